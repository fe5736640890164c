// Quadrics and the shared ParametricSurface machinery: RISpec formulas, parameter ranges,
// orientation, conservative bounds, area convergence, primvars, degenerate input, dice rates.
#include "reyes/quadrics.h"
#include "surface_test_helpers.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

using test::default_attributes;
using test::dice;
using test::grid_area;

const Mat4f k_identity(1.0f);

std::unique_ptr<Primitive> sphere(float r, float zmin, float zmax, float tmax,
                                  const PrimvarList& pv = {}, const Mat4f& m = k_identity,
                                  bool reverse = false) {
    return make_sphere(default_attributes(reverse), 1, m, r, zmin, zmax, tmax, pv);
}

TEST(Quadrics, SpherePositionsFollowRispecFormula) {
    const float r = 2.0f, zmin = -1.0f, zmax = 1.5f, tmax = 300.0f;
    const auto prim = sphere(r, zmin, zmax, tmax);
    ASSERT_TRUE(prim);
    const float phimin = std::asin(zmin / r), phimax = std::asin(zmax / r);
    Pcg32 rng(1);
    for (int i = 0; i < 200; ++i) {
        const float u = rng.next_float(), v = rng.next_float();
        const SurfacePoint sp = test::as_surface(*prim).eval(u, v);
        const float phi = phimin + v * (phimax - phimin), theta = u * radians(tmax);
        EXPECT_NEAR(sp.P.x, r * std::cos(theta) * std::cos(phi), 1e-5f);
        EXPECT_NEAR(sp.P.y, r * std::sin(theta) * std::cos(phi), 1e-5f);
        EXPECT_NEAR(sp.P.z, r * std::sin(phi), 1e-5f);
    }
}

TEST(Quadrics, EachQuadricSatisfiesItsImplicitEquation) {
    Pcg32 rng(2);
    const PrimvarList none;
    const auto a = default_attributes();
    const Mat4f I(1.0f);
    struct Case {
        std::unique_ptr<Primitive> prim;
        std::function<float(Vec3f, float, float)> residual;  // 0 on the surface
    };
    std::vector<Case> cases;
    cases.push_back({make_disk(a, 1, I, 0.5f, 2.0f, 270.0f, none),
                     [](Vec3f p, float u, float v) {
                         return std::abs(p.z - 0.5f) + std::abs(glm::length(Vec2f(p)) - 2 * (1 - v)) +
                                std::abs(wrap_angle(std::atan2(p.y, p.x) - u * radians(270.0f))) *
                                    (1 - v);
                     }});
    cases.push_back({make_cylinder(a, 1, I, 1.5f, -1.0f, 2.0f, 360.0f, none),
                     [](Vec3f p, float, float v) {
                         return std::abs(glm::length(Vec2f(p)) - 1.5f) +
                                std::abs(p.z - (-1.0f + 3.0f * v));
                     }});
    cases.push_back({make_cone(a, 1, I, 3.0f, 1.0f, 360.0f, none), [](Vec3f p, float, float) {
                         return std::abs(p.z - 3.0f * (1.0f - glm::length(Vec2f(p)) / 1.0f));
                     }});
    cases.push_back({make_paraboloid(a, 1, I, 2.0f, 0.5f, 3.0f, 360.0f, none),
                     [](Vec3f p, float, float) {
                         return std::abs(p.z / 3.0f - glm::dot(Vec2f(p), Vec2f(p)) / 4.0f);
                     }});
    cases.push_back({make_hyperboloid(a, 1, I, Vec3f(1, -1, -1), Vec3f(1, 1, 1), 360.0f, none),
                     [](Vec3f p, float, float) {
                         // Rotating the line x=1, y=z about z gives x^2 + y^2 - z^2 = 1.
                         return std::abs(p.x * p.x + p.y * p.y - p.z * p.z - 1.0f);
                     }});
    cases.push_back({make_torus(a, 1, I, 3.0f, 1.0f, 0.0f, 360.0f, 360.0f, none),
                     [](Vec3f p, float, float) {
                         return std::abs(sqr(glm::length(Vec2f(p)) - 3.0f) + p.z * p.z - 1.0f);
                     }});
    for (size_t c = 0; c < cases.size(); ++c) {
        ASSERT_TRUE(cases[c].prim) << c;
        for (int i = 0; i < 200; ++i) {
            const float u = rng.next_float(), v = rng.next_float();
            const Vec3f p = test::as_surface(*cases[c].prim).eval(u, v).P;
            EXPECT_LT(cases[c].residual(p, u, v), 2e-5f) << "case " << c << " at " << u << "," << v;
        }
    }
}

