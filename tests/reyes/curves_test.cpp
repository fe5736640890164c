// Curves: basis conversion to Bezier, segment counts by RISpec's rules, periodic curves, ribbons.
#include "reyes/basis.h"
#include "reyes/curves.h"
#include "reyes/util/hash.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

// Evaluates a cubic with basis matrix m (RIB row convention) at t directly from its CVs.
Vec3f eval_basis(const std::array<float, 16>& m, const Vec3f cv[4], float t) {
    const float T[4] = {t * t * t, t * t, t, 1.0f};
    Vec3f p(0.0f);
    for (int j = 0; j < 4; ++j) {
        float w = 0.0f;
        for (int i = 0; i < 4; ++i) w += T[i] * m[i * 4 + j];
        p += w * cv[j];
    }
    return p;
}

Vec3f eval_bezier(const float* q, int stride, float t) {
    const float s = 1.0f - t;
    const float w[4] = {s * s * s, 3 * t * s * s, 3 * t * t * s, t * t * t};
    Vec3f p(0.0f);
    for (int k = 0; k < 4; ++k) p += w[k] * Vec3f(q[k * stride], q[k * stride + 1], q[k * stride + 2]);
    return p;
}

TEST(Basis, EveryNamedBasisConvertsToTheSameCurve) {
    Pcg32 rng(11);
    for (const char* name : {"bezier", "b-spline", "catmull-rom", "hermite", "power"}) {
        const CubicBasis b = *named_basis(name);
        const auto c = to_bezier_matrix(b.m);
        Vec3f cv[4];
        float q[12];
        for (int k = 0; k < 4; ++k) {
            cv[k] = Vec3f(rng.next_float(), rng.next_float(), rng.next_float());
            q[3 * k] = cv[k].x, q[3 * k + 1] = cv[k].y, q[3 * k + 2] = cv[k].z;
        }
        convert_controls(c, q, 3, 3);
        for (float t = 0.0f; t <= 1.0f; t += 0.125f) {
            const Vec3f a = eval_basis(b.m, cv, t), e = eval_bezier(q, 3, t);
            EXPECT_NEAR(glm::length(a - e), 0.0f, 1e-5f) << name << " t=" << t;
        }
    }
}

TEST(Basis, StepsFollowRISpec) {
    EXPECT_EQ(named_basis("bezier")->step, 3);
    EXPECT_EQ(named_basis("b-spline")->step, 1);
    EXPECT_EQ(named_basis("catmull-rom")->step, 1);
    EXPECT_EQ(named_basis("hermite")->step, 2);
    EXPECT_EQ(named_basis("power")->step, 4);
    EXPECT_FALSE(named_basis("nurbs"));
}

CurvesDesc line_curves(std::vector<int> nverts, bool cubic, bool periodic, const char* basis) {
    CurvesDesc d;
    d.nvertices = std::move(nverts);
    d.cubic = cubic;
    d.periodic = periodic;
    d.basis = *named_basis(basis);
    int total = 0;
    for (int n : d.nvertices) total += n;
    for (int i = 0; i < total; ++i) d.P.push_back(Vec3f(float(i), 0.5f * i, 3.0f));
    d.width = {0.1f};
    return d;
}

TEST(Curves, SegmentCountsFollowRISpec) {
    std::string err;
    // Bezier step 3: (nv - 4) / 3 + 1 segments.
    auto a = CurveData::build(line_curves({4, 7, 10}, true, false, "bezier"), &err);
    ASSERT_TRUE(a) << err;
    EXPECT_EQ(a->segment_count(0), 1);
    EXPECT_EQ(a->segment_count(1), 2);
    EXPECT_EQ(a->segment_count(2), 3);
    // B-spline step 1: nv - 3 segments; periodic: nv segments.
    auto b = CurveData::build(line_curves({6}, true, false, "b-spline"), &err);
    ASSERT_TRUE(b) << err;
    EXPECT_EQ(b->segment_count(0), 3);
    auto c = CurveData::build(line_curves({6}, true, true, "b-spline"), &err);
    ASSERT_TRUE(c) << err;
    EXPECT_EQ(c->segment_count(0), 6);
    // Linear: nv - 1, periodic nv.
    auto d = CurveData::build(line_curves({5, 2}, false, false, "bezier"), &err);
    ASSERT_TRUE(d) << err;
    EXPECT_EQ(d->segment_count(0), 4);
    EXPECT_EQ(d->segment_count(1), 1);
    auto e = CurveData::build(line_curves({5}, false, true, "bezier"), &err);
    ASSERT_TRUE(e) << err;
    EXPECT_EQ(e->segment_count(0), 5);
    // Bad counts are refused with a message.
    EXPECT_FALSE(CurveData::build(line_curves({5}, true, false, "bezier"), &err));
    EXPECT_NE(err.find("4 + 3k"), std::string::npos) << err;
    EXPECT_FALSE(CurveData::build(line_curves({3}, true, false, "b-spline"), &err));
}

