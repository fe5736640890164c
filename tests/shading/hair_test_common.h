// Helpers shared by the hair tests: parameter configurations, the slow-test switch, and an adaptive
// nested Gauss-Legendre quadrature in (theta_i, phi) with break points at the lobe peaks, accurate
// for lobes far narrower than any fixed grid would resolve.
#pragma once

#include "shading/hair_sadeghi.h"
#include "support/sphere_quadrature.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace tress::test {

/// TRESS_SLOW_TESTS=1 turns on the full grids (chi-square over every configuration, 1e8 stress).
inline bool slow_tests_enabled() {
    const char* v = std::getenv("TRESS_SLOW_TESTS");
    return v && std::string(v) == "1";
}

struct HairConfig {
    std::string name;
    HairArtistParams artist;
    float theta_r_deg = 0.0f;
};

inline std::string describe(const HairConfig& c) {
    const HairArtistParams& a = c.artist;
    return fmt::format("{} [theta_r {} deg, alphaR {} betaR {} gammaTT {} gammaG {} phiG {} glint {} "
                       "I_R {} I_TT {} I_TRT {}]",
                       c.name, c.theta_r_deg, a.alpha_r_deg, a.beta_r_deg, a.gamma_tt_deg,
                       a.gamma_g_deg, a.phi_g_deg, a.glint, a.color_r.x, a.color_tt.x,
                       a.color_trt.x);
}

/// The grid of the pdf-normalisation test: theta_r x (widths, glint placement, lobes off).
inline std::vector<HairConfig> hair_config_grid() {
    std::vector<HairConfig> out;
    const float thetas[] = {-89.0f, -60.0f, -30.0f, 0.0f, 30.0f, 60.0f, 89.0f};
    struct Shape {
        const char* name;
        float beta_r, gamma_tt, gamma_g, phi_g;
        int off;  // lobe switched off: -1 none, 0 R, 1 TT, 2 TRT (and glint), 3 glint
    };
    const Shape shapes[] = {
        {"default", 7.5f, 15.0f, 15.0f, 37.5f, -1}, {"narrow", 1.0f, 2.0f, 2.0f, 30.0f, -1},
        {"wide", 15.0f, 60.0f, 40.0f, 45.0f, -1},   {"mixed", 3.0f, 40.0f, 3.0f, 45.0f, -1},
        {"no R", 5.0f, 10.0f, 10.0f, 30.0f, 0},     {"no TT", 10.0f, 25.0f, 5.0f, 45.0f, 1},
        {"no TRT", 2.0f, 5.0f, 20.0f, 30.0f, 2},    {"no glint", 12.0f, 3.0f, 25.0f, 45.0f, 3},
    };
    for (const Shape& s : shapes) {
        for (float t : thetas) {
            HairConfig c;
            c.name = s.name;
            c.theta_r_deg = t;
            c.artist.beta_r_deg = s.beta_r;
            c.artist.gamma_tt_deg = s.gamma_tt;
            c.artist.gamma_g_deg = s.gamma_g;
            c.artist.phi_g_deg = s.phi_g;
            c.artist.glint = 2.0f;
            c.artist.color_r = Color3f(0.9f, 0.8f, 0.7f);
            c.artist.color_tt = Color3f(0.8f, 0.5f, 0.3f);
            c.artist.color_trt = Color3f(0.6f, 0.4f, 0.2f);
            if (s.off == 0) c.artist.color_r = Color3f(0.0f);
            if (s.off == 1) c.artist.color_tt = Color3f(0.0f);
            if (s.off == 2) c.artist.color_trt = Color3f(0.0f);
            if (s.off == 3) c.artist.glint = 0.0f;
            out.push_back(c);
        }
    }
    return out;
}

inline SadeghiHair make_hair(const HairConfig& c) {
    return SadeghiHair::from_theta_r(resolve(c.artist), radians(c.theta_r_deg));
}

