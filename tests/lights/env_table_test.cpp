// Tests of lights/env_table.h: the probability reported for a texel is exactly the measure of the
// u that select it (a dense sweep of u, rows whose width is not a multiple of the 16-texel
// block), the warp is monotone within a row, zero-weight texels are never chosen and tiny
// positive ones can be, pdf() is probability / texel solid angle, the compensated table is
// max(L - mean, 0), and the build applies the emission scale and rejects bad texels.
#include "lights/env_table.h"
#include "reyes/util/hash.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace tress {
namespace {

// A grey map (luminance = value) from per-texel values.
RgbImage::Texels grey(const std::vector<float>& values) {
    RgbImage::Texels rgb(values.size() * 3);
    for (size_t i = 0; i < values.size(); ++i)
        rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = values[i];
    return rgb;
}

TEST(EnvTable, SweepOfUMatchesExactProbabilitiesAndIsMonotone) {
    for (const Vec2i size : {Vec2i(37, 5), Vec2i(100, 3), Vec2i(16, 4), Vec2i(1, 1), Vec2i(2, 1)}) {
        const int w = size.x, h = size.y;
        std::vector<float> v(static_cast<size_t>(w) * h);
        Pcg32 rng(static_cast<uint64_t>(w * 31 + h));
        for (float& x : v) x = rng.next_float() < 0.25f ? 0.0f : rng.next_float();
        v[0] = 1.0f;  // at least one lit texel
        if (h > 2)
            for (int x = 0; x < w; ++x) v[static_cast<size_t>(w) * 1 + x] = 0.0f;  // black row
        if (w * h > 8) v[v.size() / 2 + 1] = 1e-30f;  // tiny next to ordinary weights
        const LatLongGrid grid(w, h);
        RgbImage::Texels rgb = grey(v);
        int64_t bad = -1;
        const EnvTables t = build_env_tables(grid, rgb, Color3f(1.0f), 0.01, bad);
        EXPECT_EQ(bad, 0);
        ASSERT_TRUE(t.full.valid());
        double expected_integral = 0.0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                expected_integral += v[y * w + x] * grid.texel_solid_angle_exact(y);
        EXPECT_NEAR(t.integral, expected_integral, 1e-6 * expected_integral);

        double sum = 0.0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double p = t.full.probability({x, y});
                const double wgt = v[y * w + x] * grid.texel_solid_angle_exact(y);
                EXPECT_EQ(p > 0.0, wgt > 0.0) << w << "x" << h << " " << x << "," << y;
                EXPECT_NEAR(p, wgt / expected_integral, 1e-6) << x << "," << y;
                EXPECT_NEAR(t.full.pdf({x, y}), p / grid.texel_solid_angle_exact(y),
                            1e-6 * p / grid.texel_solid_angle_exact(y));
                sum += p;
            }
        EXPECT_NEAR(sum, 1.0, 1e-9);

        // Rows first (u.x), then a fine sweep of u.y inside each selected row.
        const int nx = 512, ny = 1 << 12;
        std::vector<double> count(v.size(), 0.0);
        for (int i = 0; i < nx; ++i) {
            int last_x = -1;
            float last_f = -1.0f;
            for (int j = 0; j < ny; ++j) {
                const EnvTable::Sample s = t.full.sample({(i + 0.5f) / nx, (j + 0.5f) / ny});
                ASSERT_GE(s.texel.x, 0);
                ASSERT_LT(s.texel.x, w);
                ASSERT_GT(v[s.texel.y * w + s.texel.x], 0.0f) << "zero-weight texel chosen";
                ASSERT_TRUE(s.texel.x > last_x || (s.texel.x == last_x && s.fraction.x >= last_f))
                    << "not monotone in u.y";
                ASSERT_GE(s.fraction.x, 0.0f);
                ASSERT_LT(s.fraction.x, 1.0f);
                ASSERT_GE(s.fraction.y, 0.0f);
                ASSERT_LT(s.fraction.y, 1.0f);
                last_x = s.texel.x;
                last_f = s.fraction.x;
                count[s.texel.y * w + s.texel.x] += 1.0;
            }
        }
        // Each texel's share of the sweep is its probability to within the sweep's resolution.
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                EXPECT_NEAR(count[y * w + x] / (double(nx) * ny), t.full.probability({x, y}),
                            3.0 / nx)
                    << w << "x" << h << " " << x << "," << y;
    }
}

