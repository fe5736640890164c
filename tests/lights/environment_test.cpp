// The environment light: PxrDomeLight's axis convention; pdfs that sum to one texel by texel and
// integrate to one; chi-square of the sampler on real and synthetic maps for the full and the
// MIS-compensated tables (bins aligned with texels by a change of variables); irradiance; and the
// degenerate maps: black, a 30,000x sun, NaN/Inf/negative texels (with the warning), 1x1, 2x1.
// Set TRESS_SLOW_TESTS=1 to also build and sample an 8192x4096 map.
#include "lights/environment.h"
#include "lights/light_factory.h"
#include "lights_test_common.h"
#include "support/sphere_quadrature.h"

#include <OpenImageIO/imageio.h>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace tress {
namespace {

const std::string k_studio = std::string(TRESS_SCENES) + "/assets/hdri/studio.exr";
const std::string k_sunset = std::string(TRESS_SCENES) + "/assets/hdri/sunset.exr";
constexpr double k_pi_d = 3.14159265358979323846;

// RIB's "Rotate -90 1 0 0" then a turn about the (new) up axis: a Y-up scene's dome.
Mat4f dome_transform() {
    Mat4f m = glm::rotate(Mat4f(1.0f), radians(30.0f), Vec3f(0.0f, 1.0f, 0.0f));
    return glm::rotate(m, radians(-90.0f), Vec3f(1.0f, 0.0f, 0.0f));
}

std::unique_ptr<EnvironmentLight> from_image(RgbImage image, const Mat4f& m = dome_transform(),
                                             Diagnostics* diag = nullptr,
                                             const std::string& source = "synthetic") {
    EnvironmentLightDesc d;
    d.render_from_light = m;
    auto b = make_environment_light(d, std::move(image), source, diag);
    EXPECT_TRUE(b) << b.error;
    return std::move(b.light);
}

std::unique_ptr<EnvironmentLight> from_file(const std::string& path, Diagnostics* diag) {
    EnvironmentLightDesc d;
    d.map_path = path;
    d.render_from_light = dome_transform();
    auto b = make_environment_light(d, diag);
    EXPECT_TRUE(b) << b.error;
    return std::move(b.light);
}

RgbImage synthetic(int w, int h, const std::function<Color3f(int, int)>& f) {
    RgbImage img{w, h, RgbImage::Texels(size_t(w) * h * 3)};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const Color3f c = f(x, y);
            for (int k = 0; k < 3; ++k) img.rgb[3 * (size_t(y) * w + x) + k] = c[k];
        }
    return img;
}

RgbImage sky(int w, int h) {
    return synthetic(w, h, [&](int x, int y) {
        const float v = (y + 0.5f) / h, u = (x + 0.5f) / w;
        return Color3f(0.6f + 2.0f * (1.0f - v) + 0.5f * std::sin(7.0f * u),
                       0.3f + 1.5f * (1.0f - v), 0.1f + v) *
               (1.0f + 0.3f * std::sin(13.0f * u + 5.0f * v));
    });
}

Mat3f light_from_render(const Mat4f& m) { return glm::transpose(Mat3f(m)); }

