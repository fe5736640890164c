// Shadows of the direct-lighting integrator against geometry: a sphere between a square light and
// a matte receiver plane casts the analytic umbra (a receiver point is in the umbra when the
// square's four corners lie inside the sphere's silhouette cone seen from it: the cone is convex,
// so the whole square is then hidden; it is fully lit when the light's bounding cone and the
// sphere's cone are disjoint). Umbra pixels must be exactly 0, fully lit pixels bitwise-equal to
// the render without the occluder's shadow, and switching shadows off (on the occluder or on the
// light) must give that render exactly. Hair in front of a matte head darkens it.
#include <algorithm>
#include <cstring>

#include "integration_helpers.h"

namespace tress::test {
namespace {

constexpr int k_res = 48;
// The light is off to the side so that the shadow falls beside the sphere's own silhouette (the
// sphere cannot be hidden from the camera: see CameraInvisibleObjectsAreHidden below).
const Vec3f k_sphere_centre(-0.5f, 0.0f, 3.5f), k_light_centre(-1.5f, 0.0f, 1.0f);
constexpr float k_sphere_radius = 0.3f, k_light_half = 0.2f, k_plane_z = 5.0f;

std::string shadow_scene(const std::string& sphere_attrs, const std::string& light_params = "") {
    return fmt::format(
        "Format {0} {0} 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\nPixelSamples 2 2\n"
        "PixelFilter \"box\" 1 1\nWorldBegin\n"
        "AttributeBegin\nTranslate {1} 0 {8}\nScale {2} {2} 1\nLight \"PxrRectLight\" \"key\" "
        "\"float "
        "intensity\" [250] \"int twoSided\" [1] \"int camera\" [0] {3}\nAttributeEnd\n"
        "Attribute \"tress\" \"int lightsamples\" [8] \"int bsdfsamples\" [8]\n"
        "AttributeBegin\nSurface \"matte\" \"Kd\" [1]\nPolygon \"P\" [-3 -3 {4} 3 -3 {4} 3 3 {4} "
        "-3 3 {4}]\n"
        "AttributeEnd\n"
        "AttributeBegin\n{5}Translate {9} 0 {6}\nSphere {7} "
        "-{7} {7} 360\nAttributeEnd\nWorldEnd\n",
        k_res, k_light_centre.x, 2.0f * k_light_half, light_params, k_plane_z, sphere_attrs,
        k_sphere_centre.z, k_sphere_radius, k_light_centre.z, k_sphere_centre.x);
}

float angle(const Vec3f& a, const Vec3f& b) {
    return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0f, 1.0f));
}
bool in_umbra(const Vec3f& x) {
    const float cone = std::asin(k_sphere_radius / glm::length(k_sphere_centre - x));
    for (float sx : {-1.0f, 1.0f})
        for (float sy : {-1.0f, 1.0f}) {
            const Vec3f corner = k_light_centre + Vec3f(sx * k_light_half, sy * k_light_half, 0.0f);
            if (angle(corner - x, k_sphere_centre - x) >= cone) return false;
        }
    return true;
}
bool fully_lit(const Vec3f& x) {
    const Vec3f& centre = k_light_centre;
    const float light_cone = std::asin(std::sqrt(2.0f) * k_light_half / glm::length(centre - x));
    const float sphere_cone = std::asin(k_sphere_radius / glm::length(k_sphere_centre - x));
    return angle(centre - x, k_sphere_centre - x) > light_cone + sphere_cone;
}
/// Classifies a pixel by points spread over it and 1.5 pixels around (micropolygon vertices
/// shade a pixel from up to about one micropolygon away): 1 umbra, 2 fully lit, 0 neither.
int classify(int px, int py) {
    const float pixel = 2.0f / k_res;
    bool all_umbra = true, all_lit = true;
    for (int j = 0; j <= 4; ++j)
        for (int i = 0; i <= 4; ++i) {
            // Raster y goes down, screen y up.
            const float sx = -1.0f + (px + 0.5f + 0.75f * (i - 2)) * pixel;
            const float sy = 1.0f - (py + 0.5f + 0.75f * (j - 2)) * pixel;
            const Vec3f x(sx, sy, k_plane_z);
            // The camera sees the sphere itself there, not the plane.
            if (glm::length(Vec2f(x) - Vec2f(k_sphere_centre)) < k_sphere_radius) return 0;
            all_umbra = all_umbra && in_umbra(x);
            all_lit = all_lit && fully_lit(x);
        }
    return all_umbra ? 1 : all_lit ? 2 : 0;
}

