// Builds the Embree scene of an OccluderSet (see occlusion.h). All meshes are merged into one
// triangle geometry, all spheres into one sphere-point geometry and all curves into one flat
// geometry (linear chords by default, or Bezier segments, one geometry per rate when the rate is
// chosen per segment) and one normal-oriented Bezier geometry, each with a per-primitive table
// back to its OccluderSet entry (key, opacity, tessellation error), so thousands of small
// primitives do not each cost a geometry; a table from every curve segment's key to its
// primitives serves the filter (index_skip_keys). Invalid elements are skipped and counted;
// Embree errors fail the build with their message.
#include "shading/occlusion_impl.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <fmt/format.h>

#include "reyes/util/check.h"
#include "reyes/util/log.h"
#include "reyes/util/stats.h"

namespace tress {

using namespace detail;

namespace {

const stats::Counter s_occ_segments("occlusion/curve segments");
const stats::Counter s_occ_chords("occlusion/linear curve chords");
const stats::Counter s_occ_bezier_fallback(
    "occlusion/curve segments as Bezier (chords over their memory limit)");
// What a chord costs: its vertex (16 bytes and 1/n of the segment's last), index and segment
// (4 + 4), and Embree's BVH over it. Embree's own count is 79 bytes a chord on occlusion_bench's
// groom (`BM_Build`, docs/occlusion.md "Session 10"); the process's resident memory grows by less.
constexpr double k_bytes_per_chord = 80.0;
const stats::Counter s_occ_triangles("occlusion/triangles");
const stats::Counter s_occ_spheres("occlusion/spheres");
const stats::Counter s_occ_skipped("occlusion/invalid occluder elements skipped");
const stats::Counter s_occ_build_time("occlusion/BVH build", stats::Kind::time_ns);

// Opacity clamped to [0, 1]; a non-finite channel counts as opaque.
Color3f sanitize_opacity(Color3f o) {
    for (int c = 0; c < 3; ++c) o[c] = std::isfinite(o[c]) ? std::clamp(o[c], 0.0f, 1.0f) : 1.0f;
    return o;
}

bool memory_monitor(void* user, ssize_t bytes, bool /*post*/) {
    static_cast<OcclusionScene::Impl*>(user)->embree_bytes.fetch_add(bytes,
                                                                   std::memory_order_relaxed);
    return true;  // never refuse an allocation
}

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
        if (opaque(op)) impl.opaque_spheres.emplace_back(s.centre, s.radius);
    }
    if (!impl.options.analytic_spheres ||
        impl.opaque_spheres.size() > OcclusionScene::Impl::k_max_exact_spheres)
        impl.opaque_spheres.clear();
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

// Point (xyz, radius) of the cubic Bezier segment q at parameter t (Bernstein form).
Vec4f bezier_point(const Vec4f* q, float t) {
    const float s = 1.0f - t;
    return (s * s * s) * q[0] + (3.0f * s * s * t) * q[1] + (3.0f * s * t * t) * q[2] +
           (t * t * t) * q[3];
}

// The smallest control radius of a segment (radii non-negative), or the largest when one is 0.
float segment_radius(const Vec4f* q) {
    const float r_min = std::min(std::min(q[0].w, q[1].w), std::min(q[2].w, q[3].w));
    return r_min > 0.0f ? r_min : std::max(std::max(q[0].w, q[1].w), std::max(q[2].w, q[3].w));
}

// A flat cubic segment's four controls with their radii made non-negative.
void absolute_radii(const Vec4f* cvs, Vec4f* q) {
    for (int k = 0; k < 4; ++k) {
        q[k] = cvs[k];
        q[k].w = std::abs(q[k].w);
    }
}

// The chord count of one flat cubic segment (radii non-negative). A segment of zero width hides
// nothing: one chord is as good as any.
int segment_chords(const Vec4f* q, const OcclusionBuildOptions& options) {
    const float r_min = segment_radius(q);
    return r_min > 0.0f ? linear_chord_count(q, options.chord_tolerance * r_min, options.max_chords)
                        : 1;
}

// The chords of the accepted flat segments (`sources`: each segment's four controls in the
// OccluderSet, in primitive order) as one linear-curve geometry. The counts come first, so the
// chords are written once, in parallel, straight into Embree's buffers: a growing vector of
// millions of chords cost more than Embree's own build in page faults and copies (session 10).
// Returns false, building nothing, when the chords would take more memory than
// OcclusionBuildOptions::chord_memory_limit_mb: the caller then builds Bezier curves.
bool build_linear_geometry(OcclusionScene::Impl& impl, const std::vector<const Vec4f*>& sources,
                           const OcclusionBuildOptions& options, std::unique_ptr<GeomData>& data) {
    const size_t nseg = sources.size();
    // first_chord[s]: the segment's first chord; its vertices start at first_chord[s] + s.
    std::vector<uint32_t> first_chord(nseg + 1, 0);
    // Each task flushes denormals to zero as the serial build did (the caller's scope covers
    // only its own thread).
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nseg, 4096),
                      [&](const tbb::blocked_range<size_t>& range) {
                          const FlushToZeroScope ftz;
                          for (size_t s = range.begin(); s < range.end(); ++s) {
                              Vec4f q[4];
                              absolute_radii(sources[s], q);
                              first_chord[s + 1] =
                                  static_cast<uint32_t>(segment_chords(q, options));
                          }
                      });
    uint64_t total = 0;
    for (size_t s = 0; s <= nseg; ++s) {
        total += first_chord[s];
        first_chord[s] = static_cast<uint32_t>(total);
    }
    // Embree indexes primitives and vertices with 32 bits.
    if (total + nseg > std::numeric_limits<uint32_t>::max()) {
        std::lock_guard lock(impl.error_mutex);
        if (impl.first_error.empty())
            impl.first_error = fmt::format("{} curve chords are more than Embree can index", total);
        return true;
    }
    const size_t chords = first_chord[nseg];
    const double megabytes = double(chords) * k_bytes_per_chord / double(1 << 20);
    if (options.chord_memory_limit_mb > 0.0 && megabytes > options.chord_memory_limit_mb) {
        log::warning("hair shadows: {} chords would take ~{:.0f} MB, over occlusionchordmemory "
                     "{:.0f} MB; the {} segments are traced as Bezier curves instead",
                     chords, megabytes, options.chord_memory_limit_mb, nseg);
        s_occ_bezier_fallback.add(static_cast<int64_t>(nseg));
        return false;
    }
    RTCGeometry geom = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE);
    auto* v = static_cast<Vec4f*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, sizeof(Vec4f), chords + nseg));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(uint32_t), chords));
    if (!v || !idx) {
        rtcReleaseGeometry(geom);
        return true;
    }
    data->segment_of_prim.resize(chords);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, nseg, 1024), [&](const tbb::blocked_range<size_t>& range) {
            const FlushToZeroScope ftz;
            for (size_t s = range.begin(); s < range.end(); ++s) {
                Vec4f q[4];
                absolute_radii(sources[s], q);
                const uint32_t c0 = first_chord[s], n = first_chord[s + 1] - c0;
                const uint32_t v0 = c0 + static_cast<uint32_t>(s);
                v[v0] = q[0];
                for (uint32_t k = 1; k < n; ++k) {
                    Vec4f p = bezier_point(q, float(k) / float(n));
                    p.w = std::max(p.w, 0.0f);
                    v[v0 + k] = p;
                }
                v[v0 + n] = q[3];
                for (uint32_t k = 0; k < n; ++k) {
                    idx[c0 + k] = v0 + k;
                    data->segment_of_prim[c0 + k] = static_cast<uint32_t>(s);
                }
            }
        });
    s_occ_segments.add(static_cast<int64_t>(nseg));
    s_occ_chords.add(static_cast<int64_t>(chords));
    if (attach(impl, geom, std::move(data))) impl.curve_prims += chords;
    return true;
}

