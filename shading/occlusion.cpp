// Builds the Embree scene of an OccluderSet and answers transmittance queries through one
// occlusion filter (see occlusion.h), installed as the query context's filter only when a query
// needs it (a ray with a skip key, or a semi-transparent occluder in the scene). All meshes are
// merged into one triangle geometry, all spheres into one sphere-point geometry and all curves
// into one flat and one normal-oriented Bezier geometry, each with a per-primitive table back to
// its OccluderSet entry (key, opacity, tessellation error): at most four Embree geometries
// whatever the scene, so thousands of small primitives do not each cost a geometry. Per-ray
// state (accumulated transmittance, skip key and the primitives already counted) travels in an
// extended RTCIntersectContext, indexed by the ray's id field, so one filter serves rtcOccluded1,
// 1M streams and 8-wide packets.
#include "shading/occlusion.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <mutex>

#include "reyes/util/hash.h"
#include "reyes/util/log.h"
#include "reyes/util/stats.h"

namespace tress {

namespace {

const stats::Counter s_occ_segments("occlusion/curve segments");
const stats::Counter s_occ_triangles("occlusion/triangles");
const stats::Counter s_occ_spheres("occlusion/spheres");
const stats::Counter s_occ_skipped("occlusion/invalid occluder elements skipped");
const stats::Counter s_occ_build_time("occlusion/BVH build", stats::Kind::time_ns);
const stats::Counter s_shadow_rays("occlusion/shadow rays traced");
const stats::Counter s_shadow_rays_invalid("occlusion/shadow rays not traced (invalid)");

/// Relative float-rounding scale of a render-space position (about 84 ulps).
constexpr float k_rounding = 1e-5f;
/// Distinct semi-transparent primitives remembered per ray; later ones are not deduplicated.
constexpr int k_max_seen = 32;
/// A ray whose transmittance falls below this in every channel stops as occluded (it carries
/// less than a millionth of the light; tracing on only costs time).
constexpr float k_min_transmittance = 1e-6f;
/// Rays per rtcOccluded1M stream (Embree recommends about 64).
constexpr int k_stream_size = 64;

/// The installed ShadowRayRecorder (benchmarks only), or null.
std::atomic<ShadowRayRecorder*> g_recorder{nullptr};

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
    uint32_t first_prim = 0;     // first Embree primitive of the entry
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
    bool is_curves() const {
        return kind == GeomKind::flat_curves || kind == GeomKind::oriented_curves;
    }
};

struct Seen {
    unsigned geom;
    unsigned element;  // curves and spheres: primitive; triangles: entry
    float t;
};

struct RayState {
    Color3f transmittance{1.0f};
    uint64_t skip_key = 0;
    bool has_skip = false;
    float surface_cos = -1.0f;  // ShadowRay::surface_cos
    float origin_scale = 0.0f;  // k_rounding * max|origin|
    int seen_count = 0;
    std::array<Seen, k_max_seen> seen;
};

struct QueryContext {
    RTCIntersectContext base;  // first member: Embree passes &base back to the filter
    RayState* states;
    const GeomData* const* geoms;  // by Embree geometry id
};

bool opaque(const Color3f& o) {
    return o.x >= 1.0f && o.y >= 1.0f && o.z >= 1.0f;
}

// Opacity clamped to [0, 1]; a non-finite channel counts as opaque.
Color3f sanitize_opacity(Color3f o) {
    for (int c = 0; c < 3; ++c) o[c] = std::isfinite(o[c]) ? std::clamp(o[c], 0.0f, 1.0f) : 1.0f;
    return o;
}

void occlusion_filter(const RTCFilterFunctionNArguments* args) {
    const auto* ctx = reinterpret_cast<const QueryContext*>(args->context);
    RTCRayN* ray = args->ray;
    RTCHitN* hit = args->hit;
    const unsigned n = args->N;
    for (unsigned i = 0; i < n; ++i) {
        if (args->valid[i] != -1) continue;
        const GeomData& g = *ctx->geoms[RTCHitN_geomID(hit, n, i)];
        RayState& s = ctx->states[RTCRayN_id(ray, n, i)];
        const unsigned prim = RTCHitN_primID(hit, n, i);
        const uint32_t entry_index = g.entry_of_prim[prim];
        const Entry& e = g.entries[entry_index];
        const float t = RTCRayN_tfar(ray, n, i);
        // Surfaces: the origin's own facet lies within the tessellation error of the origin.
        const float surface_tolerance = 2.0f * e.max_error + s.origin_scale;
        // A ray leaving a surface ignores triangles within the tessellation error above its
        // tangent plane (make_surface_shadow_ray).
        if (g.kind == GeomKind::triangles && s.surface_cos >= 0.0f &&
            t * s.surface_cos <= surface_tolerance + s.origin_scale) {
            args->valid[i] = 0;
            continue;
        }
        // A hair ray ignores the curve segment it leaves.
        if (s.has_skip && g.is_curves() &&
            occluder_key(e.id, e.first_segment + (prim - e.first_prim)) == s.skip_key) {
            args->valid[i] = 0;
            continue;
        }
        const Color3f op = g.opacity.empty() ? Color3f(1.0f) : g.opacity[prim];
        if (opaque(op)) {
            s.transmittance = Color3f(0.0f);
            continue;  // accepted: the query stops
        }
        // Count each primitive once: curves by primitive, surfaces by entry and distance (a ray
        // crossing a mesh edge is reported on both triangles at the same t).
        const unsigned element = g.kind == GeomKind::triangles ? entry_index : prim;
        const float t_tolerance = g.is_curves() ? k_infinity : 1e-4f * t + surface_tolerance;
        bool duplicate = false;
        for (int k = 0; k < s.seen_count && !duplicate; ++k)
            duplicate = s.seen[k].geom == g.geom_id && s.seen[k].element == element &&
                        std::abs(s.seen[k].t - t) <= t_tolerance;
        if (!duplicate) {
            if (s.seen_count < k_max_seen) s.seen[s.seen_count++] = {g.geom_id, element, t};
            s.transmittance *= Color3f(1.0f) - op;
            if (max_component(s.transmittance) < k_min_transmittance) continue;  // accepted
        }
        args->valid[i] = 0;  // rejected: traversal goes on
    }
}

bool valid_ray(const ShadowRay& r) {
    return is_finite(r.origin) && is_finite(r.dir) && std::isfinite(r.tnear) && r.tnear >= 0.0f &&
           !std::isnan(r.tfar) && r.tfar > r.tnear && glm::dot(r.dir, r.dir) > 0.0f;
}

void init_state(const ShadowRay& r, RayState& s) {
    s.transmittance = Color3f(1.0f);
    s.skip_key = r.skip_key;
    s.has_skip = r.has_skip;
    s.surface_cos = r.surface_cos;
    s.origin_scale = k_rounding * max_component(glm::abs(r.origin));
    s.seen_count = 0;
}

// With the filter the state holds the answer; without it a hit (tfar = -inf) is opaque.
Color3f result(bool filter, float tfar, const RayState& s) {
    if (filter) return s.transmittance;
    return tfar == -k_infinity ? Color3f(0.0f) : Color3f(1.0f);
}

void to_rtc(const ShadowRay& r, unsigned id, RTCRay& out) {
    out.org_x = r.origin.x;
    out.org_y = r.origin.y;
    out.org_z = r.origin.z;
    out.dir_x = r.dir.x;
    out.dir_y = r.dir.y;
    out.dir_z = r.dir.z;
    out.tnear = r.tnear;
    out.tfar = r.tfar;
    out.time = 0.0f;
    out.mask = 0xffffffffu;
    out.id = id;
    out.flags = 0;
}

}  // namespace

