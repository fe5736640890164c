// NuPatch (reyes/nurbs.h): the Bezier-knot NuPatch is the bicubic Patch, uniform knots are the
// b-spline PatchMesh, order 2 is the bilinear patch, rational circles lie on their circle with
// quotient-rule derivatives, bounds are conservative, vertex / uniform / varying values land
// where RISpec puts them, and bad knots are located errors.
#include "reyes/nurbs.h"

#include <fmt/format.h>

#include <cmath>

#include "reyes/patch_mesh.h"
#include "reyes/patches.h"
#include "support/render_helpers.h"
#include "surface_test_helpers.h"

namespace tress::test {
namespace {

uint64_t g_id = 1;
uint64_t next_test_id() {
    return g_id++;
}

std::string floats(const std::vector<float>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? " " : "", v[i]);
    return s + "]";
}

// A curved nu x nv net (u fastest) in front of the camera.
std::vector<Vec3f> curved_net(int nu, int nv) {
    std::vector<Vec3f> p;
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i)
            p.push_back(Vec3f(-0.9f + 1.8f * i / float(nu - 1) + 0.05f * std::sin(3.0f * j),
                              -0.9f + 1.8f * j / float(nv - 1),
                              5.0f + 0.4f * std::sin(1.3f * i + 0.7f * j)));
    return p;
}

PrimvarData points(const std::vector<Vec3f>& p) {
    PrimvarData d{"P", Interp::vertex, 3, {}};
    for (const Vec3f& q : p) d.values.insert(d.values.end(), {q.x, q.y, q.z});
    return d;
}

std::vector<Vec4f> homogeneous(const std::vector<Vec3f>& p, const std::vector<float>& w = {}) {
    std::vector<Vec4f> h;
    for (size_t i = 0; i < p.size(); ++i) {
        const float wi = w.empty() ? 1.0f : w[i];
        h.push_back(Vec4f(p[i] * wi, wi));
    }
    return h;
}

std::vector<std::unique_ptr<Primitive>> nurbs(const NurbsDesc& d, const std::vector<Vec4f>& pw,
                                              const PrimvarList& primvars = {}) {
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    EXPECT_TRUE(
        make_nurbs_patches(default_attributes(), d, pw, primvars, next_test_id, out, &error))
        << error;
    EXPECT_EQ(error, "");
    return out;
}

NurbsDesc desc(int nu, int uorder, std::vector<float> uknot, float umin, float umax, int nv,
               int vorder, std::vector<float> vknot, float vmin, float vmax) {
    return {nu, uorder, std::move(uknot), umin, umax, nv, vorder, std::move(vknot), vmin, vmax};
}

float distance(const SurfacePoint& a, const SurfacePoint& b) {
    return std::max(
        {glm::length(a.P - b.P), glm::length(a.dPdu - b.dPdu), glm::length(a.dPdv - b.dPdv)});
}

TEST(Nurbs, BezierKnotsAreTheBicubicPatch) {
    const std::vector<Vec3f> p = curved_net(4, 4);
    const auto pieces =
        nurbs(desc(4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1, 4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1),
              homogeneous(p));
    ASSERT_EQ(pieces.size(), 1u);
    std::string error;
    const auto patch = make_patch(default_attributes(), 1, true, *named_basis("bezier"),
                                  *named_basis("bezier"), {points(p)}, &error);
    Pcg32 rng(3);
    for (int k = 0; k < 200; ++k) {
        const float u = rng.next_float(), v = rng.next_float();
        EXPECT_LT(distance(as_surface(*pieces[0]).eval(u, v), as_surface(*patch).eval(u, v)),
                  1e-5f);
    }
    // Rendered through RIB, with vertex colours (rational interpolation with unit weights).
    std::string net;
    for (const Vec3f& q : curved_net(4, 4)) net += fmt::format("{} {} {} ", q.x, q.y, q.z - 5.0f);
    std::vector<float> cs;
    for (int k = 0; k < 16; ++k) cs.insert(cs.end(), {k / 15.0f, 1.0f - k / 15.0f, (k % 4) / 3.0f});
    const std::string head = ortho_header(64, 2) +
                             "WorldBegin\nSurface \"constant\"\n"
                             "Translate 0 0 5\nRotate 25 1 0.5 0\n";
    const std::string vars =
        "\"P\" [" + net + "] \"vertex color Cs\" " + floats(cs) + "\nWorldEnd\n";
    const Image a = render_rib(head + "Patch \"bicubic\" " + vars);
    const Image b =
        render_rib(head + "NuPatch 4 4 [0 0 0 0 1 1 1 1] 0 1 4 4 [0 0 0 0 1 1 1 1] 0 1 " + vars);
    EXPECT_GT(channel_sum(a, 3), 100.0);
    // Bit for bit: a non-rational cubic span sums the same Bernstein terms as BicubicPatch.
    EXPECT_TRUE(identical(a, b));
}

