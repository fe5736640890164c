// Primitive::add_occluders: curves pass their Bezier controls with radius = width / 2, normals and
// per-segment opacity; full spheres become exact spheres and everything else triangles within the
// stated chord error; castshadows off and emitters add nothing; a tessellated concave surface does
// not shadow itself under the tangent-plane rule of surface rays, yet still shadows its own far
// wall.
#include <gtest/gtest.h>

#include "reyes/basis.h"
#include "reyes/curves.h"
#include "reyes/patches.h"
#include "reyes/quadrics.h"
#include "reyes/util/hash.h"
#include "reyes/util/transform.h"
#include "shading/occlusion.h"

namespace tress {
namespace {

std::shared_ptr<const Attributes> attributes(bool casts_shadows = true,
                                             SurfaceKind kind = SurfaceKind::matte) {
    auto a = std::make_shared<Attributes>();
    a->casts_shadows = casts_shadows;
    auto m = std::make_shared<Material>();
    m->kind = kind;
    a->material = m;
    return a;
}

// Two Bezier curves (1 and 2 segments) with varying widths and varying Os.
CurvesDesc two_curves() {
    CurvesDesc d;
    d.nvertices = {4, 7};
    d.cubic = true;
    d.basis = *named_basis("bezier");
    for (int i = 0; i < 11; ++i)
        d.P.push_back(Vec3f(0.1f * i, std::sin(float(i)), 2.0f + 0.01f * i));
    d.width = {0.02f, 0.01f, 0.04f, 0.03f, 0.01f};  // varying: 2 + 3 values
    d.width_varying = true;
    PrimvarData os;
    os.name = "Os";
    os.interp = Interp::varying;
    os.components = 3;
    for (int i = 0; i < 5; ++i) os.values.insert(os.values.end(), {0.1f * i, 0.5f, 1.0f});
    d.primvars.push_back(os);
    return d;
}

TEST(Occluders, CurvesPassBezierControlsRadiiAndOpacity) {
    std::string error;
    const auto data = CurveData::build(two_curves(), &error);
    ASSERT_TRUE(data) << error;
    const CurvesPrimitive prim(attributes(), 42, data, 0, 2);
    OccluderSet set;
    prim.add_occluders(set);
    ASSERT_EQ(set.curves.size(), 1u);
    const OccluderSet::Curves& c = set.curves[0];
    EXPECT_EQ(c.id, 42u);
    EXPECT_EQ(c.first_segment, 0u);
    ASSERT_EQ(c.segment_count(), 3u);
    EXPECT_TRUE(c.normals.empty());
    const CurvesDesc d = two_curves();
    // Bezier basis: segment controls are the input points (curve 0: P0..P3, curve 1: P4..P7,
    // P7..P10); radii are the widths elevated to a cubic, halved.
    const int first_cv[3] = {0, 4, 7};
    const float w0[3] = {0.02f, 0.04f, 0.03f}, w1[3] = {0.01f, 0.03f, 0.01f};
    for (int s = 0; s < 3; ++s)
        for (int k = 0; k < 4; ++k) {
            const Vec4f cv = c.cvs[4 * s + k];
            EXPECT_NEAR(glm::length(Vec3f(cv) - d.P[first_cv[s] + k]), 0.0f, 1e-5f) << s << k;
            EXPECT_NEAR(cv.w, 0.5f * (w0[s] + (w1[s] - w0[s]) * k / 3.0f), 1e-7f) << s << k;
        }
    // Opacity per segment: the mean of its linear Os, i.e. of the two end values.
    const float os0[3] = {0.0f, 0.2f, 0.3f}, os1[3] = {0.1f, 0.3f, 0.4f};
    ASSERT_EQ(c.opacity.size(), 3u);
    for (int s = 0; s < 3; ++s) {
        EXPECT_NEAR(c.opacity[s].x, 0.5f * (os0[s] + os1[s]), 1e-6f) << s;
        EXPECT_NEAR(c.opacity[s].y, 0.5f, 1e-6f);
    }
    // A split half covers its own curves, keyed by the global segment index.
    const CurvesPrimitive half(attributes(), 42, data, 1, 2);
    OccluderSet set_half;
    half.add_occluders(set_half);
    ASSERT_EQ(set_half.curves.size(), 1u);
    EXPECT_EQ(set_half.curves[0].first_segment, 1u);
    EXPECT_EQ(set_half.curves[0].segment_count(), 2u);
}

TEST(Occluders, CurvesWithNormalsBecomeOrientedRibbonsWhereTheNormalIsUsable) {
    CurvesDesc d = two_curves();
    d.primvars.clear();
    for (int i = 0; i < 5; ++i) d.N.push_back(i == 4 ? Vec3f(0.0f) : Vec3f(0, 0, 1));
    std::string error;
    const auto data = CurveData::build(d, &error);
    ASSERT_TRUE(data) << error;
    OccluderSet set;
    CurvesPrimitive(attributes(), 7, data, 0, 2).add_occluders(set);
    // Segments 0 and 1 have normals everywhere; segment 2 ends on a zero normal (flat ribbon).
    ASSERT_EQ(set.curves.size(), 2u);
    EXPECT_EQ(set.curves[0].segment_count(), 2u);
    EXPECT_EQ(set.curves[0].normals.size(), 8u);
    EXPECT_EQ(set.curves[0].normals[5], Vec3f(0, 0, 1));
    EXPECT_EQ(set.curves[1].first_segment, 2u);
    EXPECT_TRUE(set.curves[1].normals.empty());
    EXPECT_TRUE(set.curves[0].opacity.empty());  // opaque
    std::string err;
    EXPECT_NE(OcclusionScene::build(set, &err), nullptr) << err;
}

TEST(Occluders, CastShadowsOffAndEmittersAddNothing) {
    std::string error;
    const auto data = CurveData::build(two_curves(), &error);
    OccluderSet set;
    CurvesPrimitive(attributes(false), 1, data, 0, 2).add_occluders(set);
    make_sphere(attributes(false), 2, Mat4f(1.0f), 1, -1, 1, 360, {})->add_occluders(set);
    make_sphere(attributes(false), 3, Mat4f(1.0f), 1, -1, 0.5f, 360, {})->add_occluders(set);
    make_cylinder(attributes(true, SurfaceKind::emitter), 4, Mat4f(1.0f), 1, 0, 1, 360, {})
        ->add_occluders(set);
    EXPECT_TRUE(set.empty());
    EXPECT_EQ(OcclusionScene::build(set, &error), nullptr);
    // The same primitives with shadows on add geometry.
    CurvesPrimitive(attributes(), 1, data, 0, 2).add_occluders(set);
    make_sphere(attributes(), 2, Mat4f(1.0f), 1, -1, 1, 360, {})->add_occluders(set);
    make_sphere(attributes(), 3, Mat4f(1.0f), 1, -1, 0.5f, 360, {})->add_occluders(set);
    EXPECT_EQ(set.curves.size(), 1u);
    EXPECT_EQ(set.spheres.size(), 1u);
    EXPECT_EQ(set.meshes.size(), 1u);
}

TEST(Occluders, FullSpheresAreExactUnderSimilarities) {
    const Mat4f m =
        glm::scale(glm::rotate(glm::translate(Mat4f(1.0f), Vec3f(1, 2, 3)), 0.7f, Vec3f(1, 1, 0)),
                   Vec3f(2.0f));
    OccluderSet set;
    make_sphere(attributes(), 9, m, 1.5f, -1.5f, 1.5f, 360, {})->add_occluders(set);
    ASSERT_EQ(set.spheres.size(), 1u);
    EXPECT_TRUE(set.meshes.empty());
    EXPECT_NEAR(glm::length(set.spheres[0].centre - Vec3f(1, 2, 3)), 0.0f, 1e-5f);
    EXPECT_NEAR(set.spheres[0].radius, 3.0f, 1e-5f);
    EXPECT_EQ(set.spheres[0].id, 9u);
    // A non-uniform scale makes an ellipsoid: triangles with vertices on it.
    OccluderSet ell;
    const Mat4f squash = glm::scale(Mat4f(1.0f), Vec3f(1.0f, 2.0f, 0.5f));
    make_sphere(attributes(), 10, squash, 1.0f, -1.0f, 1.0f, 360, {})->add_occluders(ell);
    ASSERT_TRUE(ell.spheres.empty());
    ASSERT_EQ(ell.meshes.size(), 1u);
    for (const Vec3f& p : ell.meshes[0].positions)
        EXPECT_NEAR(p.x * p.x + p.y * p.y / 4.0f + p.z * p.z * 4.0f, 1.0f, 1e-4f);
}

TEST(Occluders, TessellationStaysWithinItsStatedChordError) {
    // A partial sphere (radius 2 at (0, 0, 5)) becomes triangles.
    const Mat4f m = glm::translate(Mat4f(1.0f), Vec3f(0, 0, 5));
    OccluderSet set;
    make_sphere(attributes(), 3, m, 2.0f, -2.0f, 1.0f, 270, {})->add_occluders(set);
    ASSERT_EQ(set.meshes.size(), 1u);
    const OccluderSet::Mesh& mesh = set.meshes[0];
    EXPECT_EQ(mesh.id, 3u);
    EXPECT_GT(mesh.max_error, 0.0f);
    EXPECT_LT(mesh.max_error, 5e-4f * 2.0f * 4.0f);  // the rule: 5e-4 of the box diagonal
    EXPECT_GT(mesh.indices.size() / 3, 500u);
    float worst = 0.0f;
    for (const Vec3f& p : mesh.positions) EXPECT_NEAR(glm::length(p - Vec3f(0, 0, 5)), 2.0f, 1e-5f);
    for (size_t k = 0; k < mesh.indices.size(); k += 3) {
        const Vec3f c = (mesh.positions[mesh.indices[k]] + mesh.positions[mesh.indices[k + 1]] +
                         mesh.positions[mesh.indices[k + 2]]) /
                        3.0f;
        worst = std::max(worst, 2.0f - glm::length(c - Vec3f(0, 0, 5)));
    }
    EXPECT_GT(worst, 0.0f);
    EXPECT_LE(worst, mesh.max_error);
    // A flat bilinear patch is two exact triangles.
    OccluderSet flat;
    BilinearPatch(attributes(), 5, {Vec3f(0, 0, 1), Vec3f(1, 0, 1), Vec3f(0, 1, 1), Vec3f(1, 1, 1)})
        .add_occluders(flat);
    ASSERT_EQ(flat.meshes.size(), 1u);
    EXPECT_EQ(flat.meshes[0].indices.size(), 6u);
    EXPECT_EQ(flat.meshes[0].max_error, 0.0f);
}

TEST(Occluders, ExactSphereBlocksItsWholeSilhouetteTrianglesDoNot) {
    OccluderSet exact, tess;
    make_sphere(attributes(), 1, Mat4f(1.0f), 1.0f, -1.0f, 1.0f, 360, {})->add_occluders(exact);
    // Nearly full (zmax just below the pole): tessellated.
    make_sphere(attributes(), 2, Mat4f(1.0f), 1.0f, -1.0f, 0.999f, 360, {})->add_occluders(tess);
    ASSERT_EQ(exact.spheres.size(), 1u);
    ASSERT_EQ(tess.meshes.size(), 1u);
    const auto s_exact = OcclusionScene::build(exact, nullptr);
    const auto s_tess = OcclusionScene::build(tess, nullptr);
    ASSERT_TRUE(s_exact && s_tess);
    // Rays along y grazing the equator's silhouette circle at 0.9998 r (inside the sphere).
    int exact_hits = 0, tess_hits = 0;
    for (int k = 0; k < 90; ++k) {
        const float a = k_two_pi * (k + 0.37f) / 90.0f;
        const Vec3f o(0.9998f * std::cos(a), -3.0f, 0.9998f * std::sin(a));
        exact_hits += s_exact->transmittance(o, Vec3f(0, 1, 0), 0.0f, 6.0f) == Color3f(0.0f);
        tess_hits += s_tess->transmittance(o, Vec3f(0, 1, 0), 0.0f, 6.0f) == Color3f(0.0f);
    }
    EXPECT_EQ(exact_hits, 90);
    EXPECT_LT(tess_hits, 90);
}

TEST(Occluders, ATessellatedBowlDoesNotShadowItselfButShadowsItsFarWall) {
    // The lower hemisphere of the unit sphere: concave seen from inside, so points of the true
    // surface lie behind (below) the inscribed triangles.
    const auto bowl = make_sphere(attributes(), 77, Mat4f(1.0f), 1.0f, -1.0f, 0.0f, 360, {});
    const auto& surface = dynamic_cast<const ParametricSurface&>(*bowl);
    OccluderSet set;
    bowl->add_occluders(set);
    ASSERT_EQ(set.meshes.size(), 1u);
    const auto scene = OcclusionScene::build(set, nullptr);
    ASSERT_TRUE(scene);
    Pcg32 rng(9);
    int surface_rule = 0, plain = 0, far_wall = 0;
    const int n = 400;
    for (int k = 0; k < n; ++k) {
        // Points low in the bowl, away from the lattice vertices; up leaves through the rim.
        const float u = rng.next_float(), v = 0.05f + 0.5f * rng.next_float();
        const Vec3f p = surface.eval(u, v).P;
        const Vec3f inner = -p;  // toward the centre
        const Vec3f up = glm::normalize(
            Vec3f(0.2f * (rng.next_float() - 0.5f), 0.2f * (rng.next_float() - 0.5f), 1.0f));
        surface_rule += scene->transmittance(make_surface_shadow_ray(p, up, k_infinity, inner)) !=
                        Color3f(1.0f);
        plain += scene->transmittance(make_shadow_ray(p, up, k_infinity, 0.0f, inner,
                                                      std::nullopt)) != Color3f(1.0f);
        // Across the bowl, horizontally: the far wall occludes under the surface rule too.
        const Vec3f across = glm::normalize(Vec3f(-p.x, -p.y, 0.0f));
        far_wall += scene->transmittance(make_surface_shadow_ray(p, across, k_infinity, inner)) ==
                    Color3f(0.0f);
    }
    EXPECT_EQ(surface_rule, 0);
    EXPECT_GT(plain, n / 4);  // the tessellation error is real: the surface rule is what fixes it
    EXPECT_EQ(far_wall, n);
}

}  // namespace
}  // namespace tress
