// The hider's and the film's fast paths against plain versions of the same computations, bit for
// bit: a reset hider against a fresh one, occluded() against its definition from the resolved
// samples, FilterTable's four-wide lookup against the scalar one, and filter_pixels against a
// direct sum in the film's order (hider pixel row, column, sample; zero weights skipped) for
// several filters, sample counts (with and without the film's bit masks) and channel counts.
#include "reyes/film.h"
#include "reyes/filter.h"
#include "reyes/hider.h"
#include "reyes/util/hash.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace tress::test {
namespace {

/// Ribbons two vertices across through the region [x0, x1) x [y0, y1), opaque or not, with
/// varying colours, nearest first. `flat_z` > 0 puts every vertex at that depth.
std::vector<std::unique_ptr<ShadedGrid>> ribbons(int count, uint64_t seed, float x0, float y0,
                                                 float x1, float y1, bool transparent,
                                                 float flat_z = 0.0f, int aov_stride = 0) {
    Pcg32 rng(seed);
    std::vector<std::unique_ptr<ShadedGrid>> grids;
    for (int n = 0; n < count; ++n) {
        auto g = std::make_unique<ShadedGrid>();
        const int rows = 12;
        g->nu = 2;
        g->nv = rows + 1;
        const float angle = 6.2831853f * rng.next_float();
        const Vec2f dir(std::cos(angle), std::sin(angle)), side(-dir.y, dir.x);
        const Vec2f mid(x0 + (x1 - x0) * rng.next_float(), y0 + (y1 - y0) * rng.next_float());
        const float z = flat_z > 0.0f ? flat_z : 2.0f + 3.0f * rng.next_float();
        const float half = 0.3f + 1.5f * rng.next_float();
        for (int j = 0; j <= rows; ++j) {
            const Vec2f c = mid + dir * (0.9f * (float(j) - 0.5f * rows));
            const float zj = flat_z > 0.0f ? flat_z : z + 0.05f * float(j);
            g->raster.push_back(Vec3f(c - side * half, zj));
            g->raster.push_back(Vec3f(c + side * half, zj));
        }
        for (size_t v = 0; v < g->raster.size(); ++v)
            g->Ci.push_back(Color3f(rng.next_float(), rng.next_float(), rng.next_float()));
        if (transparent && n % 3 == 0) {
            g->opaque = false;
            for (size_t v = 0; v < g->raster.size(); ++v)
                g->Oi.push_back(Color3f(0.3f + 0.6f * rng.next_float()));
        }
        g->aov_stride = aov_stride;
        for (size_t v = 0; v < g->raster.size() * size_t(aov_stride); ++v)
            g->aov.push_back(rng.next_float());
        g->zmin = z;
        compute_band_bounds(*g);
        grids.push_back(std::move(g));
    }
    return grids;
}

void sample_all(BucketHider& h, const std::vector<std::unique_ptr<ShadedGrid>>& grids) {
    uint64_t order = 0;
    for (const auto& g : grids) h.sample(*g, order++);
    h.resolve();
}

TEST(Hider, ResetGivesExactlyWhatAFreshHiderGives) {
    HiderSettings hs;
    hs.samples_x = 4, hs.samples_y = 3, hs.seed = 5;
    hs.near_clip = 1e-3f;
    // A reused hider carries samples, depths and fragments of its last bucket; after reset()
    // every position and resolved value must equal a new hider's on the new region.
    BucketHider reused(hs, 40, 10, 58, 28);
    sample_all(reused, ribbons(60, 1, 40, 10, 58, 28, true));
    for (int round = 0; round < 3; ++round) {
        const int x0 = 10 + 17 * round, y0 = 30 - 9 * round, x1 = x0 + 18, y1 = y0 + 14 + round;
        const auto grids =
            ribbons(50, 10 + round, float(x0), float(y0), float(x1), float(y1), true);
        reused.reset(x0, y0, x1, y1);
        sample_all(reused, grids);
        BucketHider fresh(hs, x0, y0, x1, y1);
        sample_all(fresh, grids);
        for (int py = y0; py < y1; ++py)
            for (int px = x0; px < x1; ++px)
                for (int s = 0; s < fresh.samples_per_pixel(); ++s) {
                    ASSERT_EQ(reused.sample_position(px, py, s), fresh.sample_position(px, py, s));
                    ASSERT_EQ(std::memcmp(reused.sample_value(px, py, s),
                                          fresh.sample_value(px, py, s),
                                          sizeof(float) * size_t(fresh.channels())),
                              0)
                        << "round " << round << " pixel " << px << "," << py << " sample " << s;
                }
    }
}

TEST(Hider, OccludedIsTrueExactlyWhenEverySampleUnderTheBoundHasANearerOpaqueHit) {
    // Opaque ribbons all at depth 3: a sample with alpha 1 has its opaque hit at depth 3 (up to
    // the rounding of the barycentric interpolation), so occluded(bound, 3.5) must hold iff every
    // sample of every pixel the bound touches (inside the hider) has alpha 1, and
    // occluded(bound, 2.9) never for a bound inside.
    HiderSettings hs;
    hs.samples_x = hs.samples_y = 4;
    hs.seed = 9;
    const int x0 = 0, y0 = 0, x1 = 18, y1 = 18;
    for (int count : {20, 60, 200}) {
        BucketHider h(hs, x0, y0, x1, y1);
        sample_all(h, ribbons(count, 77 + uint64_t(count), 0, 0, 18, 18, false, 3.0f));
        Pcg32 rng(static_cast<uint64_t>(count));
        int covered = 0, uncovered = 0;
        for (int q = 0; q < 2000; ++q) {
            const float bx = -2.0f + 21.0f * rng.next_float();
            const float by = -2.0f + 21.0f * rng.next_float();
            const Bounds2f b(Vec2f(bx, by), Vec2f(bx + 6.0f * rng.next_float(),
                                                  by + 6.0f * rng.next_float()));
            const int px0 = std::max(x0, int(std::floor(b.min.x)));
            const int px1 = std::min(x1 - 1, int(std::floor(b.max.x)));
            const int py0 = std::max(y0, int(std::floor(b.min.y)));
            const int py1 = std::min(y1 - 1, int(std::floor(b.max.y)));
            bool all = true;
            for (int py = py0; py <= py1; ++py)
                for (int px = px0; px <= px1; ++px)
                    for (int s = 0; s < h.samples_per_pixel(); ++s)
                        all = all && h.sample_value(px, py, s)[3] == 1.0f;
            const bool inside = px0 <= px1 && py0 <= py1;
            ASSERT_EQ(h.occluded(b, 3.5f), all) << count << " query " << q;
            if (inside) {
                ASSERT_FALSE(h.occluded(b, 2.9f)) << count << " query " << q;
            }
            (inside && all ? covered : uncovered) += 1;
        }
        // Both answers occur, or the test would not test anything.
        EXPECT_GT(covered, 0) << count;
        EXPECT_GT(uncovered, 0) << count;
    }
}

TEST(Filter, FourWideLookupEqualsTheScalarLookupBitForBit) {
    for (const PixelFilter f : {PixelFilter{FilterKind::gaussian, 2.0f, 3.0f},
                                PixelFilter{FilterKind::catmull_rom, 4.0f, 3.0f},
                                PixelFilter{FilterKind::sinc, 6.0f, 5.0f},
                                PixelFilter{FilterKind::box, 1.0f, 1.0f}}) {
        const FilterTable t(f);
        Pcg32 rng(3);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        const float special[] = {0.0f, -0.0f, 0.5f, 1.0f, 1.5f, 2.0f, -2.0f, 3.0f, 1e30f, -1e30f,
                                 nan, std::numeric_limits<float>::infinity()};
        for (int k = 0; k < 20000; ++k) {
            float off[4], ox[4], oy[4];
            for (int q = 0; q < 4; ++q)
                off[q] = k < 3 ? special[(4 * k + q) % 12] : -4.0f + 8.0f * rng.next_float();
            const int mx = t.x4(off, ox), my = t.y4(off, oy);
            for (int q = 0; q < 4; ++q) {
                const float ex = t.x(off[q]), ey = t.y(off[q]);
                ASSERT_EQ(std::memcmp(&ox[q], &ex, 4), 0) << off[q];
                ASSERT_EQ(std::memcmp(&oy[q], &ey, 4), 0) << off[q];
                ASSERT_EQ((mx >> q) & 1, ex != 0.0f ? 1 : 0) << off[q];
                ASSERT_EQ((my >> q) & 1, ey != 0.0f ? 1 : 0) << off[q];
            }
        }
    }
}

TEST(Filter, FilmEqualsTheDirectSumInItsOrderBitForBit) {
    // The film's sum of weight * value over the samples of the hider pixels around an output
    // pixel, zero weights left out, in the order hider pixel row, column, sample; then divided
    // by the summed weight. Same floats, so the same bits.
    struct Case {
        PixelFilter filter;
        int sx, sy, aovs;
    };
    const Case cases[] = {{{FilterKind::gaussian, 2.0f, 2.0f}, 4, 4, 0},
                          {{FilterKind::catmull_rom, 4.0f, 3.0f}, 3, 2, 0},
                          {{FilterKind::sinc, 3.0f, 3.0f}, 2, 2, 3},
                          {{FilterKind::triangle, 3.0f, 2.0f}, 6, 6, 0},  // 36: no bit masks
                          {{FilterKind::box, 1.0f, 1.0f}, 5, 5, 2}};
    for (const Case& c : cases) {
        HiderSettings hs;
        hs.samples_x = c.sx, hs.samples_y = c.sy, hs.seed = 21, hs.aov_floats = c.aovs;
        const int rx = int(std::ceil(c.filter.radius_x()));
        const int ry = int(std::ceil(c.filter.radius_y()));
        const int x0 = 20, y0 = 30, x1 = 33, y1 = 41;  // the bucket, 13 x 11, odd width
        const int hx0 = x0 - rx, hy0 = y0 - ry, hx1 = x1 + rx, hy1 = y1 + ry;
        BucketHider h(hs, hx0, hy0, hx1, hy1);
        sample_all(h, ribbons(80, 4, float(hx0), float(hy0), float(hx1), float(hy1), true, 0.0f,
                              c.aovs));
        const int channels = h.channels();
        std::vector<std::string> names;
        for (int k = 0; k < channels; ++k) names.push_back(fmt::format("c{}", k));
        Image img;
        img.allocate(x1 - x0, y1 - y0, names);
        FilmSettings fs;
        fs.filter = c.filter;
        fs.crop_x0 = x0, fs.crop_y0 = y0;
        filter_pixels(h, fs, x0, y0, x1, y1, img);
        const FilterTable table(c.filter);
        int weighed = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                std::vector<float> acc(size_t(channels), 0.0f);
                float weight = 0.0f;
                for (int py = std::max(hy0, y - ry); py <= std::min(hy1 - 1, y + ry); ++py)
                    for (int px = std::max(hx0, x - rx); px <= std::min(hx1 - 1, x + rx); ++px)
                        for (int s = 0; s < h.samples_per_pixel(); ++s) {
                            const Vec2f p = h.sample_position(px, py, s);
                            const float w = table.x(p.x - (px + (x - px) + 0.5f)) *
                                            table.y(p.y - (py + (y - py) + 0.5f));
                            if (w == 0.0f) continue;
                            const float* v = h.sample_value(px, py, s);
                            for (int k = 0; k < channels; ++k) acc[size_t(k)] += w * v[k];
                            weight += w;
                        }
                weighed += weight != 0.0f;
                for (int k = 0; k < channels; ++k) {
                    const float expect = weight != 0.0f ? acc[size_t(k)] / weight : 0.0f;
                    const float got = img.at(x - x0, y - y0, k);
                    ASSERT_EQ(std::memcmp(&got, &expect, 4), 0)
                        << int(c.filter.kind) << " " << c.sx << "x" << c.sy << " pixel " << x
                        << "," << y << " channel " << k << ": " << got << " vs " << expect;
                }
            }
        EXPECT_GT(weighed, 0);
    }
}

}  // namespace
}  // namespace tress::test
