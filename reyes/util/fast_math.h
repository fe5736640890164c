// Elementary functions cheaper than libm's where Tress calls them millions of times a frame:
// atan and atan2 by one polynomial (the hair model's angles, the lat-long texel of a direction),
// exp(-x) of four floats at once (the hair model's four Gaussian lobes) and sine and cosine in
// double precision, one or two at a time (the rectangle light's spherical-rectangle sampler).
// Each states its error; every caller that must agree with another (sample, pdf and eval of one
// light or BSDF) goes through the same function. Thread-safety: pure functions.
#pragma once

#include "reyes/util/math.h"

#include <emmintrin.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace tress {

/// An angle in [0, pi/2] and its complement pi/2 - angle, each computed without cancellation.
struct QuadrantAngle {
    float angle, complement;
};

/// atan(t) for t in [0, 1], max error 4e-8 rad plus float rounding: t P(t^2), a
/// least-squares/minimax fit made for the hair model (shading/hair_sadeghi.cpp), where every
/// angle derived from a direction goes through it, so eval, pdf and sample see the same values;
/// it is 2-3x cheaper than atan. T is float or GCC's four-float vector __v4sf (lane-wise
/// arithmetic; __m128 itself would lose its may_alias attribute as a template argument): the
/// same operations either way, so a lane equals the scalar result bit for bit.
template <typename T>
[[gnu::always_inline]] inline T polynomial_atan(T t) {
    // Estrin's scheme: a third of Horner's dependency chain, the same coefficients.
    const T t2 = t * t, t4 = t2 * t2, t8 = t4 * t4;
    const T p01 = 0.99999933808700192f - 0.33329866316461054f * t2;
    const T p23 = 0.19946615937231771f - 0.13908855564794512f * t2;
    const T p45 = 0.096427395704225399f - 0.055919394344866591f * t2;
    const T p67 = 0.021867675025217147f - 0.0040558291935863409f * t2;
    return t * ((p01 + t4 * p23) + t8 * (p45 + t4 * p67));
}

/// atan2(y, x) for x, y >= 0, not both 0, by octant folding of polynomial_atan.
[[gnu::always_inline]] inline QuadrantAngle quadrant_atan2(float y, float x) {
    const float hi = std::max(x, y), lo = std::min(x, y);
    if (!(hi > 0.0f)) return {0.0f, k_pi_over_2};
    const float a = polynomial_atan(lo / hi);  // the angle to the nearer axis, [0, pi/4]
    return y > x ? QuadrantAngle{k_pi_over_2 - a, a} : QuadrantAngle{a, k_pi_over_2 - a};
}

/// atan2(y, x) through quadrant_atan2, within 4e-7 rad of the exact angle (the axes exact);
/// (+-0, +-0) gives +-0, also for x = -0 where std::atan2 gives +-pi (the lat-long look-up then
/// puts an exact pole direction in column 0 rather than W/2: harmless, as every look-up of a
/// texel goes through the same function and the pole rows have no safe interior).
[[gnu::always_inline]] inline float fast_atan2(float y, float x) {
    const QuadrantAngle q = quadrant_atan2(std::abs(y), std::abs(x));
    const float a = x < 0.0f ? k_pi - q.angle : q.angle;
    return std::copysign(a, y);
}

/// A sine and cosine pair.
template <typename T>
struct SinCosOf {
    T sin, cos;
};

/// c_0 x^n + c_1 x^(n-1) + ... + c_n by Horner's rule, ((c_0 x + c_1) x + ...) x + c_n, at
/// least two coefficients. T is a float type or a GCC vector of one (a scalar coefficient is
/// broadcast); the same operations, in the same order, as the hand-written chain.
template <typename T, typename A, typename B>
[[gnu::always_inline]] inline T horner(T x, A a, B b) {
    return a * x + b;
}
template <typename T, typename A, typename B, typename... C>
[[gnu::always_inline]] inline T horner(T x, A a, B b, C... rest) {
    return horner(x, a * x + b, rest...);
}

