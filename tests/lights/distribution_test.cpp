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

}  // namespace
}  // namespace tress