TEST(Nurbs, UniformCubicKnotsAreTheBsplinePatchMesh) {
    // 6 x 5 points on uniform knots 0..9 and 0..8 over their full domains [3, 6] x [3, 5]: three
    // by two knot spans, each the uniform b-spline patch of its 4 x 4 points.
    const std::vector<Vec3f> p = curved_net(6, 5);
    const auto pieces = nurbs(
        desc(6, 4, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, 3, 6, 5, 4, {0, 1, 2, 3, 4, 5, 6, 7, 8}, 3, 5),
        homogeneous(p));
    PatchMeshDesc m;
    m.bicubic = true;
    m.nu = 6, m.nv = 5;
    m.ubasis = m.vbasis = *named_basis("b-spline");
    std::vector<std::unique_ptr<Primitive>> patches;
    std::string error;
    ASSERT_TRUE(
        make_patch_mesh(default_attributes(), m, {points(p)}, next_test_id, patches, &error));
    ASSERT_EQ(pieces.size(), 6u);
    ASSERT_EQ(patches.size(), 6u);
    Pcg32 rng(4);
    for (size_t k = 0; k < 6; ++k)
        for (int t = 0; t < 50; ++t) {
            const float u = rng.next_float(), v = rng.next_float();
            EXPECT_LT(
                distance(as_surface(*pieces[k]).eval(u, v), as_surface(*patches[k]).eval(u, v)),
                2e-5f)
                << "span " << k;
        }
    // A sub-range [3.5, 5.25] x [3, 5]: pieces [3.5, 4], [4, 5], [5, 5.25] of the first row.
    const auto part = nurbs(desc(6, 4, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, 3.5f, 5.25f, 5, 4,
                                 {0, 1, 2, 3, 4, 5, 6, 7, 8}, 3, 5),
                            homogeneous(p));
    ASSERT_EQ(part.size(), 6u);
    for (float v : {0.0f, 0.3f, 1.0f}) {
        EXPECT_LT(glm::length(as_surface(*part[0]).eval(0, v).P -
                              as_surface(*patches[0]).eval(0.5f, v).P),
                  2e-5f);
        EXPECT_LT(
            glm::length(as_surface(*part[0]).eval(1, v).P - as_surface(*patches[0]).eval(1, v).P),
            2e-5f);
        EXPECT_LT(glm::length(as_surface(*part[2]).eval(1, v).P -
                              as_surface(*patches[2]).eval(0.25f, v).P),
                  2e-5f);
        EXPECT_LT(glm::length(as_surface(*part[2]).eval(0.5f, v).P -
                              as_surface(*patches[2]).eval(0.125f, v).P),
                  2e-5f);
    }
}

TEST(Nurbs, OrderTwoIsTheBilinearPatch) {
    const std::vector<Vec3f> p = {
        {-0.8f, -0.7f, 5}, {0.7f, -0.8f, 5.3f}, {-0.6f, 0.8f, 4.8f}, {0.9f, 0.6f, 5.1f}};
    const auto pieces =
        nurbs(desc(2, 2, {0, 0, 1, 1}, 0, 1, 2, 2, {0, 0, 1, 1}, 0, 1), homogeneous(p));
    ASSERT_EQ(pieces.size(), 1u);
    const BilinearPatch bl(default_attributes(), 1, {p[0], p[1], p[2], p[3]});
    Pcg32 rng(5);
    for (int k = 0; k < 100; ++k) {
        const float u = rng.next_float(), v = rng.next_float();
        EXPECT_LT(distance(as_surface(*pieces[0]).eval(u, v), bl.eval(u, v)), 1e-5f);
    }
}

