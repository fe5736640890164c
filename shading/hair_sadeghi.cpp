// Sadeghi et al. 2010 hair BSDF and ISHair sampling (Ou et al. 2012). The model (Sadeghi Eq. 2-6):
//   S = [I_R M_R N_R + I_TT M_TT N_TT + I_TRT M_TRT (N_TRT-g + I_g N_g)] / cos^2(theta_d)
// with M_x = g(theta_h; alpha_x, beta_x), N_R = N_TRT-g = cos(phi/2), N_TT = g(pi - |phi|; 0,
// gamma_TT), N_g = g(|phi|; phi_g, gamma_g). The sampler (Ou et al. Sec. 4): per lobe a truncated
// Cauchy in theta_h with that lobe's own (alpha, beta), so theta_i stays in [-pi/2, pi/2]:
//   A = atan((pi/4 + theta_r/2 - alpha)/beta), B = atan((-pi/4 + theta_r/2 - alpha)/beta),
//   theta_h = alpha + beta tan(xi (A - B) + B), p(theta_i) = beta / (2 (A - B) ((theta_h-alpha)^2
//   + beta^2)); azimuth by the inverse CDF of cos(phi/2)/4 (R, TRT-g), a Cauchy about pi on the
//   full circle (TT), two Cauchys at +-phi_g truncated to |phi| <= pi/2 (glints); lobes chosen
//   with probability proportional to their energies. Everything that depends on wo and the
//   parameters only (tangents of A, B and (A+B)/2, A - B, normalisations, lobe CDF) is set up in
//   the constructor without libm calls; a sample costs one tangent per dimension (addition
//   formula from the nearest anchor) and one sine/cosine pair per angle. One code path (evaluate)
//   computes f and the pdf for eval(), pdf() and sample(); sample() feeds it the sampled angles,
//   so its values equal eval() at the returned direction up to the float resolution of wi.
//   eval4() is local() and evaluate() once more, four directions in SSE2 lanes, for eval_n():
//   a change to either must be mirrored there, operation for operation (the test
//   EvalNIsEvalBitForBit compares every float).
#include "shading/hair_sadeghi.h"

#include "reyes/util/fast_math.h"

#include <cmath>
#include <limits>

