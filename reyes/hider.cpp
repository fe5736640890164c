#include "reyes/hider.h"

#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

#include <emmintrin.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>

namespace tress {

namespace {

const stats::Counter s_micropolygons("hider/micropolygons sampled");
const stats::Counter s_sample_tests("hider/sample tests");
const stats::Counter s_depth_culled("hider/micropolygons behind every sample under them");
const stats::Counter s_fragments("hider/transparent fragments");
const stats::Counter s_opaque_samples("hider/samples with an opaque hit");

// Relative bound on the rounding error of one edge-function evaluation A x + B y + C (a few
// float roundings of terms no larger than |A x| + |B y| + |C|), with a wide safety factor.
constexpr float k_edge_margin = 1e-5f;

// The stratum-lattice index floor(v) of a scaled coordinate, clamped to the strata of pixels
// [p - 1, p + 1] (so a huge coordinate never overflows the conversion).
inline int stratum(float v, int p, int n) {
    return static_cast<int>(std::floor(std::clamp(v, float((p - 1) * n), float((p + 2) * n))));
}

inline float edge(const Vec2f& a, const Vec2f& b, const Vec2f& p) {
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

}  // namespace

BucketHider::BucketHider(const HiderSettings& settings, int x0, int y0, int x1, int y1)
    : m_settings(settings),
      m_sx(std::max(1, settings.samples_x)),
      m_sy(std::max(1, settings.samples_y)),
      m_spp(m_sx * m_sy),
      m_channels(4 + settings.aov_floats) {
    reset(x0, y0, x1, y1);
}

void BucketHider::reset(int x0, int y0, int x1, int y1) {
    m_x0 = x0, m_y0 = y0, m_x1 = x1, m_y1 = y1;
    const int npix = (x1 - x0) * (y1 - y0);
    const int n = npix * m_spp;
    m_samples = n;
    // Positions and depths are read k_lanes at a time: lanes past the last sample are padding
    // (never a candidate: their depth is 0).
    m_pos.resize(size_t(n) + k_lanes);
    m_z.assign(size_t(n) + k_lanes, 0.0f);
    std::fill_n(m_z.begin(), n, k_infinity);
    // Hits are read only where m_z is finite, and resolve() writes every value: no clearing.
    m_hit.resize(n);
    m_value.resize(size_t(n) * m_channels);
    m_pixel_max_z.assign(npix, k_infinity);
    m_row_max_z.assign(size_t(y1 - y0), k_infinity);
    m_fragments.clear();
    m_fragment_hits.clear();
    m_any_deferred = false;
    const int sx = m_sx, sy = m_sy;
    // Dividing by a power of two is multiplying by its exact reciprocal (the same float), which
    // costs a fraction of a division; other strata counts divide.
    const bool pow2 = std::has_single_bit(unsigned(sx)) && std::has_single_bit(unsigned(sy));
    const float inv_sx = 1.0f / float(sx), inv_sy = 1.0f / float(sy);
    // Stratified jitter seeded by the pixel, so a pixel's samples do not depend on the bucket.
    for (int py = y0; py < y1; ++py)
        for (int px = x0; px < x1; ++px) {
            Pcg32 rng(hash_combine({m_settings.seed, uint64_t(px), uint64_t(py)}));
            Vec2f* pos = &m_pos[sample_index(px, py, 0)];
            for (int s = 0; s < m_spp; ++s) {
                const int i = s % sx, j = s / sx;
                // y's number first: the order GCC gave the two calls when they were arguments
                // of one constructor (unspecified in C++), which the images have kept since.
                const float v = j + rng.next_float();
                const float u = i + rng.next_float();
                pos[s] = pow2 ? Vec2f(px + u * inv_sx, py + v * inv_sy)
                              : Vec2f(px + u / sx, py + v / sy);
            }
        }
}

bool BucketHider::occluded(const Bounds2f& raster, float zmin) const {
    const int px0 = std::max(m_x0, static_cast<int>(std::floor(raster.min.x)));
    const int px1 = std::min(m_x1 - 1, static_cast<int>(std::floor(raster.max.x)));
    const int py0 = std::max(m_y0, static_cast<int>(std::floor(raster.min.y)));
    const int py1 = std::min(m_y1 - 1, static_cast<int>(std::floor(raster.max.y)));
    if (px0 > px1 || py0 > py1) return true;  // covers no sample of this bucket at all
    for (int py = py0; py <= py1; ++py) {
        if (m_row_max_z[py - m_y0] < zmin) continue;  // every pixel of the row is nearer
        for (int px = px0; px <= px1; ++px)
            if (!(m_pixel_max_z[(py - m_y0) * (m_x1 - m_x0) + (px - m_x0)] < zmin)) return false;
    }
    return true;
}

void BucketHider::update_pixel_depth(int px, int py) {
    const int base = sample_index(px, py, 0);
    float zmax = 0.0f;
    for (int s = 0; s < m_spp; ++s) zmax = std::max(zmax, m_z[base + s]);
    const int width = m_x1 - m_x0;
    float* row = &m_pixel_max_z[(py - m_y0) * width];
    const float old = row[px - m_x0];
    row[px - m_x0] = zmax;
    // Depths only fall: the row's farthest changes only when this pixel held it, and stays
    // when another pixel still holds it (no pixel is farther).
    if (old < m_row_max_z[py - m_y0]) return;
    float rmax = 0.0f;
    for (int x = 0; x < width; ++x) {
        if (row[x] == old) return;
        rmax = std::max(rmax, row[x]);
    }
    m_row_max_z[py - m_y0] = rmax;
}

inline void BucketHider::store_value(int si, const ShadedGrid& g, const int v[3],
                                     const float l[3]) {
    const int v0 = v[0], v1 = v[1], v2 = v[2];
    const float l0 = l[0], l1 = l[1], l2 = l[2];
    // A grid's shared colour is read for every vertex (mask 0), a centre line's per row (shift
    // 1): the same sum of products of the same operands as per-vertex colours.
    const Color3f* const C = g.colours();
    const size_t cm = g.colour_mask();
    const int cs = g.colour_shift;
    const Color3f Ci =
        l0 * C[(v0 & cm) >> cs] + l1 * C[(v1 & cm) >> cs] + l2 * C[(v2 & cm) >> cs];
    float* dst = &m_value[size_t(si) * m_channels];
    dst[0] = Ci.x, dst[1] = Ci.y, dst[2] = Ci.z, dst[3] = 1.0f;
    const int gs = g.aov_stride;
    for (int k = 0; k < gs; ++k)
        dst[4 + k] = l0 * g.aov[size_t(v0) * gs + k] + l1 * g.aov[size_t(v1) * gs + k] +
                     l2 * g.aov[size_t(v2) * gs + k];
    std::fill(dst + 4 + gs, dst + m_channels, 0.0f);
}

inline bool BucketHider::write_hit(const ShadedGrid& g, uint64_t order, int si, const int v[3],
                                   float l0, float l1, float l2) {
    const int v0 = v[0], v1 = v[1], v2 = v[2];
    const float z = l0 * g.raster[v0].z + l1 * g.raster[v1].z + l2 * g.raster[v2].z;
    if (!(z >= m_settings.near_clip && z <= m_settings.far_clip) || z >= m_z[si]) return false;
    const Color3f* const O = g.opacities();
    const size_t om = g.opacity_mask();
    const Color3f Oi =
        g.opaque ? Color3f(1.0f) : l0 * O[v0 & om] + l1 * O[v1 & om] + l2 * O[v2 & om];
    const bool opaque = g.opaque || (Oi.x >= 1.0f && Oi.y >= 1.0f && Oi.z >= 1.0f);
    const Hit hit{&g, {v0, v1, v2}, {l0, l1, l2}};
    if (opaque) {
        m_z[si] = z;
        m_hit[si] = hit;
        // A grid that needs no lighting has its colours now: the value is final (the same
        // arithmetic as resolve()'s, while the grid is in cache), and the hit says so.
        if (!g.deferred) {
            store_value(si, g, hit.v, hit.l);
            m_hit[si].grid = nullptr;
        }
    } else {
        m_fragments.push_back({si, z, order, static_cast<uint32_t>(m_fragment_hits.size())});
        m_fragment_hits.push_back({hit, Oi});
    }
    return opaque;
}

void BucketHider::sample(const ShadedGrid& g, uint64_t order) {
    int64_t tests = 0, mps = 0, depth_culled = 0;
    if (g.deferred) m_any_deferred = true;
    const float fx0 = float(m_x0), fx1 = float(m_x1), fy0 = float(m_y0), fy1 = float(m_y1);
    const int width = m_x1 - m_x0;
    const Vec3f* R = g.raster.data();
    const int bands = static_cast<int>(g.band_bounds.size());
    // The grid comes cold from the thread that diced it: ask for the vertices (positions, and
    // the colours of grids coloured when hit) of the bands over this region at once, so their
    // cache misses overlap instead of following each other band by band.
    for (int b = 0; b < bands; ++b) {
        const Bounds2f& bb = g.band_bounds[size_t(b)];
        if (!(bb.max.x >= fx0 && bb.min.x < fx1 && bb.max.y >= fy0 && bb.min.y < fy1)) continue;
        const size_t first = size_t(b) * ShadedGrid::k_band_rows * size_t(g.nu);
        const size_t end = std::min(size_t(b + 1) * ShadedGrid::k_band_rows + 1, size_t(g.nv)) *
                           size_t(g.nu);
        for (size_t k = first; k < end; k += 64 / sizeof(Vec3f)) {
            __builtin_prefetch(R + k);
            if (!g.deferred && !g.Ci.empty())
                __builtin_prefetch(g.Ci.data() + (k >> g.colour_shift));
        }
    }
    for (int j = 0; j + 1 < g.nv; ++j) {
        // A band of rows outside the sample region holds no micropolygon that could pass the
        // test below (its bound contains theirs): skip to the next band.
        if (j % ShadedGrid::k_band_rows == 0 && j / ShadedGrid::k_band_rows < bands) {
            const Bounds2f& bb = g.band_bounds[j / ShadedGrid::k_band_rows];
            if (!(bb.max.x >= fx0 && bb.min.x < fx1 && bb.max.y >= fy0 && bb.min.y < fy1)) {
                j += ShadedGrid::k_band_rows - 1;
                continue;
            }
        }
        for (int i = 0; i + 1 < g.nu; ++i) {
            const int ia = j * g.nu + i, ib = ia + 1, ic = ia + g.nu + 1, id = ia + g.nu;
            const Vec3f ra = R[ia], rb = R[ib], rc = R[ic], rd = R[id];
            const float xmin = std::min(std::min(ra.x, rb.x), std::min(rc.x, rd.x));
            const float xmax = std::max(std::max(ra.x, rb.x), std::max(rc.x, rd.x));
            const float ymin = std::min(std::min(ra.y, rb.y), std::min(rc.y, rd.y));
            const float ymax = std::max(std::max(ra.y, rb.y), std::max(rc.y, rd.y));
            // Most micropolygons of a grid lie outside this bucket's sample region: reject them
            // before any set-up (a NaN fails the comparisons, an infinity the finiteness test).
            if (!(xmax >= fx0 && xmin < fx1 && ymax >= fy0 && ymin < fy1)) continue;
            if (!std::isfinite(xmin + xmax + ymin + ymax)) continue;
            const int px0 = std::max(m_x0, static_cast<int>(std::floor(xmin)));
            const int px1 = std::min(m_x1 - 1, static_cast<int>(std::floor(xmax)));
            const int py0 = std::max(m_y0, static_cast<int>(std::floor(ymin)));
            const int py1 = std::min(m_y1 - 1, static_cast<int>(std::floor(ymax)));
            ++mps;
            // Depth early-out: a pixel whose every sample holds an opaque hit nearer than the
            // micropolygon's nearest vertex takes nothing from it. The decision depends only on
            // the micropolygon and that pixel's own samples, so it is the same in every bucket.
            const float zlo = std::min(std::min(ra.z, rb.z), std::min(rc.z, rd.z));
            bool any_live = false;
            for (int py = py0; py <= py1 && !any_live; ++py) {
                if (m_row_max_z[py - m_y0] < zlo) continue;
                const float* pz = &m_pixel_max_z[(py - m_y0) * width];
                for (int px = px0; px <= px1; ++px)
                    if (!(pz[px - m_x0] < zlo)) {
                        any_live = true;
                        break;
                    }
            }
            if (!any_live) {
                ++depth_culled;
                continue;
            }
            // Two triangles (a, b, c) and (a, c, d); the shared edge a-c belongs to the first.
            // Edge functions are set up once per triangle: w_k(p) = A_k p.x + B_k p.y + C_k,
            // scaled so that the three sum to one inside (barycentrics).
            struct Setup {
                float A[3], B[3], C[3], M[3];
                int v[3];
                bool valid;
            } tri[2] = {};
            const int verts[2][3] = {{ia, ib, ic}, {ia, ic, id}};
            for (int t = 0; t < 2; ++t) {
                const Vec2f a(R[verts[t][0]]), b(R[verts[t][1]]), c(R[verts[t][2]]);
                const float area = edge(a, b, c);
                Setup& st = tri[t];
                st.valid = area != 0.0f && std::isfinite(area);
                if (!st.valid) continue;
                const float inv = 1.0f / area;
                const Vec2f p[3] = {a, b, c};
                for (int k = 0; k < 3; ++k) {
                    // Barycentric of vertex k: edge function of the opposite edge (k+1, k+2).
                    const Vec2f& e0 = p[(k + 1) % 3];
                    const Vec2f& e1 = p[(k + 2) % 3];
                    st.A[k] = -(e1.y - e0.y) * inv;
                    st.B[k] = (e1.x - e0.x) * inv;
                    st.C[k] = ((e1.y - e0.y) * e0.x - (e1.x - e0.x) * e0.y) * inv;
                    st.v[k] = verts[t][k];
                }
            }
            if (!tri[0].valid && !tri[1].valid) continue;
            const float xabs = std::max(std::abs(xmin), std::abs(xmax));
            const float yabs = std::max(std::abs(ymin), std::abs(ymax));
            // The per-pixel rectangle test can only reject when the bound spans pixels both ways.
            const bool test_pixels = px1 > px0 && py1 > py0;
            // Bound on the rounding error of an edge function evaluated anywhere in the bound.
            if (test_pixels)
                for (Setup& st : tri)
                    for (int k = 0; st.valid && k < 3; ++k)
                        st.M[k] = k_edge_margin * (std::abs(st.A[k]) * xabs +
                                                   std::abs(st.B[k]) * yabs + std::abs(st.C[k]));
            // Only the strata the bound overlaps can hold a covered sample: sample s = j sx + i
            // of pixel (px, py) lies in column px sx + i and row py sy + j of the stratum lattice,
            // up to the rounding of its position, which the margins cover.
            const float mx = 1e-3f + 1e-6f * float(m_sx) * (xabs + 2.0f);
            const float my = 1e-3f + 1e-6f * float(m_sy) * (yabs + 2.0f);
            const int sx0 = stratum(xmin * m_sx - mx, px0, m_sx);
            const int sx1 = stratum(xmax * m_sx + mx, px1, m_sx);
            const int sy0 = stratum(ymin * m_sy - my, py0, m_sy);
            const int sy1 = stratum(ymax * m_sy + my, py1, m_sy);
            const __m128 v_xmin = _mm_set1_ps(xmin), v_xmax = _mm_set1_ps(xmax);
            const __m128 v_ymin = _mm_set1_ps(ymin), v_ymax = _mm_set1_ps(ymax);
            const __m128 v_zlo = _mm_set1_ps(zlo);
            // The per-pixel edge test below, four edge functions at a time (lanes 0-2: the
            // triangle's edges; lane 3 is zero and never rejects), without branches.
            struct EdgeLanes {
                __m128 A, B, C, M, a_pos, b_pos;
            } lanes[2];
            if (test_pixels)
                for (int t = 0; t < 2; ++t) {
                    const Setup& st = tri[t];
                    if (!st.valid) continue;
                    EdgeLanes& e = lanes[t];
                    e.A = _mm_setr_ps(st.A[0], st.A[1], st.A[2], 0.0f);
                    e.B = _mm_setr_ps(st.B[0], st.B[1], st.B[2], 0.0f);
                    e.C = _mm_setr_ps(st.C[0], st.C[1], st.C[2], 0.0f);
                    e.M = _mm_setr_ps(st.M[0], st.M[1], st.M[2], 0.0f);
                    e.a_pos = _mm_cmpgt_ps(e.A, _mm_setzero_ps());
                    e.b_pos = _mm_cmpgt_ps(e.B, _mm_setzero_ps());
                }
            for (int py = py0; py <= py1; ++py) {
                const float ylo = std::max(float(py), ymin), yhi = std::min(float(py + 1), ymax);
                const int j0 = std::max(0, sy0 - py * m_sy);
                const int j1 = std::min(m_sy - 1, sy1 - py * m_sy);
                for (int px = px0; px <= px1; ++px) {
                    if (m_pixel_max_z[(py - m_y0) * width + (px - m_x0)] < zlo) continue;
                    // A pixel's samples lie in its closed square; clipped to the micropolygon's
                    // bound, a triangle whose edge function is negative over the whole rectangle
                    // (beyond rounding) covers none of them, and is not tested sample by sample.
                    bool live[2] = {tri[0].valid, tri[1].valid};
                    if (test_pixels) {
                        // Edge k's largest value over the rectangle, A (A > 0 ? xhi : xlo) +
                        // B (B > 0 ? yhi : ylo) + C, negative beyond its margin: no sample.
                        const __m128 xlo = _mm_set1_ps(std::max(float(px), xmin));
                        const __m128 xhi = _mm_set1_ps(std::min(float(px + 1), xmax));
                        const __m128 vylo = _mm_set1_ps(ylo), vyhi = _mm_set1_ps(yhi);
                        for (int t = 0; t < 2; ++t) {
                            if (!live[t]) continue;
                            const EdgeLanes& e = lanes[t];
                            const __m128 x = _mm_or_ps(_mm_and_ps(e.a_pos, xhi),
                                                       _mm_andnot_ps(e.a_pos, xlo));
                            const __m128 y = _mm_or_ps(_mm_and_ps(e.b_pos, vyhi),
                                                       _mm_andnot_ps(e.b_pos, vylo));
                            const __m128 emax = _mm_add_ps(
                                _mm_add_ps(_mm_mul_ps(e.A, x), _mm_mul_ps(e.B, y)), e.C);
                            const __m128 dead =
                                _mm_cmplt_ps(_mm_add_ps(emax, e.M), _mm_setzero_ps());
                            live[t] = _mm_movemask_ps(dead) == 0;
                        }
                        if (!live[0] && !live[1]) continue;
                    }
                    const int i0 = std::max(0, sx0 - px * m_sx);
                    const int i1 = std::min(m_sx - 1, sx1 - px * m_sx);
                    const int base = sample_index(px, py, 0);
                    const Vec2f* pos = m_pos.data() + base;
                    const float* zs = m_z.data() + base;
                    bool wrote_opaque = false;
                    for (int jj = j0; jj <= j1; ++jj) {
                        // The row's samples inside the bound and not behind their own opaque
                        // hit (see above), k_lanes at a time as a bit mask, then the two
                        // triangles' barycentrics of those lanes (the scalar arithmetic of
                        // A x + B y + C, lane by lane).
                        for (int ib = i0; ib <= i1; ib += k_lanes) {
                            const int s0 = jj * m_sx + ib;
                            const __m128 xy01 = _mm_loadu_ps(&pos[s0].x);
                            const __m128 xy23 = _mm_loadu_ps(&pos[s0 + 2].x);
                            const __m128 sx = _mm_shuffle_ps(xy01, xy23, _MM_SHUFFLE(2, 0, 2, 0));
                            const __m128 sy = _mm_shuffle_ps(xy01, xy23, _MM_SHUFFLE(3, 1, 3, 1));
                            // !(x < xmin) & !(x > xmax) & !(y < ymin) & !(y > ymax) & zlo < z
                            const __m128 in =
                                _mm_and_ps(_mm_and_ps(_mm_cmpnlt_ps(sx, v_xmin),
                                                      _mm_cmpngt_ps(sx, v_xmax)),
                                           _mm_and_ps(_mm_and_ps(_mm_cmpnlt_ps(sy, v_ymin),
                                                                 _mm_cmpngt_ps(sy, v_ymax)),
                                                      _mm_cmplt_ps(v_zlo, _mm_loadu_ps(zs + s0))));
                            const unsigned mask = unsigned(_mm_movemask_ps(in)) &
                                                  (0xfu >> std::max(0, ib + k_lanes - 1 - i1));
                            if (mask == 0) continue;
                            // The popcount of four bits, from a table of 16 nibbles.
                            tests += (0x4332322132212110ull >> (4 * mask)) & 0xf;
                            alignas(16) float bary[2][3][k_lanes];
                            unsigned inside[2] = {0u, 0u};
                            for (int t = 0; t < 2; ++t) {
                                if (!live[t]) continue;
                                const Setup& st = tri[t];
                                __m128 ok = _mm_castsi128_ps(_mm_set1_epi32(-1));
                                for (int k = 0; k < 3; ++k) {
                                    const __m128 l = _mm_add_ps(
                                        _mm_add_ps(_mm_mul_ps(_mm_set1_ps(st.A[k]), sx),
                                                   _mm_mul_ps(_mm_set1_ps(st.B[k]), sy)),
                                        _mm_set1_ps(st.C[k]));
                                    _mm_store_ps(bary[t][k], l);
                                    ok = _mm_and_ps(ok, _mm_cmpnlt_ps(l, _mm_setzero_ps()));
                                    // The second triangle leaves the shared edge a-c (where its
                                    // barycentric of d is zero) to the first.
                                    if (t == 1 && k == 2)
                                        ok = _mm_and_ps(ok, _mm_cmpneq_ps(l, _mm_setzero_ps()));
                                }
                                inside[t] = unsigned(_mm_movemask_ps(ok));
                            }
                            // A sample lies in at most one of the two triangles: the first's.
                            const unsigned in0 = mask & inside[0];
                            const unsigned hits = in0 | (mask & inside[1]);
                            for (unsigned m = hits; m != 0; m &= m - 1) {
                                const int q = std::countr_zero(m);
                                const int t = (in0 >> q) & 1u ? 0 : 1;
                                wrote_opaque |= write_hit(g, order, base + s0 + q, tri[t].v,
                                                          bary[t][0][q], bary[t][1][q],
                                                          bary[t][2][q]);
                            }
                        }
                    }
                    if (wrote_opaque) update_pixel_depth(px, py);
                }
            }
        }
    }
    s_micropolygons.add(mps);
    s_depth_culled.add(depth_culled);
    s_sample_tests.add(tests);
}

void BucketHider::light_visible(const ChunkLighter& lighter) {
    // Nothing to light (and no hit to look at) unless a deferred grid was sampled.
    if (!m_any_deferred) return;
    // (grid, chunk) pairs, filtered through a small direct-mapped table of pairs already added
    // (a hair crosses the bucket's rows, so its pairs come back a row of samples later; the
    // table drops most repeats: 441 k → 206 k pairs on the dome stage scene, 169 k distinct),
    // then sorted and made unique: the order chunks are lit in does not change their colours.
    std::vector<std::pair<const ShadedGrid*, int>>& need = m_need;
    need.clear();
    using GridChunk = std::pair<const ShadedGrid*, int>;
    std::array<GridChunk, 256> seen{};  // {null, 0}: empty (a wanted pair has a grid)
    auto want = [&](const Hit& h) {
        if (!h.grid || !h.grid->deferred) return;
        for (int k = 0; k < 3; ++k) {
            const GridChunk p(h.grid, h.grid->chunk_of(h.v[k]));
            const uint64_t key = mix64(reinterpret_cast<uintptr_t>(p.first) ^
                                       (uint64_t(uint32_t(p.second)) << 48));
            GridChunk& slot = seen[key >> 56];
            if (p == slot) continue;
            slot = p;
            need.push_back(p);
        }
    };
    for (int si = 0; si < m_samples; ++si)
        if (m_z[si] < k_infinity) want(m_hit[si]);
    for (const Fragment& f : m_fragments)
        if (f.z < m_z[f.sample]) want(m_fragment_hits[f.index].hit);
    if (need.empty()) return;
    std::sort(need.begin(), need.end());
    need.erase(std::unique(need.begin(), need.end()), need.end());
    // Every grid's chunks (ascending), then one request per grid: all in one lighting call.
    m_chunks.clear();
    for (const auto& p : need) m_chunks.push_back(p.second);
    m_requests.clear();
    for (size_t i = 0; i < need.size();) {
        const size_t first = i;
        while (i < need.size() && need[i].first == need[first].first) ++i;
        m_requests.push_back({need[first].first,
                              std::span<const int>(m_chunks.data() + first, i - first)});
    }
    if (lighter) lighter(m_requests);
    else light_chunks(m_requests);
}

void BucketHider::resolve(const ChunkLighter& lighter) {
    s_fragments.add(static_cast<int64_t>(m_fragments.size()));
    light_visible(lighter);
    // Opaque hits: Ci and the AOVs interpolated as the sample's triangle has them (hits on grids
    // without deferred lighting have theirs already); the background where nothing is hit.
    const int stride = m_channels - 4;
    int64_t hit = 0;
    for (int si = 0; si < m_samples; ++si) {
        float* dst = &m_value[size_t(si) * m_channels];
        if (!(m_z[si] < k_infinity)) {
            const Color3f c =
                m_settings.background ? m_settings.background(m_pos[si]) : Color3f(0.0f);
            dst[0] = c.x, dst[1] = c.y, dst[2] = c.z;
            std::fill(dst + 3, dst + m_channels, 0.0f);
            continue;
        }
        ++hit;
        const Hit& h = m_hit[si];
        if (h.grid) store_value(si, *h.grid, h.v, h.l);
    }
    s_opaque_samples.add(hit);
    if (m_fragments.empty()) return;
    std::sort(m_fragments.begin(), m_fragments.end(), [](const Fragment& a, const Fragment& b) {
        if (a.sample != b.sample) return a.sample < b.sample;
        if (a.z != b.z) return a.z < b.z;
        return a.order < b.order;
    });
    std::vector<float> acc(m_channels);
    size_t f = 0;
    while (f < m_fragments.size()) {
        const int si = m_fragments[f].sample;
        // Front to back: acc += T * Oi * Ci, T *= 1 - Oi, then the opaque value behind.
        std::fill(acc.begin(), acc.end(), 0.0f);
        Color3f T(1.0f);
        bool any = false;
        for (; f < m_fragments.size() && m_fragments[f].sample == si; ++f) {
            if (!(m_fragments[f].z < m_z[si])) continue;  // hidden by the opaque hit
            any = true;
            const FragmentHit& fh = m_fragment_hits[m_fragments[f].index];
            const ShadedGrid& g = *fh.hit.grid;
            const int v0 = fh.hit.v[0], v1 = fh.hit.v[1], v2 = fh.hit.v[2];
            const float l0 = fh.hit.l[0], l1 = fh.hit.l[1], l2 = fh.hit.l[2];
            const Color3f Ci = l0 * g.colour(v0) + l1 * g.colour(v1) + l2 * g.colour(v2);
            const Color3f Oi = fh.Oi;
            const Color3f w = T * Oi;
            acc[0] += w.x * Ci.x;
            acc[1] += w.y * Ci.y;
            acc[2] += w.z * Ci.z;
            const float wa = (w.x + w.y + w.z) / 3.0f;
            const int gs = g.aov_stride;
            for (int k = 0; k < gs; ++k) {
                const float a = l0 * g.aov[size_t(v0) * gs + k] + l1 * g.aov[size_t(v1) * gs + k] +
                                l2 * g.aov[size_t(v2) * gs + k];
                acc[4 + k] += wa * a;
            }
            T *= Color3f(1.0f) - Oi;
        }
        if (!any) continue;
        float* dst = &m_value[size_t(si) * m_channels];
        const float ta = (T.x + T.y + T.z) / 3.0f;
        dst[0] = acc[0] + T.x * dst[0];
        dst[1] = acc[1] + T.y * dst[1];
        dst[2] = acc[2] + T.z * dst[2];
        dst[3] = 1.0f - ta * (1.0f - dst[3]);
        for (int k = 0; k < stride; ++k) dst[4 + k] = acc[4 + k] + ta * dst[4 + k];
    }
}

}  // namespace tress