// Embree 3.13 intersects a flat Bezier segment as at most this many quads, whatever the rate
// asked (measured by bisecting a bent fibre's silhouette: rates 16, 32 and 64 give identical
// edges; tests/shading/occlusion_curves_test.cpp shows a fibre that 16 quads cannot follow).
constexpr int k_max_bezier_rate = 16;

// Embree's tessellation rate for an adaptive flat Bezier segment: the chord count of the
// tolerance rounded up to a power of two (so at most 5 geometries hold all flat segments).
int bezier_rate_class(const Vec4f* q, const OcclusionBuildOptions& options) {
    const float r = segment_radius(q);
    const int n = r > 0.0f ? linear_chord_count(q, options.chord_tolerance * r,
                                                std::min(options.max_chords, k_max_bezier_rate))
                           : 1;
    int rate = 1;
    while (rate < n) rate *= 2;
    return rate;
}

// `rate` > 0: only the flat Bezier segments of that rate class, traced at that tessellation rate.
void build_curves(OcclusionScene::Impl& impl, const OccluderSet& set, bool oriented,
                  const OcclusionBuildOptions& options, int rate = 0) {
    auto data = std::make_unique<GeomData>();
    data->kind = oriented ? GeomKind::oriented_curves : GeomKind::flat_curves;
    const bool linear = !oriented && options.curves == CurveOccluders::linear;
    std::vector<Vec4f> cvs;
    std::vector<Vec3f> normals;
    std::vector<const Vec4f*> chord_sources;  // linear: each accepted segment's controls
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
            Vec4f q[4];
            absolute_radii(&c.cvs[4 * s], q);
            if (rate > 0 && bezier_rate_class(q, options) != rate) {
                new_entry = true;  // in another rate class's geometry
                continue;
            }
            if (new_entry) {
                data->entries.push_back({c.id, static_cast<uint32_t>(data->entry_of_prim.size()),
                                         c.first_segment + static_cast<uint32_t>(s), 0.0f});
                new_entry = false;
            }
            if (oriented)
                for (int k = 0; k < 4; ++k) normals.push_back(c.normals[4 * s + k]);
            // Bezier segments go to Embree as they are; linear ones become chords after the
            // loop, once every segment's count is known.
            if (linear)
                chord_sources.push_back(&c.cvs[4 * s]);
            else
                cvs.insert(cvs.end(), q, q + 4);
            data->entry_of_prim.push_back(static_cast<uint32_t>(data->entries.size() - 1));
            data->opacity.push_back(op);
            any_transparent |= !opaque(op);
        }
    }
    if (data->entry_of_prim.empty()) return;
    if (!any_transparent) data->opacity.clear();
    // The tessellation rate of a fixed-rate geometry (Embree's largest for the chord fallback).
    int fixed_rate = std::clamp(options.bezier_rate, 1, k_max_bezier_rate);
    if (linear) {
        if (build_linear_geometry(impl, chord_sources, options, data)) return;
        for (const Vec4f* source : chord_sources) {
            Vec4f q[4];
            absolute_radii(source, q);
            cvs.insert(cvs.end(), q, q + 4);
        }
        if (options.bezier_rate <= 0) fixed_rate = k_max_bezier_rate;
    }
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
    if (!oriented) rtcSetGeometryTessellationRate(geom, float(rate > 0 ? rate : fixed_rate));
    s_occ_segments.add(static_cast<int64_t>(nseg));
    if (attach(impl, geom, std::move(data))) impl.curve_prims += nseg;
}

}  // namespace

