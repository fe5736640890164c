#include "lights/env_table.h"

#include "reyes/util/check.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <xmmintrin.h>

#include <algorithm>
#include <cmath>

namespace tress {

namespace {

constexpr double k_units = static_cast<double>(k_cdf_units);
constexpr double k_four_pi_d = 4.0 * 3.14159265358979323846;

int ceil_log2(int n) {
    int g = 0;
    while ((1 << g) < n) ++g;
    return g;
}

inline float texel_luminance(const float* c) { return luminance({c[0], c[1], c[2]}); }

// Rows per parallel task: about 16k texels.
size_t row_grain(int width) { return static_cast<size_t>(std::max(1, 16384 / width)); }

}  // namespace

// Builds the rows of a table. A row's CDF is the running sum of its weights in 32-bit fixed
// point: cdf[x] = round(sum_{j<x} w_j * scale) + (positive bins before x), with the units left
// after one per positive bin shared by the rounding, capped so that every positive bin still to
// come keeps one unit (so a positive bin is never squeezed to zero width). The running sum is
// formed per block of 16 (block sums, then block offsets, then offset + in-block prefix, with
// the same additions in the same order as the block sum) so that blocks are independent chains
// the CPU overlaps, and the result stays monotone across block boundaries.
struct EnvTableBuilder {
    EnvTable& table;

    void allocate(int width, int height) {
        table.m_width = width;
        table.m_height = height;
        table.m_blocks = (width + EnvTable::k_block - 1) / EnvTable::k_block;
        table.m_padded_width = table.m_blocks * EnvTable::k_block;
        // At least as many guide entries as blocks: a sample's bracket then holds about two
        // block starts on average, where 16 blocks per entry meant ~17 (the expected bracket is
        // 1 + blocks / entries), whatever the row's distribution. A sample still reads one
        // cache line of the guide; the guides take as much memory as the block starts.
        const int bits = std::min(ceil_log2(table.m_blocks), 24);
        table.m_guide_size = 1 << bits;
        table.m_guide_shift = 32 - bits;
        const size_t h = static_cast<size_t>(height);
        table.m_cdf = LargeArray<uint32_t>(h * table.m_padded_width);
        table.m_block_start = LargeArray<uint32_t>(h * table.m_blocks);
        table.m_guide = LargeArray<uint32_t>(h * table.m_guide_size);
        table.m_row_pdf_scale.assign(h, 0.0);
    }

    // Writes row y from its weights w (size width); `scratch` holds one double per block.
    // Returns the row's total weight.
    double build_row(int y, const float* w, double* scratch) {
        const int width = table.m_width, blocks = table.m_blocks, kb = EnvTable::k_block;
        uint32_t* cdf = &table.m_cdf[static_cast<size_t>(y) * table.m_padded_width];
        uint32_t* starts = &table.m_block_start[static_cast<size_t>(y) * blocks];
        int positive = 0;
        for (int b = 0; b < blocks; ++b) {
            double s = 0.0;
            const int end = std::min(width, (b + 1) * kb);
            for (int x = b * kb; x < end; ++x) {
                TRESS_DCHECK(std::isfinite(w[x]) && w[x] >= 0.0f);
                s += w[x];
                positive += w[x] > 0.0f ? 1 : 0;
            }
            scratch[b] = s;
        }
        double total = 0.0;
        for (int b = 0; b < blocks; ++b) {
            const double s = scratch[b];
            scratch[b] = total;
            total += s;
        }
        if (!(total > 0.0)) {
            // No weight: a uniform CDF so that the row is well formed (never sampled).
            for (int x = 0; x < width; ++x)
                cdf[x] = static_cast<uint32_t>(static_cast<uint64_t>(x) * k_cdf_units / width);
        } else {
            // In integers: cdf = seen + min(round(running * scale), units - positive).
            const double scale = (k_units - positive) / total;
            const uint64_t limit = k_cdf_units - static_cast<uint32_t>(positive);
            uint32_t seen = 0;
            for (int b = 0; b < blocks; ++b) {
                const double offset = scratch[b];
                double prefix = 0.0;
                const int end = std::min(width, (b + 1) * kb);
                for (int x = b * kb; x < end; ++x) {
                    const uint64_t q = static_cast<uint64_t>((offset + prefix) * scale + 0.5);
                    cdf[x] = seen + static_cast<uint32_t>(std::min(q, limit));
                    prefix += w[x];
                    seen += w[x] > 0.0f ? 1u : 0u;
                }
            }
        }
        for (int x = width; x < table.m_padded_width; ++x) cdf[x] = k_cdf_units;
        for (int b = 0; b < blocks; ++b) starts[b] = cdf[b * kb];
        // guide[k] = the block containing the fixed-point value k << shift.
        uint32_t* guide = &table.m_guide[static_cast<size_t>(y) * table.m_guide_size];
        int block = 0;
        for (int k = 0; k < table.m_guide_size; ++k) {
            const uint64_t t = static_cast<uint64_t>(k) << table.m_guide_shift;
            while (block + 1 < blocks && starts[block + 1] <= t) ++block;
            guide[k] = static_cast<uint32_t>(block);
        }
        return total;
    }

