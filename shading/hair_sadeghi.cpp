// Sadeghi et al. 2010 hair BSDF and ISHair sampling (Ou et al. 2012). The model (Sadeghi Eq. 2-6):
//   S = [I_R M_R N_R + I_TT M_TT N_TT + I_TRT M_TRT (N_TRT-g + I_g N_g)] / cos^2(theta_d)
// with M_x = g(theta_h; alpha_x, beta_x), N_R = N_TRT-g = cos(phi/2), N_TT = g(pi - |phi|; 0,
// gamma_TT), N_g = g(|phi|; phi_g, gamma_g). The sampler (Ou et al. Sec. 4): per lobe a truncated
// Cauchy in theta_h with that lobe's own (alpha, beta), so theta_i stays in [-pi/2, pi/2]:
//   A = atan((pi/4 + theta_r/2 - alpha)/beta), B = atan((-pi/4 + theta_r/2 - alpha)/beta),
//   theta_h = alpha + beta tan(xi (A - B) + B), p(theta_i) = beta / (2 (A - B) ((theta_h-alpha)^2
//   + beta^2)); azimuth by the inverse CDF of cos(phi/2)/4 (R, TRT-g), a Cauchy about pi on the
//   full circle (TT), two Cauchys at +-phi_g truncated to |phi| <= pi/2 (glints); lobes chosen
//   with probability proportional to their energies. One code path (evaluate) computes f and the
//   pdf for eval(), pdf() and sample(), so they cannot disagree.
#include "shading/hair_sadeghi.h"

#include <cmath>