TEST(Quadrics, NormalsPointOutwardAndAreUnit) {
    const auto a = default_attributes();
    const PrimvarList none;
    const Mat4f I(1.0f);
    // Sphere: N = P / r exactly, including the poles.
    {
        const Grid g = dice(*sphere(2.0f, -2.0f, 2.0f, 360.0f), 16, 16);
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-5f);
            EXPECT_GT(glm::dot(g.N[k], g.P[k] / 2.0f), 0.999f) << k;
        }
    }
    // Cylinder radial, disk +z, torus away from the tube centre, cone / paraboloid / hyperboloid
    // away from the axis.
    std::vector<std::pair<std::unique_ptr<Primitive>, std::function<Vec3f(Vec3f)>>> cases;
    cases.emplace_back(make_cylinder(a, 1, I, 1.0f, 0.0f, 1.0f, 360.0f, none),
                       [](Vec3f p) { return glm::normalize(Vec3f(p.x, p.y, 0)); });
    cases.emplace_back(make_disk(a, 1, I, 1.0f, 1.0f, 360.0f, none),
                       [](Vec3f) { return Vec3f(0, 0, 1); });
    cases.emplace_back(make_torus(a, 1, I, 3.0f, 1.0f, 0.0f, 360.0f, 360.0f, none), [](Vec3f p) {
        return glm::normalize(p - 3.0f * glm::normalize(Vec3f(p.x, p.y, 0)));
    });
    cases.emplace_back(make_cone(a, 1, I, 1.0f, 1.0f, 360.0f, none), [](Vec3f p) {
        // The cone z = 1 - r has outward normal (x/r, y/r, 1) / sqrt(2); at the apex the
        // normal is the limit along the diced meridian (theta = u * thetamax), never NaN.
        const float r = glm::length(Vec2f(p));
        return r > 0 ? glm::normalize(Vec3f(p.x / r, p.y / r, 1.0f)) : Vec3f(0, 0, 0);
    });
    for (size_t c = 0; c < cases.size(); ++c) {
        const Grid g = dice(*cases[c].first, 12, 12);
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-5f);
            const Vec3f expected = cases[c].second(g.P[k]);
            if (expected == Vec3f(0.0f)) {
                EXPECT_NEAR(g.N[k].z, std::sqrt(0.5f), 1e-3f) << "cone apex";
                continue;
            }
            EXPECT_GT(glm::dot(g.N[k], expected), 0.999f) << c << " vertex " << k;
        }
    }
    for (auto* prim : {make_paraboloid(a, 1, I, 1.0f, 0.0f, 2.0f, 360.0f, none).release(),
                       make_hyperboloid(a, 1, I, Vec3f(1, -1, -1), Vec3f(1, 1, 1), 360.0f, none)
                           .release()}) {
        std::unique_ptr<Primitive> owner(prim);
        const Grid g = dice(*prim, 12, 12);
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_TRUE(is_finite(g.N[k]));
            EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-5f);
            const Vec2f radial(g.P[k]);
            if (glm::length(radial) > 1e-3f) {
                EXPECT_GT(glm::dot(Vec2f(g.N[k]), radial), 0.0f);
            }
        }
    }
}

