#include "lights/rect.h"

namespace tress {

namespace {

constexpr double k_two_pi_d = 2.0 * 3.14159265358979323846;
// Below this solid angle (sr) the rectangle is sampled by area: the cancellation in
// S = sum(gamma) - 2 pi would cost digits, and area sampling is uniform in solid angle there.
constexpr double k_min_solid_angle = 1e-7;

enum class RectMode : int { spherical = 0, area = 1 };

// Per-point constants of Urena et al. 2013, section 3: the rectangle [x0,x1] x [y0,y1] at
// z = z0 < 0 in a frame at p whose x, y axes are the rectangle's edges.
struct RectState {
    double x0, y0, z0, x1, y1;
    double b0, b1, k, S;
    float z_sign;  // the frame's z axis is z_sign * m_ez
    RectMode mode;
};

}  // namespace

RectLight::RectLight(const Vec3f& corner, const Vec3f& edge_x, const Vec3f& edge_y,
                     const Vec3f& normal, const Color3f& L, bool two_sided)
    : PlanarLight(L, PlanarEmitter(PlanarEmitter::Shape::parallelogram, corner, edge_x, edge_y,
                                   normal, two_sided)) {
    m_len_x = glm::length(edge_x);
    m_len_y = glm::length(edge_y);
    m_ex = edge_x / m_len_x;
    m_ey = edge_y / m_len_y;
    m_rectangle = std::abs(glm::dot(m_ex, m_ey)) < 1e-5f;
    m_ez = glm::normalize(glm::cross(m_ex, m_ey));
}

namespace {

// Fills the spherical-rectangle constants; false if the rectangle must be sampled by area.
bool spherical_setup(const Vec3f& p, const Vec3f& corner, const Vec3f& ex, const Vec3f& ey,
                     const Vec3f& ez, double len_x, double len_y, RectState& s) {
    const Vec3d d = Vec3d(corner) - Vec3d(p);
    double z0 = glm::dot(d, Vec3d(ez));
    s.z_sign = 1.0f;
    if (z0 > 0.0) {
        z0 = -z0;
        s.z_sign = -1.0f;
    }
    if (!(z0 < 0.0)) return false;
    s.x0 = glm::dot(d, Vec3d(ex));
    s.y0 = glm::dot(d, Vec3d(ey));
    s.z0 = z0;
    s.x1 = s.x0 + len_x;
    s.y1 = s.y0 + len_y;
    const double z2 = z0 * z0;
    // z components of the unit normals of the four planes through p and an edge.
    const double n0z = -s.y0 / std::sqrt(z2 + s.y0 * s.y0);
    const double n1z = s.x1 / std::sqrt(z2 + s.x1 * s.x1);
    const double n2z = s.y1 / std::sqrt(z2 + s.y1 * s.y1);
    const double n3z = -s.x0 / std::sqrt(z2 + s.x0 * s.x0);
    const auto angle = [](double c) { return std::acos(std::clamp(c, -1.0, 1.0)); };
    const double g0 = angle(-n0z * n1z), g1 = angle(-n1z * n2z);
    const double g2 = angle(-n2z * n3z), g3 = angle(-n3z * n0z);
    s.b0 = n0z;
    s.b1 = n2z;
    s.k = k_two_pi_d - g2 - g3;
    s.S = g0 + g1 + g2 + g3 - k_two_pi_d;
    return s.S >= k_min_solid_angle && std::isfinite(s.S);
}

}  // namespace

double RectLight::solid_angle(const Vec3f& p) const {
    if (!m_emitter.lit_side(p) || !m_rectangle) return 0.0;
    RectState s{};
    spherical_setup(p, m_emitter.origin(), m_ex, m_ey, m_ez, m_len_x, m_len_y, s);
    return std::max(s.S, 0.0);
}

bool RectLight::prepare(const Vec3f& p, LightPoint& lp) const {
    lp.p = p;
    if (is_black(m_L) || !m_emitter.lit_side(p)) return false;
    RectState s{};
    const bool spherical =
        m_rectangle && spherical_setup(p, m_emitter.origin(), m_ex, m_ey, m_ez, m_len_x, m_len_y, s);
    s.mode = spherical ? RectMode::spherical : RectMode::area;
    store_point_state(lp, s);
    return true;
}

bool RectLight::sample(const LightPoint& lp, Vec2f u, LightTable, LightSample& out) const {
    const RectState s = load_point_state<RectState>(lp);
    Vec3f v;
    if (s.mode == RectMode::spherical) {
        // Urena et al. 2013, Algorithm 1: u.x picks the sub-solid-angle S * u.x, which fixes
        // the x coordinate; u.y is linear in the sine of the elevation along that column.
        // With cu = sign(fu) / sqrt(fu^2 + b0^2), xu = -cu z0 / sqrt(1 - cu^2) simplifies to
        // sign(fu) |z0| / sqrt(fu^2 + b0^2 - 1) (z0 < 0): one square root and division fewer.
        const double au = u.x * s.S + s.k;
        const double fu = (std::cos(au) * s.b0 - s.b1) / std::sin(au);
        double xu = std::copysign(s.z0, fu) /
                    std::sqrt(std::max(fu * fu + s.b0 * s.b0 - 1.0, 1e-300));
        xu = std::clamp(xu, s.x0, s.x1);
        const double dd = std::sqrt(xu * xu + s.z0 * s.z0);
        const double h0 = s.y0 / std::sqrt(dd * dd + s.y0 * s.y0);
        const double h1 = s.y1 / std::sqrt(dd * dd + s.y1 * s.y1);
        const double hv = h0 + u.y * (h1 - h0), hv2 = hv * hv;
        double yv = hv2 < 1.0 - 1e-14 ? (hv * dd) / std::sqrt(1.0 - hv2) : s.y1;
        yv = std::clamp(yv, s.y0, s.y1);
        const Vec3d local = xu * Vec3d(m_ex) + yv * Vec3d(m_ey) + s.z0 * s.z_sign * Vec3d(m_ez);
        v = Vec3f(local);
        out.pdf = static_cast<float>(1.0 / s.S);
    } else {
        const Vec3f q = m_emitter.origin() + u.x * m_emitter.axis_x() + u.y * m_emitter.axis_y();
        v = q - lp.p;
        const float d2 = glm::dot(v, v);
        const float cos_l = std::abs(glm::dot(v, m_emitter.normal())) / std::sqrt(d2);
        out.pdf = d2 / (m_emitter.area() * cos_l);
    }
    const float dist = glm::length(v);
    if (!(dist > 0.0f) || !(out.pdf > 0.0f) || !std::isfinite(out.pdf)) return false;
    out.wi = v / dist;
    out.distance = dist;
    out.Li = m_L;
    return is_finite(out.wi);
}

float RectLight::pdf(const LightPoint& lp, const Vec3f& wi, LightTable) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f) return 0.0f;
    const RectState s = load_point_state<RectState>(lp);
    if (s.mode == RectMode::spherical) return static_cast<float>(1.0 / s.S);
    return t * t / (m_emitter.area() * cos_l);
}

bool RectLight::eval(const LightPoint& lp, const Vec3f& wi, LightTable table,
                     LightHit& out) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f || is_black(m_L)) {
        out = LightHit{};
        return false;
    }
    out.Le = m_L;
    out.distance = t;
    out.pdf = pdf(lp, wi, table);
    return true;
}

}  // namespace tress
