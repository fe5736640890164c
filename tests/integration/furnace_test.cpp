// White-furnace checks of the direct-lighting integrator (shading/integrator.h) at the integrator
// level: one constant white environment, no occlusion, a batch of chosen vertices. Hair: Ci must
// be the integral over the sphere of S(wo, wi) cos(theta_i) dw_i (Sadeghi et al. 2010 with the
// conventions of shading/bsdf.h), computed here by composite Gauss-Legendre quadrature of
// SadeghiHair::eval in (theta_i, phi) with dw = cos(theta) dtheta dphi, shown converged by
// comparing two resolutions. Lambert: Ci must be the albedo (exactly for the cosine-sampled BSDF
// strategy, within the estimator's measured noise for the others). Tolerances come from the
// spread of independent seeds, never from guesses.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "lights/light_factory.h"
#include "lights/light_list.h"
#include "reyes/util/stats.h"
#include "shading/hair_sadeghi.h"
#include "shading/integrator.h"
#include "support/sphere_quadrature.h"

namespace tress::test {
namespace {

/// Independent seeds per estimate, and the Student t critical value for 31 degrees of freedom at
/// two-sided 1e-4: about 60 comparisons per test, so a correct integrator fails one with
/// probability under 1%.
constexpr int k_seeds = 32;
constexpr float k_t_critical = 4.48f;

constexpr Strategy k_strategies[] = {Strategy::mis, Strategy::light, Strategy::bsdf,
                                     Strategy::uniform};

LightList white_furnace() {
    EnvironmentLightDesc d;  // no map: constant lightColor * intensity
    d.color = Color3f(1.0f);
    auto built = make_environment_light(d);
    EXPECT_TRUE(built) << built.error;
    std::vector<std::unique_ptr<Light>> lights;
    lights.push_back(std::move(built.light));
    return LightList(std::move(lights));
}

/// Composite Gauss-Legendre (8 nodes per panel) of f(theta) over [a, b] with `panels` panels.
template <typename F>
double composite(const F& f, double a, double b, int panels) {
    const GaussLegendre& gl = gauss_legendre(8);
    double sum = 0.0;
    const double w = (b - a) / panels;
    for (int p = 0; p < panels; ++p) {
        const double lo = a + p * w, h = 0.5 * w, m = lo + h;
        for (size_t i = 0; i < gl.nodes.size(); ++i)
            sum += gl.weights[i] * h * f(m + h * gl.nodes[i]);
    }
    return sum;
}

/// Integral of channel c of f(wi) cos_term(wi) L(wi) over the sphere for one hair shading point
/// (L = 1 without an environment).
double hair_reflectance(const SadeghiHair& hair, int c, int panels,
                        const EnvironmentLight* env = nullptr) {
    const double pi = 3.14159265358979323846;
    return composite(
        [&](double theta) {
            return std::cos(theta) * composite(
                                         [&](double phi) {
                                             const Vec3f wi =
                                                 hair.direction(float(theta), float(phi));
                                             const SadeghiHair::Eval e = hair.eval(wi);
                                             const double L = env ? env->radiance(wi)[c] : 1.0;
                                             return double(e.f[c]) * double(e.cos_term) * L;
                                         },
                                         -pi, pi, panels);
        },
        -0.5 * pi, 0.5 * pi, panels);
}

struct Vertices {
    std::vector<Vec3f> P, N, T, wo;
    std::vector<float> width;
    std::vector<uint64_t> id;
    void add(Vec3f p, Vec3f n, Vec3f t, Vec3f w) {
        P.push_back(p), N.push_back(glm::normalize(n)), T.push_back(glm::normalize(t));
        wo.push_back(glm::normalize(w)), width.push_back(0.01f), id.push_back(1000 + id.size());
    }
    ShadingBatch batch(std::span<const int> lights, int n) const {
        ShadingBatch b;
        b.count = static_cast<int>(P.size());
        b.P = P.data(), b.N = N.data(), b.T = T.data(), b.wo = wo.data();
        b.width = width.data(), b.id = id.data();
        b.lights = lights;
        b.light_samples = b.bsdf_samples = n;
        return b;
    }
};

/// Tangents and view directions from head-on to grazing (tangent 0.5 degrees from wo).
Vertices hair_vertices() {
    Vertices v;
    v.add({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {0, 0, 1});           // theta_r = 0
    v.add({1, 0, 0}, {0, 0, 1}, {0, 1, 0.3f}, {0.2f, 0.1f, 1});  // mild incline
    v.add({0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {0, 0, 1});           // 35 degrees
    v.add({0, 0, 1}, {0, 0, 1}, {0.2f, 0.3f, -1}, {0, 0, 1});    // theta_r ~ -70 deg
    const float g = std::tan(radians(0.5f));
    v.add({2, 0, 0}, {0, 0, 1}, {g, 0, 1}, {0, 0, 1});  // grazing
    return v;
}

/// Mean and standard error over seeds of Ci, per vertex and channel.
struct SeedStats {
    std::vector<Color3f> mean, stderr_;
};

SeedStats run_seeds(const LightList& lights, const LitMaterial& m, const Vertices& v, Strategy s,
                    int n, int seeds) {
    const int count = static_cast<int>(v.P.size());
    const std::vector<int> all = {0};
    std::vector<Color3f> sum(count, Color3f(0.0f)), sum2(count, Color3f(0.0f)), Ci(count);
    for (int k = 0; k < seeds; ++k) {
        IntegratorSettings is;
        is.strategy = s;
        is.seed = 77 + uint64_t(k);
        const Integrator integrator(lights, nullptr, is);
        integrator.shade(m, v.batch(all, n), AovLayout{}, Ci.data(), nullptr);
        for (int i = 0; i < count; ++i) sum[i] += Ci[i], sum2[i] += Ci[i] * Ci[i];
    }
    SeedStats out;
    for (int i = 0; i < count; ++i) {
        const Color3f mean = sum[i] / float(seeds);
        const Color3f var =
            glm::max((sum2[i] - float(seeds) * mean * mean) / float(seeds - 1), Color3f(0.0f));
        out.mean.push_back(mean);
        out.stderr_.push_back(glm::sqrt(var / float(seeds)));
    }
    return out;
}

int64_t nonfinite_count() {
    const auto s = stats::snapshot();
    const auto it = s.find("integrator/non-finite contributions (bugs)");
    return it == s.end() ? 0 : it->second.value;
}

TEST(Furnace, HairInWhiteEnvironmentIntegratesSCosOverTheSphere) {
    const LightList lights = white_furnace();
    HairArtistParams a;
    a.color_r = Color3f(0.9f, 0.7f, 0.5f);
    a.color_tt = Color3f(0.8f, 0.5f, 0.3f);
    a.color_trt = Color3f(0.6f, 0.4f, 0.2f);
    a.glint = 1.5f;
    LitMaterial m;
    m.kind = LitMaterial::Kind::hair;
    m.hair = resolve(a);
    const Vertices v = hair_vertices();
    const int64_t nonfinite_before = nonfinite_count();
    // References: quadrature at two resolutions must agree, so the finer one is converged.
    std::vector<Color3f> ref(v.P.size());
    for (size_t i = 0; i < v.P.size(); ++i) {
        const SadeghiHair hair(m.hair, v.T[i], v.wo[i]);
        for (int c = 0; c < 3; ++c) {
            const double coarse = hair_reflectance(hair, c, 32),
                         fine = hair_reflectance(hair, c, 64);
            ASSERT_NEAR(coarse, fine, 1e-4 * fine) << "vertex " << i << " channel " << c;
            ref[i][c] = float(fine);
            EXPECT_GT(fine, 0.01);
        }
    }
    const int seeds = k_seeds, n = 64;
    for (Strategy s : k_strategies) {
        const SeedStats st = run_seeds(lights, m, v, s, n, seeds);
        for (size_t i = 0; i < v.P.size(); ++i)
            for (int c = 0; c < 3; ++c) {
                // The test has teeth only if the noise is small next to the value.
                EXPECT_LT(st.stderr_[i][c], 0.02f * ref[i][c]) << to_string(s) << " vertex " << i;
                // Student t test at the critical value below, plus float rounding of the sum.
                EXPECT_NEAR(st.mean[i][c], ref[i][c],
                            k_t_critical * st.stderr_[i][c] + 1e-5f * ref[i][c])
                    << to_string(s) << " vertex " << i << " channel " << c;
            }
    }
    EXPECT_EQ(nonfinite_count(), nonfinite_before);
}

TEST(Furnace, LambertInWhiteEnvironmentReturnsItsAlbedo) {
    const LightList lights = white_furnace();
    LitMaterial m;
    m.kind = LitMaterial::Kind::lambert;
    m.albedo = Color3f(0.8f, 0.5f, 0.2f);
    Vertices v;
    v.add({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {0, 0, 1});
    v.add({1, 0, 0}, {0, 1, 1}, {0, 1, 0}, {0, 0, 1});
    v.add({0, 1, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1});     // wo in the tangent plane
    v.add({0, 0, 1}, {0, 0, -1}, {0, 1, 0}, {0, 0, 1});     // back-facing normal: flipped to wo
    v.add({2, 0, 0}, {0, 0, 1}, {0, 1, 0}, {1, 0, 1e-3f});  // grazing view
    const std::vector<int> all = {0};
    // The cosine-sampled BSDF strategy is exact: each sample carries f cos / pdf = albedo.
    {
        IntegratorSettings is;
        is.strategy = Strategy::bsdf;
        const Integrator integrator(lights, nullptr, is);
        std::vector<Color3f> Ci(v.P.size());
        integrator.shade(m, v.batch(all, 16), AovLayout{}, Ci.data(), nullptr);
        for (size_t i = 0; i < Ci.size(); ++i)
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(Ci[i][c], m.albedo[c], 2e-6f) << "vertex " << i;
    }
    for (Strategy s : k_strategies) {
        const SeedStats st = run_seeds(lights, m, v, s, 32, k_seeds);
        for (size_t i = 0; i < v.P.size(); ++i)
            for (int c = 0; c < 3; ++c) {
                EXPECT_LT(st.stderr_[i][c], 0.02f * m.albedo[c]) << to_string(s);
                EXPECT_NEAR(st.mean[i][c], m.albedo[c], k_t_critical * st.stderr_[i][c] + 2e-6f)
                    << to_string(s) << " vertex " << i << " channel " << c;
            }
    }
}

TEST(Furnace, HairUnderTheStudioMapMatchesQuadrature) {
    // Not a furnace: the studio HDR map, nearest-texel radiance. The light-sampling strategies
    // (mis: compensated table + ISHair; light: full table) must reproduce the quadrature of
    // S cos L. bsdf and uniform are left out: their estimates are heavy-tailed under the map's
    // small bright source (measured: 3% standard error at 8192 samples).
    EnvironmentLightDesc d;
    d.map_path = std::string(TRESS_SCENES) + "/assets/hdri/studio.exr";
    auto built = make_environment_light(d);
    ASSERT_TRUE(built) << built.error;
    const EnvironmentLight* env = built.light.get();
    std::vector<std::unique_ptr<Light>> list;
    list.push_back(std::move(built.light));
    const LightList lights(std::move(list));
    LitMaterial m;
    m.kind = LitMaterial::Kind::hair;
    m.hair = resolve(HairArtistParams{});
    Vertices v;
    // One vertex: for others tried (tangent (1, 0.2, 0), wo (0, 1, 0.4)) the quadrature of the
    // discontinuous map had not converged to 0.5% at 256 x 256 panels.
    v.add({0, 0, 0}, {0, 0, 1}, {0, 1, 0.3f}, {0.2f, 0.1f, 1});
    std::vector<Color3f> ref(v.P.size());
    std::vector<Color3f> quad_err(v.P.size());
    for (size_t i = 0; i < v.P.size(); ++i) {
        const SadeghiHair hair(m.hair, v.T[i], v.wo[i]);
        for (int c = 0; c < 3; ++c) {
            // The nearest-texel map is discontinuous: the error is bounded by the change between
            // two resolutions, which must itself be small.
            const double coarse = hair_reflectance(hair, c, 128, env),
                         fine = hair_reflectance(hair, c, 256, env);
            ASSERT_NEAR(coarse, fine, 5e-3 * fine) << "vertex " << i;
            ref[i][c] = float(fine);
            quad_err[i][c] = float(2.0 * std::abs(coarse - fine));
        }
    }
    for (Strategy s : {Strategy::mis, Strategy::light}) {
        const SeedStats st = run_seeds(lights, m, v, s, 512, 16);
        for (size_t i = 0; i < v.P.size(); ++i)
            for (int c = 0; c < 3; ++c) {
                EXPECT_LT(st.stderr_[i][c], 0.01f * ref[i][c]) << to_string(s);
                // t(15 dof), two-sided 1e-4: 5.24.
                EXPECT_NEAR(st.mean[i][c], ref[i][c], 5.24f * st.stderr_[i][c] + quad_err[i][c])
                    << to_string(s) << " vertex " << i << " channel " << c;
            }
    }
}

}  // namespace
}  // namespace tress::test
