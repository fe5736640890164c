#include "reyes/util/distribution.h"

#include "reyes/util/check.h"

#include <algorithm>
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

}  // namespace tress