// A full circle of radius r in z = z0..z1 (9 points, quadratic rational arcs of 90 degrees,
// weights 1 and sqrt(2)/2) as a cylinder: order 3 x order 2.
std::vector<Vec4f> cylinder_net(float r, float z0, float z1) {
    const float c = std::sqrt(0.5f);
    const float xy[9][3] = {{1, 0, 1},   {1, 1, c},  {0, 1, 1},  {-1, 1, c}, {-1, 0, 1},
                            {-1, -1, c}, {0, -1, 1}, {1, -1, c}, {1, 0, 1}};
    std::vector<Vec4f> pw;
    for (float z : {z0, z1})
        for (const auto& q : xy) pw.push_back(Vec4f(Vec3f(r * q[0], r * q[1], z) * q[2], q[2]));
    return pw;
}

const std::vector<float> k_circle_knots = {0,    0,     0,     0.25f, 0.25f, 0.5f,
                                           0.5f, 0.75f, 0.75f, 1,     1,     1};

TEST(Nurbs, RationalCylinderLiesOnTheCylinder) {
    // The whole circle and a sub-range that cuts two arcs (knot insertion on rational controls).
    for (const auto& [lo, hi, spans] : {std::tuple{0.0f, 1.0f, 4u}, std::tuple{0.1f, 0.6f, 3u}}) {
        const auto pieces = nurbs(desc(9, 3, k_circle_knots, lo, hi, 2, 2, {0, 0, 1, 1}, 0, 1),
                                  cylinder_net(0.7f, 4.0f, 6.0f));
        ASSERT_EQ(pieces.size(), spans);
        Pcg32 rng(6);
        for (size_t k = 0; k < pieces.size(); ++k) {
            const auto& s = as_surface(*pieces[k]);
            for (int t = 0; t < 100; ++t) {
                const float u = rng.next_float(), v = rng.next_float();
                const SurfacePoint sp = s.eval(u, v);
                EXPECT_NEAR(std::hypot(sp.P.x, sp.P.y), 0.7f, 1e-5f);
                EXPECT_NEAR(sp.P.z, 4.0f + 2.0f * v, 1e-5f);
                // Quotient-rule derivatives against central differences.
                const float h = 1e-3f;
                const float ua = std::max(u - h, 0.0f), ub = std::min(u + h, 1.0f);
                const Vec3f du = (s.eval(ub, v).P - s.eval(ua, v).P) / (ub - ua);
                EXPECT_LT(glm::length(du - sp.dPdu), 2e-3f * glm::length(sp.dPdu));
                EXPECT_LT(glm::length(sp.dPdv - Vec3f(0, 0, 2)), 1e-5f);
            }
            // Pieces tile the range: each ends where the next starts.
            if (k + 1 < pieces.size()) {
                const Vec3f next = as_surface(*pieces[k + 1]).eval(0, 0.5f).P;
                EXPECT_LT(glm::length(s.eval(1, 0.5f).P - next), 1e-5f);
            }
            expect_bounds_conservative(*pieces[k], 40 + k, "rational cylinder span");
        }
        // The first piece starts at parameter lo: for lo = 0.1 inside the first 90-degree arc,
        // angle = atan2 of the quadratic rational arc at local t = 0.4.
        const Vec3f start = as_surface(*pieces[0]).eval(0, 0).P;
        const float t = lo / 0.25f, c = std::sqrt(0.5f);
        const float w = (1 - t) * (1 - t) + 2 * t * (1 - t) * c + t * t;
        const float x = ((1 - t) * (1 - t) + 2 * t * (1 - t) * c) / w,
                    y = (2 * t * (1 - t) * c + t * t) / w;
        EXPECT_NEAR(std::atan2(start.y, start.x), std::atan2(y, x), 1e-5f);
    }
}

