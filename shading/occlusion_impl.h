// Internal to shading/occlusion.cpp (queries, the occlusion filter, the ray recorder) and
// shading/occlusion_build.cpp (the Embree scene built from an OccluderSet): the merged Embree
// geometries with their per-primitive tables back to OccluderSet entries, the scene's private
// state, and the ray recorder's. Nothing outside those two files includes it.
#pragma once

#include "shading/occlusion.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace tress {

namespace detail {

// FTZ and DAZ bits of MXCSR.
constexpr unsigned k_ftz_daz = 0x8040u;

class FlushToZeroScope {
  public:
    FlushToZeroScope() : m_saved(_mm_getcsr()) { _mm_setcsr(m_saved | k_ftz_daz); }
    ~FlushToZeroScope() { _mm_setcsr(m_saved); }
    FlushToZeroScope(const FlushToZeroScope&) = delete;
    FlushToZeroScope& operator=(const FlushToZeroScope&) = delete;

  private:
    unsigned m_saved;
};

enum class GeomKind { triangles, spheres, flat_curves, oriented_curves };

// One OccluderSet entry as the filter sees it.
struct Entry {
    uint64_t id = 0;
    uint32_t first_prim = 0;     // first primitive of the entry (curves: its first segment)
    uint32_t first_segment = 0;  // curves: key offset (OccluderSet::Curves::first_segment)
    float max_error = 0.0f;      // surfaces: tessellation error bound
};

// One merged Embree geometry.
struct GeomData {
    GeomKind kind = GeomKind::triangles;
    unsigned geom_id = RTC_INVALID_GEOMETRY_ID;
    std::vector<Entry> entries;
    std::vector<uint32_t> entry_of_prim;
    std::vector<Color3f> opacity;  // per primitive; empty when every primitive is opaque
    // Linear curves: the cubic segment (index into entry_of_prim and opacity) of each chord.
    // Empty for every other geometry, whose Embree primitive is the segment itself.
    std::vector<uint32_t> segment_of_prim;
    bool is_curves() const {
        return kind == GeomKind::flat_curves || kind == GeomKind::oriented_curves;
    }
};

inline bool opaque(const Color3f& o) { return o.x >= 1.0f && o.y >= 1.0f && o.z >= 1.0f; }

struct RayState;
struct QueryContext;

/// The installed ShadowRayRecorder (benchmarks only), or null.
extern std::atomic<ShadowRayRecorder*> g_recorder;

}  // namespace detail

struct OcclusionScene::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    std::vector<std::unique_ptr<detail::GeomData>> geoms;
    std::vector<const detail::GeomData*> by_geom_id;
    bool any_transparent = false;
    bool any_triangles = false;  // the surface rule of make_surface_shadow_ray needs the filter
    std::mutex error_mutex;
    std::string first_error;
    std::atomic<int64_t> embree_bytes{0};  // the device's memory monitor
    size_t curve_prims = 0;
    // The opaque spheres (centre, radius) when there are at most k_max_exact_spheres of them: a
    // ray that clearly passes through one is occluded whatever else it meets, so trace_stream
    // answers it without Embree.
    std::vector<Vec4f> opaque_spheres;
    static constexpr size_t k_max_exact_spheres = 8;
    OcclusionBuildOptions options;  // as built
    // The Embree primitives of every curve segment by its skip key (occluder_key), so the filter
    // tells a hit on the segment a ray leaves by its geometry and primitive ids alone: reading
    // segment_of_prim and entry_of_prim for every hit were two cache misses that made the
    // filter the render's hottest function on a large groom (session 10). Open addressing in a
    // power-of-two table; count 0 marks an empty slot.
    struct SkipRange {
        uint64_t key = 0;
        uint32_t first = 0;   // the segment's first Embree primitive
        uint16_t geom = 0;    // Embree geometry id
        uint16_t count = 0;   // primitives (chords, or 1 for a Bezier segment)
    };
    std::vector<SkipRange> skip_ranges;
    // Some key names two segments (a 64-bit hash collision, or one id used twice): the filter
    // then compares keys as it did before the table.
    bool skip_keys_ambiguous = false;
    // Fills skip_ranges from the curve geometries (after they are attached).
    void index_skip_keys();
    // The segment of `key`, or nullptr when no segment has it.
    const SkipRange* find_skip(uint64_t key) const {
        if (skip_ranges.empty()) return nullptr;
        const size_t mask = skip_ranges.size() - 1;
        for (size_t i = static_cast<size_t>(key) & mask;; i = (i + 1) & mask) {
            const SkipRange& r = skip_ranges[i];
            if (r.count == 0) return nullptr;
            if (r.key == key) return &r;
        }
    }

    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }

    // The filter runs only when some ray of the query needs it (a skip key) or some occluder is
    // semi-transparent; opaque scenes without skip keys traverse filter-free (about 20% faster
    // on dense hair, docs/occlusion.md).
    void init_context(detail::QueryContext& ctx, detail::RayState* states, RayCoherence coherence,
                      bool filter) const;

    // Whether a ray needs the filter.
    bool needs_filter(const ShadowRay& r) const {
        return r.has_skip || (any_triangles && r.surface_cos >= 0.0f);
    }

    // One rtcOccluded1 query of a valid ray.
    Color3f trace_one(const ShadowRay& ray) const;
    // A batch as rtcOccluded1M streams; returns the number of invalid rays.
    int64_t trace_stream(const ShadowRay* rays, int count, Color3f* results,
                         RayCoherence coherence) const;
};

struct ShadowRayRecorder::State {
    std::mutex mutex;
    std::shared_ptr<const OcclusionScene::Impl> impl;
    std::vector<ShadowRay> rays;
};

}  // namespace tress
