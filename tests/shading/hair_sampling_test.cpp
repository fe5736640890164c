// ISHair sampling (Ou et al. 2012) checked against its own density and against the uniform
// baseline: Pearson chi-square of sample() against pdf() (pbrt/Mitsuba manner), per-sample
// agreement of sample() with pdf()/eval(), lobe frequencies against P_k, support (f > 0 implies
// pdf > 0), and ISHair vs uniform vs quadrature estimates of reflected radiance.
// The full chi-square grid runs with TRESS_SLOW_TESTS=1; the default run takes a handful.
#include "hair_test_common.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"
#include "shading/uniform_sphere.h"
#include "support/chi2.h"

#include <gtest/gtest.h>

namespace tress::test {
namespace {

/// The default suite's chi-square configurations: defaults, grazing, narrow, wide, glint-heavy,
/// single lobes.
std::vector<HairConfig> default_chi2_configs() {
    std::vector<HairConfig> out;
    auto add = [&](const char* name, float theta_r, auto edit) {
        HairConfig c;
        c.name = name;
        c.theta_r_deg = theta_r;
        c.artist.color_tt = Color3f(0.8f, 0.5f, 0.3f);
        c.artist.color_trt = Color3f(0.6f, 0.4f, 0.2f);
        edit(c.artist);
        out.push_back(c);
    };
    add("default", 30.0f, [](HairArtistParams&) {});
    add("default", -60.0f, [](HairArtistParams&) {});
    add("grazing narrow", 89.0f, [](HairArtistParams& a) {
        a.beta_r_deg = 2.0f;
        a.gamma_tt_deg = 5.0f;
        a.gamma_g_deg = 5.0f;
    });
    add("wide", 0.0f, [](HairArtistParams& a) {
        a.beta_r_deg = 15.0f;
        a.gamma_tt_deg = 40.0f;
        a.gamma_g_deg = 30.0f;
        a.phi_g_deg = 45.0f;
    });
    add("glint heavy", -30.0f, [](HairArtistParams& a) {
        a.glint = 5.0f;
        a.color_r = Color3f(0.0f);
        a.phi_g_deg = 30.0f;
        a.gamma_g_deg = 6.0f;
    });
    add("TT only", -89.0f, [](HairArtistParams& a) {
        a.color_r = a.color_trt = Color3f(0.0f);
        a.gamma_tt_deg = 8.0f;
    });
    return out;
}

Chi2Result run_chi2(const HairConfig& c, int test_count, uint64_t seed) {
    const SadeghiHair hair = make_hair(c);
    Chi2Options o;
    o.test_count = test_count;
    o.seed = seed;
    o.zero_cell_tolerance = 0.0;  // any sample where the pdf is zero fails
    return chi2_sphere(
        [&](Vec2f u) -> std::optional<Vec3f> {
            const BsdfSample s = hair.sample(u);
            if (!(s.pdf > 0.0f)) return std::nullopt;
            return s.wi;
        },
        [&](const Vec3f& w) { return double(hair.pdf(w)); }, o);
}

TEST(HairSampling, ChiSquareDefaultConfigurations) {
    const std::vector<HairConfig> configs = default_chi2_configs();
    for (size_t i = 0; i < configs.size(); ++i) {
        const Chi2Result r = run_chi2(configs[i], static_cast<int>(configs.size()), 100 + i);
        EXPECT_TRUE(r.passed) << describe(configs[i]) << ": " << r.message;
        std::printf("  %-60s %s\n", describe(configs[i]).substr(0, 60).c_str(), r.message.c_str());
    }
}

TEST(HairSampling, ChiSquareFullGridSlow) {
    if (!slow_tests_enabled()) GTEST_SKIP() << "set TRESS_SLOW_TESTS=1 for the 56-configuration grid";
    const std::vector<HairConfig> configs = hair_config_grid();
    int failures = 0;
    for (size_t i = 0; i < configs.size(); ++i) {
        const Chi2Result r = run_chi2(configs[i], static_cast<int>(configs.size()), 1000 + i);
        EXPECT_TRUE(r.passed) << describe(configs[i]) << ": " << r.message;
        failures += !r.passed;
    }
    EXPECT_EQ(failures, 0);
}

/// The range of eval() over wi and four neighbours at angular distance `delta`: a float unit
/// vector pins its direction down only to ~1e-7 rad, so this is what "the value at the returned
/// direction" can mean where f or the pdf is steep (lobe widths of 1e-2 rad, 1/cos^2(theta_d)
/// near 1000).
struct EvalRange {
    Color3f f_lo{INFINITY}, f_hi{0.0f};
    float pdf_lo = INFINITY, pdf_hi = 0.0f;
};

EvalRange eval_range(const SadeghiHair& hair, const Vec3f& wi, float delta) {
    Vec3f b1, b2;
    coordinate_system(wi, b1, b2);
    EvalRange r;
    for (const Vec3f& w : {wi, glm::normalize(wi + delta * b1), glm::normalize(wi - delta * b1),
                           glm::normalize(wi + delta * b2), glm::normalize(wi - delta * b2)}) {
        const SadeghiHair::Eval e = hair.eval(w);
        if (!(e.pdf > 0.0f)) continue;
        r.f_lo = glm::min(r.f_lo, e.f);
        r.f_hi = glm::max(r.f_hi, e.f);
        r.pdf_lo = std::min(r.pdf_lo, e.pdf);
        r.pdf_hi = std::max(r.pdf_hi, e.pdf);
    }
    return r;
}

/// True when v lies in [lo, hi] widened by the relative tolerance rel and by 1e-12 absolute (the
/// far tails of narrow Gaussians, exp(-40) and below, carry float rounding of their exponent).
bool within(float v, float lo, float hi, float rel) {
    return v >= lo * (1.0f - rel) - 1e-12f && v <= hi * (1.0f + rel) + 1e-12f;
}

TEST(HairSampling, SampleAgreesWithPdfAndEval) {
    // sample() returns f and the mixture pdf computed from the sampled angles, not re-derived
    // from the direction, so the two agree up to the float resolution of wi. Checked: (1) f, pdf
    // and the weight f cos / pdf lie in the range of eval()/pdf() over the directions within
    // 4e-7 rad of wi (2x the measured angle round trip through a direction), widened by 1e-5;
    // (2) the literal check, f and pdf equal to eval()/pdf() at wi to 1e-5 relative, for
    // every sample at which wi determines them to 1e-5 (their range over that neighbourhood is
    // narrower than 1e-5); the rest are lobe tails of beta or gamma near 1e-2 rad and 1/cos^2 near
    // 1000, where one float step of wi moves eval by more than 1e-5 and no float direction could
    // carry the sampled value; (3) >= 97 % of all samples equal eval(wi) to 1e-5 outright. A
    // lobe-only pdf, a missing 1/cos or a formula that differs from the density by more than
    // rounding fails (1) by orders of magnitude; a 1e-4 relative pdf error fails it too.
    Pcg32 rng(3);
    const float edges[] = {0.0f, 0x1p-24f, 0.25f, 0.5f, 0.75f, k_one_minus_epsilon};
    constexpr float k_delta = 4e-7f, k_rel = 1e-5f;
    int64_t valid = 0, exact = 0, conditioned = 0;
    for (const HairConfig& c : hair_config_grid()) {
        const SadeghiHair hair = make_hair(c);
        auto check = [&](Vec2f u) {
            const BsdfSample s = hair.sample(u);
            ASSERT_TRUE(std::isfinite(s.pdf) && s.pdf >= 0.0f) << describe(c);
            if (s.pdf == 0.0f) return;
            ++valid;
            const SadeghiHair::Eval e = hair.eval(s.wi);
            ASSERT_NEAR(glm::length(s.wi), 1.0f, 1e-5f);
            ASSERT_EQ(e.pdf, hair.pdf(s.wi));
            ASSERT_NEAR(s.cos_term, e.cos_term, 1e-6f);
            const EvalRange r = eval_range(hair, s.wi, k_delta);
            ASSERT_TRUE(within(s.pdf, r.pdf_lo, r.pdf_hi, k_rel))
                << describe(c) << ": pdf " << s.pdf << " vs [" << r.pdf_lo << ", " << r.pdf_hi
                << "] around wi, pdf(wi) " << e.pdf;
            const auto equal = [&](float a, float b) { return std::abs(a - b) <= k_rel * b + 1e-30f; };
            // wi determines eval to 1e-5 when the neighbourhood's range is that narrow.
            bool determined = r.pdf_hi - r.pdf_lo <= 0.5f * k_rel * e.pdf;
            for (int ch = 0; ch < 3; ++ch)
                determined = determined && r.f_hi[ch] - r.f_lo[ch] <= 0.5f * k_rel * e.f[ch] + 1e-30f;
            bool all_exact = equal(s.pdf, e.pdf);
            for (int ch = 0; ch < 3; ++ch) {
                ASSERT_TRUE(within(s.f[ch], r.f_lo[ch], r.f_hi[ch], k_rel))
                    << describe(c) << ": f " << s.f[ch] << " vs [" << r.f_lo[ch] << ", "
                    << r.f_hi[ch] << "], eval(wi) " << e.f[ch];
                // The weight within the range its f and pdf ranges allow.
                const float w = s.f[ch] * s.cos_term / s.pdf;
                ASSERT_TRUE(std::isfinite(w) && w >= 0.0f);
                ASSERT_TRUE(within(w, r.f_lo[ch] * s.cos_term / r.pdf_hi,
                                   r.f_hi[ch] * s.cos_term / r.pdf_lo, 2.0f * k_rel))
                    << describe(c) << ": weight " << w;
                all_exact = all_exact && equal(s.f[ch], e.f[ch]);
            }
            exact += all_exact;
            if (determined) {
                ++conditioned;
                ASSERT_TRUE(all_exact) << describe(c) << ": sample() differs from eval(wi) by more "
                                       << "than 1e-5 where wi determines eval: pdf " << s.pdf
                                       << " vs " << e.pdf;
            }
            ASSERT_GE(s.lobe, 0);
            ASSERT_GT(hair.lobe_probability(static_cast<HairLobe>(s.lobe)), 0.0f)
                << "a lobe without energy was selected";
        };
        for (float a : edges)
            for (float b : edges) check(Vec2f(a, b));
        for (int n = 0; n < 20000; ++n) check(Vec2f(rng.next_float(), rng.next_float()));
    }
    EXPECT_GT(valid, 56 * 20000 * 99 / 100);
    std::printf("  %lld valid samples, %.4f %% equal eval(wi) and pdf(wi) to 1e-5 relative; "
                "all %lld (%.4f %%) at which wi determines eval to 1e-5 do\n",
                static_cast<long long>(valid), 100.0 * double(exact) / double(valid),
                static_cast<long long>(conditioned), 100.0 * double(conditioned) / double(valid));
    EXPECT_GT(double(conditioned), 0.5 * double(valid));  // measured 55.1 % (4e-7 rad is generous)
    EXPECT_GT(double(exact), 0.97 * double(valid));  // measured 98.8 %
}

TEST(HairSampling, LobeFrequenciesMatchProbabilities) {
    for (const HairConfig& c : default_chi2_configs()) {
        const SadeghiHair hair = make_hair(c);
        std::array<int64_t, 4> count{};
        const int n = 400000;
        Pcg32 rng(11);
        for (int i = 0; i < n; ++i) {
            const BsdfSample s = hair.sample(Vec2f(rng.next_float(), rng.next_float()));
            ASSERT_GE(s.lobe, 0);
            ++count[s.lobe];
        }
        for (int k = 0; k < 4; ++k) {
            const double p = hair.lobe_probability(static_cast<HairLobe>(k));
            const double sigma = std::sqrt(n * p * (1 - p));
            EXPECT_NEAR(double(count[k]), n * p, 5.0 * sigma + 1e-9) << describe(c) << " lobe " << k;
        }
    }
}

TEST(HairSampling, PdfPositiveWhereverFIsPositive) {
    // Dense (theta_i, phi) grid plus random directions, every configuration. The only place where
    // f > 0 may meet pdf = 0 is the measure-zero half circle |phi| = pi exactly with TT off (see
    // docs/hair.md); neither probe set contains it.
    Pcg32 rng(5);
    int64_t probes = 0;
    for (const HairConfig& c : hair_config_grid()) {
        const SadeghiHair hair = make_hair(c);
        auto probe = [&](const Vec3f& wi) {
            const SadeghiHair::Eval e = hair.eval(wi);
            ++probes;
            if (max_component(e.f) > 0.0f) {
                ASSERT_GT(e.pdf, 0.0f) << describe(c) << " wi " << wi.x << " " << wi.y << " " << wi.z;
            }
            for (int k = 0; k < 3; ++k) {
                // Each sampled lobe covers its own f (the glint beyond pi/2 is covered by TRT).
                if (max_component(e.lobes[k]) > 0.0f) {
                    ASSERT_GT(hair.lobe_pdf(static_cast<HairLobe>(k), wi), 0.0f) << describe(c);
                }
            }
        };
        const int n = 300;
        for (int i = 0; i < n; ++i) {
            const float theta = -k_pi_over_2 + k_pi * (i + 0.5f) / n;
            for (int j = 0; j < 2 * n; ++j) probe(hair.direction(theta, -k_pi + k_pi * (j + 0.5f) / n));
        }
        for (int i = 0; i < 50000; ++i)
            probe(sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float())));
    }
    EXPECT_GT(probes, 10'000'000);
}

