// CurveSegment::dice (reyes/curves.cpp) against a plain dicer written from its definition: the
// sub-segment's controls (sub_controls), each row at t = j / (nv - 1) from the Bernstein
// weights, the tangent (derivative, else chord, else the previous row's), the ribbon's side
// (from N when the curve has normals, else camera-facing, else any perpendicular), the normal,
// and per vertex P = centre + (u - 0.5) width side, u = i / (nu - 1), v along the whole curve,
// width, Cs, Os, extra primitive variables and the id hash_combine({segment id, vertex index}).
// The fast path (ids' first hash round once per grid, u per column, hoisted array pointers) must
// give every array bit for bit the same, for camera-facing and oriented ribbons, varying and
// constant colours, extras, ribbons several vertices across and halves of segments.
#include "reyes/basis.h"
#include "reyes/curves.h"
#include "reyes/grid.h"
#include "reyes/util/hash.h"
#include "shading/occlusion.h"

#include <gtest/gtest.h>

#include <cstring>

namespace tress::test {
namespace {

// n b-spline strands of 6 CVs (3 segments), optionally with normals, a vertex colour, a uniform
// opacity and an extra vertex float; the first strand has coincident CVs (chord and previous
// tangents).
CurvesDesc strands(int n, bool normals, bool colours) {
    CurvesDesc d;
    d.cubic = true;
    d.basis = *named_basis("b-spline");
    Pcg32 rng(11);
    PrimvarData cs{"Cs", Interp::vertex, 3, {}}, os{"Os", Interp::uniform, 3, {}};
    PrimvarData extra{"user", Interp::vertex, 2, {}};
    for (int c = 0; c < n; ++c) {
        d.nvertices.push_back(6);
        const Vec3f root(rng.next_float() - 0.5f, rng.next_float() - 0.5f,
                         3.0f + rng.next_float());
        for (int k = 0; k < 6; ++k) {
            const Vec3f p = c == 0 ? root
                                   : root + Vec3f(0.05f * k, 0.1f * k * rng.next_float(),
                                                  0.03f * k * k);
            d.P.push_back(p);
            cs.values.insert(cs.values.end(), {0.1f * k, rng.next_float(), float(c) / n});
            extra.values.insert(extra.values.end(), {float(k), rng.next_float()});
        }
        os.values.insert(os.values.end(), {0.5f, 0.6f, 0.7f});
        for (int k = 0; k < 4; ++k) {
            d.width.push_back(0.02f + 0.003f * k);
            if (normals) d.N.push_back(glm::normalize(Vec3f(rng.next_float(), 0.3f, -1.0f)));
        }
    }
    d.width_varying = true;
    if (colours) d.primvars = {cs, os, extra};
    return d;
}

/// The definition (see the file comment), from the segment's public sub_controls().
void reference_dice(const CurveSegment& seg, const CurveData& d, int curve, int segment,
                    float t0, float t1, const Camera& camera, Vec2i rate, Grid& grid) {
    const int stride = d.stride();
    const size_t n = static_cast<size_t>(stride);
    std::vector<float> q(4 * n), value(n), dvalue(n);
    seg.sub_controls(q.data());
    const int nu = rate.x + 1, nv = rate.y + 1;
    grid.allocate(nu, nv, GridKind::hair);
    grid.primitive_id = grid.grid_id = seg.id();
    grid.primvars.clear();
    for (const CurveData::Extra& e : d.extras)
        grid.primvars.push_back(
            {e.name, e.components, std::vector<float>(size_t(nu) * nv * e.components)});
    const int local_segment = segment - d.first_segment(curve);
    const float nsegs = static_cast<float>(d.segment_count(curve));
    Vec3f previous_T(0.0f);
    for (int j = 0; j < nv; ++j) {
        const float t = j / float(nv - 1);
        float w[4], dw[4];
        bernstein(t, w, dw);
        for (int k = 0; k < stride; ++k) {
            value[k] = w[0] * q[k] + w[1] * q[stride + k] + w[2] * q[2 * stride + k] +
                       w[3] * q[3 * stride + k];
            dvalue[k] = dw[0] * q[k] + dw[1] * q[stride + k] + dw[2] * q[2 * stride + k] +
                        dw[3] * q[3 * stride + k];
        }
        const Vec3f P(value[0], value[1], value[2]);
        Vec3f T(dvalue[0], dvalue[1], dvalue[2]);
        if (!(glm::dot(T, T) > 1e-30f)) {
            T = Vec3f(q[3 * stride] - q[0], q[3 * stride + 1] - q[1], q[3 * stride + 2] - q[2]);
            if (!(glm::dot(T, T) > 1e-30f))
                T = previous_T != Vec3f(0.0f) ? previous_T : Vec3f(0, 1, 0);
        }
        T = glm::normalize(T);
        previous_T = T;
        const Vec3f view = camera.view_vector(P);
        Vec3f side(0.0f), normal(0.0f);
        if (d.ch_N >= 0) {
            const Vec3f N(value[d.ch_N], value[d.ch_N + 1], value[d.ch_N + 2]);
            side = glm::cross(N, T);
            normal = N;
        }
        if (!(glm::dot(side, side) > 1e-20f)) {
            side = glm::cross(T, view);
            normal = Vec3f(0.0f);
        }
        if (!(glm::dot(side, side) > 1e-20f)) {
            Vec3f b2;
            coordinate_system(T, side, b2);
        }
        side = glm::normalize(side);
        if (normal == Vec3f(0.0f)) {
            normal = glm::cross(side, T);
            if (glm::dot(normal, view) < 0.0f) normal = -normal;
        } else {
            normal = glm::normalize(normal - T * glm::dot(normal, T));
        }
        const float width = std::abs(value[3]);
        const Color3f Cs = d.ch_Cs >= 0
                               ? Color3f(value[d.ch_Cs], value[d.ch_Cs + 1], value[d.ch_Cs + 2])
                               : d.constant_Cs;
        const Color3f Os = d.ch_Os >= 0
                               ? Color3f(value[d.ch_Os], value[d.ch_Os + 1], value[d.ch_Os + 2])
                               : d.constant_Os;
        const float v_curve = (local_segment + glm::mix(t0, t1, t)) / nsegs;
        for (int i = 0; i < nu; ++i) {
            const float u = i / float(nu - 1);
            const int k = grid.index(i, j);
            grid.P[k] = P + ((u - 0.5f) * width) * side;
            grid.N[k] = normal;
            grid.T[k] = T;
            grid.u[k] = u;
            grid.v[k] = v_curve;
            grid.width[k] = width;
            grid.Cs[k] = Cs;
            grid.Os[k] = Os;
            grid.id[k] = hash_combine({seg.id(), uint64_t(k)});
            for (size_t e = 0; e < d.extras.size(); ++e) {
                const CurveData::Extra& ex = d.extras[e];
                float* dst = &grid.primvars[e].values[size_t(k) * ex.components];
                for (int m = 0; m < ex.components; ++m)
                    dst[m] = ex.channel >= 0 ? value[ex.channel + m] : ex.value[m];
            }
        }
    }
}

template <typename T>
void expect_same(const std::vector<T>& a, const std::vector<T>& b, const char* what, int at) {
    ASSERT_EQ(a.size(), b.size()) << what << " segment " << at;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(T)), 0)
        << what << " segment " << at;
}