namespace tress {

namespace {

constexpr int k_r = static_cast<int>(HairLobe::r);
constexpr int k_tt = static_cast<int>(HairLobe::tt);
constexpr int k_trt = static_cast<int>(HairLobe::trt);
constexpr int k_g = static_cast<int>(HairLobe::glint);

constexpr float k_pi_over_2_lo = 4.37113883e-8f;  // float(pi/2) - pi/2

using SinCos = SinCosOf<float>;  // reyes/util/fast_math.h

/// sin and cos of |x| <= pi/4 by their Taylor series (to x^9 and x^10: truncation below 2e-9).
/// T is float or __v4sf, as for polynomial_atan.
template <typename T>
[[gnu::always_inline]] inline SinCosOf<T> sincos_quarter_pi(T x) {
    const T x2 = x * x;
    const T s = horner(x2, 1.0f / 362880.0f, -1.0f / 5040.0f, 1.0f / 120.0f, -1.0f / 6.0f);
    const T c =
        horner(x2, -1.0f / 3628800.0f, 1.0f / 40320.0f, -1.0f / 720.0f, 1.0f / 24.0f, -0.5f);
    return {x + x * x2 * s, 1.0f + x2 * c};
}

/// sin and cos of |x| <= pi/2 without data-dependent branches. Above pi/4 the roles swap about
/// pi/2 - |x|, which is formed with a two-part pi/2 (float pi/2 exceeds pi/2 by 4.37e-8), so a
/// cosine near pi/2 keeps its relative precision: the direction built from theta_i then has the
/// angle theta_i, which evaluate() re-derives.
[[gnu::always_inline]] inline SinCos sincos_half_pi(float x) {
    const float ax = std::abs(x);
    const bool swap = ax > k_pi_over_4;
    const SinCos q = sincos_quarter_pi(swap ? (k_pi_over_2 - ax) - k_pi_over_2_lo : ax);
    return {std::copysign(swap ? q.cos : q.sin, x), swap ? q.sin : q.cos};
}

/// tan of |x| <= pi/4; cos >= 0.70 there, so the quotient is well conditioned.
[[gnu::always_inline]] inline float tan_quarter_pi(float x) {
    const SinCos q = sincos_quarter_pi(x);
    return q.sin / q.cos;
}

/// sin and cos of any finite angle: the polynomial inside [-pi/2, pi/2], libm outside.
inline SinCos sincos_any(float x) {
    if (std::abs(x) <= k_pi_over_2) return sincos_half_pi(x);
    return {std::sin(x), std::cos(x)};
}

/// Unit vector or `fallback` when v has no usable length.
Vec3f normalized_or(const Vec3f& v, const Vec3f& fallback) {
    const float len = glm::length(v);
    if (!(len > 0.0f) || !std::isfinite(len)) return fallback;
    return v / len;
}

/// The scalar helpers above in four SSE2 lanes (GCC's vector arithmetic: + - * / are lane-wise
/// addps, subps, mulps and divps), with the same operations in the same order and std::min's and
/// std::max's choices on ties, so that a lane equals the scalar result bit for bit.
namespace lanes {

// GCC's plain four-float vector: __m128 is the same with a may_alias attribute, which a
// template argument (SinCosOf<F4>) would drop.
using F4 = __v4sf;
inline F4 set(float v) { return _mm_set1_ps(v); }
inline F4 sel(F4 mask, F4 a, F4 b) {
    return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b));
}
inline F4 abs(F4 v) { return _mm_andnot_ps(set(-0.0f), v); }
inline F4 copysign(F4 magnitude, F4 sign) {
    return _mm_or_ps(abs(magnitude), _mm_and_ps(set(-0.0f), sign));
}
inline F4 min(F4 a, F4 b) { return sel(_mm_cmplt_ps(b, a), b, a); }  // std::min(a, b)
inline F4 max(F4 a, F4 b) { return sel(_mm_cmplt_ps(a, b), b, a); }  // std::max(a, b)

/// sincos_half_pi(x).cos.
inline F4 cos_half_pi(F4 x) {
    const F4 ax = abs(x);
    const F4 swap = _mm_cmpgt_ps(ax, set(k_pi_over_4));
    const SinCosOf<F4> q = sincos_quarter_pi(sel(swap, (k_pi_over_2 - ax) - k_pi_over_2_lo, ax));
    return sel(swap, q.sin, q.cos);
}

}  // namespace lanes

}  // namespace

void SadeghiHair::TruncatedCauchy::init(float lo, float hi) {
    // tan(A - B) = (hi - lo) / (1 + hi lo) with A - B in (0, pi): one atan2 instead of two atans.
    const float y = hi - lo, x = 1.0f + hi * lo;
    width = fast_atan2(y, x);
    // tan((A - B)/2) by the half-angle formula, each branch free of cancellation; then the tangent
    // of the midpoint B + (A - B)/2 by the addition formula (its denominator is cos M / (cos B
    // cos((A - B)/2)) > 0, and at least half its largest value).
    const float r = std::sqrt(x * x + y * y);
    const float half = x >= 0.0f ? y / (r + x) : (r - x) / y;
    anchor_tan = {lo, (lo + half) / (1.0f - lo * half), hi};
}

