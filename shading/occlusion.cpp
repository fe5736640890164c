// Answers transmittance queries on the Embree scene of occlusion_build.cpp through one occlusion
// filter (see occlusion.h), installed as the query context's filter only when a query needs it
// (a ray with a skip key or the surface rule, or a semi-transparent occluder in the scene).
// Per-ray state (accumulated transmittance, skip key and the primitives already counted) travels
// in an extended RTCIntersectContext, indexed by the ray's id field, so one filter serves
// rtcOccluded1, 1M streams and 8-wide packets. Also the benchmark's ShadowRayRecorder.
#include "shading/occlusion_impl.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

namespace tress {

namespace detail {

std::atomic<ShadowRayRecorder*> g_recorder{nullptr};


/// Relative float-rounding scale of a render-space position (about 84 ulps).
constexpr float k_rounding = 1e-5f;
/// Distinct semi-transparent primitives remembered per ray; later ones are not deduplicated.
constexpr int k_max_seen = 32;
/// A ray whose transmittance falls below this in every channel stops as occluded (it carries
/// less than a millionth of the light; tracing on only costs time).
constexpr float k_min_transmittance = 1e-6f;
/// Rays per rtcOccluded1M stream (Embree recommends about 64).
constexpr int k_stream_size = 64;


struct Seen {
    unsigned geom;
    unsigned element;  // curves and spheres: primitive; triangles: entry
    float t;
};

struct RayState {
    Color3f transmittance{1.0f};
    uint64_t skip_key = 0;
    // The primitives of the segment the ray leaves (OcclusionScene::Impl::skip_ranges): hits on
    // them are ignored without looking anything up. key_test: compare keys instead (ambiguous
    // table).
    bool key_test = false;
    unsigned skip_geom = RTC_INVALID_GEOMETRY_ID, skip_first = 0, skip_count = 0;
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

}  // namespace detail

using namespace detail;

namespace {

const stats::Counter s_shadow_rays("occlusion/shadow rays traced");
const stats::Counter s_shadow_rays_sphere("occlusion/shadow rays answered by an opaque sphere");
const stats::Counter s_shadow_rays_invalid("occlusion/shadow rays not traced (invalid)");

void occlusion_filter(const RTCFilterFunctionNArguments* args) {
    const auto* ctx = reinterpret_cast<const QueryContext*>(args->context);
    RTCRayN* ray = args->ray;
    RTCHitN* hit = args->hit;
    const unsigned n = args->N;
    for (unsigned i = 0; i < n; ++i) {
        if (args->valid[i] != -1) continue;
        const unsigned geom_id = RTCHitN_geomID(hit, n, i);
        const unsigned hit_prim = RTCHitN_primID(hit, n, i);
        RayState& s = ctx->states[RTCRayN_id(ray, n, i)];
        // A hair ray ignores the curve segment it leaves.
        if (geom_id == s.skip_geom && hit_prim - s.skip_first < s.skip_count) {
            args->valid[i] = 0;
            continue;
        }
        const GeomData& g = *ctx->geoms[geom_id];
        // Any other hit on opaque curves or spheres stops the query, with nothing to look up.
        if (!s.key_test && g.opacity.empty() && g.kind != GeomKind::triangles) {
            s.transmittance = Color3f(0.0f);
            continue;
        }
        // Linear chords answer for their cubic segment: keys, opacity and duplicates go by it.
        const unsigned prim = g.segment_of_prim.empty() ? hit_prim : g.segment_of_prim[hit_prim];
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
        // The segment it leaves, by key when the table is ambiguous.
        if (s.key_test && g.is_curves() &&
            occluder_key(e.id, e.first_segment + (prim - e.first_prim)) == s.skip_key) {
            args->valid[i] = 0;
            continue;
        }
        const Color3f op = g.opacity.empty() ? Color3f(1.0f) : g.opacity[prim];
        if (opaque(op)) {
            s.transmittance = Color3f(0.0f);
            continue;  // accepted: the query stops
        }
        // Count each primitive once: curves by cubic segment (a ray through the joint of two
        // chords may hit both), surfaces by entry and distance (a ray crossing a mesh edge is
        // reported on both triangles at the same t).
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

// Finds skip keys in the scene's table, remembering the last (a vertex's rays share one).
class SkipLookup {
public:
    explicit SkipLookup(const OcclusionScene::Impl& impl) : m_impl(impl) {}
    const OcclusionScene::Impl::SkipRange* operator()(uint64_t key) {
        if (!m_valid || key != m_key) {
            m_key = key;
            m_range = m_impl.find_skip(key);
            m_valid = true;
        }
        return m_range;
    }
    bool ambiguous() const { return m_impl.skip_keys_ambiguous; }

private:
    const OcclusionScene::Impl& m_impl;
    uint64_t m_key = 0;
    const OcclusionScene::Impl::SkipRange* m_range = nullptr;
    bool m_valid = false;
};

void init_state(const ShadowRay& r, RayState& s, SkipLookup& skip) {
    s.transmittance = Color3f(1.0f);
    s.skip_key = r.skip_key;
    s.key_test = r.has_skip && skip.ambiguous();
    s.skip_geom = RTC_INVALID_GEOMETRY_ID;
    s.skip_first = s.skip_count = 0;
    if (r.has_skip && !s.key_test)
        if (const auto* range = skip(r.skip_key)) {
            s.skip_geom = range->geom;
            s.skip_first = range->first;
            s.skip_count = range->count;
        }
    s.surface_cos = r.surface_cos;
    s.origin_scale = k_rounding * max_component(glm::abs(r.origin));
    s.seen_count = 0;
}

// Whether the segment [tnear, tfar] of a valid ray clearly crosses the surface of the sphere
// s = (centre, radius): a root t of |o + t d - c| = r lies inside the segment by more than 1e-4
// of the sphere's size plus its distance, and the discriminant is far from zero, so float
// rounding in Embree's own test cannot disagree. Solved in double precision in the units of t
// (d need not be unit).
bool crosses_sphere(const ShadowRay& r, const Vec4f& s) {
    const glm::dvec3 o = glm::dvec3(r.origin) - glm::dvec3(s.x, s.y, s.z);
    const glm::dvec3 d(r.dir);
    const double radius = s.w;
    const double a = glm::dot(d, d), b = glm::dot(o, d);
    const double disc = b * b - a * (glm::dot(o, o) - radius * radius);
    if (!(disc > 1e-6 * a * radius * radius)) return false;  // a miss or near a tangent
    const double q = std::sqrt(disc);
    const double margin = 1e-4 * (radius + glm::length(o)) / std::sqrt(a);
    const double lo = double(r.tnear) + margin, hi = double(r.tfar) - margin;
    const double t0 = (-b - q) / a, t1 = (-b + q) / a;
    return (t0 > lo && t0 < hi) || (t1 > lo && t1 < hi);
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

void OcclusionScene::Impl::init_context(QueryContext& ctx, RayState* states,
                                       RayCoherence coherence, bool filter) const {
    rtcInitIntersectContext(&ctx.base);
    ctx.base.filter = filter ? occlusion_filter : nullptr;
    ctx.geoms = by_geom_id.data();
    ctx.base.flags = coherence == RayCoherence::coherent
                         ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                         : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    ctx.states = states;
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
    SkipLookup skip(*this);
    init_state(ray, state, skip);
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
    std::array<bool, k_stream_size> by_sphere;
    SkipLookup skip(*this);
    int64_t invalid = 0, answered = 0;
    for (int base = 0; base < count; base += k_stream_size) {
        const int m = std::min(k_stream_size, count - base);
        bool filter = any_transparent;
        for (int k = 0; k < m; ++k) filter |= needs_filter(rays[base + k]);
        init_context(ctx, states.data(), coherence, filter);
        int active = 0;
        for (int k = 0; k < m; ++k) {
            const ShadowRay& ray = rays[base + k];
            init_state(ray, states[k], skip);
            to_rtc(ray, static_cast<unsigned>(k), rtc[k]);
            const bool valid = valid_ray(ray);
            by_sphere[k] = false;
            if (valid)
                for (const Vec4f& s : opaque_spheres)
                    if (crosses_sphere(ray, s)) {
                        by_sphere[k] = true;
                        break;
                    }
            if (!valid || by_sphere[k]) {
                // Inactive in a stream: tnear > tfar.
                rtc[k] = RTCRay{};
                rtc[k].tnear = 1.0f;
                rtc[k].tfar = 0.0f;
                rtc[k].dir_z = 1.0f;
                rtc[k].id = static_cast<unsigned>(k);
                if (!valid) ++invalid;
                else ++answered;
            } else {
                ++active;
            }
        }
        if (active > 0)
            rtcOccluded1M(scene, &ctx.base, rtc.data(), static_cast<unsigned>(m), sizeof(RTCRay));
        for (int k = 0; k < m; ++k)
            results[base + k] =
                by_sphere[k] ? Color3f(0.0f) : result(filter, rtc[k].tfar, states[k]);
    }
    if (answered) s_shadow_rays_sphere.add(answered);
    return invalid;
}

void OcclusionScene::transmittance_packets(const ShadowRay* rays, int count, Color3f* results,
                                           RayCoherence coherence) const {
    const FlushToZeroScope ftz;
    std::array<RayState, 8> states;
    RTCRay8 packet;
    alignas(32) std::array<int, 8> valid;
    QueryContext ctx;
    SkipLookup skip(*m_impl);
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
            init_state(r, states[k], skip);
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