TEST(CurveDice, EveryArrayMatchesThePlainDicerBitForBit) {
    CameraDesc cd;
    cd.xres = 640, cd.yres = 480;
    cd.projection = ProjectionKind::perspective;
    cd.fov_deg = 40.0f;
    const Camera camera(cd);
    DiceContext ctx{&camera, 256};
    auto attrs = std::make_shared<Attributes>();
    int diced = 0;
    for (const bool normals : {false, true})
        for (const bool colours : {false, true}) {
            std::string error;
            const std::shared_ptr<const CurveData> data =
                CurveData::build(strands(6, normals, colours), &error);
            ASSERT_TRUE(data) << error;
            EXPECT_EQ(data->ch_N >= 0, normals);
            for (int c = 0; c < data->curve_count(); ++c)
                for (int s = 0; s < data->segment_count(c); ++s) {
                    const int segment = data->first_segment(c) + s;
                    const uint64_t id = 1000 * uint64_t(c) + uint64_t(s);
                    for (const auto& [t0, t1] : {std::pair(0.0f, 1.0f), std::pair(0.25f, 0.5f)})
                        for (const Vec2i rate : {Vec2i(1, 7), Vec2i(3, 12), Vec2i(1, 1)}) {
                            const CurveSegment seg(attrs, id, data, c, segment, t0, t1, 77);
                            Grid fast, plain;
                            seg.dice(ctx, rate, fast);
                            reference_dice(seg, *data, c, segment, t0, t1, camera, rate, plain);
                            EXPECT_EQ(fast.grid_id, plain.grid_id);
                            EXPECT_EQ(fast.occluder_key, occluder_key(77, uint32_t(segment)));
                            expect_same(fast.P, plain.P, "P", segment);
                            expect_same(fast.N, plain.N, "N", segment);
                            expect_same(fast.T, plain.T, "T", segment);
                            expect_same(fast.u, plain.u, "u", segment);
                            expect_same(fast.v, plain.v, "v", segment);
                            expect_same(fast.width, plain.width, "width", segment);
                            expect_same(fast.Cs, plain.Cs, "Cs", segment);
                            expect_same(fast.Os, plain.Os, "Os", segment);
                            expect_same(fast.id, plain.id, "id", segment);
                            ASSERT_EQ(fast.primvars.size(), plain.primvars.size());
                            for (size_t e = 0; e < fast.primvars.size(); ++e)
                                expect_same(fast.primvars[e].values, plain.primvars[e].values,
                                            "extra", segment);
                            ++diced;
                        }
                }
        }
    EXPECT_EQ(diced, 4 * 6 * 3 * 2 * 3);
}

}  // namespace
}  // namespace tress::test