TEST(EnvTable, SingleTexelInARowIsFoundAcrossBlockBoundaries) {
    // One lit texel at every position of a 50-wide row (blocks end at 15, 31, 47): all samples
    // land on it, fraction continuous across [0,1).
    for (int lit = 0; lit < 50; ++lit) {
        std::vector<float> v(50, 0.0f);
        v[lit] = 3.0f;
        RgbImage::Texels rgb = grey(v);
        int64_t bad = 0;
        const EnvTables t = build_env_tables(LatLongGrid(50, 1), rgb, Color3f(1.0f), 0.01, bad);
        EXPECT_DOUBLE_EQ(t.full.probability({lit, 0}), 1.0);
        for (float u : {0.0f, 0.25f, 0.5f, k_one_minus_epsilon}) {
            const EnvTable::Sample s = t.full.sample({0.5f, u});
            EXPECT_EQ(s.texel, Vec2i(lit, 0));
            EXPECT_NEAR(s.fraction.x, u, 1e-6f);
        }
    }
}

TEST(EnvTable, CompensatedTableIsTheExcessOverTheMean) {
    const int w = 40, h = 20;
    std::vector<float> v(w * h);
    for (int i = 0; i < w * h; ++i) v[i] = 1.0f + float(i % 7);
    const LatLongGrid grid(w, h);
    RgbImage::Texels rgb = grey(v);
    int64_t bad = 0;
    const EnvTables t = build_env_tables(grid, rgb, Color3f(1.0f), 0.01, bad);
    ASSERT_TRUE(t.compensated.valid());
    const double mean = t.integral / (4.0 * 3.14159265358979323846);
    double excess = 0.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            excess += std::max(v[y * w + x] - mean, 0.0) * grid.texel_solid_angle_exact(y);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double e = std::max(v[y * w + x] - mean, 0.0) * grid.texel_solid_angle_exact(y);
            EXPECT_NEAR(t.compensated.probability({x, y}), e / excess, 1e-6);
            EXPECT_EQ(t.compensated.probability({x, y}) > 0.0, e > 0.0);
        }
    // Constant: no compensated table. Black: no table at all.
    RgbImage::Texels flat = grey(std::vector<float>(w * h, 2.0f));
    EXPECT_FALSE(build_env_tables(grid, flat, Color3f(1.0f), 0.01, bad).compensated.valid());
    RgbImage::Texels black = grey(std::vector<float>(w * h, 0.0f));
    const EnvTables none = build_env_tables(grid, black, Color3f(1.0f), 0.01, bad);
    EXPECT_FALSE(none.full.valid());
    EXPECT_FALSE(none.compensated.valid());
    EXPECT_EQ(none.integral, 0.0);
    EXPECT_EQ(none.full.probability({0, 0}), 0.0);
}

TEST(EnvTable, BuildScalesTheMapAndRejectsBadTexels) {
    std::vector<float> v(16 * 8, 1.0f);
    RgbImage::Texels rgb = grey(v);
    rgb[3 * 5 + 1] = std::numeric_limits<float>::quiet_NaN();
    rgb[3 * 9] = -1.0f;
    rgb[3 * 9 + 2] = std::numeric_limits<float>::infinity();  // same texel: counted once
    rgb[3 * 20] = 3e38f;  // finite, but overflows when scaled by 2
    int64_t bad = 0;
    const EnvTables t = build_env_tables(LatLongGrid(16, 8), rgb, Color3f(2.0f, 0.5f, 1.0f),
                                         0.01, bad);
    EXPECT_EQ(bad, 3);
    EXPECT_EQ(rgb[0], 2.0f);
    EXPECT_EQ(rgb[1], 0.5f);
    EXPECT_EQ(rgb[2], 1.0f);
    EXPECT_EQ(rgb[3 * 5 + 1], 0.0f);
    EXPECT_EQ(rgb[3 * 9], 0.0f);
    EXPECT_EQ(rgb[3 * 9 + 2], 0.0f);
    EXPECT_EQ(rgb[3 * 20], 0.0f);
    ASSERT_TRUE(t.full.valid());
    for (int x = 0; x < 16; ++x)
        for (int y = 0; y < 8; ++y) EXPECT_GT(t.full.probability({x, y}), 0.0) << x << "," << y;
}

}  // namespace
}  // namespace tress