TEST(Shadows, SphereCastsTheAnalyticUmbraOnAPlane) {
    const Image shadowed = render_rib(shadow_scene(""));
    const Image no_cast =
        render_rib(shadow_scene("Attribute \"visibility\" \"int transmission\" [0]\n"));
    const Image light_off = render_rib(shadow_scene("", "\"int shadows\" [0]"));
    int umbra = 0, lit = 0;
    double lit_mean = 0.0;
    for (int y = 0; y < k_res; ++y)
        for (int x = 0; x < k_res; ++x) {
            const int cls = classify(x, y);
            for (int c = 0; c < 3; ++c) {
                if (cls == 1) {
                    EXPECT_EQ(shadowed.at(x, y, c), 0.0f) << "umbra pixel " << x << " " << y;
                    // Without the shadow the same point is brightly lit.
                    EXPECT_GT(no_cast.at(x, y, c), 0.3f) << x << " " << y;
                } else if (cls == 2) {
                    EXPECT_EQ(shadowed.at(x, y, c), no_cast.at(x, y, c))
                        << "lit pixel " << x << " " << y;
                }
            }
            umbra += cls == 1, lit += cls == 2;
            if (cls == 2) lit_mean += no_cast.at(x, y, 0);
        }
    // The geometry was chosen so that both regions are large.
    EXPECT_GT(umbra, 40);
    EXPECT_GT(lit, 400);
    EXPECT_GT(lit_mean / std::max(lit, 1), 0.3);
    // Shadows off on the light: no ray is traced, and the image is exactly the occluder-less one.
    ASSERT_EQ(light_off.pixels.size(), no_cast.pixels.size());
    EXPECT_EQ(
        0, std::memcmp(light_off.pixels.data(), no_cast.pixels.data(), no_cast.pixels.size() * 4));
}

TEST(Shadows, HairInFrontOfAMatteHeadDarkensIt) {
    // Three renders with the same samples: hair casting shadows, hair not casting, no hair. Pixels
    // where the last two agree show only the head; there the hair's shadow may only darken.
    const std::string light = rect_light(6.0f, 1.5f);
    const std::string rib = hair_scene(light, 48, 40, 8, 2);
    const Image with = render_rib(rib);
    const Image without = render_rib(
        hair_scene(light, 48, 40, 8, 2, "Attribute \"visibility\" \"int transmission\" [0]\n"));
    std::string bald = rib;
    const size_t c0 = bald.find("Curves"), c1 = bald.find("\"constantwidth\" 0.02");
    ASSERT_NE(c0, std::string::npos);
    bald.erase(c0, c1 + std::strlen("\"constantwidth\" 0.02") - c0);
    const Image head = render_rib(bald);
    double sum_with = 0.0, sum_without = 0.0;
    int head_pixels = 0, darker = 0;
    for (int y = 0; y < with.height; ++y)
        for (int x = 0; x < with.width; ++x) {
            for (int c = 0; c < 3; ++c)  // same samples, each multiplied by a transmittance <= 1
                EXPECT_LE(with.at(x, y, c), without.at(x, y, c) * (1.0f + 1e-6f) + 1e-9f)
                    << x << " " << y;
            bool head_only = head.at(x, y, 3) > 0.0f;
            for (int c = 0; c < 4; ++c)
                head_only = head_only && head.at(x, y, c) == without.at(x, y, c);
            if (!head_only) continue;
            ++head_pixels;
            sum_with += with.at(x, y, 0), sum_without += without.at(x, y, 0);
            if (with.at(x, y, 0) < 0.8f * without.at(x, y, 0)) ++darker;
        }
    EXPECT_GT(head_pixels, 200);
    EXPECT_GT(sum_without, 0.0);
    EXPECT_LT(sum_with, 0.98 * sum_without);
    EXPECT_GT(darker, 10);
}

TEST(Visibility, CameraInvisibleObjectsAreHiddenButCastShadows) {
    // Attribute "visibility" "int camera" [0]: the camera does not see the object.
    const Image img = render_rib(fmt::format(
        "Format 32 32 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\nWorldBegin\n"
        "Surface \"constant\"\nAttribute \"visibility\" \"int camera\" [0]\nTranslate 0 0 3\n"
        "Sphere 0.5 -0.5 0.5 360\nWorldEnd\n"));
    EXPECT_EQ(channel_sum(img, 3), 0.0);
    // ...but it still shadows: the umbra scene with the sphere hidden from the camera keeps its
    // shadow where the visible sphere would have been seen.
    const Image hidden = render_rib(shadow_scene("Attribute \"visibility\" \"int camera\" [0]\n"));
    const Image no_cast = render_rib(shadow_scene("Attribute \"visibility\" \"int camera\" [0]\n"
                                                  "Attribute \"visibility\" \"int transmission\" [0]\n"));
    EXPECT_LT(channel_sum(hidden, 0), channel_sum(no_cast, 0) * 0.99);
}

}  // namespace
}  // namespace tress::test