TEST(Quadrics, ReverseOrientationAndNegativeSweepFlipNormals) {
    const Grid out = dice(*sphere(1, -1, 1, 360), 8, 8);
    const Grid rev = dice(*sphere(1, -1, 1, 360, {}, k_identity, true), 8, 8);
    const Grid neg = dice(*sphere(1, -1, 1, -360), 8, 8);
    for (int k = 0; k < out.vertex_count(); ++k) {
        EXPECT_GT(glm::dot(out.N[k], out.P[k]), 0.99f);
        EXPECT_LT(glm::dot(rev.N[k], rev.P[k]), -0.99f);
        EXPECT_LT(glm::dot(neg.N[k], neg.P[k]), -0.99f);
    }
    // A mirroring transform turns dP/du x dP/dv inwards; reverse_orientation (which the scene
    // builder sets when the handedness and Orientation disagree) turns it out again.
    const Mat4f mirror = glm::scale(Mat4f(1.0f), Vec3f(-1, 1, 1));
    const Grid m = dice(*sphere(1, -1, 1, 360, {}, mirror, false), 8, 8);
    const Grid mr = dice(*sphere(1, -1, 1, 360, {}, mirror, true), 8, 8);
    for (int k = 0; k < m.vertex_count(); ++k) {
        EXPECT_LT(glm::dot(m.N[k], m.P[k]), -0.99f);
        EXPECT_GT(glm::dot(mr.N[k], mr.P[k]), 0.99f);
    }
}

TEST(Quadrics, ZAndThetaRangesAreRespected) {
    const Grid g = dice(*sphere(2.0f, -0.5f, 1.0f, 120.0f), 32, 32);
    float zlo = 1e9f, zhi = -1e9f, tlo = 1e9f, thi = -1e9f;
    for (const Vec3f& p : g.P) {
        zlo = std::min(zlo, p.z);
        zhi = std::max(zhi, p.z);
        const float t = std::atan2(p.y, p.x);
        tlo = std::min(tlo, t);
        thi = std::max(thi, t);
    }
    EXPECT_NEAR(zlo, -0.5f, 1e-5f);
    EXPECT_NEAR(zhi, 1.0f, 1e-5f);
    EXPECT_NEAR(tlo, 0.0f, 1e-5f);
    EXPECT_NEAR(thi, radians(120.0f), 1e-5f);
    // Negative thetamax sweeps clockwise: angles in [-120, 0] degrees.
    const Grid n = dice(*sphere(2.0f, -2.0f, 2.0f, -120.0f), 16, 16);
    for (const Vec3f& p : n.P)
        if (glm::length(Vec2f(p)) > 1e-4f) {
            EXPECT_LE(std::atan2(p.y, p.x), 1e-5f);
            EXPECT_GE(std::atan2(p.y, p.x), -radians(120.0f) - 1e-5f);
        }
    // zmin / zmax beyond the radius clamp to the poles.
    const Grid c = dice(*sphere(1.0f, -5.0f, 5.0f, 360.0f), 8, 8);
    EXPECT_NEAR(c.P[0].z, -1.0f, 1e-6f);
    EXPECT_NEAR(c.P.back().z, 1.0f, 1e-6f);
}