void OcclusionScene::Impl::index_skip_keys() {
    size_t segments = 0;
    for (const auto& g : geoms)
        if (g->is_curves()) segments += g->entry_of_prim.size();
    if (segments == 0) return;
    // More slots than segments, so every probe sequence meets an empty one and ends.
    size_t size = 16;
    while (size < segments + segments / 4) size *= 2;
    TRESS_CHECK(size > segments);
    skip_ranges.assign(size, SkipRange{});
    const size_t mask = size - 1;
    std::vector<uint32_t> first_prim;
    for (const auto& g : geoms) {
        if (!g->is_curves()) continue;
        const size_t nseg = g->entry_of_prim.size();
        // Chords of one segment are consecutive primitives (build_linear_geometry).
        first_prim.assign(nseg + 1, 0);
        if (g->segment_of_prim.empty()) {
            for (size_t p = 0; p <= nseg; ++p) first_prim[p] = static_cast<uint32_t>(p);
        } else {
            first_prim[nseg] = static_cast<uint32_t>(g->segment_of_prim.size());
            for (size_t c = g->segment_of_prim.size(); c-- > 0;)
                first_prim[g->segment_of_prim[c]] = static_cast<uint32_t>(c);
        }
        for (size_t p = 0; p < nseg; ++p) {
            const Entry& e = g->entries[g->entry_of_prim[p]];
            const uint64_t key =
                occluder_key(e.id, e.first_segment + static_cast<uint32_t>(p - e.first_prim));
            size_t i = static_cast<size_t>(key) & mask;
            while (skip_ranges[i].count != 0 && skip_ranges[i].key != key) i = (i + 1) & mask;
            // A key met twice, or ids beyond the slot's fields: keys are compared instead, and
            // the table is not needed.
            if (skip_ranges[i].count != 0 || g->geom_id > 0xffffu ||
                first_prim[p + 1] - first_prim[p] > 0xffffu) {
                skip_keys_ambiguous = true;
                skip_ranges.clear();
                return;
            }
            skip_ranges[i] = {key, first_prim[p], static_cast<uint16_t>(g->geom_id),
                              static_cast<uint16_t>(first_prim[p + 1] - first_prim[p])};
        }
    }
}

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

