// How hair segments become Embree curves (OcclusionBuildOptions): the chord-count bound of
// linear_chord_count against the true distance between a cubic Bezier segment and its chords;
// for every representation (linear chords, flat Bezier at a per-segment rate, at Embree's old
// default rate 4 and at the default 16) the silhouette of a strongly curved fibre against the
// analytic curve (Embree uses at most 16 quads: a thinner fibre defeats it, not linear chords),
// the own-segment skip key through chords, and semi-transparent fibres counted once per cubic
// segment even where a ray crosses the joint of two chords; the build options and the
// benchmarks' override switch.
#include "shading/occlusion.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

namespace tress {
namespace {

Vec4f bezier(const std::array<Vec4f, 4>& q, float t) {
    const float s = 1.0f - t;
    return s * s * s * q[0] + 3.0f * s * s * t * q[1] + 3.0f * s * t * t * q[2] + t * t * t * q[3];
}

Vec4f bezier_derivative(const std::array<Vec4f, 4>& q, float t) {
    const float s = 1.0f - t;
    return 3.0f * s * s * (q[1] - q[0]) + 6.0f * s * t * (q[2] - q[1]) +
           3.0f * t * t * (q[3] - q[2]);
}

// Distance from x to the segment [a, b].
float distance_to_segment(const Vec3f& x, const Vec3f& a, const Vec3f& b) {
    const Vec3f ab = b - a;
    const float len2 = glm::dot(ab, ab);
    const float t = len2 > 0.0f ? std::clamp(glm::dot(x - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
    return glm::length(x - (a + t * ab));
}

// Chords within a tenth of the radius, up to 64: the bent fibre below needs 43.
OcclusionBuildOptions linear_options() {
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::linear;
    o.chord_tolerance = 0.1f;
    o.max_chords = 64;
    return o;
}

OcclusionBuildOptions bezier_adaptive() {
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::bezier;
    o.bezier_rate = 0;
    o.chord_tolerance = 0.1f;
    o.max_chords = 64;
    return o;
}

OcclusionBuildOptions bezier_fixed(int rate) {
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::bezier;
    o.bezier_rate = rate;
    return o;
}

// A strongly bent fibre in the xy plane (close to a half circle of radius ~0.75), radius r.
std::array<Vec4f, 4> bent_segment(float r) {
    return {Vec4f(-1, 0, 0, r), Vec4f(-1, 1.3f, 0, r), Vec4f(1, 1.3f, 0, r), Vec4f(1, 0, 0, r)};
}

OccluderSet::Curves curves_of(const std::array<Vec4f, 4>& q, uint64_t id,
                              Color3f opacity = Color3f(1.0f)) {
    OccluderSet::Curves c;
    c.id = id;
    c.cvs.assign(q.begin(), q.end());
    if (opacity != Color3f(1.0f)) c.opacity = {opacity};
    return c;
}

std::unique_ptr<OcclusionScene> build(const OccluderSet& set, const OcclusionBuildOptions& o) {
    std::string error;
    auto scene = OcclusionScene::build(set, &error, o);
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_NE(scene, nullptr);
    return scene;
}

// Rays along z through points of the bent fibre's plane at signed distance `offset` (in radii)
// from the true curve, along its in-plane normal; returns how many of `count` are blocked.
int blocked_at_offset(const OcclusionScene& scene, const std::array<Vec4f, 4>& q, float offset,
                      int count) {
    int blocked = 0;
    for (int k = 0; k < count; ++k) {
        const float t = 0.05f + 0.9f * (k + 0.5f) / count;
        const Vec3f p(bezier(q, t));
        const Vec3f tangent = glm::normalize(Vec3f(bezier_derivative(q, t)));
        const Vec3f normal(-tangent.y, tangent.x, 0.0f);
        const Vec3f x = p + offset * q[0].w * normal;
        blocked += scene.transmittance(x - Vec3f(0, 0, 1), Vec3f(0, 0, 1), 0.0f, 2.0f) ==
                   Color3f(0.0f);
    }
    return blocked;
}

}  // namespace

TEST(OcclusionCurves, ChordCountBoundsTheDistanceToTheCurve) {
    Pcg32 rng(41);
    int checked = 0;
    for (int k = 0; k < 300; ++k) {
        std::array<Vec4f, 4> q;
        const float scale = 0.01f + rng.next_float();
        for (Vec4f& c : q)
            c = Vec4f(scale * (rng.next_float() - 0.5f), scale * (rng.next_float() - 0.5f),
                      scale * (rng.next_float() - 0.5f), 0.0f);
        for (float tolerance : {1e-4f, 1e-3f, 1e-2f}) {
            const int n = linear_chord_count(q.data(), tolerance, 64);
            ASSERT_GE(n, 1);
            if (n == 64) continue;  // capped: no claim
            ++checked;
            std::vector<Vec3f> pts;
            for (int i = 0; i <= n; ++i) pts.emplace_back(bezier(q, float(i) / n));
            float worst = 0.0f;
            for (int s = 0; s <= 2000; ++s) {
                const float t = s / 2000.0f;
                const int i = std::min(n - 1, static_cast<int>(t * n));
                worst = std::max(worst,
                                 distance_to_segment(Vec3f(bezier(q, t)), pts[i], pts[i + 1]));
            }
            EXPECT_LE(worst, tolerance * 1.0001f + 1e-6f * scale) << k << " n=" << n;
            // One chord fewer would not meet the bound (n is the smallest such count).
            if (n > 1) {
                const float m = std::max(glm::length(q[0] - 2.0f * q[1] + q[2]),
                                         glm::length(q[1] - 2.0f * q[2] + q[3]));
                EXPECT_GT(0.75f * m / float((n - 1) * (n - 1)), tolerance) << k;
            }
        }
    }
    EXPECT_GT(checked, 600);
    // A straight segment is one chord; bad tolerances and counts never crash.
    const std::array<Vec4f, 4> line = {Vec4f(0, 0, 0, 1), Vec4f(1, 0, 0, 1), Vec4f(2, 0, 0, 1),
                                       Vec4f(3, 0, 0, 1)};
    EXPECT_EQ(linear_chord_count(line.data(), 1e-6f, 16), 1);
    const std::array<Vec4f, 4> bent = bent_segment(0.01f);
    EXPECT_EQ(linear_chord_count(bent.data(), 0.0f, 16), 16);
    EXPECT_EQ(linear_chord_count(bent.data(), NAN, 16), 16);
    EXPECT_EQ(linear_chord_count(bent.data(), -1.0f, 16), 16);
    EXPECT_EQ(linear_chord_count(bent.data(), 1e-9f, 16), 16);
    EXPECT_EQ(linear_chord_count(bent.data(), 1e-3f, 0), 1);
    const std::array<Vec4f, 4> inf = {Vec4f(0), Vec4f(k_infinity), Vec4f(0), Vec4f(0)};
    EXPECT_EQ(linear_chord_count(inf.data(), 1e-3f, 8), 8);
}

TEST(OcclusionCurves, ABentFibreShadowsWithinTheToleranceOfTheTrueCurve) {
    // A thick fibre (15 chords for a tenth of its radius: within the 16 quads of Embree's
    // Bezier intersector) and a thin one (43 chords: linear only).
    const float r = 0.08f;
    const std::array<Vec4f, 4> q = bent_segment(r);
    ASSERT_EQ(linear_chord_count(q.data(), 0.1f * r, 64), 15);
    OccluderSet set;
    set.curves.push_back(curves_of(q, 1));
    // Inside the fibre (0.8 radii from the curve) every ray is blocked, outside (1.2 radii)
    // none: the chords are within 0.1 radii of the curve. The defaults (chords within a quarter
    // radius: 10 here, each well inside it) and flat Bezier at Embree's maximum rate of 16 quads
    // meet it too.
    for (const OcclusionBuildOptions& o :
         {linear_options(), bezier_adaptive(), bezier_fixed(16), OcclusionBuildOptions{}}) {
        SCOPED_TRACE(static_cast<int>(o.curves) * 100 + o.bezier_rate);
        const auto scene = build(set, o);
        for (float side : {1.0f, -1.0f}) {
            EXPECT_EQ(blocked_at_offset(*scene, q, 0.8f * side, 200), 200) << side;
            EXPECT_EQ(blocked_at_offset(*scene, q, 1.2f * side, 200), 0) << side;
        }
        EXPECT_EQ(blocked_at_offset(*scene, q, 0.0f, 200), 200);
    }
    // Embree's fixed rate of 4 quads is off by about a radius on this fibre: the test fails.
    const auto coarse = build(set, bezier_fixed(4));
    EXPECT_LT(blocked_at_offset(*coarse, q, 0.8f, 200) + blocked_at_offset(*coarse, q, -0.8f, 200),
              360);
    // Chords: as many Embree primitives as linear_chord_count says.
    EXPECT_EQ(build(set, linear_options())->curve_primitive_count(), 15u);
    EXPECT_EQ(build(set, bezier_adaptive())->curve_primitive_count(), 1u);
    // The thin fibre: linear chords still follow the curve, Embree's Bezier at its maximum rate
    // of 16 does not (its quads are ~0.7 radii off).
    const float thin = 0.01f;
    const std::array<Vec4f, 4> q_thin = bent_segment(thin);
    OccluderSet thin_set;
    thin_set.curves.push_back(curves_of(q_thin, 1));
    const auto lin = build(thin_set, linear_options());
    EXPECT_EQ(lin->curve_primitive_count(), 43u);
    for (float side : {1.0f, -1.0f}) {
        EXPECT_EQ(blocked_at_offset(*lin, q_thin, 0.8f * side, 200), 200) << side;
        EXPECT_EQ(blocked_at_offset(*lin, q_thin, 1.2f * side, 200), 0) << side;
    }
    const auto at16 = build(thin_set, bezier_adaptive());
    EXPECT_LT(blocked_at_offset(*at16, q_thin, 0.8f, 200), 150);
    EXPECT_GT(blocked_at_offset(*at16, q_thin, -1.2f, 200), 50);
}

TEST(OcclusionCurves, TheSkipKeyCoversEveryChordOfItsSegment) {
    const float r = 0.01f;
    const std::array<Vec4f, 4> q = bent_segment(r);
    OccluderSet set;
    OccluderSet::Curves c = curves_of(q, 7);
    c.first_segment = 3;
    // A second, straight segment of the same strand far away (key 4).
    for (int k = 0; k < 4; ++k) c.cvs.emplace_back(5.0f + k, 5.0f, 0.0f, r);
    set.curves.push_back(c);
    for (const OcclusionBuildOptions& o : {linear_options(), bezier_adaptive(), bezier_fixed(4),
                                           bezier_fixed(16), OcclusionBuildOptions{}}) {
        SCOPED_TRACE(static_cast<int>(o.curves) * 100 + o.bezier_rate);
        const auto scene = build(set, o);
        int own_hits = 0, unkeyed_hits = 0, other_key_hits = 0;
        for (int k = 0; k < 100; ++k) {
            // From the left leg across to the right leg of the same segment (other chords).
            const float t = 0.05f + 0.25f * (k + 0.5f) / 100.0f;
            const Vec3f p(bezier(q, t));
            auto traced = [&](std::optional<uint64_t> key) {
                return scene->transmittance(
                    make_shadow_ray(p, Vec3f(1, 0, 0), 4.0f, 2 * r, Vec3f(0), key));
            };
            own_hits += traced(occluder_key(7, 3)) != Color3f(1.0f);
            unkeyed_hits += traced(std::nullopt) == Color3f(0.0f);
            other_key_hits += traced(occluder_key(7, 4)) == Color3f(0.0f);
        }
        EXPECT_EQ(own_hits, 0);
        // Without the key (or with another segment's) the right leg hides them: every one with
        // ribbons that follow the curve; Embree's 4 quads, ~1 radius off and with cracks at
        // their joints, let a few through.
        EXPECT_GE(unkeyed_hits, o.bezier_rate == 4 ? 90 : 100);
        EXPECT_EQ(other_key_hits, unkeyed_hits);
    }
}

TEST(OcclusionCurves, ASemiTransparentSegmentCountsOnceAcrossItsChords) {
    const float r = 0.01f, op = 0.5f;
    const std::array<Vec4f, 4> q = bent_segment(r);
    OccluderSet set;
    set.curves.push_back(curves_of(q, 1, Color3f(op)));
    ASSERT_GT(linear_chord_count(q.data(), 0.1f * r, 64), 2);
    for (const OcclusionBuildOptions& o : {linear_options(), bezier_adaptive(), bezier_fixed(4),
                                           bezier_fixed(16), OcclusionBuildOptions{}}) {
        SCOPED_TRACE(static_cast<int>(o.curves) * 100 + o.bezier_rate);
        const auto scene = build(set, o);
        // Along z through the joints of the chords or of Embree's quads (the points at
        // parameters i / m; linear 43 chords at a tenth of the radius and 16 at the default
        // quarter, adaptive Bezier 16 quads, its maximum, fixed rates 4 and 16), half a radius
        // toward the inside of the bend, where both neighbours cover the point.
        const int m = o.curves == CurveOccluders::linear
                          ? linear_chord_count(q.data(), o.chord_tolerance * r, o.max_chords)
                      : o.bezier_rate > 0 ? o.bezier_rate
                                          : 16;
        for (int i = 1; i < m; ++i) {
            const float t = float(i) / m;
            const Vec3f tangent = glm::normalize(Vec3f(bezier_derivative(q, t)));
            const Vec3f p = Vec3f(bezier(q, t)) - 0.5f * r * Vec3f(-tangent.y, tangent.x, 0.0f);
            EXPECT_NEAR(scene->transmittance(p - Vec3f(0, 0, 1), Vec3f(0, 0, 1), 0.0f, 2.0f).x,
                        1.0f - op, 1e-6f)
                << i;
        }
        // In the plane of the fibre, along x at y = 0.3: both legs of the one segment, once.
        EXPECT_NEAR(scene->transmittance(Vec3f(-2, 0.3f, 0), Vec3f(1, 0, 0), 0.0f, 4.0f).x,
                    1.0f - op, 1e-6f);
    }
}

TEST(OcclusionCurves, BuildOptionsFlagsMemoryAndTheOverride) {
    const float r = 0.01f;
    OccluderSet set;
    set.curves.push_back(curves_of(bent_segment(r), 1));
    OccluderSet::Curves oriented = curves_of(bent_segment(r), 2);
    oriented.normals.assign(4, Vec3f(0, 0, 1));
    set.curves.push_back(oriented);
    const int n = linear_chord_count(bent_segment(r).data(), 0.1f * r, 64);
    for (OcclusionBuildQuality quality :
         {OcclusionBuildQuality::low, OcclusionBuildQuality::medium, OcclusionBuildQuality::high})
        for (bool compact : {false, true})
            for (bool robust : {false, true}) {
                OcclusionBuildOptions o = linear_options();
                o.quality = quality;
                o.compact = compact;
                o.robust = robust;
                const auto scene = build(set, o);
                EXPECT_GT(scene->embree_bytes(), 0);
                // The oriented segment stays one normal-oriented Bezier curve.
                EXPECT_EQ(scene->curve_primitive_count(), size_t(n + 1));
                EXPECT_EQ(scene->transmittance(Vec3f(0, 0.975f, -1), Vec3f(0, 0, 1), 0.0f, 2.0f),
                          Color3f(0.0f));
            }
    // The options are the caller's: Bezier segments stay one primitive each.
    EXPECT_EQ(build(set, bezier_fixed(4))->curve_primitive_count(), 2u);
    // Chords over their memory limit are traced as Bezier curves (counted), still shadowing;
    // a limit of 0 is none.
    for (const double limit : {1e-6, 0.0}) {
        SCOPED_TRACE(limit);
        OcclusionBuildOptions o = linear_options();
        o.chord_memory_limit_mb = limit;
        const auto before = stats::snapshot();
        const auto scene = build(set, o);
        const auto after = stats::snapshot();
        const char* name = "occlusion/curve segments as Bezier (chords over their memory limit)";
        const auto b = before.find(name);
        const auto a = after.find(name);
        const int64_t fallback = (a == after.end() ? 0 : a->second.value) -
                                 (b == before.end() ? 0 : b->second.value);
        EXPECT_EQ(fallback, limit > 0.0 ? 1 : 0);
        EXPECT_EQ(scene->curve_primitive_count(), limit > 0.0 ? 2u : size_t(n + 1));
        EXPECT_EQ(scene->transmittance(Vec3f(0, 0.975f, -1), Vec3f(0, 0, 1), 0.0f, 2.0f),
                  Color3f(0.0f));
    }
    EXPECT_EQ(build(set, linear_options())->curve_primitive_count(), size_t(n + 1));
    // Statistics: chords are counted besides the segments.
    const auto before = stats::snapshot();
    build(set, linear_options());
    const auto after = stats::snapshot();
    auto delta = [&](const char* name) {
        const auto b = before.find(name);
        return after.at(name).value - (b == before.end() ? 0 : b->second.value);
    };
    EXPECT_EQ(delta("occlusion/curve segments"), 2);
    EXPECT_EQ(delta("occlusion/linear curve chords"), n);
}

// Linear chords are counted first and written in parallel ranges of segments, and the filter
// finds the segment a ray leaves from a table of every segment's primitives: every chord must
// still answer for its own cubic segment. Three strands' worth of entries with thousands of
// segments of different bends (1 to 16 chords), invalid segments between them (each starts a new
// entry), key offsets and normal-oriented strands beside them, opaque and semi-transparent: a ray
// through a point of a segment is free with that segment's key and crosses it once with a
// neighbouring segment's, a ray halfway between two segments is free, and the chords are
// exactly linear_chord_count's.
TEST(OcclusionCurves, ChordsOfThousandsOfSegmentsKeepTheirKeys) {
    const float r = 0.004f;
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::linear;
    for (const float opacity : {1.0f, 0.5f}) {
        SCOPED_TRACE(opacity);
        OccluderSet set;
        int64_t expected_chords = 0;
        struct Probe {
            Vec3f p;
            uint64_t key, other;
        };
        std::vector<Probe> probes;
        for (uint64_t id : {11u, 12u, 13u}) {
            OccluderSet::Curves c;
            c.id = id;
            c.first_segment = static_cast<uint32_t>(100 * id);
            if (opacity < 1.0f) c.opacity = {Color3f(opacity)};
            const int nseg = 3000;
            for (int s = 0; s < nseg; ++s) {
                // Horizontal segments 0.05 apart in y, each bent by its own amount in y.
                const float y = 0.05f * s + 200.0f * float(id - 11), bend = 0.004f * float(s % 9);
                std::array<Vec4f, 4> q = {Vec4f(0, y, 0, r), Vec4f(0.33f, y + bend, 0, r),
                                          Vec4f(0.67f, y - bend, 0, r), Vec4f(1, y, 0, r)};
                if (s % 7 == 3) q[1].x = std::nanf("");  // skipped, and a new entry after it
                c.cvs.insert(c.cvs.end(), q.begin(), q.end());
                if (s % 7 == 3) continue;
                expected_chords +=
                    linear_chord_count(q.data(), o.chord_tolerance * r, o.max_chords);
                const uint64_t key = occluder_key(id, c.first_segment + s);
                // A neighbour that exists: the next segment, or the previous before a skipped one.
                const int next = s % 7 == 2 || s + 1 == nseg ? s - 1 : s + 1;
                const uint64_t other = occluder_key(id, c.first_segment + next);
                for (float t : {0.05f, 0.3f, 0.5f, 0.7f, 0.95f})
                    probes.push_back({Vec3f(bezier(q, t)), key, other});
            }
            set.curves.push_back(c);
        }
        // Normal-oriented strands beside them (a Bezier geometry of their own in the table).
        OccluderSet::Curves oriented;
        oriented.id = 20;
        if (opacity < 1.0f) oriented.opacity = {Color3f(opacity)};
        for (int s = 0; s < 50; ++s) {
            const float y = 0.05f * s - 50.0f;
            for (int k = 0; k < 4; ++k) {
                oriented.cvs.emplace_back(0.33f * k, y, 0.0f, r);
                oriented.normals.emplace_back(0.0f, 0.0f, -1.0f);
            }
            const std::array<Vec4f, 4> q = {oriented.cvs[4 * s], oriented.cvs[4 * s + 1],
                                            oriented.cvs[4 * s + 2], oriented.cvs[4 * s + 3]};
            for (float t : {0.05f, 0.5f, 0.95f})
                probes.push_back({Vec3f(bezier(q, t)), occluder_key(20, s),
                                  occluder_key(20, s == 49 ? 48 : s + 1)});
        }
        set.curves.push_back(oriented);
        const auto before = stats::snapshot();
        const auto scene = build(set, o);
        const auto after = stats::snapshot();
        const auto b = before.find("occlusion/linear curve chords");
        EXPECT_EQ(after.at("occlusion/linear curve chords").value -
                      (b == before.end() ? 0 : b->second.value),
                  expected_chords);
        EXPECT_EQ(scene->curve_primitive_count(), size_t(expected_chords) + 50);
        int own_blocked = 0, other_wrong = 0, between_blocked = 0;
        for (const Probe& pr : probes) {
            const Vec3f from = pr.p - Vec3f(0, 0, 1), gap = pr.p + Vec3f(0, 0.025f, -1);
            between_blocked +=
                scene->transmittance(gap, Vec3f(0, 0, 1), 0.0f, 2.0f) != Color3f(1.0f);
            own_blocked += scene->transmittance(make_shadow_ray(from, Vec3f(0, 0, 1), 2.0f, 0.0f,
                                                                Vec3f(0), pr.key)) !=
                           Color3f(1.0f);
            other_wrong += scene->transmittance(make_shadow_ray(from, Vec3f(0, 0, 1), 2.0f, 0.0f,
                                                                Vec3f(0), pr.other)) !=
                           Color3f(1.0f - opacity);
        }
        EXPECT_EQ(own_blocked, 0);
        EXPECT_EQ(other_wrong, 0);
        EXPECT_EQ(between_blocked, 0);
    }
}

// Two segments with one key (the same id and segment index given twice): the filter's table
// cannot name both, so it compares keys, and a ray with that key ignores both segments, as
// every ray did before the table. With the neighbour's key both block.
TEST(OcclusionCurves, ASkipKeyNamingTwoSegmentsIgnoresBoth) {
    const float r = 0.01f;
    OccluderSet set;
    for (float z : {0.0f, 1.0f}) {
        OccluderSet::Curves c;
        c.id = 5;
        c.first_segment = 2;
        for (int k = 0; k < 4; ++k) c.cvs.emplace_back(-1.0f + 0.67f * k, 0.0f, z, r);
        set.curves.push_back(c);
    }
    for (const OcclusionBuildOptions& o : {linear_options(), bezier_fixed(16)}) {
        SCOPED_TRACE(static_cast<int>(o.curves));
        const auto scene = build(set, o);
        // From below both fibres, up through both.
        const Vec3f from(0.1f, 0.0f, -1.0f);
        EXPECT_EQ(scene->transmittance(make_shadow_ray(from, Vec3f(0, 0, 1), 4.0f, 0.0f, Vec3f(0),
                                                       occluder_key(5, 2))),
                  Color3f(1.0f));
        EXPECT_EQ(scene->transmittance(make_shadow_ray(from, Vec3f(0, 0, 1), 4.0f, 0.0f, Vec3f(0),
                                                       occluder_key(5, 3))),
                  Color3f(0.0f));
        // The batch and packet paths agree.
        const ShadowRay rays[2] = {
            make_shadow_ray(from, Vec3f(0, 0, 1), 4.0f, 0.0f, Vec3f(0), occluder_key(5, 2)),
            make_shadow_ray(from, Vec3f(0, 0, 1), 4.0f, 0.0f, Vec3f(0), occluder_key(5, 3))};
        Color3f out[2], packed[2];
        scene->transmittance(rays, 2, out);
        EXPECT_EQ(out[0], Color3f(1.0f));
        EXPECT_EQ(out[1], Color3f(0.0f));
        scene->transmittance_packets(rays, 2, packed, RayCoherence::incoherent);
        EXPECT_EQ(packed[0], Color3f(1.0f));
        EXPECT_EQ(packed[1], Color3f(0.0f));
    }
}

}  // namespace tress