inline float SadeghiHair::TruncatedCauchy::sample(float xi) const {
    // t = B + xi (A - B), measured from the nearest anchor: B for xi < 1/4, the midpoint for
    // xi < 3/4, A above, so the offset is at most (A - B)/4 < pi/4 (selected without branches).
    const int i = int(xi >= 0.25f) + int(xi >= 0.75f);
    const float tau = tan_quarter_pi((xi - 0.5f * float(i)) * width);
    const float c = anchor_tan[i];
    // tan(anchor + offset); the denominator is positive (both angles and the sum lie in
    // (-pi/2, pi/2)) and, with the nearest anchor, never small.
    return (c + tau) / (1.0f - c * tau);
}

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
    // theta_r through the same polynomial atan as every theta_i.
    m_theta_r = fast_atan2(sin_r, cos_r);

    // Per-lobe longitudinal constants, each from that lobe's own alpha and beta; the glint shares
    // TRT's. theta_h spans [theta_r/2 - pi/4, theta_r/2 + pi/4], so theta_i stays in [-pi/2, pi/2].
    m_alpha = {m_p.alpha_r, m_p.alpha_tt, m_p.alpha_trt, m_p.alpha_trt};
    m_beta = {m_p.beta_r, m_p.beta_tt, m_p.beta_trt, m_p.beta_trt};
    for (int k = 0; k < k_g; ++k) {
        const float centre = 0.5f * m_theta_r - m_alpha[k], inv_beta = 1.0f / m_beta[k];
        m_theta_h[k].init((centre - k_pi_over_4) * inv_beta, (centre + k_pi_over_4) * inv_beta);
        m_theta_norm[k] = m_beta[k] / (2.0f * m_theta_h[k].width);
        m_beta2[k] = m_beta[k] * m_beta[k];
        m_inv_two_beta2[k] = 0.5f * inv_beta * inv_beta;
    }
    m_theta_h[k_g] = m_theta_h[k_trt];
    m_theta_norm[k_g] = m_theta_norm[k_trt];
    m_beta2[k_g] = m_beta2[k_trt];
    m_inv_two_beta2[k_g] = m_inv_two_beta2[k_trt];

    // Azimuthal constants: TT on the full circle, C_TT = 2 atan(pi / gamma_TT); the glint on
    // |phi| in [0, pi/2], C_g = atan((pi/2 - phi_g) / gamma_g), D_g = atan(-phi_g / gamma_g).
    const float gamma_tt = m_p.gamma_tt, gamma_g = m_p.gamma_g, phi_g = m_p.phi_g;
    m_tt_phi.init(-k_pi / gamma_tt, k_pi / gamma_tt);
    m_tt_phi.anchor_tan[1] = 0.0f;  // exactly, by symmetry
    m_g_phi.init(-phi_g / gamma_g, (k_hair_glint_phi_max - phi_g) / gamma_g);
    m_gamma_tt2 = gamma_tt * gamma_tt;
    m_gamma_g2 = gamma_g * gamma_g;
    m_inv_two_gamma_tt2 = 0.5f / m_gamma_tt2;
    m_inv_two_gamma_g2 = 0.5f / m_gamma_g2;
    m_tt_norm = gamma_tt / m_tt_phi.width;
    m_g_norm = gamma_g / (2.0f * m_g_phi.width);

    // Lobe energies (Ou et al. Sec. 4.4: integrals of the unnormalised lobes), in double.
    constexpr double k_pi_d = 3.14159265358979323846;
    const double sqrt_two_pi = 2.5066282746310002;  // sqrt(2 pi)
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
    const double inv_total = 1.0 / total;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        if (!m_active[k]) continue;
        prob[k] = std::max(energy[k] * inv_total, static_cast<double>(k_hair_min_lobe_probability));
        prob_sum += prob[k];
    }
    const double inv_prob_sum = 1.0 / prob_sum;
    double cdf = 0.0;
    int last = 0;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        if (m_active[k]) {
            prob[k] *= inv_prob_sum;
            cdf += prob[k];
            last = k;
        }
        m_cdf[k] = static_cast<float>(cdf);
    }
    for (int k = last; k < k_hair_lobe_count; ++k) m_cdf[k] = 1.0f;
    // P_k as the sampler realises it: the width of its CDF interval in float. An inactive lobe's
    // interval is empty, so the branch-free selection in sample() can never land on it.
    float lo = 0.0f;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        m_cdf_lo[k] = lo;
        m_prob[k] = m_active[k] ? m_cdf[k] - lo : 0.0f;
        m_inv_prob[k] = m_prob[k] > 0.0f ? 1.0f / m_prob[k] : 0.0f;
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
    // phi = phi_r - phi_i with phi_r = 0 along m_v, so phi_i = -phi. phi through its half angle.
    const SinCos t = sincos_any(theta_i), h = sincos_any(0.5f * phi);
    const float cos_phi = 1.0f - 2.0f * h.sin * h.sin, sin_phi = 2.0f * h.sin * h.cos;
    return t.sin * m_u + t.cos * (cos_phi * m_v - sin_phi * m_w);
}