TEST(Nurbs, RationalDiskCoversItsArea) {
    // The circle of radius 0.8 swept from its centre (a collapsed row): a disk in the image
    // plane, rendered through RIB with Pw.
    std::string pw;
    const float c = std::sqrt(0.5f);
    const float xy[9][3] = {{1, 0, 1},   {1, 1, c},  {0, 1, 1},  {-1, 1, c}, {-1, 0, 1},
                            {-1, -1, c}, {0, -1, 1}, {1, -1, c}, {1, 0, 1}};
    for (float r : {0.0f, 0.8f})
        for (const auto& q : xy)
            pw += fmt::format("{} {} 0 {} ", r * q[0] * q[2], r * q[1] * q[2], q[2]);
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\n"
                            "Translate 0.03 -0.02 5\nNuPatch 9 3 " +
                            floats(k_circle_knots) + " 0 1 2 2 [0 0 1 1] 0 1 \"Pw\" [" + pw +
                            "]\nWorldEnd\n";
    const double expected = k_pi * 0.64 * 100.0 * 100.0;
    EXPECT_NEAR(channel_sum(render_rib(rib), 3), expected, 0.005 * expected);
}

TEST(Nurbs, VariablesLandOnTheirSpans) {
    // Two spans along u (knots 0 0 0.5 1 1, order 2, 3 x 2 points): uniform colours one per span,
    // varying values at the 3 x 2 span corners, vertex values interpolated like P.
    const std::vector<Vec3f> p = {{0, 0, 5}, {1, 0, 5}, {3, 0, 5}, {0, 1, 5}, {1, 1, 5}, {3, 1, 5}};
    PrimvarList pv = {{"Cs", Interp::uniform, 3, {1, 0, 0, 0, 0, 1}},
                      {"f", Interp::varying, 1, {0, 10, 20, 30, 40, 50}},
                      {"px", Interp::vertex, 1, {0, 1, 3, 0, 1, 3}}};
    // The range [0.25, 1] cuts the first span in half.
    const auto pieces = nurbs(desc(3, 2, {0, 0, 0.5f, 1, 1}, 0.25f, 1, 2, 2, {0, 0, 1, 1}, 0, 1),
                              homogeneous(p), pv);
    ASSERT_EQ(pieces.size(), 2u);
    const Grid a = dice(*pieces[0], 2, 2), b = dice(*pieces[1], 2, 2);
    for (const Color3f& c : a.Cs) EXPECT_EQ(c, Color3f(1, 0, 0));
    for (const Color3f& c : b.Cs) EXPECT_EQ(c, Color3f(0, 0, 1));
    const GridPrimvar* fa = a.find_primvar("f");
    const GridPrimvar* fb = b.find_primvar("f");
    ASSERT_TRUE(fa && fb);
    // Piece 0 spans [0.25, 0.5]: corner values 5 and 10 at v = 0, 35 and 40 at v = 1.
    EXPECT_NEAR(fa->values[a.index(0, 0)], 5.0f, 1e-5f);
    EXPECT_NEAR(fa->values[a.index(2, 0)], 10.0f, 1e-5f);
    EXPECT_NEAR(fa->values[a.index(0, 2)], 35.0f, 1e-5f);
    EXPECT_NEAR(fb->values[b.index(2, 2)], 50.0f, 1e-5f);
    EXPECT_NEAR(fb->values[b.index(1, 1)], 30.0f, 1e-5f);
    for (const Grid* g : {&a, &b}) {
        const GridPrimvar* px = g->find_primvar("px");
        ASSERT_TRUE(px);
        for (int k = 0; k < g->vertex_count(); ++k) EXPECT_NEAR(px->values[k], g->P[k].x, 1e-5f);
    }
    // Rational vertex variables follow the rational P too.
    PrimvarList x = {{"px", Interp::vertex, 1, {}}};
    for (const Vec4f& q : cylinder_net(0.7f, 4.0f, 6.0f)) x[0].values.push_back(q.x / q.w);
    for (const auto& piece : nurbs(desc(9, 3, k_circle_knots, 0.1f, 0.9f, 2, 2, {0, 0, 1, 1}, 0, 1),
                                   cylinder_net(0.7f, 4.0f, 6.0f), x)) {
        const Grid g = dice(*piece, 5, 3);
        for (int k = 0; k < g.vertex_count(); ++k)
            EXPECT_NEAR(g.find_primvar("px")->values[k], g.P[k].x, 1e-5f);
    }
}

