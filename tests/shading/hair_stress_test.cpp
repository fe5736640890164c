// Robustness of the hair model and its samplers over random and extreme input: theta_r = +-pi/2
// exactly, wi along the tangent, u = 0 and 1 - 2^-24, widths down to 1e-4 rad, intensities at their
// ceiling, lobes switched off, degenerate frames. Nothing may be NaN, Inf or negative. Also the
// largest sample weight f cos / pdf for the default parameters, with a bound. The default run does
// 2e6 evaluations + samples; TRESS_SLOW_TESTS=1 does 1e8.
#include "hair_test_common.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"
#include "shading/uniform_sphere.h"

#include <gtest/gtest.h>

namespace tress::test {
namespace {

float pick_width(Pcg32& rng) {
    switch (rng.next_u32() % 5) {
    case 0: return k_hair_min_width;
    case 1: return k_hair_min_width * (1.0f + 100.0f * rng.next_float());
    case 2: return k_hair_max_width;
    default: return radians(0.01f + 60.0f * rng.next_float());
    }
}

Color3f pick_colour(Pcg32& rng) {
    switch (rng.next_u32() % 5) {
    case 0: return Color3f(0.0f);
    case 1: return Color3f(k_hair_max_intensity);
    case 2: return Color3f(rng.next_float(), 0.0f, 0.0f);
    default: return Color3f(rng.next_float(), rng.next_float(), rng.next_float());
    }
}

HairParams random_params(Pcg32& rng) {
    HairParams p;
    p.color_r = pick_colour(rng);
    p.color_tt = pick_colour(rng);
    p.color_trt = pick_colour(rng);
    const uint32_t g = rng.next_u32() % 4;
    p.glint = g == 0 ? 0.0f : g == 1 ? k_hair_max_intensity : 10.0f * rng.next_float();
    p.alpha_r = (rng.next_float() - 0.5f) * k_pi;
    p.alpha_tt = (rng.next_float() - 0.5f) * k_pi;
    p.alpha_trt = (rng.next_float() - 0.5f) * k_pi;
    p.beta_r = pick_width(rng);
    p.beta_tt = pick_width(rng);
    p.beta_trt = pick_width(rng);
    p.gamma_tt = pick_width(rng);
    p.gamma_g = pick_width(rng);
    p.phi_g = rng.next_u32() % 4 == 0 ? (rng.next_u32() % 2 ? 0.0f : k_pi_over_2)
                                      : rng.next_float() * k_pi_over_2;
    return p;
}

float pick_u(Pcg32& rng) {
    switch (rng.next_u32() % 8) {
    case 0: return 0.0f;
    case 1: return k_one_minus_epsilon;
    case 2: return 0.5f;
    default: return rng.next_float();
    }
}

struct Counters {
    int64_t evals = 0, samples = 0, valid = 0;
};

void check_eval(const SadeghiHair::Eval& e) {
    for (int k = 0; k < k_hair_lobe_count; ++k)
        for (int c = 0; c < 3; ++c)
            ASSERT_TRUE(std::isfinite(e.lobes[k][c]) && e.lobes[k][c] >= 0.0f);
    ASSERT_TRUE(is_finite(e.f) && min_component(e.f) >= 0.0f);
    ASSERT_TRUE(std::isfinite(e.pdf) && e.pdf >= 0.0f);
    ASSERT_TRUE(e.cos_term >= 0.0f && e.cos_term <= 1.0f);
}

void check_sample(const BsdfSample& s, Counters& n) {
    ++n.samples;
    ASSERT_TRUE(std::isfinite(s.pdf) && s.pdf >= 0.0f);
    if (s.pdf == 0.0f) return;
    ++n.valid;
    ASSERT_TRUE(is_finite(s.wi));
    ASSERT_NEAR(glm::length(s.wi), 1.0f, 1e-4f);
    ASSERT_TRUE(is_finite(s.f) && min_component(s.f) >= 0.0f);
    const Vec3f w = s.f * (s.cos_term / s.pdf);
    ASSERT_TRUE(is_finite(w) && min_component(w) >= 0.0f);
}

void stress(int64_t budget, uint64_t seed) {
    Pcg32 rng(seed);
    Counters n;
    while (n.evals + n.samples < budget) {
        const HairParams p = random_params(rng);
        // Frames: canonical with special theta_r, or random world frames with wo = +-tangent.
        Vec3f u = sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float()));
        Vec3f wo = sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float()));
        const uint32_t frame = rng.next_u32() % 6;
        if (frame == 0) wo = u;
        if (frame == 1) wo = -u;
        if (frame == 2) u = Vec3f(0.0f);  // degenerate tangent: falls back to +z
        const float special[] = {-k_pi_over_2, k_pi_over_2, 0.0f, 1.5707f, -1.5707f};
        const SadeghiHair hair = frame == 3 ? SadeghiHair::from_theta_r(p, special[rng.next_u32() % 5])
                                            : SadeghiHair(p, u, wo);
        const UniformSphereHair uniform(hair);
        for (int i = 0; i < 100; ++i) {
            Vec3f wi = sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float()));
            switch (rng.next_u32() % 10) {
            case 0: wi = u; break;
            case 1: wi = -u; break;
            case 2: wi = wo; break;
            case 3: wi = -wo; break;
            default: break;
            }
            check_eval(hair.eval(wi));
            ASSERT_TRUE(std::isfinite(hair.pdf(wi)) && hair.pdf(wi) >= 0.0f);
            check_eval(hair.eval_angles((rng.next_float() - 0.5f) * 4.0f,
                                        (rng.next_float() - 0.5f) * 8.0f));
            n.evals += 3;
            check_sample(hair.sample(Vec2f(pick_u(rng), pick_u(rng))), n);
            check_sample(uniform.sample(Vec2f(pick_u(rng), pick_u(rng))), n);
            if (::testing::Test::HasFatalFailure()) return;
        }
    }
    std::printf("stress: %lld evaluations, %lld samples (%lld valid)\n",
                static_cast<long long>(n.evals), static_cast<long long>(n.samples),
                static_cast<long long>(n.valid));
}

