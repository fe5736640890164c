#include "reyes/quadrics.h"

#include "reyes/util/transform.h"

namespace tress {

namespace {

// The box of the annular sector {r in [r0, r1], angle in [a0, a1]} in the xy plane.
Bounds2f sector_box(float r0, float r1, float a0, float a1) {
    Bounds2f b;
    if (r0 < 0.0f || a1 - a0 >= k_two_pi) {
        const float r = std::max(std::abs(r0), std::abs(r1));
        return Bounds2f(Vec2f(-r), Vec2f(r));
    }
    for (float a : {a0, a1})
        for (float r : {r0, r1}) b.extend(Vec2f(r * std::cos(a), r * std::sin(a)));
    // The circle's extreme points at multiples of pi/2 inside the interval.
    for (float k = std::ceil(a0 / k_pi_over_2); k * k_pi_over_2 <= a1; k += 1.0f) {
        const int q = ((static_cast<int>(k) % 4) + 4) % 4;
        const Vec2f dir = q == 0 ? Vec2f(1, 0) : q == 1 ? Vec2f(0, 1) : q == 2 ? Vec2f(-1, 0)
                                                                               : Vec2f(0, -1);
        b.extend(r1 * dir);
    }
    return b;
}

bool finite_desc(const QuadricDesc& d) {
    const float vals[] = {d.radius, d.rminor, d.height, d.zmin,   d.zmax,
                          d.phimin, d.phimax, d.thetamax};
    for (float x : vals)
        if (!std::isfinite(x)) return false;
    return is_finite(d.p1) && is_finite(d.p2);
}

// True when the description describes a surface with area.
bool non_empty(const QuadricDesc& d) {
    if (d.thetamax == 0.0f) return false;
    switch (d.kind) {
        case QuadricKind::sphere: return d.radius != 0.0f && d.phimin != d.phimax;
        case QuadricKind::disk: return d.radius != 0.0f;
        case QuadricKind::cylinder: return d.radius != 0.0f && d.zmin != d.zmax;
        case QuadricKind::cone: return d.radius != 0.0f;
        case QuadricKind::paraboloid:
            return d.radius != 0.0f && d.zmax != 0.0f && d.zmin != d.zmax;
        case QuadricKind::hyperboloid:
            return d.p1 != d.p2 && (d.p1.x != 0.0f || d.p1.y != 0.0f || d.p2.x != 0.0f ||
                                    d.p2.y != 0.0f);
        case QuadricKind::torus: return d.rminor != 0.0f && d.phimin != d.phimax;
    }
    return false;
}

}  // namespace

Quadric::Quadric(std::shared_ptr<const Attributes> attributes, uint64_t id,
                 const Mat4f& render_from_object, const QuadricDesc& desc, Bounds2f uv_range)
    : ParametricSurface(std::move(attributes), id, uv_range),
      m_render_from_object(render_from_object),
      m_desc(desc) {}

void Quadric::profile(float v, float& r, float& z, float& alpha) const {
    const QuadricDesc& d = m_desc;
    alpha = 0.0f;
    switch (d.kind) {
        case QuadricKind::sphere: {
            const float phi = glm::mix(d.phimin, d.phimax, v);
            // cos(float(pi/2)) is slightly negative: a pole must sit on the axis, not past it.
            r = d.radius * std::max(std::cos(phi), 0.0f);
            z = d.radius * std::sin(phi);
            break;
        }
        case QuadricKind::disk:
            r = d.radius * (1.0f - v);
            z = d.height;
            break;
        case QuadricKind::cylinder:
            r = d.radius;
            z = glm::mix(d.zmin, d.zmax, v);
            break;
        case QuadricKind::cone:
            r = d.radius * (1.0f - v);
            z = v * d.height;
            break;
        case QuadricKind::paraboloid:
            z = glm::mix(d.zmin, d.zmax, v);
            r = d.radius * std::sqrt(std::max(z / d.zmax, 0.0f));
            break;
        case QuadricKind::hyperboloid: {
            const Vec3f p = glm::mix(d.p1, d.p2, v);
            r = std::sqrt(p.x * p.x + p.y * p.y);
            z = p.z;
            alpha = r > 0.0f ? std::atan2(p.y, p.x) : 0.0f;
            break;
        }
        case QuadricKind::torus: {
            const float phi = glm::mix(d.phimin, d.phimax, v);
            r = d.radius + d.rminor * std::cos(phi);
            z = d.rminor * std::sin(phi);
            break;
        }
    }
}

SurfacePoint Quadric::eval_object(float u, float v) const {
    const QuadricDesc& d = m_desc;
    const float theta = u * d.thetamax;
    const float ct = std::cos(theta), st = std::sin(theta);
    SurfacePoint sp;
    // Profile derivatives dr/dv, dz/dv (in the rotating frame; hyperboloid handled apart).
    float r = 0.0f, z = 0.0f, drdv = 0.0f, dzdv = 0.0f;
    switch (d.kind) {
        case QuadricKind::sphere: {
            const float phi = glm::mix(d.phimin, d.phimax, v);
            const float dphi = d.phimax - d.phimin;
            const float cp = std::max(std::cos(phi), 0.0f), sphi = std::sin(phi);
            r = d.radius * cp;
            z = d.radius * sphi;
            drdv = -d.radius * sphi * dphi;
            dzdv = d.radius * cp * dphi;
            break;
        }
        case QuadricKind::disk:
            r = d.radius * (1.0f - v);
            z = d.height;
            drdv = -d.radius;
            break;
        case QuadricKind::cylinder:
            r = d.radius;
            z = glm::mix(d.zmin, d.zmax, v);
            dzdv = d.zmax - d.zmin;
            break;
        case QuadricKind::cone:
            r = d.radius * (1.0f - v);
            z = v * d.height;
            drdv = -d.radius;
            dzdv = d.height;
            break;
        case QuadricKind::paraboloid: {
            z = glm::mix(d.zmin, d.zmax, v);
            dzdv = d.zmax - d.zmin;
            const float s = std::sqrt(std::max(z / d.zmax, 0.0f));
            r = d.radius * s;
            // dr/dz = rmax / (2 zmax s): infinite at the apex, where the normal comes from the
            // surface surface nearby instead (the cross product is zero there).
            drdv = s > 0.0f ? d.radius * dzdv / (2.0f * d.zmax * s) : 0.0f;
            break;
        }
        case QuadricKind::hyperboloid: {
            const Vec3f p = glm::mix(d.p1, d.p2, v), dp = d.p2 - d.p1;
            sp.P = Vec3f(p.x * ct - p.y * st, p.x * st + p.y * ct, p.z);
            sp.dPdu = d.thetamax * Vec3f(-sp.P.y, sp.P.x, 0.0f);
            sp.dPdv = Vec3f(dp.x * ct - dp.y * st, dp.x * st + dp.y * ct, dp.z);
            return sp;
        }
        case QuadricKind::torus: {
            const float phi = glm::mix(d.phimin, d.phimax, v);
            const float dphi = d.phimax - d.phimin;
            r = d.radius + d.rminor * std::cos(phi);
            z = d.rminor * std::sin(phi);
            drdv = -d.rminor * std::sin(phi) * dphi;
            dzdv = d.rminor * std::cos(phi) * dphi;
            break;
        }
    }
    sp.P = Vec3f(r * ct, r * st, z);
    sp.dPdu = d.thetamax * Vec3f(-r * st, r * ct, 0.0f);
    sp.dPdv = Vec3f(drdv * ct, drdv * st, dzdv);
    return sp;
}

SurfacePoint Quadric::eval(float u, float v) const {
    const SurfacePoint o = eval_object(u, v);
    SurfacePoint sp;
    sp.P = transform_point(m_render_from_object, o.P);
    sp.dPdu = transform_vector(m_render_from_object, o.dPdu);
    sp.dPdv = transform_vector(m_render_from_object, o.dPdv);
    return sp;
}

std::unique_ptr<ParametricSurface> Quadric::with_range(const Bounds2f& uv, uint64_t id) const {
    auto q = std::make_unique<Quadric>(shared_attributes(), id, m_render_from_object, m_desc, uv);
    copy_base_to(*q);
    return q;
}

Bounds3f Quadric::bound() const {
    const QuadricDesc& d = m_desc;
    const float v0 = range().min.y, v1 = range().max.y;
    // Parameters where the profile's radius or height is extreme inside [v0, v1].
    float vs[8];
    int nvs = 0;
    vs[nvs++] = v0;
    vs[nvs++] = v1;
    if (d.kind == QuadricKind::sphere || d.kind == QuadricKind::torus) {
        const float dphi = d.phimax - d.phimin;
        for (int k = -4; k <= 4 && nvs < 8; ++k) {
            const float v = (k * k_pi_over_2 - d.phimin) / dphi;
            if (v > v0 && v < v1) vs[nvs++] = v;
        }
    } else if (d.kind == QuadricKind::hyperboloid) {
        // The distance of the line from the axis is smallest at its closest point.
        const Vec2f a(d.p1), dp(Vec2f(d.p2) - Vec2f(d.p1));
        const float len2 = glm::dot(dp, dp);
        if (len2 > 0.0f) {
            const float v = -glm::dot(a, dp) / len2;
            if (v > v0 && v < v1) vs[nvs++] = v;
        }
    }
    float r0 = k_infinity, r1 = -k_infinity, z0 = k_infinity, z1 = -k_infinity;
    float alpha0 = 0.0f, alpha1 = 0.0f;
    for (int i = 0; i < nvs; ++i) {
        float r, z, alpha;
        profile(vs[i], r, z, alpha);
        r0 = std::min(r0, r);
        r1 = std::max(r1, r);
        z0 = std::min(z0, z);
        z1 = std::max(z1, z);
    }
    bool full_circle = false;
    if (d.kind == QuadricKind::hyperboloid) {
        // The polar angle of a point of the line changes monotonically by less than pi, unless
        // the line passes through the axis (then any angle is possible).
        float ra, za, rb, zb, aa, ab;
        profile(v0, ra, za, aa);
        profile(v1, rb, zb, ab);
        const float delta = wrap_angle(ab - aa);
        alpha0 = std::min(aa, aa + delta);
        alpha1 = std::max(aa, aa + delta);
        full_circle = !(ra > 0.0f && rb > 0.0f) || r0 <= 1e-6f * r1;
        r0 = std::max(r0, 0.0f);
    }
    const float ta = range().min.x * d.thetamax, tb = range().max.x * d.thetamax;
    const float t0 = std::min(ta, tb) + alpha0, t1 = std::max(ta, tb) + alpha1;
    const Bounds2f xy = full_circle ? Bounds2f(Vec2f(-r1), Vec2f(r1)) : sector_box(r0, r1, t0, t1);
    Bounds3f b;
    for (int k = 0; k < 8; ++k) {
        const Vec3f c((k & 1) ? xy.max.x : xy.min.x, (k & 2) ? xy.max.y : xy.min.y,
                      (k & 4) ? z1 : z0);
        b.extend(transform_point(m_render_from_object, c));
    }
    return pad_for_rounding(b);
}

std::unique_ptr<Primitive> make_quadric(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                        const Mat4f& render_from_object, const QuadricDesc& desc,
                                        const PrimvarList& primvars) {
    if (!finite_desc(desc) || !non_empty(desc)) return nullptr;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(render_from_object[c][r])) return nullptr;
    auto q = std::make_unique<Quadric>(std::move(attributes), id, render_from_object, desc);
    q->set_variables(std::make_shared<const SurfaceVariables>(
        make_surface_variables(primvars, VariableLayout{}, nullptr)));
    return q;
}

