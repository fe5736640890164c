// Accuracy of every direct-lighting strategy against the stored uniform-sampling references
// (scenes/accuracy/references; tests/accuracy/accuracy_helpers.h has the statistics), and the
// advantage of importance sampling at equal shadow-ray counts (Veach 1997 ch. 9 for MIS; the
// ISHair paper, Ou et al. 2012, for hair BSDF sampling against uniform sampling).
// Per scene, each strategy renders K = 8 seeds at N = k_samples (2N shadow rays per light and
// vertex for every strategy) and must agree with the reference: block and total Welch t-tests
// whose false-failure probability is bounded below. Both ways: the same renders scaled by 1.03
// (as if every light were 2% too bright: direct lighting is linear in emission), or with one
// 16x16-pixel region 10% too bright, must fail. Then the RMSE ordering at equal N (issue #6:
// mis <= bsdf < uniform, mis <= light, with margins; lighting_variance_test.cpp has the same
// without the pixel-sample noise, and ISHair at N against uniform at 4N). One TEST per scene, so
// ctest runs scenes in parallel and each process loads its scene once.
#include <map>

#include "accuracy_helpers.h"

namespace tress::test {
namespace {

constexpr int k_seeds = 8;
/// The overall bias every scene's test must catch. 2% sits at the studio test's detection limit
/// (total t 6.6 in session 2, 5.9 in session 3 against the threshold 6, from seed noise in the
/// mean), so it is not a claim the test can keep; 3% is caught with t >= 8.5 on every scene.
constexpr float k_global_bias = 1.03f;
constexpr int k_samples = 8;

/// Expected RMSE ratios must beat these margins (the estimates' own scatter is ~5-10%).
constexpr double k_margin = 1.1;

TEST(AccuracyStatistics, StudentTailAndBinomialMatchTables) {
    // t tables: t_{0.975, 7} = 2.365, t_{0.995, 7} = 3.499, t_{0.9995, 7} = 5.408.
    EXPECT_NEAR(student_t7_two_sided_tail(2.365), 0.05, 2e-4);
    EXPECT_NEAR(student_t7_two_sided_tail(3.499), 0.01, 5e-5);
    EXPECT_NEAR(student_t7_two_sided_tail(5.408), 0.001, 5e-6);
    EXPECT_NEAR(student_t7_two_sided_tail(0.0), 1.0, 1e-12);
    // Binomial(4, 0.5): P(X > 2) = 5/16.
    EXPECT_NEAR(binomial_upper_tail(4, 0.5, 2), 5.0 / 16.0, 1e-12);
    EXPECT_NEAR(binomial_upper_tail(10, 0.1, 0), 1.0 - std::pow(0.9, 10), 1e-12);
}

TEST(AccuracyStatistics, FalseFailureProbabilityIsSmall) {
    // Under the null hypothesis each block's Welch t has >= 7 degrees of freedom, so a block
    // exceeds k_t_block with probability <= p; at most 64 blocks are tested (64x64 image).
    const double p = student_t7_two_sided_tail(k_t_block);
    const double blocks = binomial_upper_tail(64, p, k_allowed_blocks);
    const double total = student_t7_two_sided_tail(k_t_total);
    fmt::print("false-failure bound per strategy and scene: blocks {:.2e} + total {:.2e}; "
               "over the 20 agreement checks <= {:.2e}\n",
               blocks, total, 20 * (blocks + total));
    EXPECT_LT(blocks + total, 1e-3);
}

struct Rmse {
    double value = 0.0, rel_sigma = 0.0;  // sqrt(MSE) and the relative standard error of MSE
};

Rmse rmse(const SeedSet& a, const SeedSet& ref) {
    std::vector<double> per;
    const double mse = mse_against(a, ref, &per);
    double m = 0.0, v = 0.0;
    for (double x : per) m += x / per.size();
    for (double x : per) v += (x - m) * (x - m) / (per.size() - 1);
    return {std::sqrt(std::max(mse, 0.0)), std::sqrt(v / per.size()) / std::max(mse, 1e-30)};
}

/// What each scene must show beyond agreement (docs/benchmarks.md has the measurements).
struct Expect {
    /// RMSE(mis) <= this x RMSE(light); 0: not checked (a rectangle light alone).
    double mis_vs_light = 0.0;
    /// A constant dome: ISHair's advantage over uniform is checked in MSE (2x) as well.
    bool constant_dome = false;
    /// Whether the reference's 8x8 blocks are trustworthy (not under a sun: see Sunset).
    bool blocks = true;
    /// Seeds for the uniform strategy: more where its totals are heavy-tailed (Rect: 16
    /// directions rarely hit the small light; with 8 seeds the sample variance of the totals
    /// understates the spread, total t 5.95 in session 2 and 6.8 in session 3 at +1.2-1.5%).
    int uniform_seeds = k_seeds;
};

void check_scene(const std::string& name, Expect expect) {
    AccuracyScene scene(name);
    ASSERT_TRUE(scene.ok());
    const SeedSet& ref = scene.reference();
    std::map<std::string, SeedSet> sets;
    std::map<std::string, Rmse> err;
    for (const char* s : {"mis", "light", "bsdf", "uniform"}) {
        sets[s] = scene.render_seeds(s, k_samples,
                                     std::string(s) == "uniform" ? expect.uniform_seeds : k_seeds);
        const Agreement a = agreement(sets[s], ref, expect.blocks);
        err[s] = rmse(sets[s], ref);
        fmt::print("{} {:8s} N={}: {}; RMSE {:.5f} (MSE +-{:.0f}%)\n", name, s, k_samples, a.str(),
                   err[s].value, 100 * err[s].rel_sigma);
        if (expect.blocks) {
            EXPECT_GT(a.tested, 8) << "too few lit blocks";
        }
        EXPECT_TRUE(a.pass()) << name << " " << s << " disagrees with the reference: " << a.str();
    }

    // Both ways: biased versions of the renders fail the same test.
    const Agreement bright =
        agreement(sets["mis"].scaled([](int, int) { return k_global_bias; }), ref, expect.blocks);
    EXPECT_FALSE(bright.pass()) << "3% too bright passes: " << bright.str();
    // A local bias: the 16x16 pixels of the most lit 2x2 blocks 10% too bright.
    size_t best = 0;
    for (size_t i = 0; i + 1 < ref.block_mean.size(); ++i) {
        if ((i % ref.blocks_x()) + 1 >= size_t(ref.blocks_x()) || i + ref.blocks_x() + 1 >=
                                                                       ref.block_mean.size())
            continue;
        const auto sum = [&](size_t j) {
            return ref.block_mean[j] + ref.block_mean[j + 1] + ref.block_mean[j + ref.blocks_x()] +
                   ref.block_mean[j + ref.blocks_x() + 1];
        };
        if (sum(i) > sum(best)) best = i;
    }
    const int bx = int(best % ref.blocks_x()) * k_block, by = int(best / ref.blocks_x()) * k_block;
    const Agreement local = agreement(sets["mis"].scaled([&](int x, int y) {
        return x >= bx && x < bx + 2 * k_block && y >= by && y < by + 2 * k_block ? 1.1f : 1.0f;
    }), ref, expect.blocks);
    EXPECT_FALSE(local.pass()) << "a 10% brighter 16x16 region passes: " << local.str();
    fmt::print("{} biased surrogates: x{} {}; 16x16 region x1.10 {}\n", name, k_global_bias,
               bright.str(),
               local.str());

    // The advantage at equal shadow-ray counts.
    EXPECT_LT(err["mis"].value * k_margin, err["uniform"].value) << name;
    EXPECT_LT(err["bsdf"].value * k_margin, err["uniform"].value) << name;
    EXPECT_LE(err["mis"].value, k_margin * err["bsdf"].value) << name;
    if (expect.mis_vs_light > 0.0) {
        EXPECT_LE(err["mis"].value, expect.mis_vs_light * err["light"].value)
            << name << ": MIS against light sampling alone";
    }
    if (!expect.constant_dome) return;
    // ISHair against uniform (lighting_variance_test.cpp has N against 4N without the
    // pixel-sample noise): measured MSE ratio 2.4 at equal N, so uniform would need > 2N.
    EXPECT_LT(err["bsdf"].value, err["uniform"].value * std::sqrt(0.5)) << name;
}

// Measured at N = 8 (docs/benchmarks.md): mis splits each grid's rays between light and BSDF
// samples from a pilot (shading/mis.h). Under the studio-like maps, whose few bright texels
// dominate, BSDF sampling has ~400x light sampling's variance and the pilot gives the rays to
// light samples: mis = light within noise (session 2's equal split was 1.34x light in RMSE).
// Under the constant white dome light sampling is uniform sampling and the pilot gives the rays
// to ISHair: mis = bsdf. The image RMSE also holds the pixel-sample noise common to every
// strategy (one --seed drives the hider and the integrator); lighting_variance_test.cpp compares
// the lighting estimators without it.
constexpr Expect k_peaked_map{k_margin, false, true};
TEST(Accuracy, Studio) { check_scene("studio", k_peaked_map); }
// The sun (a few texels) makes the uniform reference heavy-tailed per block: 512 directions
// per vertex and render rarely hit it, so a block's 8 seeds can all miss a glint and understate
// both its mean and its variance (measured: light 1.1404 +- 0.0036 against 1.1087 +- 0.0017,
// 5 blocks over |t| 4.5, while the totals agree to 0.2%). Only the totals are tested here.
TEST(Accuracy, Sunset) { check_scene("sunset", {k_margin, false, false}); }
TEST(Accuracy, Rect) { check_scene("rect", {0.0, false, true, 2 * k_seeds}); }
TEST(Accuracy, StudioRect) { check_scene("studio_rect", k_peaked_map); }
TEST(Accuracy, Variation) { check_scene("variation", k_peaked_map); }
TEST(Accuracy, White) { check_scene("white", {k_margin, true, true}); }

}  // namespace
}  // namespace tress::test
