// Bilinear and bicubic patches: known points in the bezier, b-spline, catmull-rom and power
// bases against an independent power-form evaluation, bound containment of split pieces, vertex
// primvars following the basis, input validation.
#include "reyes/patches.h"
#include "surface_test_helpers.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

using test::default_attributes;
using test::dice;

PrimvarData points(const std::vector<Vec3f>& p) {
    PrimvarData d{"P", Interp::vertex, 3, {}};
    for (const Vec3f& q : p) d.values.insert(d.values.end(), {q.x, q.y, q.z});
    return d;
}

CubicBasis basis(const char* name) { return *named_basis(name); }

// The RISpec definition evaluated directly in double: P(u,v) = sum_ij Bu_i(u) Bv_j(v) P_ij with
// basis weights [t^3 t^2 t 1] * B (B row-major as in RIB).
Vec3d power_form(const CubicBasis& bu, const CubicBasis& bv, const std::vector<Vec3f>& p,
                 double u, double v) {
    auto weights = [](const CubicBasis& b, double t, double w[4]) {
        const double T[4] = {t * t * t, t * t, t, 1};
        for (int i = 0; i < 4; ++i) {
            w[i] = 0;
            for (int k = 0; k < 4; ++k) w[i] += T[k] * b.m[k * 4 + i];
        }
    };
    double wu[4], wv[4];
    weights(bu, u, wu);
    weights(bv, v, wv);
    Vec3d r(0.0);
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) r += wu[i] * wv[j] * Vec3d(p[j * 4 + i]);
    return r;
}

std::vector<Vec3f> random_net(Pcg32& rng) {
    std::vector<Vec3f> p;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i)
            p.push_back(Vec3f(i + rng.next_float() - 0.5f, j + rng.next_float() - 0.5f,
                              5.0f + 2.0f * rng.next_float()));
    return p;
}

TEST(Patches, BicubicMatchesPowerFormInEveryBasis) {
    Pcg32 rng(5);
    const char* names[] = {"bezier", "b-spline", "catmull-rom", "hermite", "power"};
    for (const char* nu : names)
        for (const char* nv : {"bezier", "b-spline", "catmull-rom"}) {
            const std::vector<Vec3f> p = random_net(rng);
            std::string error;
            const auto prim = make_patch(default_attributes(), 1, true, basis(nu), basis(nv),
                                         {points(p)}, &error);
            ASSERT_TRUE(prim) << error;
            const auto& s = test::as_surface(*prim);
            for (int k = 0; k < 50; ++k) {
                const float u = rng.next_float(), v = rng.next_float();
                const Vec3d ref = power_form(basis(nu), basis(nv), p, u, v);
                EXPECT_LT(glm::length(Vec3d(s.eval(u, v).P) - ref), 1e-4)
                    << nu << " x " << nv << " at " << u << "," << v;
            }
        }
}