namespace tress {

namespace {

constexpr int k_r = static_cast<int>(HairLobe::r);
constexpr int k_tt = static_cast<int>(HairLobe::tt);
constexpr int k_trt = static_cast<int>(HairLobe::trt);
constexpr int k_g = static_cast<int>(HairLobe::glint);
constexpr double k_pi_d = 3.14159265358979323846;

/// atan2 for (y, x) != (0, 0), max error 4e-8 rad plus float rounding: atan(t) = t P(t^2) on
/// [0, 1], a least-squares/minimax fit made for this file, then octant folding. Every angle the
/// model derives from a direction goes through it, so eval, pdf and sample see the same values;
/// it is 2-3x cheaper than std::atan2.
[[gnu::always_inline]] inline float fast_atan2(float y, float x) {
    const float ax = std::abs(x), ay = std::abs(y);
    const float hi = std::max(ax, ay), lo = std::min(ax, ay);
    if (!(hi > 0.0f)) return 0.0f;
    const float t = lo / hi, t2 = t * t;
    float p = -0.0040558291935863409f;
    p = p * t2 + 0.021867675025217147f;
    p = p * t2 - 0.055919394344866591f;
    p = p * t2 + 0.096427395704225399f;
    p = p * t2 - 0.13908855564794512f;
    p = p * t2 + 0.19946615937231771f;
    p = p * t2 - 0.33329866316461054f;
    p = p * t2 + 0.99999933808700192f;
    float a = t * p;
    if (ay > ax) a = k_pi_over_2 - a;
    if (x < 0.0f) a = k_pi - a;
    return y < 0.0f ? -a : a;
}

/// exp(-x) for x >= 0 that skips libm's underflow path (which is slow) when the result is 0.
[[gnu::always_inline]] inline float exp_neg(float x) { return x < 103.0f ? std::exp(-x) : 0.0f; }

/// Unit vector or `fallback` when v has no usable length.
Vec3f normalized_or(const Vec3f& v, const Vec3f& fallback) {
    const float len = glm::length(v);
    if (!(len > 0.0f) || !std::isfinite(len)) return fallback;
    return v / len;
}

}  // namespace

SadeghiHair::SadeghiHair(const HairParams& params, const Vec3f& tangent, const Vec3f& wo)
    : m_p(params) {
    m_u = normalized_or(tangent, Vec3f(0.0f, 0.0f, 1.0f));
    const Vec3f o = normalized_or(wo, m_u);
    const float sin_r = std::clamp(glm::dot(o, m_u), -1.0f, 1.0f);
    Vec3f projected = o - sin_r * m_u;
    const float cos_r = glm::length(projected);
    // wo's azimuth defines phi_r = 0; when wo is along the tangent any normal-plane axis will do.
    // The projection of a wo close to u has lost its orthogonality to rounding: project again.
    projected -= glm::dot(projected, m_u) * m_u;
    const float projected_len = glm::length(projected);
    if (cos_r > 1e-7f && projected_len > 0.0f) {
        m_v = projected / projected_len;
    } else {
        Vec3f b2;
        coordinate_system(m_u, m_v, b2);
    }
    m_w = glm::cross(m_u, m_v);
    m_theta_r = std::atan2(sin_r, cos_r);
    m_sin_theta_r = std::sin(m_theta_r);
    m_cos_theta_r = std::cos(m_theta_r);

    // Per-lobe longitudinal constants, each from that lobe's own alpha and beta.
    m_alpha = {m_p.alpha_r, m_p.alpha_tt, m_p.alpha_trt, m_p.alpha_trt};
    m_beta = {m_p.beta_r, m_p.beta_tt, m_p.beta_trt, m_p.beta_trt};
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        const double alpha = m_alpha[k], beta = m_beta[k];
        m_a[k] = std::atan((k_pi_d / 4.0 + 0.5 * m_theta_r - alpha) / beta);
        m_b[k] = std::atan((-k_pi_d / 4.0 + 0.5 * m_theta_r - alpha) / beta);
        m_theta_norm[k] = static_cast<float>(beta / (2.0 * (m_a[k] - m_b[k])));
        m_a_minus_b[k] = static_cast<float>(m_a[k] - m_b[k]);
        m_b_f[k] = static_cast<float>(m_b[k]);
        m_inv_two_beta2[k] = static_cast<float>(1.0 / (2.0 * beta * beta));
    }
    const double gamma_tt = m_p.gamma_tt, gamma_g = m_p.gamma_g, phi_g = m_p.phi_g;
    m_inv_two_gamma_tt2 = static_cast<float>(1.0 / (2.0 * gamma_tt * gamma_tt));
    m_inv_two_gamma_g2 = static_cast<float>(1.0 / (2.0 * gamma_g * gamma_g));
    m_c_tt = static_cast<float>(2.0 * std::atan(k_pi_d / gamma_tt));
    m_tt_norm = static_cast<float>(gamma_tt / (2.0 * std::atan(k_pi_d / gamma_tt)));
    const double c_g = std::atan((k_pi_d / 2.0 - phi_g) / gamma_g);
    const double d_g = std::atan(-phi_g / gamma_g);
    m_c_g = static_cast<float>(c_g);
    m_d_g = static_cast<float>(d_g);
    m_g_norm = static_cast<float>(gamma_g / (2.0 * (c_g - d_g)));

    // Lobe energies (Ou et al. Sec. 4.4: integrals of the unnormalised lobes), in double.
    const double sqrt_two_pi = std::sqrt(2.0 * k_pi_d);
    const double lum_trt = luminance(m_p.color_trt);
    const std::array<double, k_hair_lobe_count> energy = {
        4.0 * sqrt_two_pi * m_p.beta_r * luminance(m_p.color_r),
        2.0 * k_pi_d * m_p.beta_tt * gamma_tt * luminance(m_p.color_tt),
        4.0 * sqrt_two_pi * m_p.beta_trt * lum_trt,
        4.0 * k_pi_d * m_p.beta_trt * gamma_g * lum_trt * m_p.glint};
    m_colour = {m_p.color_r, m_p.color_tt, m_p.color_trt, m_p.color_trt * m_p.glint};
    double total = 0.0;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        m_active[k] = energy[k] > 0.0;
        if (m_active[k]) {
            total += energy[k];
            ++m_active_count;
        } else {
            m_colour[k] = Color3f(0.0f);
        }
    }
    if (m_active_count == 0) return;
    std::array<double, k_hair_lobe_count> prob{};
    double prob_sum = 0.0;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        if (!m_active[k]) continue;
        prob[k] = std::max(energy[k] / total, static_cast<double>(k_hair_min_lobe_probability));
        prob_sum += prob[k];
    }
    double cdf = 0.0;
    int last = 0;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        if (m_active[k]) {
            prob[k] /= prob_sum;
            cdf += prob[k];
            last = k;
        }
        m_cdf[k] = static_cast<float>(cdf);
    }
    for (int k = last; k < k_hair_lobe_count; ++k) m_cdf[k] = 1.0f;
    // P_k as the sampler realises it: the width of its CDF interval in float.
    float lo = 0.0f;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        m_prob[k] = m_active[k] ? m_cdf[k] - lo : 0.0f;
        lo = m_cdf[k];
    }
}

