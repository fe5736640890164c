// A piecewise-constant distribution on [0,1), sampled by continuous CDF inversion (pbrt-v3
// section 13.6.7; the environment light's 2-D table, lights/env_table.h, is built from the same
// idea: a marginal over rows, one conditional per row). The CDFs are stored in
// 32-bit fixed point so that a bin's probability is an exact integer count of 2^32-1 units: the
// probability reported for a bin is exactly the measure of the sample values that select it, and
// every bin of positive weight keeps at least one unit, so nothing with weight > 0 ever gets
// probability 0. A guide table (Chen and Asau 1974; Cline et al. 2009 call the refined form an
// inversion table) brackets the search to a few bins, giving O(1) expected search cost while
// keeping the warp monotone, hence stratification-preserving (unlike an alias table; see
// docs/lights.md). Thread-safety: immutable after construction; any number of readers.
#pragma once

#include "reyes/util/math.h"

#include <cstdint>
#include <span>
#include <vector>

namespace tress {

/// Fixed-point scale: a CDF runs from 0 to k_cdf_units.
inline constexpr uint32_t k_cdf_units = 0xffffffffu;

/// A 1-D piecewise-constant distribution over n equal bins of [0,1).
class PiecewiseConstant1D {
public:
    PiecewiseConstant1D() = default;
    /// Weights must be finite and >= 0. All-zero (or empty) weights give an invalid distribution.
    explicit PiecewiseConstant1D(std::span<const double> weights);

    bool valid() const { return m_integral > 0.0; }
    int size() const { return static_cast<int>(m_cdf.size()); }
    /// Sum of the weights given to the constructor.
    double integral() const { return m_integral; }

    /// The bin selected by u in [0,1), and where u falls inside it, in [0,1).
    int sample(float u, float* fraction = nullptr) const;
    /// Exact probability that sample() returns bin i.
    double probability(int i) const;

private:
    std::vector<uint32_t> m_cdf;
    std::vector<uint32_t> m_guide;
    int m_guide_shift = 32;
    double m_integral = 0.0;
};

}  // namespace tress