// Chi-square in coordinates where the harness's bins are blocks of texels: z' = 1 - 2 theta/pi,
// phi' = 2 pi u - pi (u the map's horizontal coordinate); densities pick up sin(theta) pi / 2.
test::Chi2Result env_chi2(const EnvironmentLight& env, LightTable table, int cos_bins,
                          int phi_bins, uint64_t seed, const Mat4f& m = dome_transform()) {
    const Mat3f lfr = light_from_render(m), rfl = Mat3f(m);
    const LightPoint lp{};
    test::Chi2Options o = test::chi2_options(seed);
    o.cos_bins = cos_bins;
    o.phi_bins = phi_bins;
    // Bins are blocks of at most 4 x 4 texels, so the first adaptive split puts one 2-point Gauss
    // node inside every texel (no lit texel is missed) and the second lands on texel
    // boundaries, inside which the integrand (constant x sin theta) is smooth.
    o.integration_subdivisions = 2;
    const auto sample = [&](Vec2f u) -> std::optional<Vec3f> {
        LightSample s;
        if (!env.sample(lp, u, table, s)) return std::nullopt;
        const Vec3d d = Vec3d(lfr * s.wi);
        const double theta = std::atan2(std::sqrt(d.x * d.x + d.y * d.y), d.z);
        double mu = std::atan2(-d.y, d.x) / (2.0 * k_pi_d);
        if (mu < 0.0) mu += 1.0;
        const double z = 1.0 - 2.0 * theta / k_pi_d, r = std::sqrt(std::max(0.0, 1.0 - z * z));
        const double phi = 2.0 * k_pi_d * mu - k_pi_d;
        return Vec3f(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
    };
    const auto pdf = [&](const Vec3f& w) -> double {
        const double theta = k_pi_d * (1.0 - std::clamp(double(w.z), -1.0, 1.0)) * 0.5;
        const double mu = (std::atan2(double(w.y), double(w.x)) + k_pi_d) / (2.0 * k_pi_d);
        const Vec3f wi = glm::normalize(rfl * latlong_direction(mu, std::cos(theta)));
        return env.pdf(lp, wi, table) * std::sin(theta) * k_pi_d * 0.5;
    };
    return test::chi2_sphere(sample, pdf, o);
}

// Sum over texels of pdf(texel centre) x texel solid angle: exactly 1 if pdf() and the table
// agree texel by texel.
double texel_sum(const EnvironmentLight& env, LightTable table, const Mat4f& m = dome_transform()) {
    const LatLongGrid grid(env.map_width(), env.map_height());
    const Mat3f rfl(m);
    double sum = 0.0;
    for (int y = 0; y < grid.height(); ++y)
        for (int x = 0; x < grid.width(); ++x)
            sum += env.pdf({}, rfl * grid.direction(x, y, {0.5f, 0.5f}), table) *
                   grid.texel_solid_angle_exact(y);
    return sum;
}

TEST(Environment, AxisConventionMatchesPxrDomeLight) {
    // Hot texels: image centre just above the horizon, u = 0.25 and the top row.
    const int w = 16, h = 8;
    const auto img = synthetic(w, h, [&](int x, int y) {
        if (y == 0) return Color3f(0.0f, 0.0f, 5.0f);
        // Texels on both sides of the centre line u = 0.5 and of u = 0.25.
        if ((x == w / 2 || x == w / 2 - 1) && y == h / 2 - 1) return Color3f(7.0f, 0.0f, 0.0f);
        if ((x == w / 4 || x == w / 4 - 1) && y == h / 2) return Color3f(0.0f, 3.0f, 0.0f);
        return Color3f(0.01f);
    });
    const auto env = from_image(img, Mat4f(1.0f));
    EXPECT_EQ(env->radiance(glm::normalize(Vec3f(-1.0f, 0.0f, 0.05f))), Color3f(7.0f, 0, 0));
    EXPECT_EQ(env->radiance(glm::normalize(Vec3f(0.0f, -1.0f, -0.05f))), Color3f(0, 3.0f, 0));
    EXPECT_EQ(env->radiance(Vec3f(0.0f, 0.0f, 1.0f)), Color3f(0, 0, 5.0f));
    EXPECT_EQ(env->radiance(Vec3f(1.0f, 0.0f, 0.05f)), Color3f(0.01f));
    // In a Y-up scene (Rotate -90 1 0 0) the top row is +Y and the centre still faces -X.
    const Mat4f yup = glm::rotate(Mat4f(1.0f), radians(-90.0f), Vec3f(1.0f, 0.0f, 0.0f));
    const auto env_yup = from_image(img, yup);
    EXPECT_EQ(env_yup->radiance(Vec3f(0.0f, 1.0f, 0.0f)), Color3f(0, 0, 5.0f));
    EXPECT_EQ(env_yup->radiance(glm::normalize(Vec3f(-1.0f, 0.05f, 0.0f))), Color3f(7.0f, 0, 0));
    // The map's scale and translation are ignored: only the rotation orients it.
    const Mat4f scaled = glm::scale(glm::translate(yup, Vec3f(3.0f)), Vec3f(2.0f, 5.0f, 0.5f));
    EXPECT_EQ(from_image(img, scaled)->radiance(Vec3f(0.0f, 1.0f, 0.0f)), Color3f(0, 0, 5.0f));
}

TEST(Environment, PdfSumsToOneTexelByTexelAndIntegratesToOne) {
    Diagnostics diag;
    diag.set_print(false);
    for (const std::string& path : {k_studio, k_sunset}) {
        const auto env = from_file(path, &diag);
        ASSERT_TRUE(env->has_compensated_table()) << path;
        for (LightTable t : {LightTable::full, LightTable::mis_compensated}) {
            EXPECT_NEAR(texel_sum(*env, t), 1.0, 2e-5) << path;
            const double q = test::integrate_sphere(
                [&](const Vec3f& w) { return env->pdf({}, w, t); }, 1024, 2048);
            EXPECT_NEAR(q, 1.0, 2e-2) << path;  // a discontinuous integrand: coarse quadrature
        }
    }
}

TEST(Environment, SampleAgreesWithPdfAndEvalExactly) {
    const auto env = from_file(k_sunset, nullptr);
    Pcg32 rng(9);
    for (int i = 0; i < 20000; ++i) {
        for (LightTable t : {LightTable::full, LightTable::mis_compensated}) {
            LightSample s;
            ASSERT_TRUE(env->sample({}, {rng.next_float(), rng.next_float()}, t, s));
            EXPECT_EQ(s.pdf, env->pdf({}, s.wi, t));
            LightHit h;
            ASSERT_TRUE(env->eval({}, s.wi, t, h));
            EXPECT_EQ(h.Le, s.Li);
            EXPECT_EQ(h.pdf, s.pdf);
            EXPECT_EQ(env->radiance(s.wi), s.Li);
            EXPECT_TRUE(std::isinf(s.distance));
        }
    }
}

TEST(Environment, SampleSkipsTheLookUpOnlyWhereItCannotDiffer) {
    // White noise: every texel differs from its neighbours, so a sample reported in the wrong
    // texel shows in its pdf or radiance. 1e6 samples put ~1e3 within 1e-6 rad of an edge.
    Pcg32 noise(21);
    const RgbImage img = synthetic(1024, 512, [&](int, int) {
        return Color3f(noise.next_float(), noise.next_float(), noise.next_float()) + 0.01f;
    });
    const Mat4f mirror = glm::scale(dome_transform(), Vec3f(1.0f, -1.0f, 1.0f));
    for (const Mat4f& m : {dome_transform(), mirror}) {
        const auto env = from_image(img, m);
        Pcg32 rng(5);
        int64_t mismatches = 0, refused = 0;
        for (int i = 0; i < 500000; ++i)
            for (LightTable t : {LightTable::full, LightTable::mis_compensated}) {
                LightSample s;
                // A compensated sample on the edge of a texel below the mean is refused (pdf 0
                // there); the full table covers every texel and never refuses.
                if (!env->sample({}, {rng.next_float(), rng.next_float()}, t, s)) {
                    ASSERT_EQ(t, LightTable::mis_compensated);
                    ++refused;
                    continue;
                }
                mismatches += s.pdf != env->pdf({}, s.wi, t) || s.Li != env->radiance(s.wi);
            }
        EXPECT_EQ(mismatches, 0);
        EXPECT_LT(refused, 100);
    }
}

TEST(Environment, ChiSquareOnRealMaps) {
    Diagnostics diag;
    diag.set_print(false);
    uint64_t seed = 500;
    for (const std::string& path : {k_studio, k_sunset}) {
        const auto env = from_file(path, &diag);
        for (LightTable t : {LightTable::full, LightTable::mis_compensated}) {
            const auto r = env_chi2(*env, t, 128, 256, ++seed);  // 4 x 4 texels per bin
            EXPECT_TRUE(r.passed) << path << " table " << int(t) << ": " << r.message;
        }
    }
}

TEST(Environment, ChiSquareOnSyntheticMaps) {
    uint64_t seed = 600;
    // A smooth sky, a 30,000x sun in one texel, 1x1 (uniform) and 2x1 (two half-spheres).
    RgbImage sun = synthetic(64, 32, [](int x, int y) {
        return x == 40 && y == 9 ? Color3f(1.0f) : Color3f(0.5f, 0.6f, 0.7f);
    });
    {
        // Scale the sun texel to 30,000 x the map's mean luminance.
        const float mean = luminance(Color3f(0.5f, 0.6f, 0.7f));
        for (int k = 0; k < 3; ++k) sun.rgb[3 * (9 * 64 + 40) + k] = 30000.0f * mean;
    }
    struct Map {
        const char* name;
        RgbImage img;
        int cos_bins, phi_bins;
    } maps[] = {{"sky", sky(64, 32), 32, 64},
                {"sun", sun, 32, 64},
                {"1x1", synthetic(1, 1, [](int, int) { return Color3f(2.0f); }), 51, 101},
                {"2x1", synthetic(2, 1, [](int x, int) { return Color3f(x ? 3.0f : 1.0f); }), 51,
                 100}};
    for (Map& m : maps) {
        const auto env = from_image(m.img);
        EXPECT_NEAR(texel_sum(*env, LightTable::full), 1.0, 1e-5) << m.name;
        for (LightTable t : {LightTable::full, LightTable::mis_compensated}) {
            if (t == LightTable::mis_compensated && env->has_compensated_table() &&
                std::string(m.name) == "sun")
                continue;  // a single texel above the mean: one cell, checked below
            const auto r = env_chi2(*env, t, m.cos_bins, m.phi_bins, ++seed);
            EXPECT_TRUE(r.passed) << m.name << " table " << int(t) << ": " << r.message;
        }
    }
    // The sun's compensated table holds only the sun texel: every sample lands in it, with the
    // density 1 / (its solid angle).
    const auto env = from_image(maps[1].img);
    ASSERT_TRUE(env->has_compensated_table());
    const LatLongGrid grid(64, 32);
    const Mat3f lfr = light_from_render(dome_transform());
    Pcg32 rng(8);
    for (int i = 0; i < 10000; ++i) {
        LightSample s;
        ASSERT_TRUE(env->sample({}, {rng.next_float(), rng.next_float()},
                                LightTable::mis_compensated, s));
        EXPECT_EQ(grid.texel(lfr * s.wi), Vec2i(40, 9));
        EXPECT_NEAR(s.pdf, 1.0 / grid.texel_solid_angle_exact(9), 1e-3 * s.pdf);
    }
    // The full table still covers the whole sphere.
    EXPECT_GT(env->pdf({}, Mat3f(dome_transform()) * grid.direction(3, 20, {0.5f, 0.5f}),
                       LightTable::full),
              0.0f);
}

TEST(Environment, CompensatedTableIsZeroBelowTheMeanAndFallsBackWhenFlat) {
    const RgbImage img = sky(64, 32);
    const auto env = from_image(img);
    ASSERT_TRUE(env->has_compensated_table());
    const LatLongGrid grid(64, 32);
    // The solid-angle-weighted mean luminance.
    double integral = 0.0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 64; ++x) {
            const float* c = &img.rgb[3 * (y * 64 + x)];
            integral += luminance({c[0], c[1], c[2]}) * grid.texel_solid_angle_exact(y);
        }
    const double mean = integral / (4.0 * k_pi_d);
    int above = 0, below = 0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 64; ++x) {
            const float* c = &img.rgb[3 * (y * 64 + x)];
            const double L = luminance({c[0], c[1], c[2]});
            const Vec3f wi = Mat3f(dome_transform()) * grid.direction(x, y, {0.5f, 0.5f});
            const float p = env->pdf({}, wi, LightTable::mis_compensated);
            EXPECT_GT(env->pdf({}, wi, LightTable::full), 0.0f);
            if (L <= mean) {
                EXPECT_EQ(p, 0.0f);
                ++below;
            } else if (L > mean * (1.0 + 1e-5)) {
                EXPECT_GT(p, 0.0f);
                ++above;
            }
        }
    EXPECT_GT(above, 100);
    EXPECT_GT(below, 100);

    // Nearly constant (+-0.5%): the compensated table would starve the map; use the full one.
    const auto flat = from_image(synthetic(32, 16, [](int x, int y) {
        return Color3f(1.0f + 0.005f * std::sin(float(x + 3 * y)));
    }));
    EXPECT_FALSE(flat->has_compensated_table());
    for (const Vec3f w : {Vec3f(0, 0, 1), glm::normalize(Vec3f(1, 2, -3))})
        EXPECT_EQ(flat->pdf({}, w, LightTable::mis_compensated),
                  flat->pdf({}, w, LightTable::full));
}