TEST(HairStress, RandomAndExtremeInputs) { stress(2'000'000, 1); }

TEST(HairStress, HundredMillionSlow) {
    if (!slow_tests_enabled()) GTEST_SKIP() << "set TRESS_SLOW_TESTS=1 for the 1e8 run";
    stress(100'000'000, 2);
}

TEST(HairStress, NanAndGarbageThroughResolve) {
    HairArtistParams a;
    a.beta_r_deg = NAN;
    a.gamma_tt_deg = 0.0f;
    a.gamma_g_deg = -1.0f;
    a.color_trt = Color3f(INFINITY);
    a.glint = NAN;
    a.alpha_r_deg = -INFINITY;
    const SadeghiHair hair = SadeghiHair::from_theta_r(resolve(a), NAN);
    check_eval(hair.eval(Vec3f(1.0f, 0.0f, 0.0f)));
    check_eval(hair.eval(Vec3f(NAN)));
    check_eval(hair.eval(Vec3f(0.0f)));
    Counters n;
    check_sample(hair.sample(Vec2f(NAN, 2.0f)), n);
    check_sample(hair.sample(Vec2f(-1.0f, 0.5f)), n);
    const SadeghiHair nan_frame(resolve(HairArtistParams{}), Vec3f(NAN), Vec3f(NAN));
    check_eval(nan_frame.eval(Vec3f(0.0f, 1.0f, 0.0f)));
    check_sample(nan_frame.sample(Vec2f(0.3f, 0.6f)), n);
}

TEST(HairStress, LargestWeightForDefaultsIsBounded) {
    // Max over theta_r and samples of max_component(f cos / pdf) with the default parameters.
    const HairParams p = resolve(HairArtistParams{});
    Pcg32 rng(9);
    float largest = 0.0f, largest_theta_r = 0.0f;
    const int n_theta = slow_tests_enabled() ? 2000 : 200;
    for (int t = 0; t <= n_theta; ++t) {
        const float theta_r = -k_pi_over_2 + k_pi * t / n_theta;
        const SadeghiHair hair = SadeghiHair::from_theta_r(p, theta_r);
        for (int i = 0; i < 5000; ++i) {
            const BsdfSample s = hair.sample(Vec2f(rng.next_float(), rng.next_float()));
            if (s.pdf == 0.0f) continue;
            const float w = max_component(s.f) * s.cos_term / s.pdf;
            if (w > largest) largest = w, largest_theta_r = theta_r;
        }
    }
    std::printf("largest default-parameter weight: %.3f at theta_r = %.1f deg\n", largest,
                degrees(largest_theta_r));
    // Per lobe, f cos / (P_k p_k) <= 4 I_k max(M / p_theta) max(N / p_phi) / P_k, the 4 being the
    // largest cos^2(theta_i) / cos^2(theta_d); for the defaults TT (small P_TT, narrow in both
    // angles) dominates at theta_r -> +-90 deg with ~63 (docs/hair.md).
    EXPECT_LT(largest, 100.0f);
}

}  // namespace
}  // namespace tress::test
