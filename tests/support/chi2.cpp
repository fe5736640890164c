// The chi-square harness of chi2.h: histogram, adaptive expected counts, pooling, p-value.
#include "support/chi2.h"

#include "reyes/util/hash.h"
#include "support/sphere_quadrature.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <unistd.h>
#include <vector>

namespace tress::test {

namespace {

constexpr double k_pi = 3.14159265358979323846;
constexpr double k_min_expected = 5.0;
constexpr double k_max_integral = 1.0 + 1e-3;

Vec3f direction(double z, double phi) {
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
            static_cast<float>(z)};
}

/// Tensor Gauss-Legendre of pdf over the cell z in [z0, z1], phi in [p0, p1] (dw = dz dphi). The
/// z integral is taken in the polar angle t (z = cos t, dz = sin t dt), which removes the
/// integrable 1/sqrt(1 - z^2) singularity that densities such as hair's (1 / cos theta) have at
/// the poles. Flags negative or non-finite values.
double integrate_cell(const std::function<double(const Vec3f&)>& pdf, const GaussLegendre& gl,
                      double z0, double z1, double p0, double p1, bool& finite) {
    const double t0 = std::acos(std::clamp(z1, -1.0, 1.0)), t1 = std::acos(std::clamp(z0, -1.0, 1.0));
    const double ht = 0.5 * (t1 - t0), mt = 0.5 * (t0 + t1);
    const double hp = 0.5 * (p1 - p0), mp = 0.5 * (p0 + p1);
    double sum = 0.0;
    for (size_t i = 0; i < gl.nodes.size(); ++i) {
        const double t = mt + ht * gl.nodes[i];
        const double z = std::cos(t), sin_t = std::sin(t);
        double row = 0.0;
        for (size_t j = 0; j < gl.nodes.size(); ++j) {
            const double v = pdf(direction(z, mp + hp * gl.nodes[j]));
            if (!std::isfinite(v) || v < 0.0) finite = false;
            row += gl.weights[j] * v;
        }
        sum += gl.weights[i] * row * sin_t;
    }
    return sum * ht * hp;
}

double integrate_adaptive(const std::function<double(const Vec3f&)>& pdf, const GaussLegendre& gl,
                          double z0, double z1, double p0, double p1, double coarse, int depth,
                          bool& finite) {
    const double zm = 0.5 * (z0 + z1), pm = 0.5 * (p0 + p1);
    const double q[4] = {integrate_cell(pdf, gl, z0, zm, p0, pm, finite),
                         integrate_cell(pdf, gl, zm, z1, p0, pm, finite),
                         integrate_cell(pdf, gl, z0, zm, pm, p1, finite),
                         integrate_cell(pdf, gl, zm, z1, pm, p1, finite)};
    const double fine = q[0] + q[1] + q[2] + q[3];
    if (depth <= 0 || !finite || std::abs(fine - coarse) <= 1e-5 * std::abs(fine) + 1e-12)
        return fine;
    return integrate_adaptive(pdf, gl, z0, zm, p0, pm, q[0], depth - 1, finite) +
           integrate_adaptive(pdf, gl, zm, z1, p0, pm, q[1], depth - 1, finite) +
           integrate_adaptive(pdf, gl, z0, zm, pm, p1, q[2], depth - 1, finite) +
           integrate_adaptive(pdf, gl, zm, z1, pm, p1, q[3], depth - 1, finite);
}

double log_gamma(double a) { return std::lgamma(a); }

/// The table of observed and expected counts, for plotting after a failure.
std::string write_tables(const Chi2Options& o, const std::vector<double>& observed,
                         const std::vector<double>& expected, double invalid_obs,
                         double invalid_exp) {
    static std::atomic<int> counter{0};
    const std::string path =
        fmt::format("/tmp/tress_chi2_{}_{}_{}.txt", static_cast<long>(getpid()), o.seed, counter++);
    std::FILE* file = std::fopen(path.c_str(), "w");
    if (!file) return "(could not write " + path + ")";
    std::fprintf(file, "# chi2_sphere: %d cos bins x %d phi bins, %lld samples\n", o.cos_bins,
                 o.phi_bins, static_cast<long long>(o.samples));
    std::fprintf(file, "# invalid samples: observed %.0f expected %.3f\n", invalid_obs,
                 invalid_exp);
    std::fprintf(file, "# cos_bin phi_bin z_lo z_hi phi_lo phi_hi observed expected\n");
    for (int i = 0; i < o.cos_bins; ++i) {
        for (int j = 0; j < o.phi_bins; ++j) {
            const size_t c = static_cast<size_t>(i) * o.phi_bins + j;
            std::fprintf(file, "%d %d %.6f %.6f %.6f %.6f %.0f %.6f\n", i, j,
                         -1.0 + 2.0 * i / o.cos_bins, -1.0 + 2.0 * (i + 1) / o.cos_bins,
                         -k_pi + 2.0 * k_pi * j / o.phi_bins,
                         -k_pi + 2.0 * k_pi * (j + 1) / o.phi_bins, observed[c], expected[c]);
        }
    }
    std::fclose(file);
    return path;
}

}  // namespace