struct OcclusionScene::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    std::vector<std::unique_ptr<GeomData>> geoms;
    std::vector<const GeomData*> by_geom_id;
    bool any_transparent = false;
    bool any_triangles = false;  // the surface rule of make_surface_shadow_ray needs the filter
    std::mutex error_mutex;
    std::string first_error;

    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }

    // The filter runs only when some ray of the query needs it (a skip key) or some occluder is
    // semi-transparent; opaque scenes without skip keys traverse filter-free (about 20% faster
    // on dense hair, docs/occlusion.md).
    void init_context(QueryContext& ctx, RayState* states, RayCoherence coherence,
                      bool filter) const {
        rtcInitIntersectContext(&ctx.base);
        ctx.base.filter = filter ? occlusion_filter : nullptr;
        ctx.geoms = by_geom_id.data();
        ctx.base.flags = coherence == RayCoherence::coherent
                             ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                             : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
        ctx.states = states;
    }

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

namespace {

void embree_error(void* user, RTCError code, const char* message) {
    auto* impl = static_cast<OcclusionScene::Impl*>(user);
    const std::string text = fmt::format("Embree error {}: {}", static_cast<int>(code),
                                         message ? message : "(no message)");
    log::error("{}", text);
    std::lock_guard lock(impl->error_mutex);
    if (impl->first_error.empty()) impl->first_error = text;
}

bool finite4(const Vec4f& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}

// Attaches a filled geometry with its filter; returns false when Embree rejected it.
bool attach(OcclusionScene::Impl& impl, RTCGeometry geom, std::unique_ptr<GeomData> data) {
    rtcCommitGeometry(geom);
    data->geom_id = rtcAttachGeometry(impl.scene, geom);
    rtcReleaseGeometry(geom);
    if (data->geom_id == RTC_INVALID_GEOMETRY_ID) return false;
    if (impl.by_geom_id.size() <= data->geom_id) impl.by_geom_id.resize(data->geom_id + 1, nullptr);
    impl.by_geom_id[data->geom_id] = data.get();
    impl.any_transparent |= !data->opacity.empty();
    impl.any_triangles |= data->kind == GeomKind::triangles;
    impl.geoms.push_back(std::move(data));
    return true;
}

void build_triangles(OcclusionScene::Impl& impl, const OccluderSet& set) {
    auto data = std::make_unique<GeomData>();
    data->kind = GeomKind::triangles;
    std::vector<Vec3f> positions;
    std::vector<uint32_t> indices;
    bool any_transparent = false;
    for (const OccluderSet::Mesh& m : set.meshes) {
        const Color3f op = sanitize_opacity(m.opacity);
        if (is_black(op)) continue;
        const uint32_t base = static_cast<uint32_t>(positions.size());
        const uint32_t first_prim = static_cast<uint32_t>(indices.size() / 3);
        bool used = false;
        for (size_t k = 0; k + 2 < m.indices.size(); k += 3) {
            const uint32_t a = m.indices[k], b = m.indices[k + 1], c = m.indices[k + 2];
            if (a >= m.positions.size() || b >= m.positions.size() || c >= m.positions.size() ||
                !is_finite(m.positions[a]) || !is_finite(m.positions[b]) ||
                !is_finite(m.positions[c])) {
                s_occ_skipped.add();
                continue;
            }
            indices.insert(indices.end(), {base + a, base + b, base + c});
            used = true;
        }
        if (!used) continue;
        positions.insert(positions.end(), m.positions.begin(), m.positions.end());
        data->entries.push_back({m.id, first_prim, 0, std::max(m.max_error, 0.0f)});
        const size_t prims = indices.size() / 3 - first_prim;
        data->entry_of_prim.insert(data->entry_of_prim.end(), prims,
                                   static_cast<uint32_t>(data->entries.size() - 1));
        data->opacity.insert(data->opacity.end(), prims, op);
        any_transparent |= !opaque(op);
    }
    if (indices.empty()) return;
    if (!any_transparent) data->opacity.clear();
    RTCGeometry geom = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, sizeof(float) * 3, positions.size()));
    auto* idx = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                sizeof(uint32_t) * 3, indices.size() / 3));
    if (!v || !idx) {
        rtcReleaseGeometry(geom);
        return;
    }
    std::memcpy(v, positions.data(), positions.size() * sizeof(Vec3f));
    std::memcpy(idx, indices.data(), indices.size() * sizeof(uint32_t));
    s_occ_triangles.add(static_cast<int64_t>(indices.size() / 3));
    attach(impl, geom, std::move(data));
}