/// Gauss-Legendre (8 points) of a vector-valued f over [lo, hi].
template <size_t N, typename F>
std::array<double, N> gauss8(const F& f, double lo, double hi) {
    const GaussLegendre& gl = gauss_legendre(8);
    std::array<double, N> sum{};
    const double h = 0.5 * (hi - lo), m = 0.5 * (hi + lo);
    for (size_t i = 0; i < gl.nodes.size(); ++i) {
        const std::array<double, N> v = f(m + h * gl.nodes[i]);
        for (size_t k = 0; k < N; ++k) sum[k] += gl.weights[i] * v[k] * h;
    }
    return sum;
}

template <size_t N, typename F>
std::array<double, N> adaptive_refine(const F& f, double lo, double hi,
                                      const std::array<double, N>& whole, double tol, int depth) {
    const double mid = 0.5 * (lo + hi);
    const std::array<double, N> left = gauss8<N>(f, lo, mid), right = gauss8<N>(f, mid, hi);
    std::array<double, N> sum{};
    // Converged when every component agrees to tol absolute or 1e-6 relative (the float
    // integrand's own noise is ~1e-7 relative, so a purely absolute test could never stop).
    bool converged = true;
    for (size_t k = 0; k < N; ++k) {
        sum[k] = left[k] + right[k];
        if (std::abs(sum[k] - whole[k]) > std::max(tol, 1e-6 * std::abs(sum[k]))) converged = false;
    }
    if (depth <= 0 || converged) return sum;
    const std::array<double, N> l = adaptive_refine<N>(f, lo, mid, left, tol, depth - 1);
    const std::array<double, N> r = adaptive_refine<N>(f, mid, hi, right, tol, depth - 1);
    for (size_t k = 0; k < N; ++k) sum[k] = l[k] + r[k];
    return sum;
}

/// Adaptive Gauss-Legendre (8 points, bisection until halves agree to tol) of f over [a, b].
template <size_t N, typename F>
std::array<double, N> adaptive_integrate(const F& f, double a, double b, double tol, int depth) {
    return adaptive_refine<N>(f, a, b, gauss8<N>(f, a, b), tol, depth);
}

/// Adaptive integral over the sphere of f(wi) dw in the hair frame of `hair`: theta_i outer (break
/// points at every lobe's longitudinal peak), phi inner (break points at 0, +-phi_g, +-pi/2, +-pi).
template <size_t N, typename F>
std::array<double, N> integrate_hair_sphere(const SadeghiHair& hair, const HairParams& p,
                                            const F& f, double tol = 1e-8) {
    const double half_pi = 0.5 * 3.14159265358979323846, pi = 2.0 * half_pi;
    std::vector<double> theta_breaks = {-half_pi, half_pi};
    for (float alpha : {p.alpha_r, p.alpha_tt, p.alpha_trt}) {
        const double peak = 2.0 * alpha - hair.theta_r();
        if (std::abs(peak) < half_pi) theta_breaks.push_back(peak);
    }
    std::sort(theta_breaks.begin(), theta_breaks.end());
    std::vector<double> phi_breaks = {-pi, -half_pi, -p.phi_g, 0.0, p.phi_g, half_pi, pi};
    std::sort(phi_breaks.begin(), phi_breaks.end());
    phi_breaks.erase(std::unique(phi_breaks.begin(), phi_breaks.end()), phi_breaks.end());
    auto row = [&](double theta) {
        const double c = std::cos(theta);
        auto g = [&](double phi) {
            std::array<double, N> v = f(hair.direction(static_cast<float>(theta),
                                                       static_cast<float>(phi)));
            for (double& x : v) x *= c;
            return v;
        };
        std::array<double, N> sum{};
        for (size_t i = 0; i + 1 < phi_breaks.size(); ++i) {
            const std::array<double, N> part =
                adaptive_integrate<N>(g, phi_breaks[i], phi_breaks[i + 1], tol, 20);
            for (size_t k = 0; k < N; ++k) sum[k] += part[k];
        }
        return sum;
    };
    std::array<double, N> total{};
    for (size_t i = 0; i + 1 < theta_breaks.size(); ++i) {
        if (theta_breaks[i + 1] <= theta_breaks[i]) continue;
        const std::array<double, N> part =
            adaptive_integrate<N>(row, theta_breaks[i], theta_breaks[i + 1], tol, 20);
        for (size_t k = 0; k < N; ++k) total[k] += part[k];
    }
    return total;
}

}  // namespace tress::test
