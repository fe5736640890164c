// Piecewise-constant distributions on [0,1) and [0,1)^2, sampled by continuous CDF inversion
// (pbrt-v3 section 13.6.7: marginal over rows, one conditional per row). The CDFs are stored in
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
#include <functional>
#include <memory>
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

/// A 2-D piecewise-constant distribution over width x height cells of [0,1)^2, row-major. u.x
/// chooses the row (the marginal), u.y the column within it (the row's conditional).
class PiecewiseConstant2D {
public:
    /// Fills `row` (size width) with the non-negative finite weights of row y. Called once per
    /// row, possibly from several threads at once.
    using RowFill = std::function<void(int y, std::span<double> row)>;

    PiecewiseConstant2D() = default;
    /// Builds the tables, rows in parallel (TBB).
    PiecewiseConstant2D(int width, int height, const RowFill& fill);

    bool valid() const { return m_integral > 0.0; }
    int width() const { return m_width; }
    int height() const { return m_height; }
    /// Sum of all weights.
    double integral() const { return m_integral; }
    /// Bytes held by the tables.
    size_t memory_bytes() const;

    struct Sample {
        Vec2i cell{0};       ///< column (x), row (y)
        Vec2f fraction{0};   ///< position inside the cell, [0,1)^2, continuous in u
        float probability = 0.0f;  ///< exact probability of the cell
    };
    /// Warps u in [0,1)^2 to a cell; monotone in u.x (rows) and, within a row, in u.y.
    Sample sample(Vec2f u) const;
    /// Exact probability that sample() returns cell (x, y).
    float probability(int x, int y) const;

private:
    uint32_t row_units(int y) const;
    uint32_t cell_units(int x, int y) const;

    int m_width = 0, m_height = 0;
    std::vector<uint32_t> m_marginal;        // height entries
    std::vector<uint32_t> m_marginal_guide;
    int m_marginal_shift = 32;
    // width x height and height x guide size; not zero-filled (every entry is written by the
    // parallel build, which also takes the first-touch page faults in parallel).
    std::unique_ptr<uint32_t[]> m_conditional;
    std::unique_ptr<uint32_t[]> m_conditional_guide;
    int m_conditional_shift = 32;
    int m_conditional_guide_size = 1;
    double m_integral = 0.0;
};

}  // namespace tress