void build_spheres(OcclusionScene::Impl& impl, const OccluderSet& set) {
    auto data = std::make_unique<GeomData>();
    data->kind = GeomKind::spheres;
    std::vector<Vec4f> points;
    bool any_transparent = false;
    for (const OccluderSet::Sphere& s : set.spheres) {
        const Color3f op = sanitize_opacity(s.opacity);
        if (is_black(op)) continue;
        if (!is_finite(s.centre) || !std::isfinite(s.radius) || !(s.radius > 0.0f)) {
            s_occ_skipped.add();
            continue;
        }
        const uint32_t prim = static_cast<uint32_t>(points.size());
        points.emplace_back(s.centre, s.radius);
        data->entries.push_back({s.id, prim, 0, 0.0f});
        data->entry_of_prim.push_back(prim);
        data->opacity.push_back(op);
        any_transparent |= !opaque(op);
    }
    if (points.empty()) return;
    if (!any_transparent) data->opacity.clear();
    RTCGeometry geom = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
    auto* v = static_cast<Vec4f*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, sizeof(Vec4f), points.size()));
    if (!v) {
        rtcReleaseGeometry(geom);
        return;
    }
    std::memcpy(v, points.data(), points.size() * sizeof(Vec4f));
    s_occ_spheres.add(static_cast<int64_t>(points.size()));
    attach(impl, geom, std::move(data));
}