TEST(Environment, IrradianceFromConstantAndMappedEnvironments) {
    EnvironmentLightDesc d;
    d.color = Color3f(0.5f, 1.0f, 2.0f);
    d.intensity = 3.0f;
    d.exposure = -1.0f;
    auto constant = make_environment_light(d);
    ASSERT_TRUE(constant) << constant.error;
    EXPECT_FALSE(constant.light->has_map());
    const double L = luminance(d.color) * 1.5;
    const Vec3f n = glm::normalize(Vec3f(0.3f, -0.4f, 0.8f));
    EXPECT_NEAR(test::irradiance_light_sampling(*constant.light, {}, n, 512), k_pi_d * L,
                5e-3 * k_pi_d * L);
    EXPECT_NEAR(test::irradiance_uniform(*constant.light, {}, n, 256), k_pi_d * L, 5e-3 * k_pi_d * L);

    // A mapped sky: reference by dense deterministic quadrature over each texel.
    const auto env = from_image(sky(64, 32));
    double reference = 0.0;
    {
        const LatLongGrid grid(64, 32);
        const Mat3f rfl(dome_transform());
        const int k = 12;
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 64; ++x)
                for (int i = 0; i < k; ++i)
                    for (int j = 0; j < k; ++j) {
                        const Vec3f w = rfl * grid.direction(x, y, {(i + 0.5f) / k, (j + 0.5f) / k});
                        reference += luminance(env->radiance(w)) * std::max(0.0f, glm::dot(w, n)) *
                                     grid.texel_solid_angle_exact(y) / (k * k);
                    }
    }
    EXPECT_NEAR(test::irradiance_light_sampling(*env, {}, n, 512), reference, 5e-3 * reference);
    EXPECT_NEAR(test::irradiance_uniform(*env, {}, n, 512), reference, 5e-3 * reference);
}

