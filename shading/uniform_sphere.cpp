// Uniform sphere sampling for hair, the baseline strategy of uniform_sphere.h.
#include "shading/uniform_sphere.h"

#include "reyes/util/sampling.h"

namespace tress {

std::optional<HairStrategy> parse_hair_strategy(std::string_view name) {
    if (name == "ishair") return HairStrategy::ishair;
    if (name == "uniform") return HairStrategy::uniform;
    return std::nullopt;
}

SadeghiHair::Eval UniformSphereHair::eval(const Vec3f& wi) const {
    SadeghiHair::Eval e = m_model.eval(wi);
    e.pdf = pdf_uniform_sphere();
    return e;
}

float UniformSphereHair::pdf(const Vec3f&) const { return pdf_uniform_sphere(); }

BsdfSample UniformSphereHair::sample(Vec2f u) const {
    BsdfSample s;
    // Uniform in sin(theta_i) = 1 - 2 u.x and in the relative azimuth: the uniform sphere in the
    // hair frame, so stratification of u follows the hair's own axes.
    const float ux = std::isfinite(u.x) ? std::clamp(u.x, 0.0f, k_one_minus_epsilon) : 0.0f;
    const float uy = std::isfinite(u.y) ? std::clamp(u.y, 0.0f, k_one_minus_epsilon) : 0.0f;
    const float sin_theta = 1.0f - 2.0f * ux;
    const float theta_i = safe_asin(sin_theta);
    s.wi = m_model.direction(theta_i, k_two_pi * uy - k_pi);
    const SadeghiHair::Eval e = m_model.eval(s.wi);
    s.f = e.f;
    s.cos_term = e.cos_term;
    s.pdf = pdf_uniform_sphere();
    s.lobe = -1;
    return s;
}

}  // namespace tress
