// Area lights seen by the camera: the emitter geometry shows the light's radiance from its
// emitting side only (RenderMan's one-sided lights are black from behind), both sides when
// two-sided, with `areaNormalize` and exposure applied exactly as the light applies them.
#include "support/render_helpers.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

namespace tress {
namespace {

// The box filter averages four equal samples: exact up to float rounding of the weights.
#define EXPECT_RADIANCE(value, expected) EXPECT_NEAR(value, expected, 1e-5f)

// A 16x16 perspective view down +z; the light is 2x2 at z = 5, filling the centre pixels.
float centre_red(const std::string& world) {
    const std::string rib = "Format 16 16 1\nPixelSamples 2 2\nPixelFilter \"box\" 1 1\n"
                            "Projection \"perspective\" \"fov\" 40\nWorldBegin\n" + world +
                            "WorldEnd\n";
    const Image image = test::render_rib(rib);
    EXPECT_FLOAT_EQ(image.at(8, 8, 3), 1.0f) << "the emitter covers the centre";
    return image.at(8, 8, 0);
}

std::string rect_light(const std::string& transform, const std::string& params) {
    return fmt::format("AttributeBegin\nTranslate 0 0 5\n{}\nScale 2 2 1\n"
                       "Light \"PxrRectLight\" \"key\" \"float intensity\" [3] {}\nAttributeEnd\n",
                       transform, params);
}

TEST(Emitter, OneSidedRectLightIsBlackFromBehind) {
    // Light space +Z emits: away from the eye at the origin unless turned round.
    EXPECT_RADIANCE(centre_red(rect_light("", "")), 0.0f);
    EXPECT_RADIANCE(centre_red(rect_light("Rotate 180 0 1 0", "")), 3.0f);
    EXPECT_RADIANCE(centre_red(rect_light("", "\"int twoSided\" [1]")), 3.0f);
}

TEST(Emitter, NormalizedLightShowsItsPowerPerArea) {
    // 2x2 = area 4: normalised radiance is intensity / 4; exposure 1 doubles it.
    EXPECT_RADIANCE(centre_red(rect_light("Rotate 180 0 1 0", "\"int areaNormalize\" [1]")), 0.75f);
    EXPECT_FLOAT_EQ(
        centre_red(rect_light("Rotate 180 0 1 0", "\"int areaNormalize\" [1] \"float exposure\" [1]")),
        1.5f);
}

TEST(Emitter, AreaLightSourcePolygonEmitsTowardsItsNormal) {
    // docs/lights.md: a quad q0..q3 emits towards cross(q1 - q0, q3 - q0); for `towards` that is
    // (0, 0, -4), at the eye.
    const std::string towards = "Polygon \"P\" [-1 -1 5  -1 1 5  1 1 5  1 -1 5]\n";
    const std::string away = "Polygon \"P\" [-1 -1 5  1 -1 5  1 1 5  -1 1 5]\n";
    auto scene = [](const std::string& quad, const std::string& params) {
        return "AttributeBegin\nAreaLightSource \"arealight\" 1 \"float intensity\" [2] " + params +
               "\n" + quad + "AttributeEnd\n";
    };
    EXPECT_RADIANCE(centre_red(scene(towards, "")), 2.0f);
    EXPECT_RADIANCE(centre_red(scene(away, "")), 0.0f);
    EXPECT_RADIANCE(centre_red(scene(towards, "\"int twoSided\" [1]")), 2.0f);
    EXPECT_RADIANCE(centre_red(scene(away, "\"int twoSided\" [1]")), 2.0f);
}

TEST(Emitter, OneSidedSphereLightIsBlackFromInside) {
    auto sphere = [](float z, const std::string& params) {
        return fmt::format("AttributeBegin\nTranslate 0 0 {}\nScale 4 4 4\n"
                           "Light \"PxrSphereLight\" \"s\" \"float intensity\" [5] {}\nAttributeEnd\n",
                           z, params);
    };
    EXPECT_RADIANCE(centre_red(sphere(6.0f, "")), 5.0f);  // outside: radius 2 at distance 6
    EXPECT_RADIANCE(centre_red(sphere(0.5f, "")), 0.0f);  // the eye inside
    EXPECT_RADIANCE(centre_red(sphere(0.5f, "\"int twoSided\" [1]")), 5.0f);
}

}  // namespace
}  // namespace tress
