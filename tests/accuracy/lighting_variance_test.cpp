// The advantage of importance sampling at equal shadow-ray counts, measured on the lighting
// estimator alone: K renders that share the hider's pixel samples and differ only in the
// integrator's samples (AccuracyScene::render_lighting), so that the per-pixel spread between them
// is the direct-lighting variance of the strategy, without the pixel-sample (visibility) noise
// that every strategy shares and that sits in the image RMSE of accuracy_test.cpp (one --seed
// drives both today: reyes/render.cpp). All strategies are unbiased (accuracy_test.cpp), so at
// equal rays the variance orders them as the RMSE does. Asserted on the environment scenes (issue
// #6): mis <= light and mis <= bsdf < uniform (Veach 1997 ch. 9; mis splits its rays per grid
// from a pilot, shading/mis.h), and for ISHair (Ou et al. 2012) what the images show of the
// paper's claim "ISHair at N is as accurate as uniform at 4N": see the comment above the TESTs.
// TRESS_ACCURACY_EXPERIMENT=1 prints the before/after table of docs/benchmarks.md instead (the
// session-2 equal split against the pilot, every strategy, several pixel-sample seeds).
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "accuracy_helpers.h"
#include "reyes/util/stats.h"

namespace tress::test {
namespace {

constexpr int k_lighting_seeds = 4;  ///< renders per strategy (3 degrees of freedom per pixel)
constexpr int k_pixel_samples = 4;   ///< 4x4 per pixel: the hider's noise is held fixed anyway
constexpr int k_samples = 8;         ///< N: 2N samples (shadow rays at most) per light and vertex

/// Mean over pixels and channels of the lighting variance of one render.
double lighting_variance(AccuracyScene& scene, const std::string& strategy, int n,
                         uint64_t hider_seed) {
    return scene.render_lighting(strategy, n, hider_seed, k_lighting_seeds, k_pixel_samples)
        .pixel_variance();
}

/// Measured (docs/benchmarks.md, "Lighting variance"): the ratios below scatter by < 10% between
/// pixel-sample seeds, so 1.15 is a margin against noise, not a tolerance of a real loss.
constexpr double k_noise_margin = 1.15;

struct LightingExpect {
    bool constant_dome = false;  ///< mis falls back to BSDF sampling alone: mis ~ bsdf
    /// BSDF and uniform samples find the sun rarely: their variance estimates from K = 4 renders
    /// are dominated by single hits (measured bsdf 0.20 +- 100% under sunset), so only mis and
    /// light, which sample the sun, are compared there.
    bool heavy_tailed = false;
};

void check_lighting(const std::string& name, LightingExpect expect) {
    AccuracyScene scene(name);
    ASSERT_TRUE(scene.ok());
    std::map<std::string, double> v;
    for (const char* s : {"mis", "light", "bsdf", "uniform"})
        v[s] = lighting_variance(scene, s, k_samples, 1);
    fmt::print("{} lighting variance at N={}: mis {:.3e}, light {:.3e}, bsdf {:.3e}, uniform "
               "{:.3e}; mis/light {:.3f}, mis/bsdf {:.3f}, uniform/bsdf {:.3f}\n",
               name, k_samples, v["mis"], v["light"], v["bsdf"], v["uniform"],
               v["mis"] / v["light"], v["mis"] / v["bsdf"], v["uniform"] / v["bsdf"]);
    for (const auto& [s, x] : v) EXPECT_GT(x, 0.0) << s << ": a noise-free render is suspicious";
    EXPECT_LE(v["mis"], k_noise_margin * v["light"]) << name;
    EXPECT_LE(v["mis"], k_noise_margin * v["bsdf"]) << name;
    if (expect.heavy_tailed) return;
    if (!expect.constant_dome) {
        // Under a map, light sampling is far ahead of BSDF sampling: MIS must not waste rays.
        EXPECT_LT(10.0 * v["mis"], v["bsdf"]) << name;
        // ISHair against uniform at equal N: measured 1.9-2.3 in variance under the maps.
        EXPECT_LT(1.5 * v["bsdf"], v["uniform"]) << name;
        return;
    }
    // The constant dome: the pilot gives every ray to the BSDF, the only useful technique.
    EXPECT_LT(v["mis"], v["light"] / k_noise_margin) << name;
    // ISHair against uniform at equal N: measured 2.45-2.5 (5.5-5.9 without shadows).
    EXPECT_LT(2.0 * v["bsdf"], v["uniform"]) << name;
    // The paper's claim would be v["bsdf"] <= v(uniform at 4N). Measured 2.3x the other way
    // (docs/benchmarks.md): uniform's Sobol points are stratified, so its variance falls 5.7x
    // from N to 4N with shadows (13.7x without), not the 4x of independent samples the claim
    // assumes, and shadowing makes the integrand f cos V, which ISHair does not follow. Printed,
    // not asserted either way.
    const double u4 = lighting_variance(scene, "uniform", 4 * k_samples, 1);
    fmt::print("{} lighting variance: uniform N={} {:.3e}; bsdf N={} / uniform N={}: {:.3f}\n",
               name, 4 * k_samples, u4, k_samples, 4 * k_samples, v["bsdf"] / u4);
}

// Measured ratios (pilot; lighting variance, hider seeds 1-2, docs/benchmarks.md): mis/light
// 1.00-1.01 under studio, studio_rect and variation (the pilot gives the rays to light
// samples), 0.76-0.86 under sunset; on the white dome mis = bsdf and mis/light 0.38. Before the
// pilot (equal split): mis/light 1.7-2.0 under the studio map.
TEST(LightingVariance, Studio) { check_lighting("studio", {}); }
TEST(LightingVariance, Sunset) { check_lighting("sunset", {false, true}); }
// studio_rect and variation (the studio map again, plus a rect light or per-strand variation)
// measure as studio does (mis/light 1.00-1.01, uniform/bsdf 1.96-2.33): the Experiment covers
// them, the default run does not, to keep the accuracy label's CPU time down.
TEST(LightingVariance, White) { check_lighting("white", {true}); }

TEST(LightingVariance, Experiment) {
    const char* on = std::getenv("TRESS_ACCURACY_EXPERIMENT");
    if (!on) GTEST_SKIP() << "set TRESS_ACCURACY_EXPERIMENT=1 for the before/after table";
    std::vector<std::string> names{"studio", "sunset", "rect", "studio_rect", "variation",
                                   "white"};
    if (const char* list = std::getenv("TRESS_ACCURACY_EXPERIMENT_SCENES")) {
        names.clear();
        for (std::string l = list; !l.empty();) {
            const size_t comma = std::min(l.find(','), l.size());
            names.push_back(l.substr(0, comma));
            l = comma < l.size() ? l.substr(comma + 1) : std::string();
        }
    }
    for (const std::string& name : names) {
        AccuracyScene scene(name);
        for (const uint64_t hider : {1u, 2u}) {
            std::map<std::string, double> v;
            // Integrator thread-seconds and shadow rays of the mis renders, old and new.
            auto measured = [&](bool pilot) {
                scene.settings.mis_pilot = pilot;
                stats::reset();
                const double x = lighting_variance(scene, "mis", k_samples, hider);
                const auto snap = stats::snapshot();
                const auto get = [&](const char* k) {
                    return snap.count(k) ? double(snap.at(k).value) : 0.0;
                };
                fmt::print("{} hider {} mis {}: integrator {:.3f} s, shadow rays {:.0f}\n",
                           name, hider, pilot ? "pilot" : "equal split",
                           get("time/integrator") * 1e-9, get("integrator/shadow rays cast"));
                return x;
            };
            v["mis (equal split)"] = measured(false);
            v["mis"] = measured(true);
            for (const char* s : {"light", "bsdf", "uniform"})
                v[s] = lighting_variance(scene, s, k_samples, hider);
            v["uniform 4N"] = lighting_variance(scene, "uniform", 4 * k_samples, hider);
            std::string line = fmt::format("| {} | {} |", name, hider);
            for (const char* s : {"mis (equal split)", "mis", "light", "bsdf", "uniform",
                                  "uniform 4N"})
                line += fmt::format(" {:.3e} |", v[s]);
            line += fmt::format(" {:.2f} | {:.2f} | {:.2f} | {:.2f} |",
                                v["mis (equal split)"] / v["light"], v["mis"] / v["light"],
                                v["uniform"] / v["bsdf"], v["bsdf"] / v["uniform 4N"]);
            fmt::print("{}\n", line);
        }
    }
}

}  // namespace
}  // namespace tress::test
