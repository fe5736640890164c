#include "reyes/util/fast_math.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <limits>

namespace tress {
namespace {

std::array<float, 4> exp_neg4_of(float a, float b, float c, float d) {
    alignas(16) std::array<float, 4> out;
    _mm_store_ps(out.data(), exp_neg4(_mm_setr_ps(a, b, c, d)));
    return out;
}

// Relative error against exp in double over [0, 87), densely (every lane position used) and at
// the ends of each reduction interval, where r is largest.
TEST(ExpNeg4, WithinThreeUlpOfExpOverItsRange) {
    constexpr double ulp = 1.0 / (1 << 23);  // float's relative spacing in [1, 2)
    double worst = 0.0;
    float worst_x = 0.0f;
    auto check = [&](float x0) {
        const std::array<float, 4> x = {x0, x0 * 0.5f, x0 * 0.25f, std::nextafter(x0, 0.0f)};
        const std::array<float, 4> got = exp_neg4_of(x[0], x[1], x[2], x[3]);
        for (int k = 0; k < 4; ++k) {
            const double want = std::exp(-double(x[k]));
            const double rel = std::abs(got[k] - want) / want;
            if (rel > worst) worst = rel, worst_x = x[k];
        }
    };
    for (float x = 0.0f; x < 87.0f; x += 0.000731f) check(x);
    for (int n = 0; n < 125; ++n) {  // the ends of each interval n ln 2 +- ln 2 / 2
        check(float((n + 0.5) * 0.69314718055994531));
        check(std::nextafter(float((n + 0.5) * 0.69314718055994531), 100.0f));
    }
    EXPECT_LT(worst, 3.0 * ulp) << "at x = " << worst_x;
}

TEST(ExpNeg4, ExactAtZeroAndZeroBeyondItsRangeOrForNaN) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    const std::array<float, 4> a = exp_neg4_of(0.0f, 87.0f, nan, inf);
    EXPECT_EQ(a[0], 1.0f);
    EXPECT_EQ(a[1], 0.0f);
    EXPECT_EQ(a[2], 0.0f);
    EXPECT_EQ(a[3], 0.0f);
    // Just below the cut-off the result is still a normal float.
    const std::array<float, 4> b = exp_neg4_of(86.99f, 1e-30f, 1e-7f, 50.0f);
    EXPECT_GE(b[0], std::numeric_limits<float>::min());
    EXPECT_EQ(b[1], 1.0f);
    EXPECT_NEAR(b[2], 1.0f - 1e-7f, 1e-7f);
    EXPECT_NEAR(b[3] / std::exp(-50.0), 1.0, 3e-7);
}

TEST(ExpNeg4, LanesAreIndependent) {
    const std::array<float, 4> a = exp_neg4_of(1.0f, 2.0f, 3.0f, 4.0f);
    for (int k = 0; k < 4; ++k) {
        const float x = float(k + 1);
        EXPECT_EQ(a[k], exp_neg4_of(x, 0.0f, 0.0f, 0.0f)[0]);
        EXPECT_EQ(a[k], exp_neg4_of(0.0f, 0.0f, 0.0f, x)[3]);
    }
}

// The lat-long texel look-up's budget (lights/environment.cpp k_lookup_error) takes the
// polynomial atan2 to be within 4e-7 rad of the true angle everywhere, signs and axes included.
TEST(FastAtan2, WithinFourTenthsOfAMicroradianEverywhere) {
    double worst = 0.0;
    auto check = [&](float y, float x) {
        const double err = std::abs(double(fast_atan2(y, x)) - std::atan2(double(y), double(x)));
        worst = std::max(worst, err);
    };
    Pcg32 rng(3);
    for (int i = 0; i < 200000; ++i) {
        const Vec3f d = sample_uniform_sphere({rng.next_float(), rng.next_float()});
        check(d.y, d.x);
        check(std::sqrt(d.x * d.x + d.y * d.y), d.z);
    }
    for (float a = -3.14159f; a < 3.14159f; a += 1e-4f) check(std::sin(a), std::cos(a));
    for (const float v : {0.0f, 1e-30f, 1.0f, 1e30f})
        for (const float w : {1e-30f, 1.0f, 1e30f})
            check(v, w), check(-v, w), check(v, -w), check(w, v);
    EXPECT_LT(worst, 4e-7);
    // The axes exactly as atan2 has them.
    EXPECT_EQ(fast_atan2(0.0f, 1.0f), 0.0f);
    EXPECT_EQ(fast_atan2(0.0f, -1.0f), k_pi);
    EXPECT_EQ(fast_atan2(1.0f, 0.0f), k_pi_over_2);
    EXPECT_EQ(fast_atan2(-1.0f, 0.0f), -k_pi_over_2);
}

// Against long-double sin and cos, over the range the rectangle light uses (0, 2 pi) and well
// beyond, densely near multiples of pi/2 (where the reduction's remainder is tiny and a
// one-part pi/2 would lose its digits) and pi/4 (where it is largest); the two-lane version
// equal to the scalar one bit for bit.
TEST(SincosDouble, WithinTwoAndAHalfE16AndLanesEqualTheScalar) {
    long double worst = 0.0L;
    int64_t lane_mismatches = 0;
    auto check = [&](double x, double y) {
        const SinCosOf<double> a = sincos_double(x), b = sincos_double(y);
        for (const auto& [v, r] : {std::pair{x, a}, std::pair{y, b}})
            worst = std::max({worst, std::abs(r.sin - std::sin(static_cast<long double>(v))),
                              std::abs(r.cos - std::cos(static_cast<long double>(v)))});
        alignas(16) double s[2], c[2];
        const SinCosOf<__v2df> l = sincos_double(__v2df{x, y});
        _mm_store_pd(s, l.sin);
        _mm_store_pd(c, l.cos);
        lane_mismatches += std::bit_cast<uint64_t>(s[0]) != std::bit_cast<uint64_t>(a.sin);
        lane_mismatches += std::bit_cast<uint64_t>(c[0]) != std::bit_cast<uint64_t>(a.cos);
        lane_mismatches += std::bit_cast<uint64_t>(s[1]) != std::bit_cast<uint64_t>(b.sin);
        lane_mismatches += std::bit_cast<uint64_t>(c[1]) != std::bit_cast<uint64_t>(b.cos);
    };
    Pcg32 rng(11);
    for (int i = 0; i < 200000; ++i)
        check(6.283185307179586 * rng.next_double(), 200.0 * (rng.next_double() - 0.5));
    const double half_pi = 1.5707963267948966;
    for (int q = -40; q <= 40; ++q)
        for (const double d : {0.0, 1e-300, 1e-17, -1e-12, 1e-6, 0.25 * half_pi, 0.5 * half_pi,
                               -0.5 * half_pi, 0.5000001 * half_pi})
            check(q * half_pi + d, std::nextafter(q * half_pi, 1e300) + d);
    check(1e6, -1e6);
    EXPECT_LT(worst, 2.5e-16L);
    EXPECT_EQ(lane_mismatches, 0);
    // Exact at 0.
    EXPECT_EQ(sincos_double(0.0).sin, 0.0);
    EXPECT_EQ(sincos_double(0.0).cos, 1.0);
}

}  // namespace
}  // namespace tress