TEST(Environment, AllBlackMapIsNeverSampled) {
    const auto env = from_image(synthetic(8, 4, [](int, int) { return Color3f(0.0f); }));
    LightPoint lp;
    EXPECT_FALSE(env->prepare({1, 2, 3}, lp));
    EXPECT_EQ(env->importance({1, 2, 3}), 0.0f);
    EXPECT_EQ(env->power(), 0.0f);
    EXPECT_FALSE(env->can_reach(Bounds3f({0, 0, 0}, {1, 1, 1})));
    LightSample s;
    EXPECT_FALSE(env->sample(lp, {0.3f, 0.7f}, LightTable::full, s));
    EXPECT_FALSE(env->sample(lp, {0.3f, 0.7f}, LightTable::mis_compensated, s));
    EXPECT_EQ(env->pdf(lp, {0, 0, 1}, LightTable::full), 0.0f);
    LightHit h;
    env->eval(lp, {0, 0, 1}, LightTable::full, h);
    EXPECT_EQ(h.Le, Color3f(0.0f));
    EXPECT_EQ(h.pdf, 0.0f);
}

TEST(Environment, NonFiniteAndNegativeTexelsAreRejectedWithAWarning) {
    RgbImage img = sky(16, 8);
    img.rgb[0] = std::nanf("");
    img.rgb[4] = std::numeric_limits<float>::infinity();
    img.rgb[5] = -std::numeric_limits<float>::infinity();  // same texel as [4]: counted once
    img.rgb[30] = -2.0f;
    Diagnostics diag;
    diag.set_print(false);
    const auto env = from_image(img, dome_transform(), &diag, "bad.exr");
    ASSERT_EQ(diag.warning_count(), 1);
    EXPECT_EQ(diag.all()[0].message,
              "environment map \"bad.exr\": 3 texel(s) with NaN, infinite or negative values set "
              "to 0");
    EXPECT_NEAR(texel_sum(*env, LightTable::full), 1.0, 1e-5);
    Pcg32 rng(4);
    for (int i = 0; i < 10000; ++i) {
        LightSample s;
        ASSERT_TRUE(env->sample({}, {rng.next_float(), rng.next_float()}, LightTable::full, s));
        ASSERT_TRUE(is_finite(s.Li) && std::isfinite(s.pdf) && s.pdf > 0.0f);
        ASSERT_GE(min_component(s.Li), 0.0f);
    }

    // The same through a file on disk: the warning names the file.
    const std::string path =
        (std::filesystem::temp_directory_path() / "tress_lights_bad_texels.exr").string();
    {
        auto out = OIIO::ImageOutput::create(path);
        ASSERT_TRUE(out);
        const OIIO::ImageSpec spec(16, 8, 3, OIIO::TypeDesc::FLOAT);
        ASSERT_TRUE(out->open(path, spec));
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, img.rgb.data()));
        out->close();
    }
    Diagnostics file_diag;
    file_diag.set_print(false);
    const auto from_disk = from_file(path, &file_diag);
    ASSERT_EQ(file_diag.warning_count(), 1);
    EXPECT_EQ(file_diag.all()[0].message,
              "environment map \"" + path +
                  "\": 3 texel(s) with NaN, infinite or negative values set to 0");
    std::filesystem::remove(path);
}