void build_curves(OcclusionScene::Impl& impl, const OccluderSet& set, bool oriented) {
    auto data = std::make_unique<GeomData>();
    data->kind = oriented ? GeomKind::oriented_curves : GeomKind::flat_curves;
    std::vector<Vec4f> cvs;
    std::vector<Vec3f> normals;
    bool any_transparent = false;
    for (const OccluderSet::Curves& c : set.curves) {
        const size_t nseg = c.segment_count();
        const bool has_normals = c.normals.size() == c.cvs.size() && !c.cvs.empty();
        if (has_normals != oriented || nseg == 0) continue;
        // Keys count the entry's segments, so after a skipped segment a new entry starts to keep
        // primID -> key exact.
        bool new_entry = true;
        for (size_t s = 0; s < nseg; ++s) {
            bool ok = true;
            for (int k = 0; k < 4; ++k) {
                ok &= finite4(c.cvs[4 * s + k]);
                if (oriented) ok &= is_finite(c.normals[4 * s + k]);
            }
            const Color3f op = sanitize_opacity(c.opacity.empty()       ? Color3f(1.0f)
                                                : c.opacity.size() == 1 ? c.opacity[0]
                                                : s < c.opacity.size()  ? c.opacity[s]
                                                                        : Color3f(1.0f));
            if (!ok || is_black(op)) {
                if (!ok) s_occ_skipped.add();
                new_entry = true;
                continue;
            }
            if (new_entry) {
                data->entries.push_back({c.id, static_cast<uint32_t>(cvs.size() / 4),
                                         c.first_segment + static_cast<uint32_t>(s), 0.0f});
                new_entry = false;
            }
            for (int k = 0; k < 4; ++k) {
                Vec4f p = c.cvs[4 * s + k];
                p.w = std::abs(p.w);
                cvs.push_back(p);
                if (oriented) normals.push_back(c.normals[4 * s + k]);
            }
            data->entry_of_prim.push_back(static_cast<uint32_t>(data->entries.size() - 1));
            data->opacity.push_back(op);
            any_transparent |= !opaque(op);
        }
    }
    if (cvs.empty()) return;
    if (!any_transparent) data->opacity.clear();
    const size_t nseg = cvs.size() / 4;
    RTCGeometry geom =
        rtcNewGeometry(impl.device, oriented ? RTC_GEOMETRY_TYPE_NORMAL_ORIENTED_BEZIER_CURVE
                                             : RTC_GEOMETRY_TYPE_FLAT_BEZIER_CURVE);
    auto* v = static_cast<Vec4f*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, sizeof(Vec4f), cvs.size()));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(uint32_t), nseg));
    Vec3f* nv = nullptr;
    if (oriented)
        nv = static_cast<Vec3f*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_NORMAL, 0, RTC_FORMAT_FLOAT3, sizeof(Vec3f), normals.size()));
    if (!v || !idx || (oriented && !nv)) {
        rtcReleaseGeometry(geom);
        return;
    }
    std::memcpy(v, cvs.data(), cvs.size() * sizeof(Vec4f));
    for (size_t s = 0; s < nseg; ++s) idx[s] = static_cast<uint32_t>(4 * s);
    if (oriented) std::memcpy(nv, normals.data(), normals.size() * sizeof(Vec3f));
    s_occ_segments.add(static_cast<int64_t>(nseg));
    attach(impl, geom, std::move(data));
}

}  // namespace

bool OccluderSet::empty() const {
    for (const Curves& c : curves)
        if (c.segment_count() > 0) return false;
    for (const Mesh& m : meshes)
        if (m.indices.size() >= 3) return false;
    return spheres.empty();
}

size_t OccluderSet::curve_segment_count() const {
    size_t n = 0;
    for (const Curves& c : curves) n += c.segment_count();
    return n;
}

size_t OccluderSet::triangle_count() const {
    size_t n = 0;
    for (const Mesh& m : meshes) n += m.indices.size() / 3;
    return n;
}

