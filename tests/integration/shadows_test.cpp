// Shadows of the direct-lighting integrator against geometry: a sphere between a square light and
// a matte receiver plane casts the analytic umbra (a receiver point is in the umbra when the
// square's four corners lie inside the sphere's silhouette cone seen from it: the cone is convex,
// so the whole square is then hidden; it is fully lit when the light's bounding cone and the
// sphere's cone are disjoint). Umbra pixels must be exactly 0, fully lit pixels bitwise-equal to
// the render without the occluder's shadow, and switching shadows off (on the occluder or on the
// light) must give that render exactly. Hair in front of a matte head darkens it.
#include "integration_helpers.h"

#include <algorithm>
#include <cstring>

namespace tress::test {
namespace {

constexpr int k_res = 48;
const Vec3f k_sphere_centre(0.0f, 0.0f, 4.0f);
constexpr float k_sphere_radius = 0.25f, k_light_half = 0.3f, k_light_z = 1.0f, k_plane_z = 5.0f;

std::string shadow_scene(const std::string& sphere_attrs, const std::string& light_params = "") {
    return fmt::format(
        "Format {0} {0} 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\nPixelSamples 2 2\n"
        "PixelFilter \"box\" 1 1\nWorldBegin\n"
        "AttributeBegin\nTranslate 0 0 {1}\nScale {2} {2} 1\nLight \"PxrRectLight\" \"key\" \"float "
        "intensity\" [100] \"int twoSided\" [1] \"int camera\" [0] {3}\nAttributeEnd\n"
        "Attribute \"tress\" \"int lightsamples\" [8] \"int bsdfsamples\" [8]\n"
        "AttributeBegin\nSurface \"matte\" \"Kd\" [1]\nPolygon \"P\" [-3 -3 {4} 3 -3 {4} 3 3 {4} -3 3 {4}]\n"
        "AttributeEnd\n"
        "AttributeBegin\nAttribute \"visibility\" \"int camera\" [0]\n{5}Translate 0 0 {6}\nSphere {7} "
        "-{7} {7} 360\nAttributeEnd\nWorldEnd\n",
        k_res, k_light_z, 2.0f * k_light_half, light_params, k_plane_z, sphere_attrs,
        k_sphere_centre.z, k_sphere_radius);
}

float angle(const Vec3f& a, const Vec3f& b) {
    return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0f, 1.0f));
}
bool in_umbra(const Vec3f& x) {
    const float cone = std::asin(k_sphere_radius / glm::length(k_sphere_centre - x));
    for (float sx : {-1.0f, 1.0f})
        for (float sy : {-1.0f, 1.0f}) {
            const Vec3f corner(sx * k_light_half, sy * k_light_half, k_light_z);
            if (angle(corner - x, k_sphere_centre - x) >= cone) return false;
        }
    return true;
}
bool fully_lit(const Vec3f& x) {
    const Vec3f centre(0.0f, 0.0f, k_light_z);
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
            all_umbra = all_umbra && in_umbra(x);
            all_lit = all_lit && fully_lit(x);
        }
    return all_umbra ? 1 : all_lit ? 2 : 0;
}

TEST(Shadows, SphereCastsTheAnalyticUmbraOnAPlane) {
    const Image shadowed = render_rib(shadow_scene(""));
    const Image no_cast = render_rib(shadow_scene("Attribute \"visibility\" \"int transmission\" [0]\n"));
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
                    EXPECT_EQ(shadowed.at(x, y, c), no_cast.at(x, y, c)) << "lit pixel " << x << " " << y;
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
    EXPECT_EQ(0, std::memcmp(light_off.pixels.data(), no_cast.pixels.data(), no_cast.pixels.size() * 4));
}

TEST(Shadows, HairInFrontOfAMatteHeadDarkensIt) {
    // The hair is hidden from the camera, so every pixel shows the head; only its shadow differs.
    const std::string light = rect_light(6.0f, 1.5f);
    const Image with = render_rib(hair_scene(light, 48, 40, 8, 2, "Attribute \"visibility\" \"int camera\" [0]\n"));
    const Image without = render_rib(hair_scene(
        light, 48, 40, 8, 2,
        "Attribute \"visibility\" \"int camera\" [0]\nAttribute \"visibility\" \"int transmission\" [0]\n"));
    double sum_with = 0.0, sum_without = 0.0;
    int darker = 0;
    for (int y = 0; y < with.height; ++y)
        for (int x = 0; x < with.width; ++x) {
            for (int c = 0; c < 3; ++c) {
                // Same samples, each multiplied by a transmittance <= 1.
                EXPECT_LE(with.at(x, y, c), without.at(x, y, c) * (1.0f + 1e-6f) + 1e-9f) << x << " " << y;
                sum_with += with.at(x, y, c), sum_without += without.at(x, y, c);
            }
            if (with.at(x, y, 0) < 0.8f * without.at(x, y, 0)) ++darker;
        }
    EXPECT_GT(sum_without, 0.0);
    EXPECT_LT(sum_with, 0.98 * sum_without);
    EXPECT_GT(darker, 10);
}

}  // namespace
}  // namespace tress::test
