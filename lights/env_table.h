// The importance-sampling tables of a lat-long environment map: a piecewise-constant distribution
// over its texels, proportional to luminance x texel solid angle, sampled by continuous CDF
// inversion (pbrt-v3 section 13.6.7: the marginal over rows, then the row's conditional), so the
// warp is monotone in u.x (rows) and, within a row, in u.y (columns) and keeps the stratification
// of QMC samples. The row CDFs are 32-bit fixed point (the probability reported for a texel is
// exactly the measure of the u that select it, and every texel of positive weight keeps at least
// one unit of 2^-32) laid out for few cache misses per sample: a row is cut into blocks of 16
// texels whose 16 CDF entries fill one 64-byte line; a per-row guide table (Chen and Asau 1974)
// with at least one entry per block brackets the block starts (about two per sample), then the
// texel is found inside its line by counting entries <= t. sample() is locate() (row and block,
// from the small arrays) then finish() (the texel, from the block's line), so that a caller can
// prefetch the line, and the radiance of the block's texels, in between. The density stays exactly
// per texel. Both tables (full, and MIS-compensated: max(L - mean, 0), Karlik et al. 2019 eq. 12
// with the mean as offset) are built with one read of the map (which also applies the emission
// scale and rejects bad texels), rows in parallel, in huge-page memory (lights/large_array.h), with
// no per-texel transcendental (a row's conditional does not depend on its solid angle). See
// docs/lights.md for the choice of method. Thread-safety: immutable after construction.
#pragma once

#include "lights/large_array.h"
#include "lights/latlong.h"
#include "reyes/util/distribution.h"

#include <cstdint>
#include <span>
#include <vector>

namespace tress {

/// One sampling table over the texels of a lat-long map.
class EnvTable {
public:
    /// Texels per block: one cache line of 32-bit CDF entries.
    static constexpr int k_block = 16;

    struct Sample {
        Vec2i texel{0};      ///< column (x), row (y)
        Vec2f fraction{0};   ///< position inside the texel, [0,1)^2: x along u, y along the row
    };

    EnvTable() = default;

    bool valid() const { return m_marginal.valid(); }
    int width() const { return m_width; }
    int height() const { return m_height; }
    /// Integral of the table's weights over the sphere (luminance x sr).
    double integral() const { return m_integral; }
    /// Bytes held by the table.
    size_t memory_bytes() const;

    /// Where a u falls before its texel is known: the row, the block of k_block texels and the
    /// fixed-point position in the row's CDF, found from the small arrays only (the marginal,
    /// the per-row guides and the block starts: 4.1 MB at 4096 x 2048).
    struct Locus {
        int row = 0, block = 0;
        uint32_t t = 0;       ///< position in the row's CDF, in units, truncated
        double pos = 0.0;     ///< the same position, not truncated
        float fraction_y = 0.0f;
    };

    /// Warps u in [0,1)^2 to a texel: u.x picks the row, u.y the column. Monotone in u.x and,
    /// within a row, in u.y; `fraction` is continuous in u. Only for a valid table.
    Sample sample(Vec2f u) const { return finish(locate(u)); }
    /// The first half of sample(): the row and block of u. Only for a valid table.
    Locus locate(Vec2f u) const;
    /// The block's 64-byte line of CDF entries, the one line finish() reads (for a prefetch
    /// between locate() and finish(): the table is too large for the caches).
    const uint32_t* block_line(const Locus& l) const {
        return &m_cdf[static_cast<size_t>(l.row) * m_padded_width +
                      static_cast<size_t>(l.block) * k_block];
    }
    /// The second half of sample(): the texel inside the block, from the block's line.
    Sample finish(const Locus& l) const;
    /// Exact probability that sample() returns texel t (0 outside the map or if invalid).
    double probability(Vec2i t) const;
    /// The CDF entry pdf(t) reads first (for a prefetch before pdf(); t inside the map).
    const uint32_t* cell_entry(Vec2i t) const {
        return &m_cdf[static_cast<size_t>(t.y) * m_padded_width + static_cast<size_t>(t.x)];
    }
    /// Density per unit solid angle of a direction in texel t: probability / solid angle.
    float pdf(Vec2i t) const {
        const size_t y = static_cast<size_t>(t.y);
        return static_cast<float>(cell_units(t.x, y) * m_row_pdf_scale[y]);
    }

private:
    friend struct EnvTableBuilder;

    uint32_t cell_units(int x, size_t y) const {
        const uint32_t* c = &m_cdf[y * m_padded_width];
        const int b = x / k_block;
        // The end of the last texel of a block is the next block's start (already in cache).
        const uint32_t end = (x + 1) % k_block != 0 ? c[x + 1]
                             : b + 1 < m_blocks   ? m_block_start[y * m_blocks + b + 1]
                                                  : k_cdf_units;
        return end - c[x];
    }

    int m_width = 0, m_height = 0, m_padded_width = 0, m_blocks = 0;
    int m_guide_size = 1, m_guide_shift = 32;
    double m_integral = 0.0;
    PiecewiseConstant1D m_marginal;        // over rows, weights = row weight x solid angle
    LargeArray<uint32_t> m_cdf;            // height x padded width; padding = k_cdf_units
    LargeArray<uint32_t> m_block_start;    // height x blocks: the CDF at each block's first texel
    LargeArray<uint32_t> m_guide;          // height x guide size: block containing k << shift
    std::vector<double> m_row_pdf_scale;   // P(row) / (2^32 - 1) / solid angle of a texel
};

/// The two tables of a map; `compensated` is invalid (use `full`) when the map is nearly
/// constant, i.e. the integral of max(L - mean, 0) is at most `min_compensated_share` of the
/// map's integral, and both are invalid for an all-black map.
struct EnvTables {
    EnvTable full;
    EnvTable compensated;
    double integral = 0.0;  ///< integral of luminance over the sphere (luminance x sr)
};

/// Scales the texels of `rgb` (width x height, 3 floats each, row-major) by `scale` in place, sets
/// NaN, infinite and negative values to 0 (`rejected` = the number of texels that had one), and
/// builds both tables, rows in parallel (TBB), in one read of the map (luminance kept for the
/// compensated table, which needs the mean first).
EnvTables build_env_tables(const LatLongGrid& grid, std::span<float> rgb, const Color3f& scale,
                           double min_compensated_share, int64_t& rejected);

}  // namespace tress