TEST(Quadrics, DicedAreaConvergesToAnalyticArea) {
    const auto a = default_attributes();
    const PrimvarList none;
    const Mat4f I(1.0f);
    const double pi = 3.14159265358979323846;
    struct Case {
        const char* name;
        std::unique_ptr<Primitive> prim;
        double area;
    };
    std::vector<Case> cases;
    cases.push_back({"sphere", sphere(1.5f, -1.5f, 1.5f, 360.0f), 4 * pi * 1.5 * 1.5});
    cases.push_back({"sphere zone", sphere(2.0f, -0.5f, 1.0f, 90.0f), 2 * pi * 2.0 * 1.5 / 4});
    cases.push_back({"disk", make_disk(a, 1, I, 0.0f, 2.0f, 360.0f, none), pi * 4});
    cases.push_back({"cylinder", make_cylinder(a, 1, I, 1.0f, 0.0f, 3.0f, 180.0f, none), pi * 3});
    cases.push_back({"cone", make_cone(a, 1, I, 2.0f, 1.0f, 360.0f, none), pi * std::sqrt(5.0)});
    // Paraboloid z = h (r / R)^2: A = pi R / (6 h^2) ((R^2 + 4 h^2)^1.5 - R^3).
    cases.push_back({"paraboloid", make_paraboloid(a, 1, I, 1.0f, 0.0f, 2.0f, 360.0f, none),
                     pi / (6 * 4.0) * (std::pow(1.0 + 16.0, 1.5) - 1.0)});
    // A hyperboloid through (1,0,0) and (0,0,1) is a unit cone of height 1.
    cases.push_back({"hyperboloid", make_hyperboloid(a, 1, I, Vec3f(1, 0, 0), Vec3f(0, 0, 1),
                                                     360.0f, none),
                     pi * std::sqrt(2.0)});
    cases.push_back({"torus", make_torus(a, 1, I, 3.0f, 1.0f, 0.0f, 360.0f, 360.0f, none),
                     4 * pi * pi * 3.0});
    cases.push_back({"torus half", make_torus(a, 1, I, 3.0f, 1.0f, -90.0f, 90.0f, 360.0f, none),
                     2 * pi * pi * 1.0 * 3.0 + 4 * pi * 1.0});
    for (const Case& c : cases) {
        ASSERT_TRUE(c.prim) << c.name;
        const double e16 = std::abs(grid_area(dice(*c.prim, 16, 16)) - c.area) / c.area;
        const double e128 = std::abs(grid_area(dice(*c.prim, 128, 128)) - c.area) / c.area;
        EXPECT_LT(e128, 5e-4) << c.name;
        EXPECT_LT(e128, e16 * 0.1 + 1e-6) << c.name;  // converging, second order
    }
}

TEST(Quadrics, BoundsContainEveryDicedVertexUnderRandomTransforms) {
    Pcg32 rng(3);
    const PrimvarList none;
    for (int i = 0; i < 12; ++i) {
        const Mat4f m = test::random_transform(rng, i);
        const auto a = default_attributes();
        const float t = i % 2 ? 360.0f : 37.0f + 300.0f * rng.next_float();
        const float ts = i % 4 == 1 ? -t : t;
        std::vector<std::pair<const char*, std::unique_ptr<Primitive>>> prims;
        prims.emplace_back("sphere", make_sphere(a, 1, m, 1.3f, -0.7f, 1.1f, ts, none));
        prims.emplace_back("disk", make_disk(a, 1, m, 0.3f, 1.2f, ts, none));
        prims.emplace_back("cylinder", make_cylinder(a, 1, m, 0.8f, -1.0f, 0.5f, ts, none));
        prims.emplace_back("cone", make_cone(a, 1, m, 1.5f, 0.7f, ts, none));
        prims.emplace_back("paraboloid", make_paraboloid(a, 1, m, 1.0f, 0.2f, 1.7f, ts, none));
        prims.emplace_back("hyperboloid", make_hyperboloid(a, 1, m, Vec3f(1, -1, -1),
                                                           Vec3f(-0.5f, 1, 1), ts, none));
        prims.emplace_back("hyperboloid through axis",
                           make_hyperboloid(a, 1, m, Vec3f(1, 1, -1), Vec3f(-1, -1, 1), ts, none));
        prims.emplace_back("torus", make_torus(a, 1, m, 1.0f, 0.4f, -120.0f, 200.0f, ts, none));
        for (const auto& [name, p] : prims) {
            ASSERT_TRUE(p) << name;
            test::expect_bounds_conservative(*p, 100 + i, std::string(name) + " #" +
                                                              std::to_string(i));
        }
    }
}

