// ISHair's efficiency per shading point, by quadrature (no sampling noise): for the accuracy
// scenes' hair under a constant white environment without shadows, the variance of one sample of
// each estimator of I = integral of luminance(f) cos over the sphere, V = integral g^2 / q - I^2
// with g = luminance(f) cos and q the sampling density: uniform (1 / 4 pi), ISHair's mixture as
// shipped (lobes chosen by energy, Ou et al. 2012 sec. 4.4: the integrals of the unnormalised
// lobes, without cos(theta_i), the 1 / cos^2(theta_d) factor or the truncation), and the same
// lobe densities chosen by each lobe's albedo a_k = integral of luminance(f_k) cos, the ideal
// mixture weights. It settles how much the energy-based lobe selection costs (issue #6 (b)); the
// paper's N-against-4N claim in images is studied in lighting_variance_test.cpp.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <array>
#include <cmath>

#include "shading/hair_params.h"
#include "shading/hair_sadeghi.h"

namespace tress::test {
namespace {

struct Efficiency {
    double integral = 0.0;
    double v_uniform = 0.0, v_energy = 0.0, v_albedo = 0.0;
    std::array<double, k_hair_lobe_count> energy_p{}, albedo_p{};
};

Efficiency efficiency(const HairParams& params, float theta_r) {
    const SadeghiHair h = SadeghiHair::from_theta_r(params, theta_r);
    constexpr int nt = 400, np = 800;  // 16 rows per beta_R = 7.5 degrees
    constexpr double pi = 3.14159265358979323846;
    const double dt = pi / nt, dp = 2.0 * pi / np;
    // Pass 1: I and the lobe albedos; pass 2 needs the albedo mixture.
    Efficiency e;
    std::array<double, k_hair_lobe_count> albedo{};
    double m_uniform = 0.0, m_energy = 0.0, m_albedo = 0.0;
    for (int pass = 0; pass < 2; ++pass) {
        double total = 0.0;
        for (double a : albedo) total += a;
        for (int i = 0; i < nt; ++i) {
            const double theta = -0.5 * pi + (i + 0.5) * dt, ct = std::cos(theta);
            for (int j = 0; j < np; ++j) {
                const double phi = (j + 0.5) * dp;
                const Vec3f wi(float(ct * std::cos(phi)), float(ct * std::sin(phi)),
                               float(std::sin(theta)));
                const SadeghiHair::Eval ev = h.eval(wi);
                const double dw = ct * dt * dp, g = luminance(ev.f) * ev.cos_term;
                if (pass == 0) {
                    e.integral += g * dw;
                    for (int k = 0; k < k_hair_lobe_count; ++k)
                        albedo[k] += luminance(ev.lobes[k]) * ev.cos_term * dw;
                    m_uniform += g * g * (4.0 * pi) * dw;
                    if (g > 0.0) m_energy += g * g / ev.pdf * dw;
                } else if (g > 0.0) {
                    double q = 0.0;
                    for (int k = 0; k < k_hair_lobe_count; ++k)
                        if (albedo[k] > 0.0)
                            q += albedo[k] / total * h.lobe_pdf(static_cast<HairLobe>(k), wi);
                    m_albedo += g * g / q * dw;
                }
            }
        }
    }
    double total = 0.0;
    for (double a : albedo) total += a;
    for (int k = 0; k < k_hair_lobe_count; ++k) {
        e.albedo_p[k] = albedo[k] / total;
        e.energy_p[k] = h.lobe_probability(static_cast<HairLobe>(k));
    }
    const double i2 = e.integral * e.integral;
    e.v_uniform = m_uniform - i2, e.v_energy = m_energy - i2, e.v_albedo = m_albedo - i2;
    return e;
}

TEST(IsHairEfficiency, BeatsUniformFourfoldPerPointAndLobeSelectionByEnergyCostsUnder2x) {
    // The accuracy scenes' hair (scenes/accuracy/*.rib) with the groom's mean root colour as the
    // TT and TRT tint (shading/integrator.cpp multiplies them by Cs).
    HairArtistParams artist;
    artist.color_r = Color3f(0.9f, 0.8f, 0.7f);
    artist.color_tt = Color3f(0.8f, 0.5f, 0.3f) * Color3f(0.35f, 0.22f, 0.12f);
    artist.color_trt = Color3f(0.7f, 0.4f, 0.2f) * Color3f(0.35f, 0.22f, 0.12f);
    artist.glint = 1.5f;
    const HairParams params = resolve(artist);
    for (const float theta_r : {-1.2f, -0.6f, 0.0f, 0.3f, 0.6f, 1.2f}) {
        const Efficiency e = efficiency(params, theta_r);
        fmt::print("theta_r {:+.1f}: I {:.4f}; V uniform / V ISHair {:.2f}, with albedo lobe "
                   "selection {:.2f}; P energy [{:.3f} {:.3f} {:.3f} {:.3f}], albedo [{:.3f} "
                   "{:.3f} {:.3f} {:.3f}]\n",
                   theta_r, e.integral, e.v_uniform / e.v_energy, e.v_uniform / e.v_albedo,
                   e.energy_p[0], e.energy_p[1], e.energy_p[2], e.energy_p[3], e.albedo_p[0],
                   e.albedo_p[1], e.albedo_p[2], e.albedo_p[3]);
        EXPECT_GT(e.integral, 0.0);
        // Per point, without shadows, ISHair is worth more than 4x the uniform samples.
        EXPECT_GT(e.v_uniform, 4.0 * e.v_energy) << "theta_r " << theta_r;
        // The albedo weights are the better mixture where it matters: measured 1.0-1.6x less
        // variance, the most at grazing theta_r, where cos(theta_i) and 1 / cos^2(theta_d),
        // which the energies leave out, shift weight between R and TRT (at theta_r 0.3-0.6 the
        // two agree to 0.2%: albedo weights are optimal only for exact lobe densities). The
        // energy-based selection must stay within 2x of them.
        EXPECT_LT(e.v_energy, 2.0 * e.v_albedo) << "theta_r " << theta_r;
    }
}

}  // namespace
}  // namespace tress::test