/// Reflected radiance of a smooth incident field by ISHair, uniform sampling and quadrature.
struct Estimate {
    double mean, sigma;
};

template <typename Strategy>
Estimate estimate(const Strategy& strategy, const std::function<double(const Vec3f&)>& li,
                  int n, uint64_t seed) {
    Pcg32 rng(seed);
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < n; ++i) {
        const BsdfSample s = strategy.sample(Vec2f(rng.next_float(), rng.next_float()));
        double v = 0.0;
        if (s.pdf > 0.0f) v = luminance(s.f) * s.cos_term * li(s.wi) / s.pdf;
        sum += v;
        sum2 += v * v;
    }
    const double mean = sum / n;
    return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n)};
}

TEST(HairSampling, IshairUniformAndQuadratureAgree) {
    const Vec3f d = glm::normalize(Vec3f(0.4f, -0.3f, 0.6f));
    const std::vector<std::pair<const char*, std::function<double(const Vec3f&)>>> fields = {
        {"constant", [](const Vec3f&) { return 1.0; }},
        {"z^2", [](const Vec3f& w) { return double(w.z) * w.z; }},
        {"sky", [](const Vec3f& w) { return 0.2 + std::max(0.0f, w.x + 0.5f * w.y); }},
        {"lobe", [d](const Vec3f& w) { return std::exp(4.0 * (glm::dot(w, d) - 1.0)); }},
    };
    const std::vector<HairConfig> all = default_chi2_configs();
    std::vector<HairConfig> configs = {all[0], all[1], all[4], all[0]};
    configs[3].name = "narrow";
    configs[3].theta_r_deg = 45.0f;
    configs[3].artist.beta_r_deg = 3.0f;
    configs[3].artist.gamma_tt_deg = 5.0f;
    configs[3].artist.gamma_g_deg = 5.0f;
    uint64_t seed = 1;
    for (const HairConfig& c : configs) {
        const HairParams p = resolve(c.artist);
        const SadeghiHair hair = make_hair(c);
        const UniformSphereHair uniform(hair);
        for (const auto& [name, li] : fields) {
            const Estimate a = estimate(hair, li, 1 << 18, seed++);
            const Estimate b = estimate(uniform, li, 1 << 18, seed++);
            const double ref = integrate_hair_sphere<1>(hair, p, [&](const Vec3f& w) {
                const SadeghiHair::Eval e = hair.eval(w);
                return std::array<double, 1>{luminance(e.f) * e.cos_term * li(w)};
            })[0];
            const double combined = std::sqrt(a.sigma * a.sigma + b.sigma * b.sigma);
            EXPECT_NEAR(a.mean, b.mean, 3.0 * combined) << describe(c) << " field " << name;
            EXPECT_NEAR(a.mean, ref, 4.0 * a.sigma + 1e-6 * ref) << describe(c) << " " << name;
            EXPECT_NEAR(b.mean, ref, 4.0 * b.sigma + 1e-6 * ref) << describe(c) << " " << name;
            std::printf("  %-16s %-9s ref %.6f ishair %.6f +- %.2g uniform %.6f +- %.2g\n",
                        c.name.c_str(), name, ref, a.mean, a.sigma, b.mean, b.sigma);
            // With narrow lobes and a smooth field, importance sampling must win clearly (a
            // concentrated field such as "lobe" calls for light sampling instead).
            if (c.name == "narrow" && std::string(name) != "lobe") {
                EXPECT_LT(2.0 * a.sigma, b.sigma) << describe(c) << " " << name;
            }
        }
    }
}

}  // namespace
}  // namespace tress::test