TEST(Patches, BicubicKnownPoints) {
    Pcg32 rng(6);
    const std::vector<Vec3f> p = random_net(rng);
    std::string error;
    // Bezier interpolates its four corner points.
    const auto bez = make_patch(default_attributes(), 1, true, basis("bezier"), basis("bezier"),
                                {points(p)}, &error);
    const auto& b = test::as_surface(*bez);
    EXPECT_LT(glm::length(b.eval(0, 0).P - p[0]), 1e-5f);
    EXPECT_LT(glm::length(b.eval(1, 0).P - p[3]), 1e-5f);
    EXPECT_LT(glm::length(b.eval(0, 1).P - p[12]), 1e-5f);
    EXPECT_LT(glm::length(b.eval(1, 1).P - p[15]), 1e-5f);
    // Catmull-Rom interpolates the inner four points.
    const auto cr = make_patch(default_attributes(), 1, true, basis("catmull-rom"),
                               basis("catmull-rom"), {points(p)}, &error);
    const auto& c = test::as_surface(*cr);
    EXPECT_LT(glm::length(c.eval(0, 0).P - p[5]), 1e-5f);
    EXPECT_LT(glm::length(c.eval(1, 0).P - p[6]), 1e-5f);
    EXPECT_LT(glm::length(c.eval(0, 1).P - p[9]), 1e-5f);
    EXPECT_LT(glm::length(c.eval(1, 1).P - p[10]), 1e-5f);
    // A uniform B-spline reproduces linear functions: a regular planar lattice gives
    // P(u,v) = P11 + u (P12 - P11) + v (P21 - P11), with derivatives the lattice steps.
    std::vector<Vec3f> lattice;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) lattice.push_back(Vec3f(2.0f * i, 3.0f * j, 7.0f));
    const auto bs = make_patch(default_attributes(), 1, true, basis("b-spline"),
                               basis("b-spline"), {points(lattice)}, &error);
    const auto& s = test::as_surface(*bs);
    for (float u : {0.0f, 0.3f, 1.0f})
        for (float v : {0.0f, 0.6f, 1.0f}) {
            const SurfacePoint sp = s.eval(u, v);
            EXPECT_LT(glm::length(sp.P - Vec3f(2 + 2 * u, 3 + 3 * v, 7)), 1e-5f);
            EXPECT_LT(glm::length(sp.dPdu - Vec3f(2, 0, 0)), 1e-4f);
            EXPECT_LT(glm::length(sp.dPdv - Vec3f(0, 3, 0)), 1e-4f);
        }
    // That flat patch's normal: dPdu x dPdv = +x cross +y = +z, and area 2 * 3.
    const Grid g = dice(*bs, 8, 8);
    for (const Vec3f& n : g.N) EXPECT_GT(n.z, 0.9999f);
    EXPECT_NEAR(test::grid_area(g), 6.0, 1e-4);
}

TEST(Patches, BilinearInterpolatesCornersInRispecOrder) {
    const std::vector<Vec3f> p = {{0, 0, 1}, {2, 0, 1}, {0, 1, 3}, {2, 1, 3}};
    std::string error;
    PrimvarList pv = {points(p)};
    pv.push_back({"Cs", Interp::vertex, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1}});
    const auto prim = make_patch(default_attributes(), 1, false, basis("bezier"),
                                 basis("bezier"), pv, &error);
    ASSERT_TRUE(prim) << error;
    const Grid g = dice(*prim, 2, 2);
    EXPECT_EQ(g.P[g.index(0, 0)], p[0]);
    EXPECT_EQ(g.P[g.index(2, 0)], p[1]);
    EXPECT_EQ(g.P[g.index(0, 2)], p[2]);
    EXPECT_EQ(g.P[g.index(2, 2)], p[3]);
    EXPECT_EQ(g.Cs[g.index(2, 0)], Color3f(0, 1, 0));
    EXPECT_EQ(g.Cs[g.index(1, 1)], Color3f(0.5f));
    // The plane through the corners tilts up in z with v: normal (0, -2, 1) / sqrt(5) direction.
    for (const Vec3f& n : g.N) EXPECT_GT(glm::dot(n, glm::normalize(Vec3f(0, -2, 1))), 0.9999f);
}

TEST(Patches, UserNormalReplacesTheGeometricOneAndIsNotFlipped) {
    // A flat patch in z = 1 whose supplied normals lean outwards at the corners, as a smoothed
    // mesh's would; Orientation "inside" must not flip them (it flips only the geometric normal).
    const std::vector<Vec3f> p = {{0, 0, 1}, {2, 0, 1}, {0, 2, 1}, {2, 2, 1}};
    const std::vector<Vec3f> n = {{-1, -1, -2}, {1, -1, -2}, {-1, 1, -2}, {1, 1, -2}};
    PrimvarData N{"N", Interp::varying, 3, {}};
    for (const Vec3f& q : n) N.values.insert(N.values.end(), {q.x, q.y, q.z});
    for (bool reverse : {false, true}) {
        std::string error;
        const auto prim = make_patch(default_attributes(reverse), 1, false, basis("bezier"),
                                     basis("bezier"), {points(p), N}, &error);
        ASSERT_TRUE(prim) << error;
        const Grid g = dice(*prim, 4, 4);
        for (int j = 0; j <= 4; ++j)
            for (int i = 0; i <= 4; ++i) {
                const float u = i / 4.0f, v = j / 4.0f;
                const Vec3f want = glm::normalize(glm::mix(glm::mix(n[0], n[1], u),
                                                           glm::mix(n[2], n[3], u), v));
                const Vec3f got = g.N[g.index(i, j)];
                EXPECT_NEAR(glm::length(got - want), 0.0f, 1e-5f) << i << "," << j << " " << reverse;
            }
        EXPECT_TRUE(g.primvars.empty()) << "N is the normal, not an extra variable";
    }
}