HairAngles SadeghiHair::angles(const Vec3f& wi) const {
    const float z = glm::dot(wi, m_u), x = glm::dot(wi, m_v), y = glm::dot(wi, m_w);
    const float r = std::sqrt(x * x + y * y);
    return {fast_atan2(z, r), wrap_angle(-fast_atan2(y, x))};
}

SadeghiHair::Local SadeghiHair::local(const Vec3f& wi) const {
    const float z = glm::dot(wi, m_u), x = glm::dot(wi, m_v), y = std::abs(glm::dot(wi, m_w));
    const float r2 = x * x + y * y;
    const float r = std::sqrt(r2), len = std::sqrt(r2 + z * z);
    if (!(r > 0.0f) || !std::isfinite(len)) return {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    // Both angles through their half-angle tangents, whose arguments are sums of non-negative
    // terms (no cancellation) and at most 1, so the polynomial needs no octant folding and the
    // code has no data-dependent branch:
    //   tan(|theta|/2) = |z| / (len + r);
    //   with s = r + |x|, tan(|phi|/2) = y / s for x >= 0 and s / y for x < 0 ((r+x)(r-x) = y^2),
    //   so |phi|/2 is atan(y / s) or its complement, and cos(|phi|/2) = (s or y) / |(s, y)|.
    const float t = polynomial_atan(std::abs(z) / (len + r));
    const float s = r + std::abs(x);
    const float hyp = std::sqrt(s * s + y * y);
    const float a = polynomial_atan(y / s);
    const bool back = x >= 0.0f;  // |phi| <= pi/2
    // Callers pass unit vectors; normalise only what is visibly not (cheap in the common case).
    const float inv_len = std::abs(len - 1.0f) < 1e-5f ? 1.0f : 1.0f / len;
    return {std::clamp(z * inv_len, -1.0f, 1.0f),
            std::min(r * inv_len, 1.0f),
            std::copysign(2.0f * t, z),
            back ? 2.0f * a : k_pi - 2.0f * a,
            back ? k_pi - 2.0f * a : 2.0f * a,
            (back ? s : y) / hyp};
}

SadeghiHair::Local SadeghiHair::local_angles(float theta_i, float phi) const {
    if (!std::isfinite(theta_i) || !std::isfinite(phi)) return {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    const float t = std::clamp(theta_i, -k_pi_over_2, k_pi_over_2);
    const float abs_phi = std::min(std::abs(wrap_angle(phi)), k_pi);
    const SinCos st = sincos_half_pi(t), sp = sincos_half_pi(0.5f * abs_phi);
    return {st.sin, std::max(0.0f, st.cos), t, abs_phi, k_pi - abs_phi, std::max(0.0f, sp.cos)};
}

[[gnu::always_inline]] inline SadeghiHair::Eval SadeghiHair::evaluate(const Local& l) const {
    Eval e;
    e.cos_term = l.cos_theta;
    if (m_active_count == 0 || !(l.cos_theta >= k_hair_min_cos_theta)) return e;
    const float theta_h = 0.5f * (m_theta_r + l.theta_i);
    // cos(theta_d) from the angle itself: the product formula cancels where 1/cos^2 is largest.
    const float cos2_d = sqr(sincos_half_pi(0.5f * (m_theta_r - l.theta_i)).cos);
    const float inv_cos2_d = 1.0f / std::max(cos2_d, k_hair_min_cos2_theta_d);
    // The four lobes' Gaussians in one vector exp (inactive lobes' lanes are computed, unused).
    const float dh2_r = sqr(theta_h - m_alpha[k_r]);
    const float dh2_tt = sqr(theta_h - m_alpha[k_tt]);
    const float dh2_trt = sqr(theta_h - m_alpha[k_trt]);
    const float d2_tt = sqr(l.pi_minus_abs_phi);
    const float d2_g = sqr(l.abs_phi - m_p.phi_g);
    const float x_trt = dh2_trt * m_inv_two_beta2[k_trt];
    alignas(16) float gauss[4];  // R: M; TT: M N; TRT: M; glint: M N
    _mm_store_ps(gauss, exp_neg4(_mm_setr_ps(dh2_r * m_inv_two_beta2[k_r],
                                             dh2_tt * m_inv_two_beta2[k_tt] +
                                                 d2_tt * m_inv_two_gamma_tt2,
                                             x_trt, x_trt + d2_g * m_inv_two_gamma_g2)));
    // Each lobe's pdf is one quotient: its theta and phi densities share a denominator.
    float pdf = 0.0f;
    if (m_active[k_r]) {
        e.lobes[k_r] = m_colour[k_r] * (gauss[0] * l.cos_half_phi * inv_cos2_d);
        pdf += (m_prob[k_r] * m_theta_norm[k_r] * 0.25f * l.cos_half_phi) /
               (dh2_r + m_beta2[k_r]);
    }
    if (m_active[k_tt]) {
        e.lobes[k_tt] = m_colour[k_tt] * (gauss[1] * inv_cos2_d);
        pdf += (m_prob[k_tt] * m_theta_norm[k_tt] * m_tt_norm) /
               ((dh2_tt + m_beta2[k_tt]) * (d2_tt + m_gamma_tt2));
    }
    if (m_active[k_trt]) {
        e.lobes[k_trt] = m_colour[k_trt] * (gauss[2] * l.cos_half_phi * inv_cos2_d);
        const float p_theta_num = m_theta_norm[k_trt];
        const float trt_phi = m_prob[k_trt] * 0.25f * l.cos_half_phi;
        if (m_active[k_g]) {
            e.lobes[k_g] = m_colour[k_g] * (gauss[3] * inv_cos2_d);
            const float e_g = d2_g + m_gamma_g2;
            // The glint pdf is 0 beyond its sampled range |phi| <= pi/2.
            const float g_phi = l.abs_phi <= k_hair_glint_phi_max ? m_prob[k_g] * m_g_norm : 0.0f;
            pdf += p_theta_num * (trt_phi * e_g + g_phi) / ((dh2_trt + m_beta2[k_trt]) * e_g);
        } else {
            pdf += p_theta_num * trt_phi / (dh2_trt + m_beta2[k_trt]);
        }
    }
    e.f = e.lobes[0] + e.lobes[1] + e.lobes[2] + e.lobes[3];
    e.pdf = pdf / l.cos_theta;
    return e;
}

SadeghiHair::Eval SadeghiHair::eval(const Vec3f& wi) const { return evaluate(local(wi)); }

void SadeghiHair::eval_n(std::span<const Vec3f> wi, std::span<Eval> out) const {
    const size_t n = std::min(wi.size(), out.size()), full = n & ~size_t{3};
    for (size_t first = 0; first < full; first += 4) eval4(&wi[first], &out[first]);
    for (size_t k = full; k < n; ++k) out[k] = eval(wi[k]);
}

// local() and evaluate() of four directions, one per lane: the scalar code's operations in its
// order (see lanes), every branch on a direction a select.
void SadeghiHair::eval4(const Vec3f* wi, Eval* out) const {
    using namespace lanes;
    const F4 dx = _mm_setr_ps(wi[0].x, wi[1].x, wi[2].x, wi[3].x);
    const F4 dy = _mm_setr_ps(wi[0].y, wi[1].y, wi[2].y, wi[3].y);
    const F4 dz = _mm_setr_ps(wi[0].z, wi[1].z, wi[2].z, wi[3].z);
    auto dot = [&](const Vec3f& a) { return (dx * set(a.x) + dy * set(a.y)) + dz * set(a.z); };
    // local()
    const F4 z = dot(m_u), x = dot(m_v), y = abs(dot(m_w));
    const F4 r2 = x * x + y * y;
    const F4 r = _mm_sqrt_ps(r2), len = _mm_sqrt_ps(r2 + z * z);
    const F4 usable = _mm_and_ps(_mm_cmpgt_ps(r, _mm_setzero_ps()),
                                 _mm_cmplt_ps(len, set(std::numeric_limits<float>::infinity())));
    const F4 t = polynomial_atan(abs(z) / (len + r));
    const F4 s = r + abs(x);
    const F4 hyp = _mm_sqrt_ps(s * s + y * y);
    const F4 a2 = set(2.0f) * polynomial_atan(y / s);
    const F4 back = _mm_cmpge_ps(x, _mm_setzero_ps());
    const F4 inv_len = sel(_mm_cmplt_ps(abs(len - set(1.0f)), set(1e-5f)), set(1.0f),
                           set(1.0f) / len);
    const F4 cos_theta = _mm_and_ps(usable, min(r * inv_len, set(1.0f)));
    const F4 theta_i = copysign(set(2.0f) * t, z);
    const F4 abs_phi = sel(back, a2, set(k_pi) - a2);
    const F4 pi_minus_abs_phi = sel(back, set(k_pi) - a2, a2);
    const F4 cos_half_phi = sel(back, s, y) / hyp;
    // evaluate()
    const F4 valid = _mm_and_ps(_mm_cmpge_ps(cos_theta, set(k_hair_min_cos_theta)),
                                m_active_count != 0 ? _mm_castsi128_ps(_mm_set1_epi32(-1))
                                                    : _mm_setzero_ps());
    const F4 theta_h = set(0.5f) * (set(m_theta_r) + theta_i);
    const F4 cos_d = cos_half_pi(set(0.5f) * (set(m_theta_r) - theta_i));
    const F4 inv_cos2_d = set(1.0f) / max(cos_d * cos_d, set(k_hair_min_cos2_theta_d));
    auto dh2 = [&](int k) {
        const F4 d = theta_h - set(m_alpha[k]);
        return d * d;
    };
    F4 weight[k_hair_lobe_count] = {};
    F4 pdf = _mm_setzero_ps();
    if (m_active[k_r]) {
        const F4 d2 = dh2(k_r);
        weight[k_r] = (exp_neg4(d2 * set(m_inv_two_beta2[k_r])) * cos_half_phi) * inv_cos2_d;
        pdf = pdf + (set(m_prob[k_r] * m_theta_norm[k_r] * 0.25f) * cos_half_phi) /
                        (d2 + set(m_beta2[k_r]));
    }
    if (m_active[k_tt]) {
        const F4 d2 = dh2(k_tt), p2 = pi_minus_abs_phi * pi_minus_abs_phi;
        weight[k_tt] = exp_neg4(d2 * set(m_inv_two_beta2[k_tt]) + p2 * set(m_inv_two_gamma_tt2)) *
                       inv_cos2_d;
        pdf = pdf + set(m_prob[k_tt] * m_theta_norm[k_tt] * m_tt_norm) /
                        ((d2 + set(m_beta2[k_tt])) * (p2 + set(m_gamma_tt2)));
    }
    if (m_active[k_trt]) {
        const F4 d2 = dh2(k_trt), x_trt = d2 * set(m_inv_two_beta2[k_trt]);
        weight[k_trt] = (exp_neg4(x_trt) * cos_half_phi) * inv_cos2_d;
        const F4 p_theta_num = set(m_theta_norm[k_trt]);
        const F4 trt_phi = set(m_prob[k_trt] * 0.25f) * cos_half_phi;
        if (m_active[k_g]) {
            const F4 g = abs_phi - set(m_p.phi_g), g2 = g * g;
            weight[k_g] = exp_neg4(x_trt + g2 * set(m_inv_two_gamma_g2)) * inv_cos2_d;
            const F4 e_g = g2 + set(m_gamma_g2);
            const F4 g_phi = _mm_and_ps(_mm_cmple_ps(abs_phi, set(k_hair_glint_phi_max)),
                                        set(m_prob[k_g] * m_g_norm));
            pdf = pdf +
                  (p_theta_num * (trt_phi * e_g + g_phi)) / ((d2 + set(m_beta2[k_trt])) * e_g);
        } else {
            pdf = pdf + (p_theta_num * trt_phi) / (d2 + set(m_beta2[k_trt]));
        }
    }
    pdf = pdf / cos_theta;
    // Back to one Eval per direction; an invalid lane is eval()'s early return.
    alignas(16) float w[k_hair_lobe_count][4], p[4], c[4];
    for (int k = 0; k < k_hair_lobe_count; ++k) _mm_store_ps(w[k], weight[k]);
    _mm_store_ps(p, pdf);
    _mm_store_ps(c, cos_theta);
    const int valid_bits = _mm_movemask_ps(valid);
    for (int j = 0; j < 4; ++j) {
        Eval& e = out[j];
        e = Eval{};
        e.cos_term = c[j];
        if (!((valid_bits >> j) & 1)) continue;
        for (int k = 0; k < k_hair_lobe_count; ++k)
            if (m_active[k]) e.lobes[k] = m_colour[k] * w[k][j];
        e.f = e.lobes[0] + e.lobes[1] + e.lobes[2] + e.lobes[3];
        e.pdf = p[j];
    }
}

SadeghiHair::Eval SadeghiHair::eval_angles(float theta_i, float phi) const {
    return evaluate(local_angles(theta_i, phi));
}

float SadeghiHair::pdf(const Vec3f& wi) const { return evaluate(local(wi)).pdf; }

float SadeghiHair::lobe_pdf(HairLobe lobe, const Vec3f& wi) const {
    const int k = static_cast<int>(lobe);
    const Local l = local(wi);
    if (!m_active[k] || !(l.cos_theta >= k_hair_min_cos_theta)) return 0.0f;
    const float theta_h = 0.5f * (m_theta_r + l.theta_i);
    const float p_theta = m_theta_norm[k] / (sqr(theta_h - m_alpha[k]) + m_beta2[k]);
    float p_phi = 0.0f;
    if (k == k_r || k == k_trt) {
        p_phi = 0.25f * l.cos_half_phi;
    } else if (k == k_tt) {
        p_phi = m_tt_norm / (sqr(l.pi_minus_abs_phi) + m_gamma_tt2);
    } else if (l.abs_phi <= k_hair_glint_phi_max) {
        p_phi = m_g_norm / (sqr(l.abs_phi - m_p.phi_g) + m_gamma_g2);
    }
    return p_theta * p_phi / l.cos_theta;
}

BsdfSample SadeghiHair::sample(Vec2f u) const {
    BsdfSample s;
    if (m_active_count == 0) return s;
    // NaN or out-of-range numbers are caller errors; keep them in [0, 1) rather than crash.
    const float ux = std::isfinite(u.x) ? std::clamp(u.x, 0.0f, k_one_minus_epsilon) : 0.0f;
    const float uy = std::isfinite(u.y) ? std::clamp(u.y, 0.0f, k_one_minus_epsilon) : 0.0f;

    // Lobe selection by u.x (inactive lobes have empty CDF intervals), then u.x remapped to
    // [0, 1) as the longitudinal number.
    const int k = int(ux >= m_cdf[0]) + int(ux >= m_cdf[1]) + int(ux >= m_cdf[2]);
    const float xi = std::min((ux - m_cdf_lo[k]) * m_inv_prob[k], k_one_minus_epsilon);

    // Longitudinal: truncated Cauchy in theta_h. The clamp only catches rounding at the ends.
    Local l;
    const float theta_h = m_alpha[k] + m_beta[k] * m_theta_h[k].sample(xi);
    l.theta_i = std::clamp(2.0f * theta_h - m_theta_r, -k_pi_over_2, k_pi_over_2);
    const SinCos st = sincos_half_pi(l.theta_i);
    l.sin_theta = st.sin;
    l.cos_theta = std::max(st.cos, 0.0f);

    // Azimuth by u.y. Each branch produces |phi|, pi - |phi| and cos(phi/2) directly (what
    // evaluate() needs) and (cos phi, sin phi) for the direction, from one half-angle sine/cosine.
    float cos_phi, sin_phi;
    if (k == k_r || k == k_trt) {
        // phi = 2 asin(2 u.y - 1): sin(phi/2) = 2 u.y - 1.
        const float sh = 2.0f * uy - 1.0f;
        const float ch = std::sqrt((1.0f - sh) * (1.0f + sh));
        const QuadrantAngle half = quadrant_atan2(std::abs(sh), ch);
        l.abs_phi = 2.0f * half.angle;
        l.pi_minus_abs_phi = 2.0f * half.complement;
        l.cos_half_phi = ch;
        cos_phi = 1.0f - 2.0f * sh * sh;
        sin_phi = 2.0f * sh * ch;
    } else if (k == k_tt) {
        // phi = pi + gamma_TT x: relative azimuth -(pi - d) for d >= 0, pi - |d| for d < 0.
        const float d = m_p.gamma_tt * m_tt_phi.sample(uy);
        const float ad = std::min(std::abs(d), k_pi);
        const SinCos h = sincos_half_pi(0.5f * ad);  // cos(|phi|/2) = sin(|d|/2)
        l.pi_minus_abs_phi = ad;
        l.abs_phi = k_pi - ad;
        l.cos_half_phi = h.sin;
        cos_phi = 2.0f * h.sin * h.sin - 1.0f;
        sin_phi = std::copysign(2.0f * h.sin * h.cos, -d);
    } else {
        // The sign from the half of u.y, which is then remapped to [0, 1).
        const bool positive = uy < 0.5f;
        const float v = positive ? 2.0f * uy : 2.0f * uy - 1.0f;
        l.abs_phi = std::clamp(m_p.phi_g + m_p.gamma_g * m_g_phi.sample(v), 0.0f,
                               k_hair_glint_phi_max);
        const SinCos h = sincos_half_pi(0.5f * l.abs_phi);
        l.pi_minus_abs_phi = k_pi - l.abs_phi;
        l.cos_half_phi = h.cos;
        cos_phi = 1.0f - 2.0f * h.sin * h.sin;
        sin_phi = positive ? 2.0f * h.sin * h.cos : -2.0f * h.sin * h.cos;
    }

    // phi = phi_r - phi_i with phi_r = 0 along m_v, so phi_i = -phi.
    s.wi = l.sin_theta * m_u + l.cos_theta * (cos_phi * m_v - sin_phi * m_w);
    // f and the mixture pdf from the sampled angles themselves, through the code of eval().
    const Eval e = evaluate(l);
    s.lobe = k;
    if (!(e.pdf > 0.0f)) return s;  // e.g. theta_i on the tangent: an invalid sample
    s.f = e.f;
    s.cos_term = e.cos_term;
    s.pdf = e.pdf;
    return s;
}

}  // namespace tress
