// Energy-normalised Lambertian reflection with cosine-weighted sampling, for the non-hair
// surfaces (head, ground): f = albedo / pi on the hemisphere of the shading normal that faces the
// viewer, cos_term = n . wi. Conventions as in shading/bsdf.h. Value type; thread-safe.
#pragma once

#include "reyes/util/sampling.h"
#include "shading/bsdf.h"

namespace tress {

class Lambert {
public:
    /// n: unit shading normal (flipped here to the side of wo), albedo in [0, 1].
    Lambert(const Vec3f& n, const Vec3f& wo, const Color3f& albedo)
        : m_n(glm::dot(n, wo) < 0.0f ? -n : n), m_albedo(albedo) {
        coordinate_system(m_n, m_s, m_t);
    }
    const Vec3f& normal() const { return m_n; }
    bool is_black() const { return is_black(m_albedo); }

    float cos_term(const Vec3f& wi) const { return std::max(glm::dot(m_n, wi), 0.0f); }
    Color3f f(const Vec3f& wi) const { return glm::dot(m_n, wi) > 0.0f ? m_albedo * k_inv_pi : Color3f(0.0f); }
    float pdf(const Vec3f& wi) const { return pdf_cosine_hemisphere(glm::dot(m_n, wi)); }

    BsdfSample sample(Vec2f u) const {
        const Vec3f l = sample_cosine_hemisphere(u);
        BsdfSample s;
        s.wi = glm::normalize(l.x * m_s + l.y * m_t + l.z * m_n);
        s.cos_term = cos_term(s.wi);
        s.pdf = pdf(s.wi);
        s.f = s.pdf > 0.0f ? f(s.wi) : Color3f(0.0f);
        s.lobe = 0;
        return s;
    }

private:
    static bool is_black(const Color3f& c) { return c.x <= 0.0f && c.y <= 0.0f && c.z <= 0.0f; }
    Vec3f m_n, m_s, m_t;
    Color3f m_albedo;
};

}  // namespace tress
