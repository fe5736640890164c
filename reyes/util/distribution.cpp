#include "reyes/util/distribution.h"

#include "reyes/util/check.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

namespace tress {

namespace {

constexpr double k_units = static_cast<double>(k_cdf_units);

int ceil_log2(int n) {
    int g = 0;
    while ((1 << g) < n) ++g;
    return g;
}

// Writes the fixed-point CDF of n bins (cdf[i] = start of bin i; the end of the last bin is
// k_cdf_units) and returns the sum of the weights. Bins of positive weight get at least one unit:
// the units left after reserving one per positive bin are shared by rounding the running sum.
double build_cdf(const double* w, int n, uint32_t* cdf) {
    double total = 0.0;
    int positive = 0;
    for (int i = 0; i < n; ++i) {
        TRESS_DCHECK(std::isfinite(w[i]) && w[i] >= 0.0);
        total += w[i];
        positive += w[i] > 0.0 ? 1 : 0;
    }
    if (!(total > 0.0)) {
        // No weight: a uniform CDF so that the table is still well formed (never sampled).
        for (int i = 0; i < n; ++i)
            cdf[i] = static_cast<uint32_t>(static_cast<uint64_t>(i) * k_cdf_units / n);
        return 0.0;
    }
    // Multiply rather than divide per bin; the cap keeps one unit for every positive bin still
    // to come, so rounding can never squeeze one to zero width (both terms are non-decreasing,
    // and each rises by at least one across a positive bin).
    const double scale = (k_units - positive) / total;
    double running = 0.0;
    int seen = 0;
    for (int i = 0; i < n; ++i) {
        const double v = running * scale + 0.5 + seen;
        const double cap = k_units - (positive - seen);
        cdf[i] = static_cast<uint32_t>(std::min(v, cap));
        running += w[i];
        seen += w[i] > 0.0 ? 1 : 0;
    }
    return total;
}

// guide[k] = the bin containing the fixed-point value k << shift.
void build_guide(const uint32_t* cdf, int n, int guide_size, int shift, uint32_t* guide) {
    int bin = 0;
    for (int k = 0; k < guide_size; ++k) {
        const uint64_t t = static_cast<uint64_t>(k) << shift;
        while (bin + 1 < n && cdf[bin + 1] <= t) ++bin;
        guide[k] = static_cast<uint32_t>(bin);
    }
}

// The last bin whose start is <= t: the bin (of positive width) that contains t.
inline int find_bin(const uint32_t* cdf, int n, const uint32_t* guide, int guide_size, int shift,
                    uint32_t t) {
    const uint32_t k = shift >= 32 ? 0u : t >> shift;
    int lo = static_cast<int>(guide[k]);
    int hi = k + 1 < static_cast<uint32_t>(guide_size) ? static_cast<int>(guide[k + 1]) : n - 1;
    while (lo < hi) {
        const int mid = (lo + hi + 1) >> 1;
        if (cdf[mid] <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

inline uint32_t bin_units(const uint32_t* cdf, int n, int i) {
    const uint32_t end = i + 1 < n ? cdf[i + 1] : k_cdf_units;
    return end - cdf[i];
}

// Maps u to a fixed-point position and finds its bin; `fraction` is continuous in u.
inline int invert(const uint32_t* cdf, int n, const uint32_t* guide, int guide_size, int shift,
                  float u, float& fraction) {
    const double x = std::clamp(static_cast<double>(u), 0.0, 1.0) * k_units;
    const uint32_t t = static_cast<uint32_t>(std::min(x, k_units - 1.0));
    const int i = find_bin(cdf, n, guide, guide_size, shift, t);
    const double f = (x - cdf[i]) / bin_units(cdf, n, i);
    fraction = std::clamp(static_cast<float>(f), 0.0f, k_one_minus_epsilon);
    return i;
}

}  // namespace

PiecewiseConstant1D::PiecewiseConstant1D(std::span<const double> weights) {
    const int n = static_cast<int>(weights.size());
    if (n == 0) return;
    m_cdf.resize(n);
    m_integral = build_cdf(weights.data(), n, m_cdf.data());
    const int bits = std::min(ceil_log2(n), 24);
    m_guide_shift = 32 - bits;
    m_guide.resize(size_t{1} << bits);
    build_guide(m_cdf.data(), n, static_cast<int>(m_guide.size()), m_guide_shift, m_guide.data());
}

int PiecewiseConstant1D::sample(float u, float* fraction) const {
    float f;
    const int i = invert(m_cdf.data(), size(), m_guide.data(), static_cast<int>(m_guide.size()),
                         m_guide_shift, u, f);
    if (fraction) *fraction = f;
    return i;
}

double PiecewiseConstant1D::probability(int i) const {
    if (!valid() || i < 0 || i >= size()) return 0.0;
    return bin_units(m_cdf.data(), size(), i) / k_units;
}

PiecewiseConstant2D::PiecewiseConstant2D(int width, int height, const RowFill& fill)
    : m_width(width), m_height(height) {
    TRESS_CHECK(width > 0 && height > 0);
    const size_t w = static_cast<size_t>(width);
    m_conditional.reset(new uint32_t[w * static_cast<size_t>(height)]);
    // About four bins per guide entry in the rows, one per entry in the (short) marginal.
    const int row_bits = std::min(std::max(ceil_log2(width) - 2, 0), 24);
    m_conditional_guide_size = 1 << row_bits;
    m_conditional_shift = 32 - row_bits;
    m_conditional_guide.reset(new uint32_t[static_cast<size_t>(m_conditional_guide_size) * height]);

    std::vector<double> row_sums(height);
    tbb::parallel_for(tbb::blocked_range<int>(0, height, std::max(1, 16384 / width)),
                      [&](const tbb::blocked_range<int>& range) {
                          std::vector<double> row(w);
                          for (int y = range.begin(); y != range.end(); ++y) {
                              std::fill(row.begin(), row.end(), 0.0);
                              fill(y, row);
                              uint32_t* cdf = &m_conditional[w * y];
                              row_sums[y] = build_cdf(row.data(), width, cdf);
                              build_guide(cdf, width, m_conditional_guide_size,
                                          m_conditional_shift,
                                          &m_conditional_guide[static_cast<size_t>(
                                                                   m_conditional_guide_size) *
                                                               y]);
                          }
                      });

    m_marginal.resize(height);
    m_integral = build_cdf(row_sums.data(), height, m_marginal.data());
    const int bits = std::min(ceil_log2(height), 24);
    m_marginal_shift = 32 - bits;
    m_marginal_guide.resize(size_t{1} << bits);
    build_guide(m_marginal.data(), height, static_cast<int>(m_marginal_guide.size()),
                m_marginal_shift, m_marginal_guide.data());
}

size_t PiecewiseConstant2D::memory_bytes() const {
    const size_t h = static_cast<size_t>(m_height);
    return sizeof(uint32_t) * (m_marginal.size() + m_marginal_guide.size() +
                               (m_conditional ? h * (m_width + m_conditional_guide_size) : 0));
}

PiecewiseConstant2D::Sample PiecewiseConstant2D::sample(Vec2f u) const {
    Sample s;
    if (!valid()) return s;
    const int y = invert(m_marginal.data(), m_height, m_marginal_guide.data(),
                         static_cast<int>(m_marginal_guide.size()), m_marginal_shift, u.x,
                         s.fraction.y);
    const size_t row = static_cast<size_t>(y);
    const uint32_t* cdf = &m_conditional[row * m_width];
    const int x = invert(cdf, m_width,
                         &m_conditional_guide[row * static_cast<size_t>(m_conditional_guide_size)],
                         m_conditional_guide_size, m_conditional_shift, u.y, s.fraction.x);
    s.cell = {x, y};
    s.probability = static_cast<float>(static_cast<double>(bin_units(m_marginal.data(), m_height, y)) *
                                       bin_units(cdf, m_width, x) / (k_units * k_units));
    return s;
}

uint32_t PiecewiseConstant2D::row_units(int y) const {
    return bin_units(m_marginal.data(), m_height, y);
}

uint32_t PiecewiseConstant2D::cell_units(int x, int y) const {
    return bin_units(&m_conditional[static_cast<size_t>(y) * m_width], m_width, x);
}

float PiecewiseConstant2D::probability(int x, int y) const {
    if (!valid() || x < 0 || y < 0 || x >= m_width || y >= m_height) return 0.0f;
    return static_cast<float>(static_cast<double>(row_units(y)) * cell_units(x, y) /
                              (k_units * k_units));
}

}  // namespace tress
