// The analytic sphere answer of batched shadow rays (OcclusionBuildOptions::analytic_spheres):
// for every ray, the batch's transmittance with the ray-sphere pre-test equals Embree's without
// it, bit for bit, over rays built to stress the test (origins on, inside, just outside and far
// from the spheres, tangent directions, segments ending at the surface, hair and semi-transparent
// occluders around); the pre-test answers a large share of them (so the comparison exercises
// it), never a semi-transparent sphere, and nothing when the scene has more opaque spheres than
// it tests.
#include <gtest/gtest.h>

#include <vector>

#include "reyes/util/hash.h"
#include "reyes/util/stats.h"
#include "shading/occlusion.h"

namespace tress {
namespace {

constexpr const char* k_answered = "occlusion/shadow rays answered by an opaque sphere";

int64_t counter(const char* name) {
    const auto s = stats::snapshot();
    const auto it = s.find(name);
    return it == s.end() ? 0 : it->second.value;
}

std::unique_ptr<OcclusionScene> build(const OccluderSet& set, bool analytic) {
    OcclusionBuildOptions options;
    options.analytic_spheres = analytic;
    std::string error;
    auto scene = OcclusionScene::build(set, &error, options);
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_NE(scene, nullptr);
    return scene;
}

Vec3f random_direction(Pcg32& rng) {
    for (;;) {
        const Vec3f d(2 * rng.next_float() - 1, 2 * rng.next_float() - 1, 2 * rng.next_float() - 1);
        const float l = glm::length(d);
        if (l > 0.1f && l <= 1.0f) return d / l;
    }
}

// A head-like scene: opaque spheres, one semi-transparent sphere, straight opaque and
// semi-transparent strands over the big sphere, and a semi-transparent quad.
OccluderSet scene_set(Pcg32& rng, const std::vector<OccluderSet::Sphere>& spheres) {
    OccluderSet set;
    set.spheres = spheres;
    for (int s = 0; s < 400; ++s) {
        const Vec3f root = random_direction(rng);
        const Vec3f tip = root * (1.0f + 0.4f * rng.next_float()) + 0.2f * random_direction(rng);
        OccluderSet::Curves c;
        c.id = uint64_t(s);
        for (int k = 0; k < 4; ++k) c.cvs.emplace_back(glm::mix(root, tip, k / 3.0f), 0.01f);
        if (s % 2) c.opacity = {Color3f(0.4f, 0.6f, 0.8f)};
        set.curves.push_back(std::move(c));
    }
    OccluderSet::Mesh m;
    m.positions = {{-2, -2, 1.7f}, {2, -2, 1.7f}, {2, 2, 1.7f}, {-2, 2, 1.7f}};
    m.indices = {0, 1, 2, 0, 2, 3};
    m.opacity = Color3f(0.5f);
    m.id = 5000;
    set.meshes.push_back(m);
    return set;
}

// Rays that probe every case of the test against sphere s: origins on the surface (offset by
// 0 to 1e-3 of the radius either way), deep inside, outside nearby and far away; directions
// random, tangent to the surface at the origin, or through the centre; segments unbounded, ending
// at random or within rounding of a surface crossing.
std::vector<ShadowRay> probe_rays(Pcg32& rng, const OccluderSet::Sphere& s, int count) {
    std::vector<ShadowRay> rays;
    for (int k = 0; k < count; ++k) {
        const Vec3f n = random_direction(rng);
        float at = 1.0f;
        switch (k % 4) {
            case 0:
                at = 1.0f + (rng.next_float() - 0.5f) * 2e-3f * rng.next_float();
                break;
            case 1:
                at = 0.5f * rng.next_float();
                break;
            case 2:
                at = 1.0f + 0.5f * rng.next_float();
                break;
            default:
                at = 3.0f + 4.0f * rng.next_float();
                break;
        }
        const Vec3f o = s.centre + s.radius * at * n;
        Vec3f d = random_direction(rng);
        if (k % 5 == 1) d = glm::normalize(glm::cross(n, random_direction(rng)));  // tangent
        if (k % 5 == 2) d = -n;                                                    // at the centre
        if (k % 5 == 3) d = glm::normalize(-n + 1e-3f * random_direction(rng));
        ShadowRay r;
        r.origin = o;
        r.dir = d;
        r.tnear = (k % 3 == 0) ? 0.0f : 1e-4f * rng.next_float();
        r.tfar = k_infinity;
        if (k % 7 == 2) r.tfar = 3.0f * rng.next_float();
        if (k % 7 == 4) {
            // End the segment within rounding of where the line meets the sphere, if it does.
            const Vec3f oc = o - s.centre;
            const float b = glm::dot(oc, d), c = glm::dot(oc, oc) - s.radius * s.radius;
            const float disc = b * b - c;
            if (disc > 0.0f) {
                const float t = -b + (k % 2 ? 1.0f : -1.0f) * std::sqrt(disc);
                if (t > r.tnear) r.tfar = t * (1.0f + (rng.next_float() - 0.5f) * 1e-5f);
            }
        }
        if (k % 11 == 3) r.has_skip = true, r.skip_key = occluder_key(uint64_t(k % 400), 0);
        rays.push_back(r);
    }
    return rays;
}

std::vector<Color3f> trace(const OcclusionScene& scene, const std::vector<ShadowRay>& rays) {
    std::vector<Color3f> out(rays.size());
    scene.transmittance(rays.data(), int(rays.size()), out.data());
    return out;
}

TEST(OcclusionSpheres, AnalyticAnswersAreEmbreesBitForBit) {
    Pcg32 rng(2026);
    const std::vector<OccluderSet::Sphere> spheres = {
        {Vec3f(0.0f), 0.98f, Color3f(1.0f), 9000},
        {Vec3f(1.6f, 0.3f, -0.2f), 0.2f, Color3f(1.0f), 9001},
        {Vec3f(-1.5f, -0.4f, 0.5f), 0.35f, Color3f(0.5f), 9002},  // semi-transparent
    };
    const OccluderSet set = scene_set(rng, spheres);
    const auto analytic = build(set, true), plain = build(set, false);
    int64_t rays = 0, answered = 0, occluded = 0, partial = 0;
    for (const OccluderSet::Sphere& s : spheres) {
        const std::vector<ShadowRay> batch = probe_rays(rng, s, 40000);
        const int64_t before = counter(k_answered);
        const std::vector<Color3f> a = trace(*analytic, batch);
        answered += counter(k_answered) - before;
        const int64_t mid = counter(k_answered);
        const std::vector<Color3f> p = trace(*plain, batch);
        EXPECT_EQ(counter(k_answered), mid) << "the plain scene answered rays analytically";
        for (size_t i = 0; i < batch.size(); ++i) {
            ASSERT_EQ(a[i], p[i]) << "ray " << i << " of the sphere at radius " << s.radius;
            occluded += a[i] == Color3f(0.0f);
            partial += a[i] != Color3f(0.0f) && a[i] != Color3f(1.0f);
        }
        rays += int64_t(batch.size());
    }
    // The comparison means something only if the pre-test answered many rays and the other
    // outcomes occur too.
    EXPECT_GT(answered, rays / 5);
    EXPECT_LT(answered, occluded);
    EXPECT_GT(partial, rays / 50);
    EXPECT_GT(rays - occluded - partial, rays / 10);
}

TEST(OcclusionSpheres, EitherCrossingInsideTheSegmentIsAnswered) {
    OccluderSet set;
    set.spheres.push_back({Vec3f(0.0f), 1.0f, Color3f(1.0f), 1});
    const auto scene = build(set, true);
    auto ray = [](Vec3f o, float tfar) {
        ShadowRay r;
        r.origin = o;
        r.dir = Vec3f(0.0f, 0.0f, 1.0f);
        r.tfar = tfar;
        return r;
    };
    const std::vector<ShadowRay> rays = {
        ray(Vec3f(0, 0, -3), 2.5f),           // enters (t = 2) and ends inside
        ray(Vec3f(0, 0, 0), k_infinity),      // leaves from the centre (t = 1)
        ray(Vec3f(0, 0, -3), k_infinity),     // enters and leaves
        ray(Vec3f(0, 0, -3), 1.9f),           // ends before the sphere
        ray(Vec3f(0, 0, 1.5f), k_infinity),   // starts beyond it
        ray(Vec3f(0, 1.0f, -3), k_infinity),  // tangent: left to Embree
    };
    std::vector<Color3f> out(rays.size());
    const int64_t before = counter(k_answered);
    scene->transmittance(rays.data(), int(rays.size()), out.data());
    EXPECT_EQ(counter(k_answered) - before, 3);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(out[size_t(k)], Color3f(0.0f)) << k;
    EXPECT_EQ(out[3], Color3f(1.0f));
    EXPECT_EQ(out[4], Color3f(1.0f));
}

TEST(OcclusionSpheres, SemiTransparentSpheresAndCrowdedScenesGoThroughEmbree) {
    // A ray through a semi-transparent sphere crosses it twice: (1 - 0.5)^2, not 0.
    OccluderSet set;
    set.spheres.push_back({Vec3f(0.0f), 1.0f, Color3f(0.5f), 1});
    const auto scene = build(set, true);
    ShadowRay r;
    r.origin = Vec3f(0.0f, 0.0f, -3.0f);
    r.dir = Vec3f(0.0f, 0.0f, 1.0f);
    const int64_t before = counter(k_answered);
    Color3f t;
    scene->transmittance(&r, 1, &t);
    EXPECT_EQ(t, Color3f(0.25f));
    EXPECT_EQ(counter(k_answered), before);
    // More opaque spheres than the pre-test takes: none is tested, the answers stay right.
    OccluderSet crowd;
    for (int k = 0; k < 9; ++k)
        crowd.spheres.push_back({Vec3f(3.0f * k, 0.0f, 0.0f), 1.0f, Color3f(1.0f), uint64_t(k)});
    const auto crowded = build(crowd, true);
    std::vector<ShadowRay> rays(9, r);
    for (int k = 0; k < 9; ++k) rays[size_t(k)].origin.x = 3.0f * k;
    std::vector<Color3f> out(9);
    const int64_t mid = counter(k_answered);
    crowded->transmittance(rays.data(), 9, out.data());
    for (const Color3f& c : out) EXPECT_EQ(c, Color3f(0.0f));
    EXPECT_EQ(counter(k_answered), mid);
    // Eight are tested.
    crowd.spheres.pop_back();
    rays.pop_back();
    const auto eight = build(crowd, true);
    eight->transmittance(rays.data(), 8, out.data());
    for (int k = 0; k < 8; ++k) EXPECT_EQ(out[size_t(k)], Color3f(0.0f));
    EXPECT_EQ(counter(k_answered), mid + 8);
}

}  // namespace
}  // namespace tress