TEST(Quadrics, PrimvarsInterpolateByStorageClass) {
    PrimvarList pv;
    pv.push_back({"Cs", Interp::varying, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1}});
    pv.push_back({"Os", Interp::constant, 3, {0.5f, 0.25f, 0.125f}});
    pv.push_back({"s", Interp::vertex, 1, {0, 1, 0, 1}});
    pv.push_back({"t", Interp::uniform, 1, {7}});
    pv.push_back({"st", Interp::facevarying, 2, {0, 0, 1, 0, 0, 1, 1, 1}});
    const auto prim = sphere(1, -1, 1, 360, pv);
    const Grid g = dice(*prim, 4, 4);
    // Corners in (u,v) order (0,0) (1,0) (0,1) (1,1).
    EXPECT_EQ(g.Cs[g.index(0, 0)], Color3f(1, 0, 0));
    EXPECT_EQ(g.Cs[g.index(4, 0)], Color3f(0, 1, 0));
    EXPECT_EQ(g.Cs[g.index(0, 4)], Color3f(0, 0, 1));
    EXPECT_EQ(g.Cs[g.index(4, 4)], Color3f(1, 1, 1));
    // Bilinear in between.
    const Color3f mid = g.Cs[g.index(2, 2)];
    EXPECT_NEAR(mid.x, 0.5f, 1e-6f);
    EXPECT_NEAR(mid.y, 0.5f, 1e-6f);
    EXPECT_NEAR(mid.z, 0.5f, 1e-6f);
    for (const Color3f& o : g.Os) EXPECT_EQ(o, Color3f(0.5f, 0.25f, 0.125f));
    const GridPrimvar* s = g.find_primvar("s");
    const GridPrimvar* t = g.find_primvar("t");
    const GridPrimvar* st = g.find_primvar("st");
    ASSERT_TRUE(s && t && st);
    EXPECT_EQ(st->components, 2);
    for (int k = 0; k < g.vertex_count(); ++k) {
        EXPECT_NEAR(s->values[k], g.u[k], 1e-6f);
        EXPECT_EQ(t->values[k], 7.0f);
        EXPECT_NEAR(st->values[2 * k], g.u[k], 1e-6f);
        EXPECT_NEAR(st->values[2 * k + 1], g.v[k], 1e-6f);
    }
    // A split piece interpolates the same variables over its sub-range.
    const auto piece = test::as_surface(*prim).with_range(Bounds2f(Vec2f(0.5f, 0), Vec2f(1, 1)), 9);
    const Grid h = dice(*piece, 2, 2);
    EXPECT_EQ(h.Cs[h.index(2, 0)], Color3f(0, 1, 0));
    EXPECT_NEAR(h.u[0], 0.5f, 1e-7f);
    // Too few values: the variable is ignored, not read out of range.
    PrimvarList short_list;
    short_list.push_back({"Cs", Interp::varying, 3, {1, 0, 0}});
    const Grid d = dice(*sphere(1, -1, 1, 360, short_list), 2, 2);
    for (const Color3f& c : d.Cs) EXPECT_EQ(c, Color3f(1.0f));
}

