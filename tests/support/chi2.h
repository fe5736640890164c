// Pearson chi-square goodness-of-fit test of a direction sampler against its claimed density per
// unit solid angle, in the manner of pbrt-v3/v4 (src/tests/bsdfs.cpp) and Mitsuba (chi2.py):
// equal-area bins in (cos theta = w.z, phi = atan2(w.y, w.x)), expected counts by quadrature of the
// pdf over each bin, pooling of cells expected below 5, a Sidak-corrected significance level and
// hard failures for samples where the pdf says none can be. Invalid samples (nullopt) form one
// extra cell whose expected count is N (1 - integral of the pdf); it takes part in pooling, so an
// excess of invalid samples fails through the statistic.
#pragma once

#include "reyes/util/math.h"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace tress::test {

struct Chi2Options {
    int cos_bins = 51, phi_bins = 101;   // equal-area bins in (cos theta = w.z, phi = atan2(w.y, w.x))
    int64_t samples = 1'000'000;
    double significance = 0.01;
    int test_count = 1;                  // Sidak correction: alpha' = 1 - (1 - significance)^(1/test_count)
    double zero_cell_tolerance = 1e-5;   // fraction of samples allowed in cells with zero expected count
    uint64_t seed = 1;
    int integration_subdivisions = 6;    // per-bin quadrature points per axis for expected counts
};

struct Chi2Result {
    bool passed;
    double p_value;
    double statistic;
    int dof;
    std::string message;
};

/// sample(u) returns a unit direction or nullopt (invalid sample, counted as a failure if pdf mass
/// says otherwise); pdf(w) is the density per unit solid angle. Pools cells with expected < 5; fails
/// on samples in zero-pdf cells, non-finite pdfs or samples, pdf integral > 1 + 1e-3. `message`
/// explains failures (the histogram and expected table go to a file under /tmp, named there).
/// Expected counts: Gauss-Legendre with integration_subdivisions^2 points per bin (in the polar
/// angle and phi, so 1 / sin(theta) pole singularities integrate accurately), each bin refined
/// adaptively (2x2 split, up to 5 levels) until successive levels agree to 1e-5 relative.
/// Samples where pdf(w) == 0 count towards the zero-expected tolerance as well.
Chi2Result chi2_sphere(const std::function<std::optional<Vec3f>(Vec2f)>& sample,
                       const std::function<double(const Vec3f&)>& pdf, const Chi2Options& options);

/// Upper regularised incomplete gamma Q(a, x) = Gamma(a, x) / Gamma(a) (series / continued
/// fraction); the chi-square p-value for statistic s and k dof is Q(k / 2, s / 2).
double incomplete_gamma_q(double a, double x);

}  // namespace tress::test
