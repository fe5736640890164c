// Tests of the mis strategy's pilot-driven split (shading/mis.h): the candidate list never holds
// a biased estimator, the pilot's second-moment estimate M(c) = E_q0[g^2 / (q_c q_0)] agrees with
// the integral of g^2 / q_c computed by quadrature over the sphere for every candidate, and the
// chosen split is the quadrature's best: light samples alone when the light's density is the
// integrand's shape, BSDF samples alone when the BSDF's is, the equal split on the compensated
// table when the light's peak and the BSDF's broad lobe each cover their part (Karlik et al.
// 2019's case), and the scene's split when nothing is lit.
#include "shading/mis.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

namespace tress {
namespace {

TEST(MisAllocator, CandidatesAreUnbiasedSplitsOfTheBudget) {
    const MisAllocator a(8, 8);
    ASSERT_EQ(a.candidates(), 3);
    EXPECT_EQ(a.candidate(0), (MisAllocation{8, 8, LightTable::mis_compensated}));
    bool light_only = false, bsdf_only = false;
    for (int i = 0; i < a.candidates(); ++i) {
        const MisAllocation& c = a.candidate(i);
        EXPECT_EQ(c.light_samples + c.bsdf_samples, 16) << to_string(c);
        // Light samples on the compensated table alone would miss everything under the mean;
        // combined with BSDF samples they use it (issue #5).
        if (c.bsdf_samples == 0) {
            EXPECT_EQ(c.table, LightTable::full) << to_string(c);
        } else if (c.light_samples > 0) {
            EXPECT_EQ(c.table, LightTable::mis_compensated) << to_string(c);
        }
        light_only |= c == MisAllocation{16, 0, LightTable::full};
        bsdf_only |= c == MisAllocation{0, 16, LightTable::full};
    }
    EXPECT_TRUE(light_only && bsdf_only);
    // An odd budget and a scene that asked for light samples only.
    const MisAllocator odd(3, 0);
    EXPECT_EQ(odd.candidate(0), (MisAllocation{3, 0, LightTable::full}));
    for (int i = 0; i < odd.candidates(); ++i)
        EXPECT_EQ(odd.candidate(i).light_samples + odd.candidate(i).bsdf_samples, 3);
}

TEST(MisAllocator, NothingLitKeepsTheScenesSplit) {
    MisAllocator a(8, 8);
    for (int i = 0; i < 100; ++i) a.add(0.0f, 0.1f, 0.0f, 0.2f);
    a.add(0.0f, 0.0f, 0.0f, 0.0f);  // a pilot sample that found nothing
    EXPECT_EQ(a.best(), (MisAllocation{8, 8, LightTable::mis_compensated}));
    EXPECT_EQ(a.pilot_samples(), 101);
    MisAllocator empty(0, 0);  // no budget: one candidate, no division by zero
    empty.add(1.0f, 1.0f, 1.0f, 1.0f);
    EXPECT_EQ(empty.best(), (MisAllocation{0, 0, LightTable::full}));
}

/// A toy light and BSDF on the unit sphere: densities (one sampler each for the full table and
/// the BSDF) and the unshadowed integrand g.
struct Toy {
    std::function<Vec3f(Vec2f)> sample_light, sample_bsdf;
    std::function<double(const Vec3f&)> pdf_full, pdf_compensated, pdf_bsdf, g;
};

/// Integral of g^2 / q_c over the sphere by the midpoint rule in (z, phi) (dw = dz dphi).
double quadrature_moment(const Toy& t, const MisAllocation& a) {
    constexpr int nz = 1000, nphi = 1000;
    const double n = a.light_samples + a.bsdf_samples;
    double sum = 0.0;
    for (int i = 0; i < nz; ++i) {
        const double z = -1.0 + (i + 0.5) * (2.0 / nz), r = std::sqrt(1.0 - z * z);
        for (int j = 0; j < nphi; ++j) {
            const double phi = (j + 0.5) * (2.0 * 3.14159265358979323846 / nphi);
            const Vec3f w(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
            const double g = t.g(w);
            if (g == 0.0) continue;
            const double pl = a.table == LightTable::full ? t.pdf_full(w) : t.pdf_compensated(w);
            const double q = (a.light_samples * pl + a.bsdf_samples * t.pdf_bsdf(w)) / n;
            if (!(q > 0.0)) return std::numeric_limits<double>::infinity();
            sum += g * g / q;
        }
    }
    return sum * (2.0 / nz) * (2.0 * 3.14159265358979323846 / nphi);
}

/// Feeds `pairs` light and as many BSDF pilot samples of the toy into an allocator.
MisAllocator pilot(const Toy& t, int pairs) {
    MisAllocator a(8, 8);
    Pcg32 rng(1234, 5);
    auto add = [&](const Vec3f& w) {
        a.add(float(t.g(w)), float(t.pdf_full(w)), float(t.pdf_compensated(w)),
              float(t.pdf_bsdf(w)));
    };
    for (int i = 0; i < pairs; ++i) {
        add(t.sample_light({rng.next_float(), rng.next_float()}));
        add(t.sample_bsdf({rng.next_float(), rng.next_float()}));
    }
    return a;
}

/// The cosine lobe around +x (the BSDF of the toys), sampled by permuting a +z hemisphere sample.
Vec3f sample_cos_x(Vec2f u) {
    const Vec3f s = sample_cosine_hemisphere(u);
    return {s.z, s.x, s.y};
}
double pdf_cos_x(const Vec3f& w) { return std::max(double(w.x), 0.0) / 3.14159265358979323846; }

/// A uniform sphere plus a bright cone around +z of cosine half-angle cos_max and excess A:
/// L = 1 + A [cone]; the full table is proportional to L, the compensated one to max(L - mean, 0).
Toy peaked_map_toy(float cos_max, double excess, std::function<double(const Vec3f&)> f,
                   std::function<Vec3f(Vec2f)> sample_f,
                   std::function<double(const Vec3f&)> pdf_f) {
    const double four_pi = 4.0 * 3.14159265358979323846;
    const double cone = 2.0 * 3.14159265358979323846 * (1.0 - cos_max);
    const double z = four_pi + excess * cone, mean = z / four_pi;
    const double comp_z = (1.0 + excess - mean) * cone;  // mean < 1 + excess inside the cone only
    auto in_cone = [cos_max](const Vec3f& w) { return w.z > cos_max; };
    Toy t;
    auto branch = std::make_shared<Pcg32>(99, 7);  // the light sampler's branch choice
    t.sample_light = [=](Vec2f u) {
        if (branch->next_double() < excess * cone / z) return sample_uniform_cone(u, cos_max);
        return sample_uniform_sphere(u);
    };
    t.pdf_full = [=](const Vec3f& w) { return (1.0 + (in_cone(w) ? excess : 0.0)) / z; };
    t.pdf_compensated = [=](const Vec3f& w) {
        return in_cone(w) ? (1.0 + excess - mean) / comp_z : 0.0;
    };
    t.sample_bsdf = std::move(sample_f);
    t.pdf_bsdf = std::move(pdf_f);
    t.g = [=](const Vec3f& w) { return (1.0 + (in_cone(w) ? excess : 0.0)) * f(w); };
    return t;
}

void expect_pilot_matches_quadrature(const Toy& t, const MisAllocation& expected_best) {
    const MisAllocator a = pilot(t, 200000);
    int best = -1;
    double best_m = std::numeric_limits<double>::infinity();
    for (int i = 0; i < a.candidates(); ++i) {
        const MisAllocation& c = a.candidate(i);
        const double exact = quadrature_moment(t, c), estimate = a.second_moment(c);
        if (std::isinf(exact)) {
            EXPECT_TRUE(std::isinf(estimate)) << to_string(c);
        } else {
            EXPECT_NEAR(estimate / exact, 1.0, 0.03) << to_string(c) << ": " << estimate << " vs "
                                                     << exact;
        }
        if (exact < best_m) best_m = exact, best = i;
    }
    ASSERT_GE(best, 0);
    EXPECT_EQ(a.candidate(best), expected_best) << "quadrature's best";
    EXPECT_EQ(a.best(), expected_best) << "pilot's best: " << to_string(a.best());
}

TEST(MisAllocator, LightSamplesAloneWhenTheLightIsTheIntegrandsShape) {
    // A constant BSDF over the sphere (uniform sampling): g is proportional to L.
    const Toy t = peaked_map_toy(
        0.95f, 40.0, [](const Vec3f&) { return 0.1; }, sample_uniform_sphere,
        [](const Vec3f&) { return double(pdf_uniform_sphere()); });
    expect_pilot_matches_quadrature(t, {16, 0, LightTable::full});
}

TEST(MisAllocator, BsdfSamplesAloneUnderAConstantDome) {
    // L = 1 everywhere (no excess): the full table is uniform, the cosine lobe is g's shape. The
    // compensated table of a constant map is empty; the light then keeps its full one.
    Toy t = peaked_map_toy(0.95f, 0.0, pdf_cos_x, sample_cos_x, pdf_cos_x);
    t.pdf_compensated = t.pdf_full;
    expect_pilot_matches_quadrature(t, {0, 16, LightTable::full});
}

TEST(MisAllocator, EqualSplitOnTheCompensatedTableForAPeakAndABroadLobe) {
    // A cosine lobe around +x and a bright cone around +z on its edge (cos_max 0.9): the BSDF
    // samples the lobe, the compensated table the cone's excess; the mixture is close to g.
    const Toy t = peaked_map_toy(0.9f, 20.0, pdf_cos_x, sample_cos_x, pdf_cos_x);
    // Sanity of the toy: the cone lies where the lobe is positive.
    EXPECT_GT(pdf_cos_x(Vec3f(0.3f, 0.0f, 0.954f)), 0.0);
    expect_pilot_matches_quadrature(t, {8, 8, LightTable::mis_compensated});
}

}  // namespace
}  // namespace tress