TEST(Environment, MissingFileAndBadParametersAreErrors) {
    EnvironmentLightDesc d;
    d.map_path = "/nonexistent/map.exr";
    auto r = make_environment_light(d);
    EXPECT_FALSE(r);
    EXPECT_NE(r.error.find("/nonexistent/map.exr"), std::string::npos) << r.error;
    d = EnvironmentLightDesc{};
    d.color = Color3f(1.0f, -1.0f, 0.0f);
    EXPECT_EQ(make_environment_light(d).error,
              "PxrDomeLight: lightColor must be finite and >= 0 (got 1 -1 0)");
    d = EnvironmentLightDesc{};
    d.render_from_light = Mat4f(0.0f);
    EXPECT_EQ(make_environment_light(d).error, "PxrDomeLight: the light transform is singular");
    d = EnvironmentLightDesc{};
    d.camera_visible = false;
    EXPECT_FALSE(make_environment_light(d).light->camera_visible());
}

TEST(Environment, HugeMapBuildsAndSamples) {
    if (!std::getenv("TRESS_SLOW_TESTS")) GTEST_SKIP() << "set TRESS_SLOW_TESTS=1";
    const auto env = from_image(sky(8192, 4096));
    EXPECT_TRUE(env->has_compensated_table());
    Pcg32 rng(2);
    for (int i = 0; i < 100000; ++i) {
        LightSample s;
        ASSERT_TRUE(env->sample({}, {rng.next_float(), rng.next_float()}, LightTable::full, s));
        ASSERT_EQ(s.pdf, env->pdf({}, s.wi, LightTable::full));
    }
}

}  // namespace
}  // namespace tress