uint64_t occluder_key(uint64_t id, uint32_t element) {
    return hash_combine({id, element});
}

ShadowRay make_shadow_ray(const Vec3f& p, const Vec3f& wi, float distance, float hair_width,
                          const Vec3f& surface_normal, std::optional<uint64_t> skip_key) {
    ShadowRay r;
    r.origin = p;
    r.dir = wi;
    const float scale = k_rounding * max_component(glm::abs(p));
    r.tnear = scale;
    if (hair_width > 0.0f) {
        // Two fibre radii: beyond the ray-facing ribbon of the fibre the point lies on.
        r.tnear = hair_width + scale;
    } else if (glm::dot(surface_normal, surface_normal) > 0.0f) {
        const Vec3f n = glm::normalize(surface_normal);
        r.origin = p + (glm::dot(n, wi) >= 0.0f ? scale : -scale) * n;
    }
    if (std::isinf(distance) && distance > 0.0f) {
        r.tfar = k_infinity;
    } else {
        const float light_scale = k_rounding * max_component(glm::abs(p + distance * wi));
        r.tfar = distance * (1.0f - 1e-4f) - light_scale;
    }
    if (skip_key) {
        r.skip_key = *skip_key;
        r.has_skip = true;
    }
    return r;
}

ShadowRay make_surface_shadow_ray(const Vec3f& p, const Vec3f& wi, float distance,
                                  const Vec3f& normal) {
    ShadowRay r = make_shadow_ray(p, wi, distance, 0.0f, normal, std::nullopt);
    if (glm::dot(normal, normal) > 0.0f)
        r.surface_cos = std::abs(glm::dot(glm::normalize(normal), wi));
    return r;
}

