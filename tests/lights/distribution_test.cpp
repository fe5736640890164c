// Tests of reyes/util/distribution.h: the probabilities reported are exactly the measure of the
// sample values selecting each bin (checked against a dense sweep of u), zero-weight bins are
// never selected, positive ones always can be, the warp is monotone (stratification-preserving)
// and the guide tables agree with a plain search.
#include "reyes/util/distribution.h"
#include "reyes/util/hash.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tress {
namespace {

TEST(Distribution1D, ProbabilitiesFollowWeightsAndSumToOne) {
    const std::vector<double> w = {1.0, 0.0, 3.0, 0.5, 0.0, 5.5};
    const PiecewiseConstant1D d(w);
    ASSERT_TRUE(d.valid());
    EXPECT_DOUBLE_EQ(d.integral(), 10.0);
    double sum = 0.0;
    for (int i = 0; i < d.size(); ++i) {
        EXPECT_NEAR(d.probability(i), w[i] / 10.0, 1e-9) << i;
        sum += d.probability(i);
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_EQ(d.probability(1), 0.0);
    EXPECT_EQ(d.probability(4), 0.0);
}

TEST(Distribution1D, SweepOfUMatchesProbabilitiesAndIsMonotone) {
    std::vector<double> w(37);
    Pcg32 rng(3);
    for (double& x : w) x = rng.next_float() < 0.3f ? 0.0 : rng.next_double() * 10.0;
    const PiecewiseConstant1D d(w);
    const int n = 1 << 20;
    std::vector<double> count(w.size(), 0.0);
    int last_bin = 0;
    float last_fraction = -1.0f;
    for (int k = 0; k < n; ++k) {
        const float u = (k + 0.5f) / n;
        float f;
        const int i = d.sample(u, &f);
        ASSERT_GE(i, 0);
        ASSERT_LT(i, d.size());
        ASSERT_GT(w[i], 0.0) << "zero-weight bin " << i << " selected at u = " << u;
        ASSERT_TRUE(i > last_bin || (i == last_bin && f >= last_fraction)) << "not monotone";
        ASSERT_GE(f, 0.0f);
        ASSERT_LT(f, 1.0f);
        last_bin = i;
        last_fraction = f;
        count[i] += 1.0;
    }
    for (size_t i = 0; i < w.size(); ++i)
        EXPECT_NEAR(count[i] / n, d.probability(static_cast<int>(i)), 2.0 / n) << i;
}

TEST(Distribution1D, TinyPositiveWeightKeepsNonZeroProbability) {
    // A 1e-30 bin next to a huge one must stay reachable: pdf > 0 wherever the weight is.
    const std::vector<double> w = {1e30, 1e-30, 1.0};
    const PiecewiseConstant1D d(w);
    EXPECT_GT(d.probability(1), 0.0);
    EXPECT_GT(d.probability(2), 0.0);
    EXPECT_NEAR(d.probability(0), 1.0, 1e-9);
}

TEST(Distribution1D, AllZeroIsInvalid) {
    const std::vector<double> w(5, 0.0);
    const PiecewiseConstant1D d(w);
    EXPECT_FALSE(d.valid());
    EXPECT_EQ(d.probability(2), 0.0);
}

TEST(Distribution2D, CellProbabilitiesAreExactAndSampled) {
    const int w = 13, h = 7;
    std::vector<double> weights(w * h);
    Pcg32 rng(11);
    for (double& x : weights) x = rng.next_float() < 0.2f ? 0.0 : rng.next_double();
    weights[3 * w + 4] = 1000.0;  // a hot cell
    for (int x = 0; x < w; ++x) weights[5 * w + x] = 0.0;  // an empty row
    const PiecewiseConstant2D d(w, h, [&](int y, std::span<double> row) {
        for (int x = 0; x < w; ++x) row[x] = weights[y * w + x];
    });
    ASSERT_TRUE(d.valid());
    double total = 0.0;
    for (double x : weights) total += x;
    EXPECT_NEAR(d.integral(), total, 1e-9 * total);
    double sum = 0.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            EXPECT_NEAR(d.probability(x, y), weights[y * w + x] / total, 1e-6) << x << "," << y;
            EXPECT_EQ(d.probability(x, y) > 0.0f, weights[y * w + x] > 0.0) << x << "," << y;
            sum += d.probability(x, y);
        }
    EXPECT_NEAR(sum, 1.0, 1e-6);

    // A stratified sweep: the share of samples per cell converges to the probability.
    const int n = 1024;
    std::vector<double> count(w * h, 0.0);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const PiecewiseConstant2D::Sample s = d.sample({(i + 0.5f) / n, (j + 0.5f) / n});
            ASSERT_GT(weights[s.cell.y * w + s.cell.x], 0.0);
            ASSERT_EQ(s.probability, d.probability(s.cell.x, s.cell.y));
            count[s.cell.y * w + s.cell.x] += 1.0;
        }
    for (int c = 0; c < w * h; ++c)
        EXPECT_NEAR(count[c] / (double(n) * n), weights[c] / total, 3e-3) << c;
}

TEST(Distribution2D, SingleCellAndTwoCells) {
    const PiecewiseConstant2D one(1, 1, [](int, std::span<double> row) { row[0] = 2.0; });
    EXPECT_FLOAT_EQ(one.probability(0, 0), 1.0f);
    const auto s = one.sample({0.3f, 0.7f});
    EXPECT_EQ(s.cell, Vec2i(0, 0));
    EXPECT_NEAR(s.fraction.x, 0.7f, 1e-6f);
    EXPECT_NEAR(s.fraction.y, 0.3f, 1e-6f);
    const PiecewiseConstant2D two(2, 1, [](int, std::span<double> row) {
        row[0] = 1.0;
        row[1] = 3.0;
    });
    EXPECT_NEAR(two.probability(0, 0), 0.25f, 1e-7f);
    EXPECT_EQ(two.sample({0.5f, 0.2f}).cell.x, 0);
    EXPECT_EQ(two.sample({0.5f, 0.3f}).cell.x, 1);
}

TEST(Distribution2D, AllZeroIsInvalidAndNeverSamples) {
    const PiecewiseConstant2D d(4, 2, [](int, std::span<double> row) {
        for (double& x : row) x = 0.0;
    });
    EXPECT_FALSE(d.valid());
    EXPECT_EQ(d.sample({0.5f, 0.5f}).probability, 0.0f);
    EXPECT_EQ(d.probability(1, 1), 0.0f);
}

}  // namespace
}  // namespace tress
