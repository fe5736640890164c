// Builds the Embree scene of an OccluderSet (see occlusion.h). All meshes are merged into one
// triangle geometry, all spheres into one sphere-point geometry and all curves into one flat and
// one normal-oriented Bezier geometry, each with a per-primitive table back to its OccluderSet
// entry (key, opacity, tessellation error): at most four Embree geometries whatever the scene,
// so thousands of small primitives do not each cost a geometry. Invalid elements are skipped and
// counted; Embree errors fail the build with their message.
#include "shading/occlusion_impl.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "reyes/util/log.h"
#include "reyes/util/stats.h"

namespace tress {

using namespace detail;

namespace {

const stats::Counter s_occ_segments("occlusion/curve segments");
const stats::Counter s_occ_triangles("occlusion/triangles");
const stats::Counter s_occ_spheres("occlusion/spheres");
const stats::Counter s_occ_skipped("occlusion/invalid occluder elements skipped");
const stats::Counter s_occ_build_time("occlusion/BVH build", stats::Kind::time_ns);

// Opacity clamped to [0, 1]; a non-finite channel counts as opaque.
Color3f sanitize_opacity(Color3f o) {
    for (int c = 0; c < 3; ++c) o[c] = std::isfinite(o[c]) ? std::clamp(o[c], 0.0f, 1.0f) : 1.0f;
    return o;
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

}  // namespace tress