double incomplete_gamma_q(double a, double x) {
    if (!(a > 0.0) || !(x >= 0.0)) return std::nan("");
    if (x == 0.0) return 1.0;
    const double log_prefix = -x + a * std::log(x) - log_gamma(a);
    if (x < a + 1.0) {
        // Series for P(a, x).
        double term = 1.0 / a, sum = term;
        for (int n = 1; n < 100000; ++n) {
            term *= x / (a + n);
            sum += term;
            if (std::abs(term) < std::abs(sum) * 1e-16) break;
        }
        return std::max(0.0, 1.0 - sum * std::exp(log_prefix));
    }
    // Continued fraction for Q(a, x), modified Lentz.
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int n = 1; n < 100000; ++n) {
        const double an = -n * (n - a);
        b += 2.0;
        d = an * d + b;
        if (std::abs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1.0 / d;
        const double delta = d * c;
        h *= delta;
        if (std::abs(delta - 1.0) < 1e-16) break;
    }
    return std::exp(log_prefix) * h;
}

Chi2Result chi2_sphere(const std::function<std::optional<Vec3f>(Vec2f)>& sample,
                       const std::function<double(const Vec3f&)>& pdf, const Chi2Options& options) {
    Chi2Result result{false, 0.0, 0.0, 0, ""};
    const int nc = options.cos_bins, np = options.phi_bins;
    const size_t cells = static_cast<size_t>(nc) * np;
    const double n = static_cast<double>(options.samples);
    if (nc < 1 || np < 1 || options.samples < 1) {
        result.message = "invalid Chi2Options (bins and samples must be positive)";
        return result;
    }

    // Histogram of the samples.
    std::vector<double> observed(cells, 0.0);
    double invalid = 0.0, zero_pdf_samples = 0.0;
    Pcg32 rng(options.seed, 0x9e3779b97f4a7c15ull ^ options.seed);
    for (int64_t s = 0; s < options.samples; ++s) {
        const Vec2f u(rng.next_float(), rng.next_float());
        const std::optional<Vec3f> w = sample(u);
        if (!w) {
            invalid += 1.0;
            continue;
        }
        const float len = glm::length(*w);
        if (!is_finite(*w) || std::abs(len - 1.0f) > 1e-3f) {
            result.message = fmt::format("sample {} for u = ({}, {}) is not a unit direction: "
                                         "({}, {}, {})",
                                         s, u.x, u.y, w->x, w->y, w->z);
            return result;
        }
        const double p = pdf(*w);
        if (!std::isfinite(p) || p < 0.0) {
            result.message = fmt::format("pdf = {} at sample {} ({}, {}, {})", p, s, w->x, w->y,
                                         w->z);
            return result;
        }
        if (p == 0.0) zero_pdf_samples += 1.0;
        const double z = std::clamp(static_cast<double>(w->z), -1.0, 1.0);
        const double phi = std::atan2(static_cast<double>(w->y), static_cast<double>(w->x));
        const int i = std::clamp(static_cast<int>((z + 1.0) * 0.5 * nc), 0, nc - 1);
        const int j = std::clamp(static_cast<int>((phi + k_pi) / (2.0 * k_pi) * np), 0, np - 1);
        observed[static_cast<size_t>(i) * np + j] += 1.0;
    }

    // Expected counts.
    std::vector<double> expected(cells, 0.0);
    const GaussLegendre& gl = gauss_legendre(std::max(1, options.integration_subdivisions));
    double integral = 0.0;
    bool finite = true;
    for (int i = 0; i < nc; ++i) {
        const double z0 = -1.0 + 2.0 * i / nc, z1 = -1.0 + 2.0 * (i + 1) / nc;
        for (int j = 0; j < np; ++j) {
            const double p0 = -k_pi + 2.0 * k_pi * j / np, p1 = -k_pi + 2.0 * k_pi * (j + 1) / np;
            const double coarse = integrate_cell(pdf, gl, z0, z1, p0, p1, finite);
            const double mass = integrate_adaptive(pdf, gl, z0, z1, p0, p1, coarse, 5, finite);
            expected[static_cast<size_t>(i) * np + j] = mass * n;
            integral += mass;
        }
    }
    const double invalid_expected = std::max(0.0, 1.0 - integral) * n;
    auto fail = [&](std::string why) {
        result.passed = false;
        result.message = why + "; tables in " +
                         write_tables(options, observed, expected, invalid, invalid_expected);
        return result;
    };
    if (!finite) return fail("pdf is negative or not finite at some quadrature point");
    if (integral > k_max_integral)
        return fail(fmt::format("pdf integrates to {:.6f} > {}", integral, k_max_integral));

    // Zero-expected cells, then pooling of small cells in order of increasing expectation.
    std::vector<std::pair<double, double>> pairs;  // (expected, observed)
    pairs.reserve(cells + 1);
    double in_zero_cells = zero_pdf_samples;
    for (size_t c = 0; c < cells; ++c) {
        if (expected[c] == 0.0)
            in_zero_cells += observed[c];
        else
            pairs.emplace_back(expected[c], observed[c]);
    }
    // Invalid samples form a cell of their own even when the pdf mass leaves ~nothing for them:
    // a true missing mass below the quadrature's resolution (say 1e-6) must not fail outright, and
    // pooling it with the smallest cells still rejects any real excess.
    pairs.emplace_back(invalid_expected, invalid);
    if (in_zero_cells > options.zero_cell_tolerance * n)
        return fail(fmt::format("{} samples fell where the pdf is zero ({} of them returned "
                                "with pdf 0); tolerance {}",
                                in_zero_cells, zero_pdf_samples,
                                options.zero_cell_tolerance * n));
    std::sort(pairs.begin(), pairs.end());
    std::vector<std::pair<double, double>> terms;
    double pool_e = 0.0, pool_o = 0.0;
    for (const auto& [e, o] : pairs) {
        pool_e += e;
        pool_o += o;
        if (pool_e >= k_min_expected) {
            terms.emplace_back(pool_e, pool_o);
            pool_e = pool_o = 0.0;
        }
    }
    if (pool_e > 0.0) {
        if (terms.empty()) {
            terms.emplace_back(pool_e, pool_o);
        } else {
            terms.back().first += pool_e;
            terms.back().second += pool_o;
        }
    }
    double statistic = 0.0;
    for (const auto& [e, o] : terms) statistic += sqr(o - e) / e;
    result.statistic = statistic;
    result.dof = static_cast<int>(terms.size()) - 1;
    if (result.dof < 1) return fail("fewer than two cells after pooling (dof < 1)");
    result.p_value = incomplete_gamma_q(0.5 * result.dof, 0.5 * statistic);
    const double alpha =
        1.0 - std::pow(1.0 - options.significance, 1.0 / std::max(1, options.test_count));
    if (!std::isfinite(result.p_value))
        return fail(fmt::format("p-value is not finite (chi2 = {}, dof = {})", statistic,
                                result.dof));
    if (result.p_value < alpha)
        return fail(fmt::format("rejected: chi2 = {:.2f}, dof = {}, p = {:.3e} < alpha' = {:.3e}, "
                                "pdf integral {:.6f}, invalid samples {} (expected {:.2f})",
                                statistic, result.dof, result.p_value, alpha, integral, invalid,
                                invalid_expected));
    result.passed = true;
    result.message = fmt::format("chi2 = {:.2f}, dof = {}, p = {:.4f} >= alpha' = {:.3e}, pdf "
                                 "integral {:.6f}",
                                 statistic, result.dof, result.p_value, alpha, integral);
    return result;
}

}  // namespace tress::test