std::unique_ptr<Primitive> make_sphere(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                       const Mat4f& render_from_object, float radius, float zmin,
                                       float zmax, float thetamax_deg,
                                       const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::sphere;
    d.radius = radius;
    d.zmin = zmin;
    d.zmax = zmax;
    // RISpec: phimin = zmin > -r ? asin(zmin / r) : -90 degrees (and likewise for zmax).
    const float ar = std::abs(radius);
    d.phimin = zmin > -ar ? safe_asin(zmin / ar) : -k_pi_over_2;
    d.phimax = zmax < ar ? safe_asin(zmax / ar) : k_pi_over_2;
    if (ar == 0.0f) d.phimin = d.phimax = 0.0f;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_disk(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                     const Mat4f& render_from_object, float height, float radius,
                                     float thetamax_deg, const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::disk;
    d.height = height;
    d.radius = radius;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_cylinder(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                         const Mat4f& render_from_object, float radius, float zmin,
                                         float zmax, float thetamax_deg,
                                         const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::cylinder;
    d.radius = radius;
    d.zmin = zmin;
    d.zmax = zmax;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_cone(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                     const Mat4f& render_from_object, float height, float radius,
                                     float thetamax_deg, const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::cone;
    d.height = height;
    d.radius = radius;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_paraboloid(std::shared_ptr<const Attributes> attributes,
                                           uint64_t id, const Mat4f& render_from_object,
                                           float rmax, float zmin, float zmax, float thetamax_deg,
                                           const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::paraboloid;
    d.radius = rmax;
    d.zmin = zmin;
    d.zmax = zmax;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_hyperboloid(std::shared_ptr<const Attributes> attributes,
                                            uint64_t id, const Mat4f& render_from_object,
                                            const Vec3f& point1, const Vec3f& point2,
                                            float thetamax_deg, const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::hyperboloid;
    d.p1 = point1;
    d.p2 = point2;
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

std::unique_ptr<Primitive> make_torus(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      const Mat4f& render_from_object, float rmajor, float rminor,
                                      float phimin_deg, float phimax_deg, float thetamax_deg,
                                      const PrimvarList& primvars) {
    QuadricDesc d;
    d.kind = QuadricKind::torus;
    d.radius = rmajor;
    d.rminor = rminor;
    d.phimin = radians(phimin_deg);
    d.phimax = radians(phimax_deg);
    d.thetamax = radians(thetamax_deg);
    return make_quadric(std::move(attributes), id, render_from_object, d, primvars);
}

}  // namespace tress
