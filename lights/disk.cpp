#include "lights/disk.h"

#include "reyes/util/sampling.h"

namespace tress {

DiskLight::DiskLight(const Vec3f& centre, const Vec3f& axis_x, const Vec3f& axis_y,
                     const Vec3f& normal, const Color3f& L, bool two_sided)
    : PlanarLight(L, PlanarEmitter(PlanarEmitter::Shape::ellipse, centre, axis_x, axis_y, normal,
                                   two_sided)) {}

bool DiskLight::prepare(const Vec3f& p, LightPoint& lp) const {
    lp.p = p;
    return !is_black(m_L) && m_emitter.lit_side(p);
}

bool DiskLight::sample(const LightPoint& lp, Vec2f u, LightTable, LightSample& out) const {
    const Vec2f d = sample_concentric_disk(u);
    const Vec3f q = m_emitter.origin() + d.x * m_emitter.axis_x() + d.y * m_emitter.axis_y();
    const Vec3f v = q - lp.p;
    const float d2 = glm::dot(v, v);
    const float dist = std::sqrt(d2);
    if (!(dist > 0.0f)) return false;
    out.wi = v / dist;
    const float cos_l = std::abs(glm::dot(out.wi, m_emitter.normal()));
    out.pdf = d2 / (m_emitter.area() * cos_l);
    if (!(cos_l > 0.0f) || !std::isfinite(out.pdf)) return false;
    out.distance = dist;
    out.Li = m_L;
    return true;
}

float DiskLight::pdf(const LightPoint& lp, const Vec3f& wi, LightTable) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f) return 0.0f;
    return t * t / (m_emitter.area() * cos_l);
}

bool DiskLight::eval(const LightPoint& lp, const Vec3f& wi, LightTable, LightHit& out) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f || is_black(m_L)) {
        out = LightHit{};
        return false;
    }
    out.Le = m_L;
    out.distance = t;
    out.pdf = t * t / (m_emitter.area() * cos_l);
    return true;
}

}  // namespace tress