TEST(Patches, VertexPrimvarsFollowTheBasis) {
    Pcg32 rng(7);
    const std::vector<Vec3f> p = random_net(rng);
    PrimvarList pv = {points(p)};
    PrimvarData x{"px", Interp::vertex, 1, {}};
    for (const Vec3f& q : p) x.values.push_back(q.x);
    pv.push_back(x);
    pv.push_back({"st", Interp::varying, 2, {0, 0, 1, 0, 0, 1, 1, 1}});
    std::string error;
    const auto prim = make_patch(default_attributes(), 1, true, basis("b-spline"),
                                 basis("catmull-rom"), pv, &error);
    ASSERT_TRUE(prim) << error;
    const Grid g = dice(*prim, 6, 6);
    const GridPrimvar* px = g.find_primvar("px");
    const GridPrimvar* st = g.find_primvar("st");
    ASSERT_TRUE(px && st);
    for (int k = 0; k < g.vertex_count(); ++k) {
        EXPECT_NEAR(px->values[k], g.P[k].x, 1e-4f);
        EXPECT_NEAR(st->values[2 * k], g.u[k], 1e-6f);
        EXPECT_NEAR(st->values[2 * k + 1], g.v[k], 1e-6f);
    }
}

TEST(Patches, BoundsContainDicedVerticesOfEveryPiece) {
    Pcg32 rng(8);
    for (int i = 0; i < 10; ++i) {
        const Mat4f m = test::random_transform(rng, i);
        std::vector<Vec3f> p = random_net(rng);
        for (Vec3f& q : p) q = transform_point(m, q * Vec3f(1, 1, 0.2f) + Vec3f(0, 0, 3 * (q.x - 1.5f) * (q.y - 1.5f)));
        std::string error;
        const char* names[] = {"bezier", "b-spline", "catmull-rom", "hermite"};
        const auto bi = make_patch(default_attributes(), 1, true, basis(names[i % 4]),
                                   basis(names[(i + 1) % 4]), {points(p)}, &error);
        ASSERT_TRUE(bi) << error;
        test::expect_bounds_conservative(*bi, 200 + i, "bicubic");
        const auto bl = make_patch(default_attributes(), 1, false, basis("bezier"),
                                   basis("bezier"), {points({p[0], p[5], p[10], p[15]})}, &error);
        ASSERT_TRUE(bl) << error;
        test::expect_bounds_conservative(*bl, 300 + i, "bilinear");
    }
}

TEST(Patches, InvalidInputIsRejected) {
    std::string error;
    EXPECT_EQ(make_patch(default_attributes(), 1, true, basis("bezier"), basis("bezier"),
                         {points({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}})}, &error),
              nullptr);
    EXPECT_EQ(error, "Patch \"bicubic\" needs 16 vertex points P, got 4");
    EXPECT_EQ(make_patch(default_attributes(), 1, false, basis("bezier"), basis("bezier"),
                         {points({{0, 0, 0}, {1, 0, 0}, {0, NAN, 0}, {1, 1, 0}})}, &error),
              nullptr);
    EXPECT_EQ(error, "Patch: point 2 is not finite");
    // A collapsed patch (all corners equal) dices to finite values with zero-length normals.
    const auto flat = make_patch(default_attributes(), 1, false, basis("bezier"), basis("bezier"),
                                 {points({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}, {1, 1, 1}})}, &error);
    ASSERT_TRUE(flat);
    const Grid g = dice(*flat, 3, 3);
    for (int k = 0; k < g.vertex_count(); ++k) EXPECT_TRUE(is_finite(g.P[k]) && is_finite(g.N[k]));
}

}  // namespace
}  // namespace tress