    // The marginal over rows from the row totals, and the per-row pdf scale.
    void finish(const LatLongGrid& grid, std::vector<double>& row_weight) {
        double integral = 0.0;
        for (int y = 0; y < table.m_height; ++y) {
            row_weight[y] *= grid.texel_solid_angle_exact(y);
            integral += row_weight[y];
        }
        table.m_integral = integral;
        table.m_marginal = PiecewiseConstant1D(row_weight);
        for (int y = 0; y < table.m_height; ++y)
            table.m_row_pdf_scale[y] =
                table.m_marginal.probability(y) / (k_units * grid.texel_solid_angle(y));
    }
};

size_t EnvTable::memory_bytes() const {
    return sizeof(uint32_t) * (m_cdf.size() + m_block_start.size() + m_guide.size() +
                               2 * static_cast<size_t>(m_height)) +
           sizeof(double) * m_row_pdf_scale.size();
}

EnvTable::Locus EnvTable::locate(Vec2f u) const {
    Locus l;
    l.row = m_marginal.sample(u.x, &l.fraction_y);
    const size_t row = static_cast<size_t>(l.row);
    l.pos = std::clamp(static_cast<double>(u.y), 0.0, 1.0) * k_units;
    l.t = static_cast<uint32_t>(std::min(l.pos, k_units - 1.0));
    // The guide brackets the block (about two block starts on average); count the starts <= t
    // in the bracket rather than bisect it (no mispredicted branches).
    const uint32_t* starts = &m_block_start[row * m_blocks];
    const uint32_t* guide = &m_guide[row * m_guide_size];
    const uint32_t g = m_guide_shift >= 32 ? 0u : l.t >> m_guide_shift;
    const int lo = static_cast<int>(guide[g]);
    const int hi = g + 1 < static_cast<uint32_t>(m_guide_size) ? static_cast<int>(guide[g + 1])
                                                               : m_blocks - 1;
    int above = 0;
    for (int k = lo + 1; k <= hi; ++k) above += starts[k] <= l.t ? 1 : 0;
    l.block = lo + above;
    return l;
}

EnvTable::Sample EnvTable::finish(const Locus& l) const {
    // Inside the block's cache line: the last entry <= t (entry 0 is; padding never is).
    const uint32_t* c = block_line(l);
    int n = 0;
    for (int k = 1; k < k_block; ++k) n += c[k] <= l.t ? 1 : 0;
    const int x = l.block * k_block + n;
    const uint32_t units = cell_units(x, static_cast<size_t>(l.row));
    const double f = (l.pos - c[n]) / units;
    Sample s;
    s.fraction = {std::clamp(static_cast<float>(f), 0.0f, k_one_minus_epsilon), l.fraction_y};
    s.texel = {x, l.row};
    return s;
}

double EnvTable::probability(Vec2i t) const {
    if (!valid() || t.x < 0 || t.y < 0 || t.x >= m_width || t.y >= m_height) return 0.0;
    return m_marginal.probability(t.y) * (cell_units(t.x, static_cast<size_t>(t.y)) / k_units);
}

EnvTables build_env_tables(const LatLongGrid& grid, std::span<float> rgb, const Color3f& scale,
                           double min_compensated_share, int64_t& rejected) {
    EnvTables out;
    const int w = grid.width(), h = grid.height();
    TRESS_CHECK(w > 0 && h > 0 && rgb.size() == static_cast<size_t>(w) * h * 3);
    const size_t row_values = static_cast<size_t>(w) * 3;
    const size_t blocks = static_cast<size_t>((w + EnvTable::k_block - 1) / EnvTable::k_block);
    EnvTableBuilder full{out.full}, mis{out.compensated};
    full.allocate(w, h);
    LargeArray<float> lum(static_cast<size_t>(w) * h);
    std::vector<double> full_rows(h), mis_rows(h);
    const bool scaled = scale != Color3f(1.0f);

    // Pass 1, the one read of the map: scale and sanitise the texels in place, store their
    // luminance, build the full table's rows (a row's conditional is proportional to luminance).
    rejected = tbb::parallel_reduce(
        tbb::blocked_range<int>(0, h, row_grain(w)), int64_t{0},
        [&](const tbb::blocked_range<int>& rows, int64_t bad) {
            std::vector<double> scratch(blocks);
            for (int y = rows.begin(); y != rows.end(); ++y) {
                float* row = &rgb[row_values * y];
                if (scaled)  // (the usual unit scale leaves the map's cache lines clean)
                    for (size_t i = 0; i < row_values; i += 3) {
                        row[i] *= scale.x;
                        row[i + 1] *= scale.y;
                        row[i + 2] *= scale.z;
                    }
                // Scaled first, so that a value the scale overflows is rejected too.
                bad += sanitize_texels(std::span<float>(row, row_values));
                float* l = &lum[static_cast<size_t>(w) * y];
                for (int x = 0; x < w; ++x) l[x] = texel_luminance(row + 3 * x);
                full_rows[y] = full.build_row(y, l, scratch.data());
            }
            return bad;
        },
        std::plus<int64_t>());
    full.finish(grid, full_rows);
    out.integral = out.full.integral();
    if (!(out.integral > 0.0)) {  // all black: no tables
        out.full = EnvTable();
        return out;
    }

    // Pass 2: the compensated table from the stored luminance.
    const double mean = out.integral / k_four_pi_d;
    mis.allocate(w, h);
    tbb::parallel_for(tbb::blocked_range<int>(0, h, row_grain(w)),
                      [&](const tbb::blocked_range<int>& rows) {
                          std::vector<double> scratch(blocks);
                          std::vector<float> excess(w);
                          for (int y = rows.begin(); y != rows.end(); ++y) {
                              const float* l = &lum[static_cast<size_t>(w) * y];
                              for (int x = 0; x < w; ++x) {
                                  // maxss, not the branch GCC emits for std::max: noisy
                                  // maps straddle the mean (a mispredict every other texel).
                                  const float e = static_cast<float>(l[x] - mean);
                                  excess[x] = _mm_cvtss_f32(_mm_max_ss(_mm_set_ss(e),
                                                                       _mm_setzero_ps()));
                              }
                              mis_rows[y] = mis.build_row(y, excess.data(), scratch.data());
                          }
                      });
    mis.finish(grid, mis_rows);
    if (!(out.compensated.integral() > min_compensated_share * out.integral))
        out.compensated = EnvTable();
    return out;
}

}  // namespace tress