TEST(Quadrics, DegenerateInputGivesNothingOrFiniteGrids) {
    const auto a = default_attributes();
    const PrimvarList none;
    const Mat4f I(1.0f);
    EXPECT_EQ(sphere(0.0f, -1, 1, 360), nullptr);
    EXPECT_EQ(sphere(1.0f, 0.5f, 0.5f, 360), nullptr);
    EXPECT_EQ(sphere(1.0f, -1, 1, 0), nullptr);
    EXPECT_EQ(sphere(NAN, -1, 1, 360), nullptr);
    EXPECT_EQ(make_disk(a, 1, I, 0, 0, 360, none), nullptr);
    EXPECT_EQ(make_cylinder(a, 1, I, 1, 1, 1, 360, none), nullptr);
    EXPECT_EQ(make_paraboloid(a, 1, I, 1, 0, 0, 360, none), nullptr);
    EXPECT_EQ(make_hyperboloid(a, 1, I, Vec3f(0, 0, 0), Vec3f(0, 0, 1), 360, none), nullptr);
    EXPECT_EQ(make_torus(a, 1, I, 1, 0, 0, 360, 360, none), nullptr);
    Mat4f bad(1.0f);
    bad[3][0] = INFINITY;
    EXPECT_EQ(sphere(1, -1, 1, 360, {}, bad), nullptr);
    // Surfaces that collapse in places still dice to finite values and unit normals.
    std::vector<std::unique_ptr<Primitive>> prims;
    prims.push_back(make_cone(a, 1, I, 0.0f, 1.0f, 360, none));         // flat cone = disk
    prims.push_back(make_paraboloid(a, 1, I, 1.0f, 0.0f, 1.0f, 360, none));  // apex
    prims.push_back(make_torus(a, 1, I, 0.0f, 1.0f, 0, 360, 360, none));     // horn torus
    prims.push_back(make_hyperboloid(a, 1, I, Vec3f(1, 1, 0), Vec3f(-1, -1, 0), 360, none));
    for (const auto& p : prims) {
        ASSERT_TRUE(p);
        const Grid g = dice(*p, 9, 9);
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_TRUE(is_finite(g.P[k]) && is_finite(g.N[k]));
            EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-4f);
        }
    }
}

TEST(Quadrics, DiceRateFollowsShadingRateAndGridSize) {
    CameraDesc cd;
    cd.xres = cd.yres = 512;
    cd.projection = ProjectionKind::perspective;
    cd.fov_deg = 90.0f;
    const Camera cam(cd);
    DiceContext ctx;
    ctx.camera = &cam;
    ctx.max_grid_size = 1 << 20;
    // A cylinder facing the camera: radius 1 at distance 10 spans ~ 2 / 10 * 256 = 51 pixels
    // wide; its u direction is the half circumference seen in projection.
    const Mat4f m = glm::translate(Mat4f(1.0f), Vec3f(0, 0, 10));
    auto attrs = std::make_shared<Attributes>();
    attrs->shading_rate = 4.0f;  // micropolygon edge 2 pixels
    const auto flat = make_disk(attrs, 1, m, 0.0f, 1.0f, 360.0f, {});
    const auto rate = flat->dice_rate(ctx);
    ASSERT_TRUE(rate);
    // Disk seen face-on: v runs the radius (25.6 pixels -> 13 at edge 2), u the circumference
    // (2 pi 25.6 = 161 pixels -> ~81; the 5-point estimate sees the inscribed polygon, 145 px).
    EXPECT_EQ(rate->y, 13);
    EXPECT_GE(rate->x, 70);
    EXPECT_LE(rate->x, 81);
    attrs->shading_rate = 1.0f;
    const auto fine = flat->dice_rate(ctx);
    ASSERT_TRUE(fine);
    EXPECT_EQ(fine->y, 26);
    // The grid-size limit forces a split; the two halves each need about half the grid.
    ctx.max_grid_size = 256;
    EXPECT_FALSE(flat->dice_rate(ctx));
    std::vector<std::unique_ptr<Primitive>> kids;
    flat->split(ctx, kids);
    ASSERT_EQ(kids.size(), 2u);
    EXPECT_NE(kids[0]->id(), kids[1]->id());
    EXPECT_NEAR(test::total_area(kids, 64), grid_area(dice(*flat, 128, 64)), 1e-3);
    // A piece straddling the eye plane cannot be measured: split, never diced.
    const auto around_eye = make_sphere(attrs, 1, Mat4f(1.0f), 1.0f, -1, 1, 360, {});
    EXPECT_FALSE(around_eye->dice_rate(ctx));
}

}  // namespace
}  // namespace tress
