#include "reyes/points.h"

#include "reyes/surface.h"
#include "reyes/util/hash.h"
#include "shading/occlusion.h"

#include <fmt/format.h>

#include <array>
#include <map>

namespace tress {

namespace {

// Rim scale bound for the widest wedge (2 pi / k_points_min_wedges = pi/4):
// sqrt((pi/4) / sin(pi/4)) = 1.05391, rounded up.
constexpr float k_max_rim_scale = 1.0540f;
constexpr int k_occluder_wedges = 16;

// Minimum wedges for a u span (a fraction of the circle) so that no wedge is wider than pi/4.
int min_wedges(float u_span) {
    return std::max(1, static_cast<int>(std::ceil(u_span * float(k_points_min_wedges) - 1e-4f)));
}

bool casts_shadows(const Attributes& a) {
    return a.casts_shadows && !(a.material && a.material->kind == SurfaceKind::emitter);
}

// Element e of a variable with one value for all points or one per point.
const float* element(const PrimvarData& pv, size_t point) {
    const size_t e = pv.element_count() == 1 ? 0 : point;
    return pv.values.data() + e * size_t(pv.components);
}

Color3f colour_of(const PointsData& d, const char* name, size_t point) {
    const PrimvarData* pv = find_primvar(d.primvars, name);
    if (!pv || pv->components != 3) return Color3f(1.0f);
    const float* c = element(*pv, point);
    return Color3f(c[0], c[1], c[2]);
}

}  // namespace

float points_rim_scale(float wedge_angle) {
    if (!(wedge_angle > 1e-3f)) return 1.0f;  // sin D / D = 1 - D^2/6 is 1 in float below this
    return std::sqrt(wedge_angle / std::sin(wedge_angle));
}

Vec3f PointsData::facing(size_t i) const {
    if (!perspective) return Vec3f(0.0f, 0.0f, -1.0f);
    const float len = glm::length(P[i]);
    return len > 0.0f ? -P[i] / len : Vec3f(0.0f, 0.0f, -1.0f);
}

PointsPrimitive::PointsPrimitive(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                 std::shared_ptr<const PointsData> data, int begin, int end,
                                 Bounds2f polar)
    : Primitive(std::move(attributes), id),
      m_data(std::move(data)),
      m_begin(begin),
      m_end(end),
      m_polar(polar) {
    for (int i = m_begin; i < m_end; ++i) {
        const float r = k_max_rim_scale * m_data->radius_of(size_t(i));
        m_bound.extend(m_data->P[size_t(i)] - Vec3f(r));
        m_bound.extend(m_data->P[size_t(i)] + Vec3f(r));
    }
    m_bound = pad_for_rounding(m_bound);
}

bool PointsPrimitive::raster_radius(const DiceContext& ctx, size_t i, float& radius) const {
    if (!ctx.camera) return false;
    const Vec3f c = m_data->P[i];
    const float r = m_data->radius_of(i);
    if (ctx.camera->projection() == ProjectionKind::perspective && !(c.z - r > 1e-6f))
        return false;
    Vec3f e1, e2;
    coordinate_system(m_data->facing(i), e1, e2);
    const Vec2f rc(ctx.camera->raster_from_camera(c));
    const Vec2f r1(ctx.camera->raster_from_camera(c + r * e1));
    const Vec2f r2(ctx.camera->raster_from_camera(c + r * e2));
    radius = std::max(glm::length(r1 - rc), glm::length(r2 - rc));
    return std::isfinite(radius);
}

std::optional<Vec2i> PointsPrimitive::dice_rate(const DiceContext& ctx) const {
    if (m_end - m_begin != 1) return std::nullopt;
    float radius;
    if (!raster_radius(ctx, size_t(m_begin), radius)) return std::nullopt;
    const float edge = std::sqrt(std::max(attributes().shading_rate, 1e-4f));
    const Vec2f span = m_polar.diagonal();
    // Wedges from the rim's arc (not the piece's outer ring): the rings of every radial piece of
    // a sector then share their vertices.
    const float fu =
        std::max(std::ceil(radius * k_two_pi * span.x / edge), float(min_wedges(span.x)));
    const float fv = std::max(std::ceil(radius * span.y / edge), 1.0f);
    if (fu * fv > float(ctx.max_grid_size)) return std::nullopt;
    return Vec2i(static_cast<int>(fu), static_cast<int>(fv));
}

void PointsPrimitive::split(const DiceContext&,
                            std::vector<std::unique_ptr<Primitive>>& out) const {
    if (m_end - m_begin > 1) {
        const int mid = m_begin + (m_end - m_begin) / 2;
        out.push_back(std::make_unique<PointsPrimitive>(shared_attributes(), child_id(0), m_data,
                                                        m_begin, mid));
        out.push_back(std::make_unique<PointsPrimitive>(shared_attributes(), child_id(1), m_data,
                                                        mid, m_end));
        return;
    }
    // One disc: halve the (u, v) piece across its longer raster length, the arc at the rim
    // (2 pi r du) against the radial extent (r dv); the raster radius r is common to both.
    const Vec2f span = m_polar.diagonal();
    const Vec2f mid = m_polar.centre();
    Bounds2f a = m_polar, b = m_polar;
    if (k_two_pi * span.x >= span.y) {
        a.max.x = mid.x;
        b.min.x = mid.x;
    } else {
        a.max.y = mid.y;
        b.min.y = mid.y;
    }
    out.push_back(std::make_unique<PointsPrimitive>(shared_attributes(), child_id(0), m_data,
                                                    m_begin, m_end, a));
    out.push_back(std::make_unique<PointsPrimitive>(shared_attributes(), child_id(1), m_data,
                                                    m_begin, m_end, b));
}

void PointsPrimitive::dice(const DiceContext&, Vec2i rate, Grid& grid) const {
    const Vec2f span = m_polar.diagonal();
    const int wedges = std::max(rate.x, min_wedges(span.x));
    const int nu = wedges + 1, nv = std::max(rate.y, 1) + 1;
    grid.allocate(nu, nv, GridKind::surface);
    grid.attributes = &attributes();
    grid.primitive_id = id();
    grid.grid_id = id();
    grid.primvars.clear();
    if (m_end <= m_begin) return;
    const size_t point = size_t(m_begin);
    const PointsData& d = *m_data;
    const Vec3f n = d.facing(point);
    Vec3f e1, e2;
    coordinate_system(n, e1, e2);
    const float rim = d.radius_of(point) * points_rim_scale(k_two_pi * span.x / float(wedges));
    const Color3f cs = colour_of(d, "Cs", point), os = colour_of(d, "Os", point);
    for (int j = 0; j < nv; ++j) {
        const float v = glm::mix(m_polar.min.y, m_polar.max.y, j / float(nv - 1));
        for (int i = 0; i < nu; ++i) {
            const float u = glm::mix(m_polar.min.x, m_polar.max.x, i / float(nu - 1));
            const float theta = k_two_pi * u, ring = rim * (1.0f - v);
            const int k = grid.index(i, j);
            grid.P[k] = d.P[point] + ring * (std::cos(theta) * e1 + std::sin(theta) * e2);
            grid.N[k] = n;
            grid.u[k] = u;
            grid.v[k] = v;
            grid.Cs[k] = cs;
            grid.Os[k] = os;
            grid.id[k] = hash_combine({id(), static_cast<uint64_t>(k)});
        }
    }
    const int count = nu * nv;
    for (const PrimvarData& pv : d.primvars) {
        if (pv.components <= 0 || ((pv.name == "Cs" || pv.name == "Os") && pv.components == 3))
            continue;
        GridPrimvar gp{pv.name, pv.components, {}};
        gp.values.resize(size_t(count) * pv.components);
        const float* value = element(pv, point);
        for (int k = 0; k < count; ++k)
            std::copy(value, value + pv.components, gp.values.begin() + size_t(k) * pv.components);
        grid.primvars.push_back(std::move(gp));
    }
}

void PointsPrimitive::add_occluders(OccluderSet& set) const {
    if (!casts_shadows(attributes())) return;
    const PointsData& d = *m_data;
    constexpr float wedge = k_two_pi / float(k_occluder_wedges);
    const float scale = points_rim_scale(wedge);
    // The rim polygon's distance from the circle: out by (scale - 1) r at its vertices, in by
    // (1 - scale cos(wedge/2)) r at its edge midpoints.
    const float error_per_radius = std::max(scale - 1.0f, 1.0f - scale * std::cos(0.5f * wedge));
    std::map<std::array<float, 3>, size_t> mesh_of;  // opacity -> index in set.meshes
    for (int i = m_begin; i < m_end; ++i) {
        const size_t p = size_t(i);
        const Color3f os = colour_of(d, "Os", p);
        const float r = d.radius_of(p);
        if (is_black(os) || !(r > 0.0f)) continue;
        const std::array<float, 3> key{os.x, os.y, os.z};
        auto it = mesh_of.find(key);
        if (it == mesh_of.end()) {
            it = mesh_of.emplace(key, set.meshes.size()).first;
            OccluderSet::Mesh mesh;
            mesh.id = id();
            mesh.opacity = os;
            set.meshes.push_back(std::move(mesh));
        }
        OccluderSet::Mesh& mesh = set.meshes[it->second];
        mesh.max_error = std::max(mesh.max_error, error_per_radius * r);
        Vec3f e1, e2;
        coordinate_system(d.facing(p), e1, e2);
        const uint32_t centre = static_cast<uint32_t>(mesh.positions.size());
        mesh.positions.push_back(d.P[p]);
        for (int k = 0; k < k_occluder_wedges; ++k) {
            const float theta = wedge * float(k);
            mesh.positions.push_back(d.P[p] +
                                     scale * r * (std::cos(theta) * e1 + std::sin(theta) * e2));
        }
        for (int k = 0; k < k_occluder_wedges; ++k) {
            const uint32_t a = centre + 1 + uint32_t(k);
            const uint32_t b = centre + 1 + uint32_t((k + 1) % k_occluder_wedges);
            mesh.indices.insert(mesh.indices.end(), {centre, a, b});
        }
    }
}

std::unique_ptr<Primitive> make_points(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                       PointsDesc desc, std::string* error) {
    auto fail = [&](std::string message) -> std::unique_ptr<Primitive> {
        if (error) *error = std::move(message);
        return nullptr;
    };
    const size_t n = desc.P.size();
    if (n == 0) return nullptr;
    if (desc.width.size() != 1 && desc.width.size() != n)
        return fail(fmt::format("Points: {} widths for {} points (give 1 or one per point)",
                                desc.width.size(), n));
    for (size_t i = 0; i < n; ++i)
        if (!is_finite(desc.P[i])) return fail(fmt::format("Points: point {} is not finite", i));
    auto data = std::make_shared<PointsData>();
    data->radius.resize(desc.width.size());
    for (size_t i = 0; i < desc.width.size(); ++i) {
        if (!std::isfinite(desc.width[i]))
            return fail(fmt::format("Points: width {} is not finite", i));
        data->radius[i] = 0.5f * std::abs(desc.width[i]);
    }
    for (const PrimvarData& pv : desc.primvars) {
        const size_t count = pv.element_count();
        if (pv.components <= 0 || (count != 1 && count != n))
            return fail(fmt::format("Points: primitive variable \"{}\" has {} values for {} points",
                                    pv.name, count, n));
    }
    data->P = std::move(desc.P);
    data->perspective = desc.perspective;
    data->primvars = std::move(desc.primvars);
    return std::make_unique<PointsPrimitive>(std::move(attributes), id, std::move(data), 0,
                                             static_cast<int>(n));
}

}  // namespace tress