namespace detail {

/// sin and cos of |r| <= pi/4 (a little more is fine) in double: Taylor series to r^17 and
/// r^18 (truncation below 1e-20). T is double or GCC's two-double vector __v2df.
template <typename T>
[[gnu::always_inline]] inline SinCosOf<T> sincos_quarter_pi_double(T r) {
    const T r2 = r * r;
    const T s = horner(r2, 1.0 / 355687428096000.0, -1.0 / 1307674368000.0, 1.0 / 6227020800.0,
                       -1.0 / 39916800.0, 1.0 / 362880.0, -1.0 / 5040.0, 1.0 / 120.0, -1.0 / 6.0);
    const T c = horner(r2, 1.0 / 6402373705728000.0, -1.0 / 20922789888000.0,
                       1.0 / 87178291200.0, -1.0 / 479001600.0, 1.0 / 3628800.0,
                       -1.0 / 40320.0, 1.0 / 720.0, -1.0 / 24.0, 0.5);
    return {r + r * r2 * s, 1.0 - r2 * c};
}

/// x = q pi/2 + r with q = round(x 2/pi) (adding and subtracting 1.5 x 2^52 rounds to an integer
/// without SSE4.1 or libm; q's low bits stay in the low bits of the sum, returned in `shifted`)
/// and r by Cody and Waite's three-part pi/2 (fdlibm's: each part's product with q is exact for
/// |q| < 2^20), so r keeps its full precision even where it is tiny (x near a multiple of pi/2).
template <typename T>
[[gnu::always_inline]] inline T reduce_half_pi(T x, T& shifted) {
    constexpr double k_round = 6755399441055744.0;  // 1.5 x 2^52
    shifted = x * 0.63661977236758134308 + k_round;
    const T q = shifted - k_round;
    return ((x - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11) -
           q * 2.02226624879595063154e-21;
}

}  // namespace detail

/// sin and cos of a double |x| < 2^20 (then |q| < 2^20, for which the reduction's products are
/// exact), within 2.5e-16 of the exact values (1.5e-16 the largest error the test finds,
/// tests/util/fast_math_test.cpp); sincos_double of two lanes gives the same bits lane by lane.
inline SinCosOf<double> sincos_double(double x) {
    double shifted;
    const double r = detail::reduce_half_pi(x, shifted);
    const SinCosOf<double> p = detail::sincos_quarter_pi_double(r);
    // The quadrant q mod 4: swap for odd q, sin negated for q = 2, 3, cos for q = 1, 2.
    const uint64_t q = std::bit_cast<uint64_t>(shifted);
    const uint64_t sin_sign = (q & 2u) << 62, cos_sign = ((q + 1u) & 2u) << 62;
    const bool odd = (q & 1u) != 0;
    return {std::bit_cast<double>(std::bit_cast<uint64_t>(odd ? p.cos : p.sin) ^ sin_sign),
            std::bit_cast<double>(std::bit_cast<uint64_t>(odd ? p.sin : p.cos) ^ cos_sign)};
}

/// sincos_double of two doubles in SSE2 lanes.
inline SinCosOf<__v2df> sincos_double(__v2df x) {
    __v2df shifted;
    const __v2df r = detail::reduce_half_pi(x, shifted);
    const SinCosOf<__v2df> p = detail::sincos_quarter_pi_double(r);
    const __m128i q = _mm_castpd_si128(shifted);
    const __m128i one = _mm_set1_epi64x(1), two = _mm_set1_epi64x(2);
    const __m128i sin_sign = _mm_slli_epi64(_mm_and_si128(q, two), 62);
    const __m128i cos_sign = _mm_slli_epi64(_mm_and_si128(_mm_add_epi64(q, one), two), 62);
    const __m128d odd = _mm_castsi128_pd(
        _mm_sub_epi64(_mm_setzero_si128(), _mm_and_si128(q, one)));
    const __m128d s = _mm_or_pd(_mm_and_pd(odd, p.cos), _mm_andnot_pd(odd, p.sin));
    const __m128d c = _mm_or_pd(_mm_and_pd(odd, p.sin), _mm_andnot_pd(odd, p.cos));
    return {_mm_xor_pd(s, _mm_castsi128_pd(sin_sign)), _mm_xor_pd(c, _mm_castsi128_pd(cos_sign))};
}

/// exp(-x) lane by lane, in SSE2, for x >= 0 (negative x are valid down to -88). x = n ln 2 + r
/// with n = round(x / ln 2) and |r| <= ln 2 / 2 (ln 2 in two parts, so n ln 2 is exact), e^-r by
/// its Taylor polynomial to degree 7 (truncation below 7.3e-9 relative), 2^-n by building the
/// float's exponent. Relative error below 3 x 2^-23 for 0 <= x < 87 (tests/util/
/// fast_math_test.cpp); 0 for x >= 87 (where exp(-x) nears the subnormals) and for NaN. One
/// call in place of the hair model's four libm expf took its eval from 51.8 to 37.2 ns.
inline __m128 exp_neg4(__m128 x) {
    const __m128 v = _mm_sub_ps(_mm_setzero_ps(), x);
    // Adding 1.5 * 2^23 rounds v / ln 2 to an integer held in the low mantissa bits.
    const __m128 shifter = _mm_set1_ps(12582912.0f);
    const __m128 shifted = _mm_add_ps(_mm_mul_ps(v, _mm_set1_ps(1.44269504088896341f)), shifter);
    const __m128i n = _mm_sub_epi32(_mm_castps_si128(shifted), _mm_castps_si128(shifter));
    const __m128 nf = _mm_sub_ps(shifted, shifter);
    // r = v - n ln 2 with ln 2 = 0.693145751953125 (15 significant bits: n ln2_hi is exact for
    // |n| <= 2^9) + 1.42860677e-6.
    __m128 r = _mm_sub_ps(v, _mm_mul_ps(nf, _mm_set1_ps(0.693145751953125f)));
    r = _mm_sub_ps(r, _mm_mul_ps(nf, _mm_set1_ps(1.42860676533018e-6f)));
    // e^r = 1 + r (1 + r (1/2 + r (1/6 + ... + r / 7!))), Horner.
    __m128 p = _mm_set1_ps(1.0f / 5040.0f);
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f / 720.0f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f / 120.0f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f / 24.0f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f / 6.0f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(0.5f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f));
    p = _mm_add_ps(_mm_mul_ps(p, r), _mm_set1_ps(1.0f));
    // 2^n as a float: the biased exponent n + 127 (n >= -126 below the cut-off).
    const __m128i biased = _mm_add_epi32(n, _mm_set1_epi32(127));
    const __m128 scale = _mm_castsi128_ps(_mm_slli_epi32(biased, 23));
    const __m128 keep = _mm_cmplt_ps(x, _mm_set1_ps(87.0f));  // false for NaN
    return _mm_and_ps(_mm_mul_ps(p, scale), keep);
}

}  // namespace tress
