// Area lights (rect, disk, sphere): pdfs integrate to one from points far, very close and at
// grazing angles; samplers pass chi-square against their pdfs in a frame zoomed onto the light;
// irradiance matches closed-form form factors with both the light sampler and uniform sampling;
// RenderMan conventions (emission along +Z, normalize, exposure, two-sided) and culling hold.
#include "lights/disk.h"
#include "lights/rect.h"
#include "lights/sphere.h"
#include "lights_test_common.h"
#include "support/sphere_quadrature.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <vector>

namespace tress {
namespace {

using test::chi2_light_zoomed;
using test::light_frame;

std::unique_ptr<Light> make(LightKind shape, const Mat4f& m, bool two_sided = false,
                            float intensity = 1.0f) {
    AreaLightDesc d;
    d.shape = shape;
    d.render_from_light = m;
    d.two_sided = two_sided;
    d.intensity = intensity;
    BuiltLight<Light> b = make_area_light(d);
    EXPECT_TRUE(b) << b.error;
    return std::move(b.light);
}

// The tangent-plane box around the light as seen from p (see test::Zoom).
test::Zoom light_zoom(const Light& light, const Vec3f& p) {
    if (light.kind() == LightKind::sphere) {
        const auto& s = static_cast<const SphereLight&>(light);
        const Vec3f d = s.centre() - p;
        const double sin_max = s.radius() / glm::length(d);
        if (sin_max > 0.95) return test::Zoom::identity();
        // The cone's circle lies inside the square of its tangent-plane disk's corners.
        const test::Frame f(d);
        const float t = float(sin_max / std::sqrt(1.0 - sin_max * sin_max));
        const Vec3f c = p + glm::normalize(d);
        const Vec3f corners[] = {c + t * (f.x + f.y), c + t * (f.x - f.y), c - t * (f.x + f.y),
                                 c - t * (f.x - f.y)};
        return test::Zoom::fit(p, d, corners);
    }
    const PlanarEmitter& e = light.kind() == LightKind::rect
                                 ? static_cast<const RectLight&>(light).emitter()
                                 : static_cast<const DiskLight&>(light).emitter();
    const bool ellipse = e.shape() == PlanarEmitter::Shape::ellipse;
    const Vec3f o = ellipse ? e.origin() - e.axis_x() - e.axis_y() : e.origin();
    const float k = ellipse ? 2.0f : 1.0f;
    Vec3f corners[4];
    for (int i = 0; i < 4; ++i)
        corners[i] = o + float(i & 1) * k * e.axis_x() + float(i >> 1) * k * e.axis_y();
    // Looking straight at the plane, its gnomonic image is an affine copy of the emitter: the
    // box fits it tightly even from very close or grazing points.
    const float h = e.plane_distance(p);
    return test::Zoom::fit(p, h > 0.0f ? -e.normal() : e.normal(), corners);
}

// Integral of the pdf over the sphere in the zoomed frame (deterministic).
double pdf_integral(const Light& light, const LightPoint& lp) {
    const test::Zoom zoom = light_zoom(light, lp.p);
    return test::integrate_sphere(
        [&](const Vec3f& w) {
            double j;
            const Vec3f wi = zoom.from_zoomed(w, j);
            return light.pdf(lp, wi, LightTable::full) * j;
        },
        768, 1536);
}

struct Case {
    const char* name;
    LightKind shape;
    Mat4f m;
    bool two_sided;
    std::vector<Vec3f> points;  // all lit
};

// The render-space point at light-space (x, y, z) of the light frame m (z along the emission).
Vec3f at(const Mat4f& m, float x, float y, float z) {
    return Vec3f(m[3]) + x * glm::normalize(Vec3f(m[0])) + y * glm::normalize(Vec3f(m[1])) +
           z * glm::normalize(Vec3f(m[2]));
}

std::vector<Case> cases() {
    // A 2 x 1 rectangle at z = 3 facing the origin; a disk of radius 0.75 tilted; a sphere.
    const Mat4f rect = light_frame({0.0f, 0.0f, 3.0f}, {0.0f, 0.0f, -1.0f}, {2.0f, 1.0f, 1.0f});
    const Mat4f disk = light_frame({1.0f, 0.5f, 4.0f}, glm::normalize(Vec3f(-0.3f, 0.1f, -1.0f)),
                                   {1.5f, 1.5f, 1.0f});
    const Mat4f sphere = light_frame({0.5f, -0.5f, 5.0f}, {0.0f, 0.0f, 1.0f}, {2.0f, 2.0f, 2.0f});
    // Points: far, off-axis, very close to the surface, grazing (nearly in the plane).
    return {
        {"rect", LightKind::rect, rect, false,
         {{0.0f, 0.0f, 0.0f}, {1.5f, 0.3f, 2.9f}, {0.3f, 0.2f, 3.0f - 1e-3f}, {6.0f, 0.2f, 2.97f},
          {-0.9f, 0.45f, 2.999f}}},
        {"rect_two_sided_behind", LightKind::rect, rect, true, {{0.2f, -0.1f, 3.5f}}},
        {"disk", LightKind::disk, disk, false,
         {{0.0f, 0.0f, 0.0f}, at(disk, 0.3f, -0.2f, 0.1f), at(disk, 0.3f, 0.1f, 2e-3f),
          at(disk, 0.8f, 0.0f, 0.03f), at(disk, 5.0f, 1.0f, 0.05f)}},
        {"sphere", LightKind::sphere, sphere, false,
         {{0.0f, 0.0f, 0.0f}, {0.5f, -0.5f, 3.9f}, {0.5f, -0.5f + 1.0001f, 5.0f},
          {40.0f, 30.0f, -20.0f}}},
        {"sphere_inside_two_sided", LightKind::sphere, sphere, true, {{0.6f, -0.4f, 5.2f}}},
    };
}

TEST(AreaLights, PdfIntegratesToOneFromFarCloseAndGrazingPoints) {
    for (const Case& c : cases()) {
        const auto light = make(c.shape, c.m, c.two_sided);
        for (const Vec3f& p : c.points) {
            LightPoint lp;
            ASSERT_TRUE(light->prepare(p, lp)) << c.name;
            const double integral = pdf_integral(*light, lp);
            EXPECT_NEAR(integral, 1.0, 3e-3) << c.name << " at " << p.x << " " << p.y << " " << p.z;
        }
    }
}

TEST(AreaLights, SamplerMatchesPdfChiSquare) {
    uint64_t seed = 100;
    for (const Case& c : cases()) {
        const auto light = make(c.shape, c.m, c.two_sided);
        for (const Vec3f& p : c.points) {
            LightPoint lp;
            ASSERT_TRUE(light->prepare(p, lp));
            const test::Chi2Result r =
                chi2_light_zoomed(*light, lp, light_zoom(*light, p), LightTable::full, ++seed);
            EXPECT_TRUE(r.passed) << c.name << " at " << p.x << " " << p.y << " " << p.z << ": "
                                  << r.message;
        }
    }
}

TEST(AreaLights, SampleAgreesWithPdfAndEval) {
    for (const Case& c : cases()) {
        const auto light = make(c.shape, c.m, c.two_sided);
        for (const Vec3f& p : c.points) {
            LightPoint lp;
            ASSERT_TRUE(light->prepare(p, lp));
            int checked = 0;
            test::for_each_stratified(64, 5, [&](Vec2f u) {
                LightSample s;
                if (!light->sample(lp, u, LightTable::full, s)) return;
                ASSERT_TRUE(is_finite(s.wi) && std::isfinite(s.pdf) && s.pdf > 0.0f);
                LightHit h;
                ASSERT_TRUE(light->eval(lp, s.wi, LightTable::full, h)) << c.name;
                EXPECT_NEAR(h.pdf, s.pdf, 1e-3f * s.pdf) << c.name;
                EXPECT_NEAR(h.distance, s.distance, 1e-3f * s.distance + 1e-5f) << c.name;
                EXPECT_EQ(h.Le, s.Li);
                ++checked;
            });
            EXPECT_GT(checked, 4000) << c.name;
            // Directions away from the light miss it: pdf 0, no hit.
            const test::Zoom zoom = light_zoom(*light, p);
            if (!zoom.whole) {
                const Vec3f axis = zoom.frame.z;
                EXPECT_EQ(light->pdf(lp, -axis, LightTable::full), 0.0f) << c.name;
                LightHit h;
                EXPECT_FALSE(light->eval(lp, -axis, LightTable::full, h));
                EXPECT_EQ(h.pdf, 0.0f);
            }
        }
    }
}

TEST(AreaLights, BatchSamplingEqualsOneByOne) {
    // sample_n (the rectangle's four at a time in double lanes, the default one by one for the
    // others) against sample() for every u, bit for bit, for counts leaving 0 to 3 samples after
    // the last four.
    for (const Case& c : cases()) {
        const auto light = make(c.shape, c.m, c.two_sided);
        for (const Vec3f& p : c.points) {
            LightPoint lp;
            ASSERT_TRUE(light->prepare(p, lp));
            std::vector<Vec2f> u;
            test::for_each_stratified(8, 9, [&](Vec2f x) { u.push_back(x); });
            u.push_back(Vec2f(0.0f));
            u.push_back(Vec2f(k_one_minus_epsilon));
            for (size_t n = u.size() - 3; n <= u.size(); ++n) {
                const std::span<const Vec2f> numbers(u.data(), n);
                std::vector<LightSample> batch(n);
                const int drawn = light->sample_n(lp, numbers, LightTable::full, batch);
                int expected = 0;
                for (size_t i = 0; i < n; ++i) {
                    LightSample s;
                    if (light->sample(lp, u[i], LightTable::full, s)) {
                        ++expected;
                        // Bits (== would take -0 for +0).
                        EXPECT_EQ(std::memcmp(&batch[i], &s, sizeof(LightSample)), 0) << c.name;
                    } else {
                        EXPECT_EQ(batch[i].pdf, 0.0f) << c.name;
                    }
                }
                EXPECT_EQ(drawn, expected) << c.name;
                EXPECT_GT(drawn, 0) << c.name;
            }
        }
    }
}

// Closed-form form factor of a differential area parallel to an a x b rectangle, above a corner
// at distance c (Howell's catalogue, C-11).
double rect_corner_factor(double a, double b, double c) {
    const double x = a / c, y = b / c;
    const double sx = std::sqrt(1.0 + x * x), sy = std::sqrt(1.0 + y * y);
    return (x / sx * std::atan(y / sx) + y / sy * std::atan(x / sy)) / (2.0 * 3.14159265358979);
}

TEST(AreaLights, RectangleIrradianceMatchesFormFactor) {
    const double a = 1.5, b = 0.8, c = 0.7;
    const Vec3f z_axis = glm::normalize(Vec3f(0.2f, -1.0f, 0.3f));
    const Mat4f m = light_frame({0.3f, 2.0f, 1.0f}, z_axis, {float(a), float(b), 1.0f});
    const auto light = make(LightKind::rect, m, false, 2.0f);
    const test::Frame f(z_axis);
    const Vec3f corner = Vec3f(m[3]) - 0.5f * float(a) * f.x - 0.5f * float(b) * f.y;
    const Vec3f centre = Vec3f(m[3]);
    const double L = 2.0;
    struct {
        Vec3f p;
        double expected;
    } tests[] = {{corner + float(c) * z_axis, 3.14159265358979 * L * rect_corner_factor(a, b, c)},
                 {centre + float(c) * z_axis,
                  4.0 * 3.14159265358979 * L * rect_corner_factor(a / 2, b / 2, c)}};
    for (const auto& t : tests) {
        LightPoint lp;
        ASSERT_TRUE(light->prepare(t.p, lp));
        EXPECT_NEAR(test::irradiance_light_sampling(*light, lp, -z_axis, 256), t.expected,
                    5e-3 * t.expected);
        EXPECT_NEAR(test::irradiance_uniform(*light, lp, -z_axis, 512), t.expected,
                    5e-3 * t.expected);
    }
}

TEST(AreaLights, DiskIrradianceMatchesFormFactor) {
    const double r = 0.6, h = 0.9;
    const Vec3f z_axis = glm::normalize(Vec3f(-0.4f, 0.2f, 1.0f));
    const Mat4f m = light_frame({-1.0f, 0.5f, 2.0f}, z_axis, {float(2 * r), float(2 * r), 1.0f});
    const auto light = make(LightKind::disk, m, false, 3.0f);
    const test::Frame f(z_axis);
    for (const double offset : {0.0, 0.4, 1.1}) {
        const Vec3f p = Vec3f(m[3]) + float(h) * z_axis + float(offset) * f.x;
        const double F =
            0.5 * (1.0 - (h * h + offset * offset - r * r) /
                             std::sqrt(sqr(h * h + offset * offset + r * r) -
                                       4.0 * offset * offset * r * r));
        const double expected = 3.14159265358979 * 3.0 * F;
        LightPoint lp;
        ASSERT_TRUE(light->prepare(p, lp));
        EXPECT_NEAR(test::irradiance_light_sampling(*light, lp, -z_axis, 256), expected,
                    5e-3 * expected)
            << offset;
        EXPECT_NEAR(test::irradiance_uniform(*light, lp, -z_axis, 512), expected, 5e-3 * expected)
            << offset;
    }
}

TEST(AreaLights, SphereIrradianceMatchesClosedForm) {
    const Mat4f m = light_frame({0.0f, 1.0f, 3.0f}, {0.0f, 0.0f, 1.0f}, {1.6f, 1.6f, 1.6f});
    const auto light = make(LightKind::sphere, m, false, 1.5f);
    const double r = 0.8;
    for (const double d : {1.2, 4.0}) {
        for (const double beta : {0.0, 0.3}) {
            const Vec3f to_centre = glm::normalize(Vec3f(1.0f, 0.5f, -0.2f));
            const Vec3f p = Vec3f(m[3]) - float(d) * to_centre;
            const double sin_max = r / d;
            if (beta + std::asin(sin_max) > 0.5 * 3.14159265) continue;
            // Receiver normal tilted by beta away from the centre direction.
            const test::Frame f(to_centre);
            const Vec3f n = glm::normalize(float(std::cos(beta)) * to_centre +
                                           float(std::sin(beta)) * f.x);
            const double expected = 3.14159265358979 * 1.5 * sin_max * sin_max * std::cos(beta);
            LightPoint lp;
            ASSERT_TRUE(light->prepare(p, lp));
            EXPECT_NEAR(test::irradiance_light_sampling(*light, lp, n, 256), expected,
                        5e-3 * expected)
                << d << " " << beta;
            EXPECT_NEAR(test::irradiance_uniform(*light, lp, n, 512), expected, 5e-3 * expected)
                << d << " " << beta;
        }
    }
}

TEST(AreaLights, RenderManOrientationAndEmissionParameters) {
    // PxrRectLight at the identity: the unit square in XY emits towards +Z.
    AreaLightDesc d;
    d.shape = LightKind::rect;
    auto rect = make_area_light(d);
    ASSERT_TRUE(rect) << rect.error;
    LightPoint lp;
    EXPECT_TRUE(rect.light->prepare({0.1f, 0.2f, 1.0f}, lp));
    EXPECT_FALSE(rect.light->prepare({0.1f, 0.2f, -1.0f}, lp));
    EXPECT_FALSE(rect.light->prepare({0.1f, 0.2f, 0.0f}, lp));  // in the plane
    EXPECT_EQ(rect.light->importance({0.1f, 0.2f, -1.0f}), 0.0f);
    EXPECT_GT(rect.light->importance({0.1f, 0.2f, 1.0f}), 0.0f);
    EXPECT_NEAR(static_cast<const RectLight&>(*rect.light).emitter().area(), 1.0f, 1e-6f);

    // A mirroring transform (Scale 1 1 -1) keeps emission on the side of light-space +Z.
    d.render_from_light = glm::scale(Mat4f(1.0f), Vec3f(1.0f, 1.0f, -1.0f));
    rect = make_area_light(d);
    EXPECT_TRUE(rect.light->prepare({0.0f, 0.0f, -1.0f}, lp));
    EXPECT_FALSE(rect.light->prepare({0.0f, 0.0f, 1.0f}, lp));

    // intensity * 2^exposure * lightColor, divided by the render-space area when normalized.
    d.render_from_light = glm::scale(Mat4f(1.0f), Vec3f(2.0f, 3.0f, 1.0f));
    d.intensity = 2.0f;
    d.exposure = 3.0f;
    d.color = Color3f(0.5f, 1.0f, 0.25f);
    d.normalize = true;
    rect = make_area_light(d);
    const Color3f L = static_cast<const RectLight&>(*rect.light).radiance();
    EXPECT_NEAR(L.x, 0.5f * 2.0f * 8.0f / 6.0f, 1e-5f);
    EXPECT_NEAR(L.z, 0.25f * 2.0f * 8.0f / 6.0f, 1e-5f);
    // Normalized power does not depend on the size.
    const float power_small = rect.light->power();
    d.render_from_light = glm::scale(Mat4f(1.0f), Vec3f(20.0f, 30.0f, 1.0f));
    EXPECT_NEAR(make_area_light(d).light->power(), power_small, 1e-4f * power_small);

    // Disk of diameter 1 and sphere of diameter 1 at the identity.
    d = AreaLightDesc{};
    d.shape = LightKind::disk;
    auto disk = make_area_light(d);
    EXPECT_NEAR(static_cast<const DiskLight&>(*disk.light).emitter().area(), k_pi * 0.25f, 1e-6f);
    EXPECT_TRUE(disk.light->prepare({0.0f, 0.0f, 2.0f}, lp));
    EXPECT_FALSE(disk.light->prepare({0.0f, 0.0f, -2.0f}, lp));
    d.shape = LightKind::sphere;
    auto sphere = make_area_light(d);
    EXPECT_NEAR(static_cast<const SphereLight&>(*sphere.light).radius(), 0.5f, 1e-6f);
    EXPECT_FALSE(sphere.light->prepare({0.1f, 0.0f, 0.0f}, lp));  // inside, one-sided
    EXPECT_EQ(sphere.light->importance({0.1f, 0.0f, 0.0f}), 0.0f);
    EXPECT_TRUE(sphere.light->prepare({2.0f, 0.0f, 0.0f}, lp));
}

TEST(AreaLights, InvalidDescriptorsAreErrors) {
    AreaLightDesc d;
    d.intensity = -1.0f;
    auto r = make_area_light(d);
    EXPECT_FALSE(r);
    EXPECT_EQ(r.error, "PxrRectLight: intensity must be finite and >= 0 (got -1)");
    d = AreaLightDesc{};
    d.quad = std::array<Vec3f, 4>{Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(1, 2, 0), Vec3f(0, 1, 0)};
    r = make_area_light(d);
    EXPECT_FALSE(r);
    EXPECT_NE(r.error.find("not a parallelogram"), std::string::npos) << r.error;
    d = AreaLightDesc{};
    d.render_from_light = glm::scale(Mat4f(1.0f), Vec3f(0.0f, 1.0f, 1.0f));
    r = make_area_light(d);
    EXPECT_EQ(r.error, "PxrRectLight: the light has zero area");
    d.shape = LightKind::sphere;
    d.render_from_light[0][0] = std::nanf("");
    EXPECT_EQ(make_area_light(d).error, "PxrSphereLight: the light transform is not finite");
}

TEST(AreaLights, ShearedQuadFallsBackToAreaSampling) {
    AreaLightDesc d;
    d.quad = std::array<Vec3f, 4>{Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(1.5f, 1, 0),
                                  Vec3f(0.5f, 1, 0)};
    auto r = make_area_light(d);
    ASSERT_TRUE(r) << r.error;
    const auto& rect = static_cast<const RectLight&>(*r.light);
    EXPECT_FALSE(rect.is_rectangle());
    for (const Vec3f p : {Vec3f(0.5f, 0.5f, 1.0f), Vec3f(0.7f, 0.4f, 0.01f)}) {
        LightPoint lp;
        ASSERT_TRUE(r.light->prepare(p, lp));
        EXPECT_NEAR(pdf_integral(*r.light, lp), 1.0, 3e-3);
        const auto chi =
            chi2_light_zoomed(*r.light, lp, light_zoom(*r.light, p), LightTable::full, 991);
        EXPECT_TRUE(chi.passed) << chi.message;
    }
}

TEST(AreaLights, CanReachCullsBoxesBehindOneSidedEmitters) {
    AreaLightDesc d;
    auto rect = make_area_light(d);
    EXPECT_FALSE(rect.light->can_reach(Bounds3f({-1, -1, -3}, {1, 1, -0.1f})));
    EXPECT_TRUE(rect.light->can_reach(Bounds3f({-1, -1, -3}, {1, 1, 0.1f})));
    d.two_sided = true;
    EXPECT_TRUE(make_area_light(d).light->can_reach(Bounds3f({-1, -1, -3}, {1, 1, -0.1f})));
    d = AreaLightDesc{};
    d.shape = LightKind::sphere;
    auto sphere = make_area_light(d);
    EXPECT_FALSE(sphere.light->can_reach(Bounds3f({-0.2f, -0.2f, -0.2f}, {0.2f, 0.2f, 0.2f})));
    EXPECT_TRUE(sphere.light->can_reach(Bounds3f({-0.2f, -0.2f, -0.2f}, {0.2f, 0.2f, 2.0f})));
}

}  // namespace
}  // namespace tress