SadeghiHair SadeghiHair::from_theta_r(const HairParams& params, float theta_r) {
    const float t = std::clamp(theta_r, -k_pi_over_2, k_pi_over_2);
    // cos(pi/2) rounds below zero in float; clamp so the viewer's azimuth stays at +x.
    return SadeghiHair(params, Vec3f(0.0f, 0.0f, 1.0f),
                       Vec3f(std::max(std::cos(t), 0.0f), 0.0f, std::sin(t)));
}

Vec3f SadeghiHair::direction(float theta_i, float phi) const {
    // phi = phi_r - phi_i with phi_r = 0 along m_v, so phi_i = -phi.
    const float c = std::cos(theta_i), s = std::sin(theta_i);
    return s * m_u + c * (std::cos(phi) * m_v - std::sin(phi) * m_w);
}

HairAngles SadeghiHair::angles(const Vec3f& wi) const {
    const float z = glm::dot(wi, m_u), x = glm::dot(wi, m_v), y = glm::dot(wi, m_w);
    const float r = std::sqrt(x * x + y * y);
    return {fast_atan2(z, r), wrap_angle(-fast_atan2(y, x))};
}

SadeghiHair::Local SadeghiHair::local(const Vec3f& wi) const {
    const float z = glm::dot(wi, m_u), x = glm::dot(wi, m_v), y = glm::dot(wi, m_w);
    const float y2 = y * y;
    const float r2 = x * x + y2;
    const float len2 = r2 + z * z;
    const float r = std::sqrt(r2);
    if (!(r > 0.0f) || !std::isfinite(len2)) return {0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    // Callers pass unit vectors; normalise only what is visibly not (cheap in the common case).
    const float inv_len = std::abs(len2 - 1.0f) < 1e-5f ? 1.0f : 1.0f / std::sqrt(len2);
    // cos(phi/2) = (x + r) / |(x + r, y)| (the half-angle vector), with x + r = y^2 / (r - x)
    // for x < 0 where the sum cancels; selected without a branch.
    const float x_plus_r = x >= 0.0f ? x + r : y2 / (r - x);
    // At phi = pi exactly both vanish and cos(phi/2) = 0.
    const float cos_half_phi =
        x_plus_r / std::max(std::sqrt(x_plus_r * x_plus_r + y2), 1e-30f);
    return {std::clamp(z * inv_len, -1.0f, 1.0f), std::min(r * inv_len, 1.0f), fast_atan2(z, r),
            fast_atan2(std::abs(y), x), cos_half_phi};
}

SadeghiHair::Local SadeghiHair::local_angles(float theta_i, float phi) const {
    if (!std::isfinite(theta_i) || !std::isfinite(phi)) return {0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    const float t = std::clamp(theta_i, -k_pi_over_2, k_pi_over_2);
    const float abs_phi = std::min(std::abs(wrap_angle(phi)), k_pi);
    return {std::sin(t), std::max(0.0f, std::cos(t)), t, abs_phi,
            std::max(0.0f, std::cos(0.5f * abs_phi))};
}

SadeghiHair::Eval SadeghiHair::evaluate(const Local& l) const {
    Eval e;
    e.cos_term = l.cos_theta;
    if (m_active_count == 0 || !(l.cos_theta >= k_hair_min_cos_theta)) return e;
    const float theta_h = 0.5f * (m_theta_r + l.theta_i);
    // cos^2(theta_d) = (1 + cos(theta_r - theta_i)) / 2, without trigonometry.
    const float cos2_d =
        0.5f * (1.0f + m_cos_theta_r * l.cos_theta + m_sin_theta_r * l.sin_theta);
    const float inv_cos2_d = 1.0f / std::max(cos2_d, k_hair_min_cos2_theta_d);
    float pdf = 0.0f;
    auto theta_density = [&](int k) {
        return m_theta_norm[k] / (sqr(theta_h - m_alpha[k]) + sqr(m_beta[k]));
    };
    // Exponents of the Gaussians; M and N of one lobe share a single exp.
    auto m_exponent = [&](int k) { return sqr(theta_h - m_alpha[k]) * m_inv_two_beta2[k]; };
    if (m_active[k_r]) {
        const float m = exp_neg(m_exponent(k_r));
        e.lobes[k_r] = m_colour[k_r] * (m * l.cos_half_phi * inv_cos2_d);
        pdf += m_prob[k_r] * theta_density(k_r) * (0.25f * l.cos_half_phi);
    }
    if (m_active[k_tt]) {
        const float d = k_pi - l.abs_phi;
        const float mn = exp_neg(m_exponent(k_tt) + d * d * m_inv_two_gamma_tt2);
        e.lobes[k_tt] = m_colour[k_tt] * (mn * inv_cos2_d);
        pdf += m_prob[k_tt] * theta_density(k_tt) * (m_tt_norm / (d * d + sqr(m_p.gamma_tt)));
    }
    if (m_active[k_trt]) {
        const float m_exp = m_exponent(k_trt);
        const float m = exp_neg(m_exp);
        const float p_theta = theta_density(k_trt);
        e.lobes[k_trt] = m_colour[k_trt] * (m * l.cos_half_phi * inv_cos2_d);
        pdf += m_prob[k_trt] * p_theta * (0.25f * l.cos_half_phi);
        if (m_active[k_g]) {
            const float d = l.abs_phi - m_p.phi_g;
            const float mn = exp_neg(m_exp + d * d * m_inv_two_gamma_g2);
            e.lobes[k_g] = m_colour[k_g] * (mn * inv_cos2_d);
            if (l.abs_phi <= k_hair_glint_phi_max)
                pdf += m_prob[k_g] * p_theta * (m_g_norm / (d * d + sqr(m_p.gamma_g)));
        }
    }
    e.f = e.lobes[0] + e.lobes[1] + e.lobes[2] + e.lobes[3];
    e.pdf = pdf / l.cos_theta;
    return e;
}

SadeghiHair::Eval SadeghiHair::eval(const Vec3f& wi) const { return evaluate(local(wi)); }

SadeghiHair::Eval SadeghiHair::eval_angles(float theta_i, float phi) const {
    return evaluate(local_angles(theta_i, phi));
}

float SadeghiHair::pdf(const Vec3f& wi) const { return evaluate(local(wi)).pdf; }

float SadeghiHair::lobe_pdf(HairLobe lobe, const Vec3f& wi) const {
    const int k = static_cast<int>(lobe);
    const Local l = local(wi);
    if (!m_active[k] || !(l.cos_theta >= k_hair_min_cos_theta)) return 0.0f;
    const float theta_h = 0.5f * (m_theta_r + l.theta_i);
    const float p_theta = m_theta_norm[k] / (sqr(theta_h - m_alpha[k]) + sqr(m_beta[k]));
    float p_phi = 0.0f;
    if (k == k_r || k == k_trt) {
        p_phi = 0.25f * l.cos_half_phi;
    } else if (k == k_tt) {
        p_phi = m_tt_norm / (sqr(k_pi - l.abs_phi) + sqr(m_p.gamma_tt));
    } else if (l.abs_phi <= k_hair_glint_phi_max) {
        p_phi = m_g_norm / (sqr(l.abs_phi - m_p.phi_g) + sqr(m_p.gamma_g));
    }
    return p_theta * p_phi / l.cos_theta;
}

BsdfSample SadeghiHair::sample(Vec2f u) const {
    BsdfSample s;
    if (m_active_count == 0) return s;
    // NaN or out-of-range numbers are caller errors; keep them in [0, 1) rather than crash.
    const float ux = std::isfinite(u.x) ? std::clamp(u.x, 0.0f, k_one_minus_epsilon) : 0.0f;
    const float uy = std::isfinite(u.y) ? std::clamp(u.y, 0.0f, k_one_minus_epsilon) : 0.0f;

    // Lobe selection by u.x, then u.x remapped to [0, 1) as the longitudinal number.
    int k = 0;
    while (k < k_hair_lobe_count - 1 && !(m_active[k] && ux < m_cdf[k])) ++k;
    while (!m_active[k]) --k;  // only reached through rounding at the top of the CDF
    const float lo = k == 0 ? 0.0f : m_cdf[k - 1];
    const float xi = std::clamp((ux - lo) / (m_cdf[k] - lo), 0.0f, k_one_minus_epsilon);

    // Longitudinal: truncated Cauchy in theta_h. A and B come from double precision; near them tan
    // is steep, so float rounding of t moves theta_h by up to ~1e-3 rad in the outermost tail of
    // a very narrow lobe: a local jitter of a smooth tail (its effect on the density is second
    // order) that may step past +-pi/2, hence the clamp (the pdf is re-evaluated afterwards).
    const float t = xi * m_a_minus_b[k] + m_b_f[k];
    const float theta_h = m_alpha[k] + m_beta[k] * std::tan(t);
    const float theta_i = std::clamp(2.0f * theta_h - m_theta_r, -k_pi_over_2, k_pi_over_2);

    // Azimuth by u.y, as (cos phi, sin phi).
    float cos_phi, sin_phi;
    if (k == k_r || k == k_trt) {
        // phi = 2 asin(2 u.y - 1): with s = sin(phi/2), cos phi = 1 - 2 s^2, sin phi = 2 s cos(phi/2).
        const float sh = 2.0f * uy - 1.0f;
        cos_phi = 1.0f - 2.0f * sh * sh;
        sin_phi = 2.0f * sh * safe_sqrt(1.0f - sh * sh);
    } else {
        float phi;
        if (k == k_tt) {
            phi = k_pi + m_p.gamma_tt * std::tan(m_c_tt * (uy - 0.5f));
        } else {
            const bool positive = uy < 0.5f;
            const float v = positive ? 2.0f * uy : 2.0f * uy - 1.0f;
            const float abs_phi = std::clamp(
                m_p.gamma_g * std::tan(v * (m_c_g - m_d_g) + m_d_g) + m_p.phi_g, 0.0f,
                k_hair_glint_phi_max);
            phi = positive ? abs_phi : -abs_phi;
        }
        cos_phi = std::cos(phi);
        sin_phi = std::sin(phi);
    }

    // phi = phi_r - phi_i with phi_r = 0 along m_v, so phi_i = -phi.
    const float cos_t = std::cos(theta_i), sin_t = std::sin(theta_i);
    s.wi = sin_t * m_u + cos_t * (cos_phi * m_v - sin_phi * m_w);
    const Eval e = eval(s.wi);
    s.lobe = k;
    if (!(e.pdf > 0.0f)) return s;  // e.g. theta_i on the tangent: an invalid sample
    s.f = e.f;
    s.cos_term = e.cos_term;
    s.pdf = e.pdf;
    return s;
}

}  // namespace tress
