#include "lights/area_light.h"

namespace tress {

namespace {

// Relative slack of the inside test, so that a direction sampled on the very edge of the
// emitter is still found on it when intersected again in single precision.
constexpr float k_edge_slack = 1e-5f;

}  // namespace

PlanarEmitter::PlanarEmitter(Shape shape, const Vec3f& origin, const Vec3f& axis_x,
                             const Vec3f& axis_y, const Vec3f& normal, bool two_sided)
    : m_shape(shape),
      m_origin(origin),
      m_axis_x(axis_x),
      m_axis_y(axis_y),
      m_normal(normal),
      m_two_sided(two_sided) {
    const Vec3f cross = glm::cross(axis_x, axis_y);
    const float parallelogram_area = glm::length(cross);
    m_area = shape == Shape::ellipse ? k_pi * parallelogram_area : parallelogram_area;
    m_centre = shape == Shape::ellipse ? origin : origin + 0.5f * (axis_x + axis_y);
    m_plane_offset = glm::dot(m_normal, m_centre);
    // Dual basis: dot(q, dual_x) is the axis_x coordinate of an in-plane offset q.
    const Vec3f cx = glm::cross(axis_y, m_normal), cy = glm::cross(m_normal, axis_x);
    m_dual_x = cx / glm::dot(axis_x, cx);
    m_dual_y = cy / glm::dot(axis_y, cy);
    m_dual_length_x = glm::length(m_dual_x);
    m_dual_length_y = glm::length(m_dual_y);
}

float PlanarEmitter::intersect(const Vec3f& p, const Vec3f& wi, float& cos_light) const {
    const float h = plane_distance(p);
    const float cos_n = glm::dot(wi, m_normal);
    // The ray must head towards the plane from an emitting side.
    if (!(h > 0.0f && cos_n < 0.0f) && !(m_two_sided && h < 0.0f && cos_n > 0.0f)) return 0.0f;
    const float t = -h / cos_n;
    if (!(t > 0.0f) || !std::isfinite(t)) return 0.0f;
    const Vec3f q = p + t * wi - m_origin;
    const float a = glm::dot(q, m_dual_x), b = glm::dot(q, m_dual_y);
    // A single-precision direction pins the hit point down only to about t * 2^-22 / |cos|
    // along the plane (grazing rays): widen the edge test by that much, in axis units.
    const float spread = 2.4e-7f * t / std::abs(cos_n);
    const float sa = k_edge_slack + spread * m_dual_length_x;
    const float sb = k_edge_slack + spread * m_dual_length_y;
    if (m_shape == Shape::parallelogram) {
        if (a < -sa || a > 1.0f + sa || b < -sb || b > 1.0f + sb) return 0.0f;
    } else {
        const float ra = std::abs(a) / (1.0f + sa), rb = std::abs(b) / (1.0f + sb);
        if (ra * ra + rb * rb > 1.0f) return 0.0f;
    }
    cos_light = std::abs(cos_n);
    return t;
}

float PlanarEmitter::solid_angle_estimate(const Vec3f& p) const {
    if (!lit_side(p)) return 0.0f;
    const float h = std::abs(plane_distance(p));
    const Vec3f d = p - m_centre;
    const float d2 = glm::dot(d, d);
    const float omega = m_area * h / (d2 * std::sqrt(d2));
    // h > 0 here, so d2 > 0; a tiny result still counts as reachable.
    return std::clamp(omega, 1e-30f, k_two_pi);
}

bool PlanarEmitter::can_reach(const Bounds3f& b) const {
    if (b.empty()) return false;
    bool front = false, back = false;
    for (int i = 0; i < 8; ++i) {
        const Vec3f c((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y,
                      (i & 4) ? b.max.z : b.min.z);
        const float h = plane_distance(c);
        front |= h > 0.0f;
        back |= h < 0.0f;
    }
    return front || (m_two_sided && back);
}

float PlanarLight::power() const {
    return luminance(m_L) * m_emitter.area() * k_pi * (m_emitter.two_sided() ? 2.0f : 1.0f);
}

float PlanarLight::importance(const Vec3f& p) const {
    if (is_black(m_L)) return 0.0f;
    return luminance(m_L) * m_emitter.solid_angle_estimate(p);
}

bool PlanarLight::can_reach(const Bounds3f& b) const {
    return !is_black(m_L) && m_emitter.can_reach(b);
}

}  // namespace tress
