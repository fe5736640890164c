// Tests of the shared test harnesses (tests/support/chi2, sphere_quadrature): they must accept a
// correct sampler and reject wrong ones, and integrate known functions exactly.
#include "support/chi2.h"
#include "support/sphere_quadrature.h"

#include "reyes/util/sampling.h"

#include <gtest/gtest.h>

namespace tress::test {
namespace {

TEST(SphereQuadrature, IntegratesPolynomialsAndConstants) {
    EXPECT_NEAR(integrate_sphere([](const Vec3f&) { return 1.0; }), 4.0 * M_PI, 1e-9);
    // integral of z^2 over the sphere = 4 pi / 3; of x^2 y^2 = 4 pi / 15.
    EXPECT_NEAR(integrate_sphere([](const Vec3f& w) { return double(w.z) * w.z; }), 4.0 * M_PI / 3.0,
                1e-6);
    EXPECT_NEAR(integrate_sphere([](const Vec3f& w) { return double(w.x) * w.x * w.y * w.y; }),
                4.0 * M_PI / 15.0, 1e-6);
    EXPECT_NEAR(integrate_gauss([](double x) { return std::exp(x); }, 0.0, 1.0, 8), M_E - 1.0,
                1e-13);
}

TEST(Chi2, IncompleteGammaMatchesKnownValues) {
    // Q(1, x) = exp(-x); chi-square with 2 dof: p = exp(-s/2).
    EXPECT_NEAR(incomplete_gamma_q(1.0, 2.5), std::exp(-2.5), 1e-14);
    // Q(1/2, x) = erfc(sqrt(x)).
    EXPECT_NEAR(incomplete_gamma_q(0.5, 0.3), std::erfc(std::sqrt(0.3)), 1e-13);
    EXPECT_NEAR(incomplete_gamma_q(0.5, 7.0), std::erfc(std::sqrt(7.0)), 1e-13);
    // Large dof: the statistic at its mean gives p close to 1/2.
    EXPECT_NEAR(incomplete_gamma_q(2500.0, 2500.0), 0.5, 0.01);
}

std::optional<Vec3f> uniform(Vec2f u) { return sample_uniform_sphere(u); }

TEST(Chi2, AcceptsUniformSphere) {
    Chi2Options o;
    o.samples = 200'000;
    const Chi2Result r = chi2_sphere(uniform, [](const Vec3f&) { return 1.0 / (4.0 * M_PI); }, o);
    EXPECT_TRUE(r.passed) << r.message;
    EXPECT_GT(r.dof, 1000);
}

TEST(Chi2, AcceptsCosineHemisphereWithItsZeroHalf) {
    Chi2Options o;
    o.samples = 200'000;
    o.zero_cell_tolerance = 0.0;
    const Chi2Result r = chi2_sphere(
        [](Vec2f u) -> std::optional<Vec3f> { return sample_cosine_hemisphere(u); },
        [](const Vec3f& w) { return w.z > 0.0f ? w.z / M_PI : 0.0; }, o);
    EXPECT_TRUE(r.passed) << r.message;
}

TEST(Chi2, RejectsAWrongPdf) {
    Chi2Options o;
    o.samples = 200'000;
    // Claims a tilted density (1 + 0.15 z) / 4 pi for a uniform sampler.
    const Chi2Result r = chi2_sphere(
        uniform, [](const Vec3f& w) { return (1.0 + 0.15 * w.z) / (4.0 * M_PI); }, o);
    EXPECT_FALSE(r.passed);
    EXPECT_NE(r.message.find("rejected"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("/tmp/"), std::string::npos) << r.message;
}

TEST(Chi2, RejectsSamplesWherePdfIsZero) {
    Chi2Options o;
    o.samples = 100'000;
    // Uniform sphere samples checked against the upper-hemisphere-only density.
    const Chi2Result r =
        chi2_sphere(uniform, [](const Vec3f& w) { return w.z > 0.0f ? 1.0 / (2.0 * M_PI) : 0.0; }, o);
    EXPECT_FALSE(r.passed);
    EXPECT_NE(r.message.find("pdf is zero"), std::string::npos) << r.message;
}

TEST(Chi2, RejectsPdfIntegralAboveOne) {
    Chi2Options o;
    o.samples = 10'000;
    const Chi2Result r = chi2_sphere(uniform, [](const Vec3f&) { return 1.01 / (4.0 * M_PI); }, o);
    EXPECT_FALSE(r.passed);
    EXPECT_NE(r.message.find("integrates to"), std::string::npos) << r.message;
}

TEST(Chi2, CountsInvalidSamplesAgainstMissingMass) {
    Chi2Options o;
    o.samples = 200'000;
    // Half the samples are invalid and the pdf integrates to 1/2: consistent.
    auto half = [](Vec2f u) -> std::optional<Vec3f> {
        if (u.x >= 0.5f) return std::nullopt;
        return sample_uniform_sphere(Vec2f(u.x * 2.0f, u.y));
    };
    const Chi2Result ok = chi2_sphere(half, [](const Vec3f&) { return 0.5 / (4.0 * M_PI); }, o);
    EXPECT_TRUE(ok.passed) << ok.message;
    // Same sampler against a normalised pdf: the invalid samples are a failure.
    const Chi2Result bad = chi2_sphere(half, [](const Vec3f&) { return 1.0 / (4.0 * M_PI); }, o);
    EXPECT_FALSE(bad.passed) << bad.message;
}

TEST(Chi2, RejectsNonFiniteSamples) {
    Chi2Options o;
    o.samples = 1000;
    const Chi2Result r = chi2_sphere(
        [](Vec2f u) -> std::optional<Vec3f> {
            return u.x < 0.01f ? Vec3f(NAN, 0.0f, 0.0f) : sample_uniform_sphere(u);
        },
        [](const Vec3f&) { return 1.0 / (4.0 * M_PI); }, o);
    EXPECT_FALSE(r.passed);
    EXPECT_NE(r.message.find("not a unit direction"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace tress::test