TEST(Nurbs, InvalidInputIsRejected) {
    EXPECT_EQ(check_nurbs(
                  desc(4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1, 4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1)),
              std::nullopt);
    const auto decreasing = check_nurbs(
        desc(4, 4, {0, 0, 0, 1, 0.5f, 1, 1, 1}, 0, 1, 4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1));
    ASSERT_TRUE(decreasing);
    EXPECT_EQ(decreasing->arg, 2);
    EXPECT_EQ(decreasing->message, "uknot decreases at position 4 (0.5 after 1)");
    const auto range = check_nurbs(
        desc(4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1, 4, 4, {0, 0, 0, 0, 1, 1, 1, 1}, 0, 1.5f));
    ASSERT_TRUE(range);
    EXPECT_EQ(range->arg, 9);
    EXPECT_EQ(range->message, "vmax 1.5 is after the knots' domain [0, 1]");
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    std::vector<Vec4f> pw = homogeneous(curved_net(2, 2));
    pw[3].w = 0.0f;
    EXPECT_FALSE(make_nurbs_patches(default_attributes(),
                                    desc(2, 2, {0, 0, 1, 1}, 0, 1, 2, 2, {0, 0, 1, 1}, 0, 1), pw,
                                    {}, next_test_id, out, &error));
    EXPECT_EQ(error, "NuPatch: control point 3 has weight 0; weights must be positive and finite");
    EXPECT_TRUE(out.empty());
}

TEST(Nurbs, MalformedRequestsGiveLocatedErrors) {
    const std::string p = " \"P\" [0 0 0 1 0 0 0 1 0 1 1 0]";
    struct Case {
        std::string request, message;
    };
    const Case cases[] = {
        {"NuPatch 2 2 [0 1 0 1] 0 1 2 2 [0 0 1 1] 0 1" + p,
         "t.rib:2:13: error: uknot decreases at position 2 (0 after 1) [NuPatch]"},
        {"NuPatch 2 2 [0 0 1] 0 1 2 2 [0 0 1 1] 0 1" + p,
         "t.rib:2:13: error: uknot needs nu + uorder = 4 values, given 3 [NuPatch]"},
        {"NuPatch 2 2 [0 0 1 1] 0 1 2 2 [0 0 1 1] -1 1" + p,
         "t.rib:2:41: error: vmin -1 is before the knots' domain [0, 1] [NuPatch]"},
        {"NuPatch 2 2 [0 0 1 1] 1 1 2 2 [0 0 1 1] 0 1" + p,
         "t.rib:2:23: error: umin 1 must be less than umax 1 [NuPatch]"},
        {"NuPatch 2 2 [0 0 1 1] 0 1 2 2 [0 0 1 1] 0 1 \"Pw\" [0 0 0 1 1 0 0 1 0 1 0 -1 1 1 0 1]",
         "t.rib:2:45: error: \"Pw\" point 2 has weight -1; weights must be positive [NuPatch]"},
    };
    for (const Case& c : cases) test::expect_load_error(c.request, c.message);
    // A valid one loads silently; TrimCurve warns once that the surface stays untrimmed.
    const test::LoadedRib good = test::load_rib(
        "WorldBegin\nTrimCurve [1] [2] [0 0 1 1] [0] [1] [2] [0 1] [0 1] [1 1]\n"
        "TrimCurve [1] [2] [0 0 1 1] [0] [1] [2] [0 1] [0 1] [1 1]\n"
        "NuPatch 2 2 [0 0 1 1] 0 1 2 2 [0 0 1 1] 0 1" +
        p + "\nWorldEnd\n");
    EXPECT_TRUE(good.ok);
    ASSERT_EQ(good.messages.size(), 1u);
    EXPECT_EQ(good.messages[0],
              "t.rib:2:1: warning: TrimCurve is not supported and is ignored: "
              "NuPatch surfaces render untrimmed [TrimCurve]");
}

}  // namespace
}  // namespace tress::test
