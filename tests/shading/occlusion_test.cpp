// Shadow-ray occlusion against analytic geometry: silhouettes of triangles, exact spheres and
// Bezier ribbons; hair self-intersection versus a neighbouring strand; transmittance through
// semi-transparent hair (products of 1 - opacity, duplicates counted once); the batch, packet and
// single-ray paths agreeing; invalid rays and empty sets.
#include "shading/occlusion.h"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

namespace tress {
namespace {

// A straight cubic Bezier segment from a to b with constant radius r (4 control points).
void add_line_segment(OccluderSet::Curves& c, const Vec3f& a, const Vec3f& b, float r) {
    for (int k = 0; k < 4; ++k) c.cvs.emplace_back(glm::mix(a, b, k / 3.0f), r);
}

OccluderSet::Curves straight_strand(const Vec3f& a, const Vec3f& b, float r, uint64_t id,
                                    Color3f opacity = Color3f(1.0f)) {
    OccluderSet::Curves c;
    c.id = id;
    add_line_segment(c, a, b, r);
    if (opacity != Color3f(1.0f)) c.opacity = {opacity};
    return c;
}

std::unique_ptr<OcclusionScene> build(const OccluderSet& set) {
    std::string error;
    auto scene = OcclusionScene::build(set, &error);
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_NE(scene, nullptr);
    return scene;
}

// An axis-aligned quad [-1,1]^2 in the plane z = z0 as two triangles.
OccluderSet::Mesh quad(float z0, uint64_t id, Color3f opacity = Color3f(1.0f)) {
    OccluderSet::Mesh m;
    m.positions = {{-1, -1, z0}, {1, -1, z0}, {1, 1, z0}, {-1, 1, z0}};
    m.indices = {0, 1, 2, 0, 2, 3};
    m.opacity = opacity;
    m.id = id;
    return m;
}

// A UV-sphere mesh with vertices on the sphere (an inscribed polyhedron).
OccluderSet::Mesh uv_sphere(const Vec3f& c, float r, int nu, int nv) {
    OccluderSet::Mesh m;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i <= nu; ++i) {
            const float th = k_two_pi * i / nu, ph = k_pi * j / nv;
            m.positions.push_back(c + r * Vec3f(std::sin(ph) * std::cos(th),
                                                std::sin(ph) * std::sin(th), std::cos(ph)));
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const uint32_t a = j * (nu + 1) + i, b = a + 1, d = a + nu + 1, e = d + 1;
            m.indices.insert(m.indices.end(), {a, b, e, a, e, d});
        }
    return m;
}

bool blocked(const OcclusionScene& s, const Vec3f& o, const Vec3f& d, float tfar) {
    return s.transmittance(o, glm::normalize(d), 0.0f, tfar) == Color3f(0.0f);
}

TEST(Occlusion, EmptySetBuildsNoScene) {
    OccluderSet set;
    EXPECT_TRUE(set.empty());
    std::string error = "stale";
    EXPECT_EQ(OcclusionScene::build(set, &error), nullptr);
    EXPECT_TRUE(error.empty());
    set.meshes.push_back({});  // no triangles
    set.curves.push_back({});  // no segments
    EXPECT_TRUE(set.empty());
    EXPECT_EQ(OcclusionScene::build(set, &error), nullptr);
    // Only invalid elements: nothing is built either.
    OccluderSet bad;
    bad.spheres.push_back({Vec3f(NAN), 1.0f, Color3f(1.0f), 1});
    EXPECT_FALSE(bad.empty());
    EXPECT_EQ(OcclusionScene::build(bad, &error), nullptr);
    EXPECT_TRUE(error.empty());
}

TEST(Occlusion, OpaqueTriangleBlocksExactlyTheRaysCrossingIt) {
    OccluderSet set;
    set.meshes.push_back(quad(0.0f, 1));
    const auto scene = build(set);
    for (float x : {-0.999f, -0.5f, 0.0f, 0.999f})
        for (float y : {-0.999f, 0.3f, 0.999f})
            EXPECT_TRUE(blocked(*scene, Vec3f(x, y, -1.0f), Vec3f(0, 0, 1), 2.0f)) << x << " " << y;
    for (float x : {-1.001f, 1.001f, 3.0f})
        EXPECT_FALSE(blocked(*scene, Vec3f(x, 0.0f, -1.0f), Vec3f(0, 0, 1), 2.0f)) << x;
    // The segment must reach the plane: ending short of it or starting past it misses.
    EXPECT_FALSE(blocked(*scene, Vec3f(0.0f, 0.0f, -1.0f), Vec3f(0, 0, 1), 0.999f));
    EXPECT_EQ(scene->transmittance(Vec3f(0, 0, -1), Vec3f(0, 0, 1), 1.001f, 5.0f), Color3f(1.0f));
    // Both sides occlude, and an oblique ray is blocked where it crosses the quad.
    EXPECT_TRUE(blocked(*scene, Vec3f(0.0f, 0.0f, 1.0f), Vec3f(0, 0, -1), 2.0f));
    EXPECT_TRUE(
        blocked(*scene, Vec3f(-1.9f, 0.0f, -1.0f), Vec3f(1, 0, 1), 3.0f));  // crosses x=-0.9
    EXPECT_FALSE(blocked(*scene, Vec3f(-2.1f, 0.0f, -1.0f), Vec3f(1, 0, 1), 3.0f));  // x=-1.1
}

TEST(Occlusion, ExactSphereSilhouetteVersusItsTriangles) {
    const Vec3f c(0.5f, -0.25f, 4.0f);
    OccluderSet exact;
    exact.spheres.push_back({c, 1.0f, Color3f(1.0f), 7});
    OccluderSet tess;
    tess.meshes.push_back(uv_sphere(c, 1.0f, 48, 24));
    const auto s_exact = build(exact);
    const auto s_tess = build(tess);
    int exact_inside = 0, exact_outside = 0, tess_inside = 0;
    for (int k = 0; k < 64; ++k) {
        const float a = k_two_pi * (k + 0.5f) / 64.0f;
        const Vec3f off(std::cos(a), std::sin(a), 0.0f);
        const Vec3f o_in = c + 0.9995f * off - Vec3f(0, 0, 3),
                    o_out = c + 1.0005f * off - Vec3f(0, 0, 3);
        exact_inside += blocked(*s_exact, o_in, Vec3f(0, 0, 1), 6.0f);
        exact_outside += blocked(*s_exact, o_out, Vec3f(0, 0, 1), 6.0f);
        tess_inside += blocked(*s_tess, o_in, Vec3f(0, 0, 1), 6.0f);
    }
    EXPECT_EQ(exact_inside, 64);
    EXPECT_EQ(exact_outside, 0);
    // The inscribed polyhedron's silhouette lies inside the sphere's: some rays pass.
    EXPECT_LT(tess_inside, 64);
}

TEST(Occlusion, FlatRibbonSilhouetteIsTheFibreDiameterFromAnyDirection) {
    const float r = 0.01f;
    OccluderSet set;
    set.curves.push_back(straight_strand(Vec3f(-1, 0, 0), Vec3f(1, 0, 0), r, 3));
    const auto scene = build(set);
    for (float deg : {0.0f, 30.0f, 60.0f, 90.0f, 135.0f}) {
        const float a = radians(deg);
        const Vec3f d(0.0f, std::sin(a), std::cos(a));
        const Vec3f side = glm::normalize(glm::cross(Vec3f(1, 0, 0), d));
        for (float x : {-0.5f, 0.0f, 0.7f}) {
            const Vec3f centre(x, 0.0f, 0.0f);
            EXPECT_TRUE(blocked(*scene, centre - 2.0f * d + 0.97f * r * side, d, 4.0f)) << deg;
            EXPECT_TRUE(blocked(*scene, centre - 2.0f * d - 0.97f * r * side, d, 4.0f)) << deg;
            EXPECT_FALSE(blocked(*scene, centre - 2.0f * d + 1.03f * r * side, d, 4.0f)) << deg;
            EXPECT_FALSE(blocked(*scene, centre - 2.0f * d - 1.03f * r * side, d, 4.0f)) << deg;
        }
    }
    // Past the end of the fibre nothing is hit.
    EXPECT_FALSE(blocked(*scene, Vec3f(1.05f, 0, -2), Vec3f(0, 0, 1), 4.0f));
}

TEST(Occlusion, NormalOrientedRibbonFollowsItsNormal) {
    const float r = 0.01f;
    OccluderSet set;
    OccluderSet::Curves c = straight_strand(Vec3f(-1, 0, 0), Vec3f(1, 0, 0), r, 3);
    c.normals.assign(4, Vec3f(0, 0, 1));  // the band lies in the xy plane
    set.curves.push_back(c);
    const auto scene = build(set);
    EXPECT_TRUE(blocked(*scene, Vec3f(0.2f, 0.97f * r, -1), Vec3f(0, 0, 1), 2.0f));
    EXPECT_TRUE(blocked(*scene, Vec3f(0.2f, -0.97f * r, -1), Vec3f(0, 0, 1), 2.0f));
    EXPECT_FALSE(blocked(*scene, Vec3f(0.2f, 1.03f * r, -1), Vec3f(0, 0, 1), 2.0f));
    // Seen across the band's own plane at a height of half a radius it is not there (a flat
    // ribbon facing the ray would be).
    EXPECT_FALSE(blocked(*scene, Vec3f(0.2f, -1.0f, 0.5f * r), Vec3f(0, 1, 0), 2.0f));
}

TEST(Occlusion, HairRaysDoNotHitTheirOwnFibreButDoHitANeighbour) {
    const float r = 0.01f, width = 2.0f * r;
    OccluderSet set;
    OccluderSet::Curves own = straight_strand(Vec3f(-1, 0, 0), Vec3f(0, 0, 0), r, 11);
    add_line_segment(own, Vec3f(0, 0, 0), Vec3f(1, 0, 0), r);
    own.first_segment = 5;
    set.curves.push_back(own);
    set.curves.push_back(straight_strand(Vec3f(-1, 3 * width, 0), Vec3f(1, 3 * width, 0), r, 12));
    const auto scene = build(set);
    const uint64_t key = occluder_key(11, 5);  // the first segment of `own`
    Pcg32 rng(5);
    int self_hits = 0, neighbour_hits = 0, neighbour_rays = 0;
    for (int k = 0; k < 400; ++k) {
        // A point on the first segment's surface, on the side away from the neighbour.
        const float x = -0.9f + 0.8f * rng.next_float();
        const float phi = k_pi_over_2 + k_pi * rng.next_float();
        const Vec3f n(0.0f, std::cos(phi), std::sin(phi));
        const Vec3f p = Vec3f(x, 0, 0) + r * n;
        // A direction leaving the fibre, from along its normal to 63 degrees toward its axis.
        const Vec3f wi = glm::normalize(n + Vec3f(4.0f * (rng.next_float() - 0.5f), 0, 0));
        const ShadowRay ray = make_shadow_ray(p, wi, k_infinity, width, Vec3f(0.0f), key);
        self_hits += scene->transmittance(ray) != Color3f(1.0f);
        // Toward the neighbour (3 widths away), not grazing: blocked.
        const Vec3f to_neighbour =
            glm::normalize(Vec3f(0.3f * (rng.next_float() - 0.5f), 1.0f, 0.0f));
        if (std::abs(p.x + to_neighbour.x * 3 * width) < 0.95f) {
            ++neighbour_rays;
            neighbour_hits += scene->transmittance(make_shadow_ray(
                                  p, to_neighbour, 1.0f, width, Vec3f(0.0f), key)) == Color3f(0.0f);
        }
    }
    EXPECT_EQ(self_hits, 0);
    EXPECT_GT(neighbour_rays, 300);
    EXPECT_EQ(neighbour_hits, neighbour_rays);
    // The skip names one segment only: the other segment of the same strand still occludes.
    const ShadowRay along =
        make_shadow_ray(Vec3f(0.5f, 0, -0.5f), Vec3f(0, 0, 1), 1.0f, 0.0f, Vec3f(0.0f), key);
    EXPECT_EQ(scene->transmittance(along), Color3f(0.0f));
    const ShadowRay skip_second = make_shadow_ray(Vec3f(0.5f, 0, -0.5f), Vec3f(0, 0, 1), 1.0f, 0.0f,
                                                  Vec3f(0.0f), occluder_key(11, 6));
    EXPECT_EQ(scene->transmittance(skip_second), Color3f(1.0f));
}

TEST(Occlusion, TransmittanceThroughSemiTransparentRibbonsIsTheProduct) {
    const float r = 0.01f;
    const Color3f a(0.5f, 0.2f, 0.1f), b(0.3f, 0.6f, 1.0f);
    OccluderSet set;
    set.curves.push_back(straight_strand(Vec3f(-1, 0, 0), Vec3f(1, 0, 0), r, 1, a));
    set.curves.push_back(straight_strand(Vec3f(-1, 0, 1), Vec3f(1, 0, 1), r, 2, b));
    const auto scene = build(set);
    const Color3f both = scene->transmittance(Vec3f(0, 0, -1), Vec3f(0, 0, 1), 0.0f, 3.0f);
    const Color3f expected = (Color3f(1.0f) - a) * (Color3f(1.0f) - b);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(both[c], expected[c], 1e-6f) << c;
    const Color3f one = scene->transmittance(Vec3f(0, 0, -1), Vec3f(0, 0, 1), 0.0f, 1.5f);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(one[c], 1.0f - a[c], 1e-6f) << c;
    // An opaque surface behind them stops the ray.
    set.meshes.push_back(quad(2.0f, 9));
    const auto with_wall = build(set);
    EXPECT_EQ(with_wall->transmittance(Vec3f(0, 0, -1), Vec3f(0, 0, 1), 0.0f, 5.0f), Color3f(0.0f));
    // Fully transparent occluders are left out; the batch path agrees.
    OccluderSet clear;
    clear.curves.push_back(straight_strand(Vec3f(-1, 0, 0), Vec3f(1, 0, 0), r, 1, Color3f(0.0f)));
    EXPECT_EQ(OcclusionScene::build(clear, nullptr), nullptr);
}

TEST(Occlusion, APrimitiveCrossedTwiceIsCountedOnce) {
    // A U-shaped segment in the xy plane: a ray along x at y = 0.3 crosses both legs of the same
    // primitive. Two separate legs (two primitives) attenuate twice.
    const float r = 0.01f, op = 0.5f;
    OccluderSet u_shape;
    OccluderSet::Curves c;
    c.id = 1;
    c.cvs = {{-0.5f, 0, 0, r}, {-0.5f, 1, 0, r}, {0.5f, 1, 0, r}, {0.5f, 0, 0, r}};
    c.opacity = {Color3f(op)};
    u_shape.curves.push_back(c);
    OccluderSet legs;
    legs.curves.push_back(
        straight_strand(Vec3f(-0.4f, 0, 0), Vec3f(-0.4f, 1, 0), r, 1, Color3f(op)));
    legs.curves.push_back(straight_strand(Vec3f(0.4f, 0, 0), Vec3f(0.4f, 1, 0), r, 2, Color3f(op)));
    const auto s_u = build(u_shape);
    const auto s_legs = build(legs);
    const Vec3f o(-2, 0.3f, 0), d(1, 0, 0);
    EXPECT_NEAR(s_u->transmittance(o, d, 0.0f, 4.0f).x, 1.0f - op, 1e-6f);
    EXPECT_NEAR(s_legs->transmittance(o, d, 0.0f, 4.0f).x, (1.0f - op) * (1.0f - op), 1e-6f);
    // A ray through the shared edge of a semi-transparent quad's two triangles: once.
    OccluderSet glass;
    glass.meshes.push_back(quad(0.0f, 4, Color3f(0.25f)));
    const auto s_glass = build(glass);
    for (float x : {-0.5f, 0.0f, 0.5f})  // the diagonal x = y
        EXPECT_NEAR(s_glass->transmittance(Vec3f(x, x, -1), Vec3f(0, 0, 1), 0.0f, 2.0f).x, 0.75f,
                    1e-6f);
}

// Traces `rays` through every path and checks they agree; returns {occluded, partial, clear}.
std::array<int, 3> compare_paths(const OcclusionScene& scene, const std::vector<ShadowRay>& rays) {
    const int n = static_cast<int>(rays.size());
    std::vector<Color3f> single(n), loop(n), batch(n), stream(n), coherent(n), packets(n);
    for (int k = 0; k < n; ++k) single[k] = scene.transmittance(rays[k]);
    scene.transmittance_single(rays.data(), n, loop.data());
    scene.transmittance(rays.data(), n, batch.data());
    scene.transmittance_stream(rays.data(), n, stream.data());
    scene.transmittance_stream(rays.data(), n, coherent.data(), RayCoherence::coherent);
    scene.transmittance_packets(rays.data(), n, packets.data(), RayCoherence::incoherent);
    std::array<int, 3> outcomes{0, 0, 0};
    for (int k = 0; k < n; ++k) {
        for (int c = 0; c < 3; ++c) {
            EXPECT_EQ(loop[k][c], single[k][c]) << k;
            EXPECT_NEAR(batch[k][c], single[k][c], 1e-6f) << k;
            EXPECT_NEAR(stream[k][c], single[k][c], 1e-6f) << k;
            EXPECT_NEAR(coherent[k][c], single[k][c], 1e-6f) << k;
            EXPECT_NEAR(packets[k][c], single[k][c], 1e-6f) << k;
        }
        ++outcomes[single[k] == Color3f(0.0f) ? 0 : single[k] == Color3f(1.0f) ? 2 : 1];
    }
    return outcomes;
}

TEST(Occlusion, BatchPacketAndSingleRayPathsAgree) {
    Pcg32 rng(17);
    OccluderSet set, opaque_set;
    for (int s = 0; s < 300; ++s) {
        const Vec3f a(rng.next_float() * 2 - 1, rng.next_float() * 2 - 1, rng.next_float() * 2 - 1);
        const Vec3f b = a + 0.5f * Vec3f(rng.next_float() - 0.5f, 1.0f, rng.next_float() - 0.5f);
        OccluderSet::Curves c =
            straight_strand(a, b, 0.01f + 0.02f * rng.next_float(), s,
                            Color3f(0.2f + 0.8f * rng.next_float(), 0.5f, 0.3f));
        if (s % 3 == 0) c.opacity.clear();
        set.curves.push_back(c);
        c.opacity.clear();
        opaque_set.curves.push_back(c);
    }
    set.spheres.push_back({Vec3f(0.2f, 0.1f, 0.0f), 0.3f, Color3f(0.5f), 1000});
    set.meshes.push_back(quad(1.5f, 1001, Color3f(0.6f, 0.7f, 0.8f)));
    opaque_set.spheres.push_back({Vec3f(0.2f, 0.1f, 0.0f), 0.3f, Color3f(1.0f), 1000});
    std::vector<ShadowRay> rays;
    for (int k = 0; k < 1000; ++k) {
        const Vec3f o(rng.next_float() * 3 - 1.5f, rng.next_float() * 3 - 1.5f,
                      rng.next_float() * 3 - 1.5f);
        const Vec3f d = glm::normalize(
            Vec3f(rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f));
        rays.push_back(
            make_shadow_ray(o, d, k % 2 ? 3.0f : k_infinity, 0.0f, Vec3f(0.0f), std::nullopt));
        if (k % 97 == 0) rays.back().origin.x = NAN;  // invalid rays mixed in
        // Skip keys in some streams only (the filter is on for those, off for the others).
        if (k % 89 == 0 || (k / 64) % 4 == 1)
            rays.back().has_skip = true, rays.back().skip_key = occluder_key(k % 300, 0);
    }
    // The comparison means something only if all three outcomes occur.
    const std::array<int, 3> mixed = compare_paths(*build(set), rays);
    EXPECT_GT(mixed[0], 20);
    EXPECT_GT(mixed[1], 20);
    EXPECT_GT(mixed[2], 20);
    const std::array<int, 3> opaque = compare_paths(*build(opaque_set), rays);
    EXPECT_GT(opaque[0], 20);
    EXPECT_EQ(opaque[1], 0);
    EXPECT_GT(opaque[2], 20);
}

TEST(Occlusion, InvalidRaysTestNothingAndNeverCrash) {
    OccluderSet set;
    set.meshes.push_back(quad(0.0f, 1));
    set.curves.push_back(straight_strand(Vec3f(-1, 0, 1), Vec3f(1, 0, 1), 0.01f, 2));
    const auto scene = build(set);
    const Vec3f o(0, 0, -1), d(0, 0, 1);
    const float inf = k_infinity, nan = NAN;
    EXPECT_EQ(scene->transmittance(Vec3f(nan, 0, -1), d, 0.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(Vec3f(inf, 0, -1), d, 0.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, Vec3f(0, nan, 1), 0.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, Vec3f(0, 0, inf), 0.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, Vec3f(0.0f), 0.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, d, nan, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, d, 0.0f, nan), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, d, -1.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, d, 3.0f, 2.0f), Color3f(1.0f));
    EXPECT_EQ(scene->transmittance(o, d, 0.0f, inf), Color3f(0.0f));  // valid: a distant light
    const ShadowRay bad = make_shadow_ray(Vec3f(nan), d, nan, nan, Vec3f(nan), std::nullopt);
    Color3f out[2];
    const ShadowRay batch[2] = {bad, make_shadow_ray(o, d, inf, 0.0f, Vec3f(0.0f), std::nullopt)};
    scene->transmittance(batch, 2, out);
    EXPECT_EQ(out[0], Color3f(1.0f));
    EXPECT_EQ(out[1], Color3f(0.0f));
    scene->transmittance(batch, 0, out);  // an empty batch is fine
    // Invalid occluder elements are skipped, the rest still built.
    OccluderSet mixed;
    OccluderSet::Mesh m = quad(0.0f, 1);
    m.indices.insert(m.indices.end(), {0, 1, 99});  // out of range
    mixed.meshes.push_back(m);
    OccluderSet::Curves c = straight_strand(Vec3f(-1, 0, 1), Vec3f(1, 0, 1), 0.01f, 2);
    add_line_segment(c, Vec3f(NAN), Vec3f(1, 0, 1), 0.01f);
    mixed.curves.push_back(c);
    const auto s_mixed = build(mixed);
    EXPECT_EQ(s_mixed->transmittance(o, d, 0.0f, 0.5f), Color3f(1.0f));
    EXPECT_EQ(s_mixed->transmittance(o, d, 0.0f, 1.5f), Color3f(0.0f));
}

TEST(Occlusion, ShadowRayHelperStopsShortOfTheLightAndLeavesSurfaces) {
    // The light's own quad at z = 2 is not hit when tfar is the distance to it.
    OccluderSet set;
    set.meshes.push_back(quad(2.0f, 1));
    OccluderSet::Mesh floor;
    const float big = 1000.0f;
    floor.positions = {{-big, -big, 0}, {big, -big, 0}, {big, big, 0}, {-big, big, 0}};
    floor.indices = {0, 1, 2, 0, 2, 3};
    floor.id = 2;
    set.meshes.push_back(floor);
    const auto scene = build(set);
    Pcg32 rng(3);
    int self = 0;
    for (int k = 0; k < 500; ++k) {
        // Points on the floor far from the origin (large coordinates), rays up at any angle.
        const Vec3f p(big * (rng.next_float() - 0.5f), big * (rng.next_float() - 0.5f), 0.0f);
        const float a = k_two_pi * rng.next_float(), ct = 0.02f + 0.98f * rng.next_float();
        const Vec3f wi(std::sqrt(1 - ct * ct) * std::cos(a), std::sqrt(1 - ct * ct) * std::sin(a),
                       ct);
        self += scene->transmittance(make_shadow_ray(p, wi, 1.0f, 0.0f, Vec3f(0, 0, 1),
                                                     std::nullopt)) != Color3f(1.0f);
    }
    EXPECT_EQ(self, 0);
    const Vec3f p(0.3f, 0.2f, 0.0f), light(0.1f, -0.4f, 2.0f);
    const float dist = glm::length(light - p);
    const ShadowRay r =
        make_shadow_ray(p, (light - p) / dist, dist, 0.0f, Vec3f(0, 0, 1), std::nullopt);
    EXPECT_LT(r.tfar, dist);
    EXPECT_GT(r.tfar, 0.999f * dist);
    EXPECT_EQ(scene->transmittance(r), Color3f(1.0f));
    // A light beyond the quad is blocked by it.
    const ShadowRay far =
        make_shadow_ray(p, Vec3f(0, 0, 1), 3.0f, 0.0f, Vec3f(0, 0, 1), std::nullopt);
    EXPECT_EQ(scene->transmittance(far), Color3f(0.0f));
    // A surface ray toward the back side leaves from the back side.
    const ShadowRay back =
        make_shadow_ray(p, Vec3f(0, 0, -1), 1.0f, 0.0f, Vec3f(0, 0, 1), std::nullopt);
    EXPECT_LT(back.origin.z, 0.0f);
    // Hair: tnear is two radii.
    const ShadowRay hair =
        make_shadow_ray(p, Vec3f(0, 0, 1), 1.0f, 0.02f, Vec3f(0.0f), std::nullopt);
    EXPECT_NEAR(hair.tnear, 0.02f, 1e-5f);
    EXPECT_EQ(hair.origin, p);
}

TEST(Occlusion, StatisticsCountOccludersBuildTimeAndRays) {
    const auto before = stats::snapshot();
    OccluderSet set;
    OccluderSet::Curves c = straight_strand(Vec3f(-1, 0, 1), Vec3f(0, 0, 1), 0.01f, 2);
    add_line_segment(c, Vec3f(0, 0, 1), Vec3f(1, 0, 1), 0.01f);
    set.curves.push_back(c);
    set.meshes.push_back(quad(0.0f, 1));
    set.spheres.push_back({Vec3f(0, 0, 5), 1.0f, Color3f(1.0f), 3});
    const auto scene = build(set);
    ShadowRay rays[3] = {
        make_shadow_ray(Vec3f(0, 0, -1), Vec3f(0, 0, 1), 9.0f, 0.0f, Vec3f(0.0f), std::nullopt),
        make_shadow_ray(Vec3f(5, 0, -1), Vec3f(0, 0, 1), 9.0f, 0.0f, Vec3f(0.0f), std::nullopt),
        make_shadow_ray(Vec3f(NAN), Vec3f(0, 0, 1), 9.0f, 0.0f, Vec3f(0.0f), std::nullopt)};
    Color3f out[3];
    scene->transmittance(rays, 3, out);
    scene->transmittance(rays[0]);
    const auto after = stats::snapshot();
    auto delta = [&](const char* name) {
        const auto b = before.find(name);
        return after.at(name).value - (b == before.end() ? 0 : b->second.value);
    };
    EXPECT_EQ(delta("occlusion/curve segments"), 2);
    EXPECT_EQ(delta("occlusion/triangles"), 2);
    EXPECT_EQ(delta("occlusion/spheres"), 1);
    EXPECT_GT(delta("occlusion/BVH build"), 0);
    EXPECT_EQ(delta("occlusion/shadow rays traced"), 3);
    EXPECT_EQ(delta("occlusion/shadow rays not traced (invalid)"), 1);
}

}  // namespace
}  // namespace tress