OcclusionScene::OcclusionScene() : m_impl(std::make_shared<Impl>()) {}
OcclusionScene::~OcclusionScene() = default;

int linear_chord_count(const Vec4f* cvs, float tolerance, int max_chords) {
    max_chords = std::clamp(max_chords, 1, 64);
    if (!(tolerance > 0.0f) || !std::isfinite(tolerance)) return max_chords;
    const float m = std::max(glm::length(cvs[0] - 2.0f * cvs[1] + cvs[2]),
                             glm::length(cvs[1] - 2.0f * cvs[2] + cvs[3]));
    if (!std::isfinite(m)) return max_chords;
    // Error of n chords <= (1/n)^2 / 8 * 6 m.
    const float n = std::ceil(std::sqrt(0.75f * m / tolerance));
    return n >= float(max_chords) ? max_chords : std::max(1, static_cast<int>(n));
}

int64_t OcclusionScene::embree_bytes() const {
    return m_impl->embree_bytes.load(std::memory_order_relaxed);
}

size_t OcclusionScene::curve_primitive_count() const { return m_impl->curve_prims; }

const OcclusionBuildOptions& OcclusionScene::options() const { return m_impl->options; }

std::unique_ptr<OcclusionScene> OcclusionScene::build(const OccluderSet& set, std::string* error,
                                                      const OcclusionBuildOptions& options) {
    if (error) error->clear();
    if (set.empty()) return nullptr;
    const stats::ScopedTimer timer(s_occ_build_time);
    const FlushToZeroScope ftz;
    std::unique_ptr<OcclusionScene> result(new OcclusionScene());
    Impl& impl = *result->m_impl;
    impl.options = options;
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
    rtcSetDeviceMemoryMonitorFunction(impl.device, memory_monitor, &impl);
    impl.scene = rtcNewScene(impl.device);
    if (!impl.scene) return fail("cannot create the Embree scene");
    RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM;
    if (options.quality == OcclusionBuildQuality::low) quality = RTC_BUILD_QUALITY_LOW;
    if (options.quality == OcclusionBuildQuality::high) quality = RTC_BUILD_QUALITY_HIGH;
    rtcSetSceneBuildQuality(impl.scene, quality);
    int flags = RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION;
    if (options.compact) flags |= RTC_SCENE_FLAG_COMPACT;
    if (options.robust) flags |= RTC_SCENE_FLAG_ROBUST;
    rtcSetSceneFlags(impl.scene, static_cast<RTCSceneFlags>(flags));
    build_triangles(impl, set);
    build_spheres(impl, set);
    if (options.curves == CurveOccluders::bezier && options.bezier_rate <= 0) {
        for (int rate = 1; rate <= k_max_bezier_rate; rate *= 2)
            build_curves(impl, set, false, options, rate);
    } else {
        build_curves(impl, set, false, options);
    }
    build_curves(impl, set, true, options);
    impl.index_skip_keys();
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

}  // namespace tress