TEST(Curves, PeriodicCurveClosesOnItself) {
    // A periodic b-spline over 8 CVs on a circle is a closed loop: segment ends meet.
    CurvesDesc d;
    d.nvertices = {8};
    d.cubic = true;
    d.periodic = true;
    d.basis = *named_basis("b-spline");
    for (int i = 0; i < 8; ++i) d.P.push_back(Vec3f(std::cos(i * 0.785398f), std::sin(i * 0.785398f), 3.0f));
    d.width = {0.01f};
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    const int n = data->segment_count(0);
    for (int s = 0; s < n; ++s) {
        const float* a = data->controls(data->first_segment(0) + s);
        const float* b = data->controls(data->first_segment(0) + (s + 1) % n);
        const int st = data->stride();
        EXPECT_NEAR(glm::length(eval_bezier(a, st, 1.0f) - eval_bezier(b, st, 0.0f)), 0.0f, 1e-5f);
        // A uniform cubic b-spline's segment midpoint is (P0 + 23 P1 + 23 P2 + P3) / 48.
        const float r_mid = (2.0f * std::cos(3.0f * k_pi / 8.0f) + 46.0f * std::cos(k_pi / 8.0f)) / 48.0f;
        EXPECT_NEAR(glm::length(Vec2f(eval_bezier(a, st, 0.5f))), r_mid, 1e-5f);
    }
}

TEST(Curves, VaryingWidthIsLinearPerSegmentAndRibbonFacesTheCamera) {
    CurvesDesc d = line_curves({4}, true, false, "bezier");
    d.P = {Vec3f(-1, 0, 5), Vec3f(-0.3f, 0, 5), Vec3f(0.3f, 0, 5), Vec3f(1, 0, 5)};
    d.width = {0.2f, 0.1f};
    d.width_varying = true;
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    auto attrs = std::make_shared<Attributes>();
    attrs->material = std::make_shared<Material>();
    CurveSegment seg(attrs, 1, data, 0, 0, 0.0f, 1.0f);
    CameraDesc cd;
    cd.projection = ProjectionKind::perspective;
    Camera camera(cd);
    DiceContext ctx{&camera, 256};
    Grid g;
    seg.dice(ctx, Vec2i(1, 8), g);
    ASSERT_EQ(g.nu, 2);
    ASSERT_EQ(g.nv, 9);
    for (int j = 0; j < g.nv; ++j) {
        const float t = j / 8.0f;
        const int k0 = g.index(0, j), k1 = g.index(1, j);
        EXPECT_NEAR(g.width[k0], 0.2f - 0.1f * t, 1e-5f);
        EXPECT_NEAR(glm::length(g.P[k1] - g.P[k0]), g.width[k0], 1e-4f);
        // The ribbon's sideways direction is perpendicular to the view vector and the tangent.
        const Vec3f side = glm::normalize(g.P[k1] - g.P[k0]);
        const Vec3f mid = 0.5f * (g.P[k0] + g.P[k1]);
        EXPECT_NEAR(glm::dot(side, glm::normalize(mid)), 0.0f, 1e-4f);
        EXPECT_NEAR(glm::dot(side, g.T[k0]), 0.0f, 1e-4f);
        EXPECT_GT(glm::dot(g.N[k0], -mid), 0.0f);  // faces the eye
        EXPECT_NEAR(g.v[k0], t, 1e-6f);
    }
}

TEST(Curves, SplitHalvesMatchTheWhole) {
    CurvesDesc d = line_curves({4}, true, false, "catmull-rom");
    d.P = {Vec3f(0, 0, 5), Vec3f(1, 2, 6), Vec3f(2, -1, 7), Vec3f(3, 1, 5)};
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    auto attrs = std::make_shared<Attributes>();
    CurveSegment whole(attrs, 1, data, 0, 0, 0.0f, 1.0f), left(attrs, 2, data, 0, 0, 0.0f, 0.5f),
        right(attrs, 3, data, 0, 0, 0.5f, 1.0f);
    const int st = data->stride();
    std::vector<float> qw(4 * st), ql(4 * st), qr(4 * st);
    whole.sub_controls(qw.data());
    left.sub_controls(ql.data());
    right.sub_controls(qr.data());
    for (float t = 0.0f; t <= 1.0f; t += 0.25f) {
        EXPECT_NEAR(glm::length(eval_bezier(ql.data(), st, t) - eval_bezier(qw.data(), st, 0.5f * t)), 0, 1e-5f);
        EXPECT_NEAR(glm::length(eval_bezier(qr.data(), st, t) - eval_bezier(qw.data(), st, 0.5f + 0.5f * t)), 0, 1e-5f);
    }
    // The bound of a piece contains its curve.
    const Bounds3f b = right.bound();
    for (float t = 0.0f; t <= 1.0f; t += 0.05f) EXPECT_TRUE(b.contains(eval_bezier(qr.data(), st, t)));
}

}  // namespace
}  // namespace tress