void enable_flush_to_zero() {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

OcclusionScene::OcclusionScene() : m_impl(std::make_shared<Impl>()) {}
OcclusionScene::~OcclusionScene() = default;

std::unique_ptr<OcclusionScene> OcclusionScene::build(const OccluderSet& set, std::string* error) {
    if (error) error->clear();
    if (set.empty()) return nullptr;
    const stats::ScopedTimer timer(s_occ_build_time);
    const FlushToZeroScope ftz;
    std::unique_ptr<OcclusionScene> result(new OcclusionScene());
    Impl& impl = *result->m_impl;
    auto fail = [&](const std::string& what) -> std::unique_ptr<OcclusionScene> {
        std::string msg;
        {
            std::lock_guard lock(impl.error_mutex);
            msg = impl.first_error.empty() ? what : what + ": " + impl.first_error;
        }
        if (impl.first_error.empty()) log::error("{}", msg);
        if (error) *error = msg;
        return nullptr;
    };
    impl.device = rtcNewDevice(nullptr);
    if (!impl.device)
        return fail(fmt::format("cannot create the Embree device (error {})",
                                static_cast<int>(rtcGetDeviceError(nullptr))));
    rtcSetDeviceErrorFunction(impl.device, embree_error, &impl);
    impl.scene = rtcNewScene(impl.device);
    if (!impl.scene) return fail("cannot create the Embree scene");
    rtcSetSceneBuildQuality(impl.scene, RTC_BUILD_QUALITY_MEDIUM);
    rtcSetSceneFlags(impl.scene, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    build_triangles(impl, set);
    build_spheres(impl, set);
    build_curves(impl, set, false);
    build_curves(impl, set, true);
    rtcCommitScene(impl.scene);
    {
        std::lock_guard lock(impl.error_mutex);
        if (!impl.first_error.empty()) {
            const std::string msg = "building the occlusion scene failed: " + impl.first_error;
            if (error) *error = msg;
            return nullptr;
        }
    }
    if (impl.geoms.empty()) return nullptr;  // every element was invalid and skipped
    RTCBounds b;
    rtcGetSceneBounds(impl.scene, &b);
    result->m_bound_min = Vec3f(b.lower_x, b.lower_y, b.lower_z);
    result->m_bound_max = Vec3f(b.upper_x, b.upper_y, b.upper_z);
    if (ShadowRayRecorder* recorder = g_recorder.load(std::memory_order_acquire)) {
        std::lock_guard lock(recorder->m_state->mutex);
        recorder->m_state->impl = result->m_impl;
        recorder->m_state->rays.clear();
    }
    return result;
}

Color3f OcclusionScene::transmittance(const ShadowRay& ray) const {
    if (!valid_ray(ray)) {
        s_shadow_rays_invalid.add();
        return Color3f(1.0f);
    }
    const FlushToZeroScope ftz;
    s_shadow_rays.add();
    return m_impl->trace_one(ray);
}

Color3f OcclusionScene::Impl::trace_one(const ShadowRay& ray) const {
    RayState state;
    init_state(ray, state);
    QueryContext ctx;
    const bool filter = any_transparent || needs_filter(ray);
    init_context(ctx, &state, RayCoherence::incoherent, filter);
    RTCRay r;
    to_rtc(ray, 0, r);
    rtcOccluded1(scene, &ctx.base, &r);
    return result(filter, r.tfar, state);
}

Color3f OcclusionScene::transmittance(const Vec3f& origin, const Vec3f& dir, float tnear,
                                      float tfar) const {
    ShadowRay r;
    r.origin = origin;
    r.dir = dir;
    r.tnear = tnear;
    r.tfar = tfar;
    return transmittance(r);
}

void OcclusionScene::record(const ShadowRay* rays, int count) const {
    ShadowRayRecorder* recorder = g_recorder.load(std::memory_order_acquire);
    if (!recorder || count <= 0) return;
    ShadowRayRecorder::State& st = *recorder->m_state;
    std::lock_guard lock(st.mutex);
    if (st.impl.get() == m_impl.get()) st.rays.insert(st.rays.end(), rays, rays + count);
}

void OcclusionScene::transmittance(const ShadowRay* rays, int count, Color3f* results) const {
    record(rays, count);
    transmittance_stream(rays, count, results, RayCoherence::incoherent);
}

void OcclusionScene::transmittance_single(const ShadowRay* rays, int count,
                                          Color3f* results) const {
    record(rays, count);
    const FlushToZeroScope ftz;
    int64_t invalid = 0;
    for (int i = 0; i < count; ++i) {
        if (valid_ray(rays[i])) {
            results[i] = m_impl->trace_one(rays[i]);
        } else {
            results[i] = Color3f(1.0f);
            ++invalid;
        }
    }
    s_shadow_rays.add(count - invalid);
    if (invalid) s_shadow_rays_invalid.add(invalid);
}

void OcclusionScene::transmittance_stream(const ShadowRay* rays, int count, Color3f* results,
                                          RayCoherence coherence) const {
    const FlushToZeroScope ftz;
    const int64_t invalid = m_impl->trace_stream(rays, count, results, coherence);
    s_shadow_rays.add(count - invalid);
    if (invalid) s_shadow_rays_invalid.add(invalid);
}

int64_t OcclusionScene::Impl::trace_stream(const ShadowRay* rays, int count, Color3f* results,
                                           RayCoherence coherence) const {
    std::array<RayState, k_stream_size> states;
    std::array<RTCRay, k_stream_size> rtc;
    QueryContext ctx;
    int64_t invalid = 0;
    for (int base = 0; base < count; base += k_stream_size) {
        const int m = std::min(k_stream_size, count - base);
        bool filter = any_transparent;
        for (int k = 0; k < m; ++k) filter |= needs_filter(rays[base + k]);
        init_context(ctx, states.data(), coherence, filter);
        for (int k = 0; k < m; ++k) {
            const ShadowRay& ray = rays[base + k];
            init_state(ray, states[k]);
            to_rtc(ray, static_cast<unsigned>(k), rtc[k]);
            if (!valid_ray(ray)) {
                // Inactive in a stream: tnear > tfar.
                rtc[k] = RTCRay{};
                rtc[k].tnear = 1.0f;
                rtc[k].tfar = 0.0f;
                rtc[k].dir_z = 1.0f;
                rtc[k].id = static_cast<unsigned>(k);
                ++invalid;
            }
        }
        rtcOccluded1M(scene, &ctx.base, rtc.data(), static_cast<unsigned>(m), sizeof(RTCRay));
        for (int k = 0; k < m; ++k) results[base + k] = result(filter, rtc[k].tfar, states[k]);
    }
    return invalid;
}

void OcclusionScene::transmittance_packets(const ShadowRay* rays, int count, Color3f* results,
                                           RayCoherence coherence) const {
    const FlushToZeroScope ftz;
    std::array<RayState, 8> states;
    RTCRay8 packet;
    alignas(32) std::array<int, 8> valid;
    QueryContext ctx;
    int64_t traced = 0;
    for (int base = 0; base < count; base += 8) {
        const int m = std::min(8, count - base);
        bool filter = m_impl->any_transparent;
        for (int k = 0; k < m; ++k) filter |= m_impl->needs_filter(rays[base + k]);
        m_impl->init_context(ctx, states.data(), coherence, filter);
        for (int k = 0; k < 8; ++k) {
            const bool active = k < m && valid_ray(rays[base + k]);
            valid[k] = active ? -1 : 0;
            ShadowRay r;
            if (active) {
                r = rays[base + k];
                ++traced;
            }
            init_state(r, states[k]);
            packet.org_x[k] = r.origin.x;
            packet.org_y[k] = r.origin.y;
            packet.org_z[k] = r.origin.z;
            packet.dir_x[k] = r.dir.x;
            packet.dir_y[k] = r.dir.y;
            packet.dir_z[k] = r.dir.z;
            packet.tnear[k] = active ? r.tnear : 1.0f;
            packet.tfar[k] = active ? r.tfar : 0.0f;
            packet.time[k] = 0.0f;
            packet.mask[k] = 0xffffffffu;
            packet.id[k] = static_cast<unsigned>(k);
            packet.flags[k] = 0;
        }
        rtcOccluded8(valid.data(), m_impl->scene, &ctx.base, &packet);
        for (int k = 0; k < m; ++k) results[base + k] = result(filter, packet.tfar[k], states[k]);
    }
    s_shadow_rays.add(traced);
    if (count - traced > 0) s_shadow_rays_invalid.add(count - traced);
}

ShadowRayRecorder::ShadowRayRecorder() : m_state(std::make_unique<State>()) {}

ShadowRayRecorder::~ShadowRayRecorder() {
    ShadowRayRecorder* self = this;
    g_recorder.compare_exchange_strong(self, nullptr);
}

void ShadowRayRecorder::install(ShadowRayRecorder* recorder) {
    g_recorder.store(recorder, std::memory_order_release);
}

const std::vector<ShadowRay>& ShadowRayRecorder::rays() const { return m_state->rays; }

void ShadowRayRecorder::clear() {
    std::lock_guard lock(m_state->mutex);
    m_state->rays.clear();
    m_state->rays.shrink_to_fit();
    m_state->impl.reset();
}

bool ShadowRayRecorder::has_scene() const { return m_state->impl != nullptr; }

int64_t ShadowRayRecorder::trace_embree_single() const {
    if (!m_state->impl) return 0;
    const FlushToZeroScope ftz;
    const RTCScene scene = m_state->impl->scene;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    int64_t occluded = 0;
    for (const ShadowRay& ray : m_state->rays) {
        if (!valid_ray(ray)) continue;
        RTCRay r;
        to_rtc(ray, 0, r);
        rtcOccluded1(scene, &ctx, &r);
        occluded += r.tfar == -k_infinity;
    }
    return occluded;
}

int64_t ShadowRayRecorder::trace_embree_stream() const {
    if (!m_state->impl) return 0;
    const FlushToZeroScope ftz;
    const RTCScene scene = m_state->impl->scene;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    std::array<RTCRay, k_stream_size> rtc;
    int64_t occluded = 0;
    size_t k = 0;
    auto flush = [&] {
        rtcOccluded1M(scene, &ctx, rtc.data(), static_cast<unsigned>(k), sizeof(RTCRay));
        for (size_t j = 0; j < k; ++j) occluded += rtc[j].tfar == -k_infinity;
        k = 0;
    };
    for (const ShadowRay& ray : m_state->rays) {
        if (!valid_ray(ray)) continue;
        to_rtc(ray, static_cast<unsigned>(k), rtc[k]);
        if (++k == rtc.size()) flush();
    }
    if (k > 0) flush();
    return occluded;
}

void ShadowRayRecorder::trace_scene(Color3f* results) const {
    const std::vector<ShadowRay>& rays = m_state->rays;
    if (!m_state->impl) {
        std::fill(results, results + rays.size(), Color3f(1.0f));
        return;
    }
    const FlushToZeroScope ftz;
    constexpr int k_batch = 1 << 16;
    for (size_t base = 0; base < rays.size(); base += k_batch) {
        const int m = static_cast<int>(std::min<size_t>(k_batch, rays.size() - base));
        m_state->impl->trace_stream(rays.data() + base, m, results + base,
                                    RayCoherence::incoherent);
    }
}

}  // namespace tress
