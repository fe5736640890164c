// Shadows of the direct-lighting integrator against geometry: a sphere between a square light and
// a matte receiver plane casts the analytic umbra (a receiver point is in the umbra when the
// square's four corners lie inside the sphere's silhouette cone seen from it: the cone is convex,
// so the whole square is then hidden; it is fully lit when the light's bounding cone and the
// sphere's cone are disjoint). Umbra pixels must be exactly 0, fully lit pixels bitwise-equal to
// the render without the occluder's shadow, and switching shadows off (on the occluder or on the
// light) must give that render exactly (the light's switch with the shadow-ray roulette off, which
// otherwise reweights the occluder-less render's unoccluded rays). Hair in front of a matte head darkens it. Concave
// tessellated surfaces (a bowl, a subdivision dish) shadow themselves where the analytic surface
// does and nowhere else.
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

std::string shadow_scene(const std::string& sphere_attrs, const std::string& light_params = "",
                         const std::string& options = "") {
    return options + fmt::format(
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
    // The shadow-ray roulette plays on the occluder-less render's (unoccluded) rays as well: the
    // same mean, other noise; without it that render is exactly the shadows-off one.
    const Image no_cast_exact = render_rib(
        shadow_scene("Attribute \"visibility\" \"int transmission\" [0]\n", "",
                     "Option \"tress\" \"float shadowroulette\" [0]\n"));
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
    // Shadows off on the light: no ray is traced, and the image is exactly the occluder-less one
    // (without the roulette).
    ASSERT_EQ(light_off.pixels.size(), no_cast_exact.pixels.size());
    EXPECT_EQ(0, std::memcmp(light_off.pixels.data(), no_cast_exact.pixels.data(),
                             no_cast_exact.pixels.size() * 4));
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

// A bowl: the far half (z >= 0) of a unit sphere centred at (0, 0, k_bowl_z), seen from inside
// by the orthographic camera, lit by a small distant square light off the axis. Its triangles lie
// inside the sphere, in front of the shaded points, by up to the tessellation error.
constexpr float k_bowl_z = 5.0f, k_bowl_light_distance = 20.0f, k_bowl_light_half = 0.3f;
constexpr float k_bowl_tilt = 0.7f;  // radians from the axis, toward +x

Vec3f bowl_light_centre() {
    return Vec3f(0.0f, 0.0f, k_bowl_z) +
           k_bowl_light_distance * Vec3f(std::sin(k_bowl_tilt), 0.0f, -std::cos(k_bowl_tilt));
}

/// The acne tests compare a render's lit pixels bit for bit with the render whose surface casts
/// nothing (no occluders, so no shadow rays and no roulette): the roulette, which would add its
/// own noise to the first only, is off.
constexpr const char* k_exact_visibility = "Option \"tress\" \"float shadowroulette\" [0]\n";

std::string bowl_scene(const std::string& bowl_attrs) {
    const Vec3f c = bowl_light_centre();
    return fmt::format(
        "Format 48 48 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\nPixelSamples 2 2\n"
        "PixelFilter \"box\" 1 1\n{}WorldBegin\n"
        "AttributeBegin\nTranslate {} {} {}\nScale {} {} 1\nLight \"PxrRectLight\" \"key\" "
        "\"float intensity\" [3000] \"int twoSided\" [1] \"int camera\" [0]\nAttributeEnd\n"
        "Attribute \"tress\" \"int lightsamples\" [4] \"int bsdfsamples\" [4]\n"
        "AttributeBegin\n{}Surface \"matte\" \"Kd\" [1]\nTranslate 0 0 {}\nSphere 1 0 1 360\n"
        "AttributeEnd\nWorldEnd\n",
        k_exact_visibility, c.x, c.y, c.z, 2.0f * k_bowl_light_half, 2.0f * k_bowl_light_half,
        bowl_attrs, k_bowl_z);
}

/// For the bowl point seen through screen point (sx, sy) and a light point: 1 when the segment
/// toward it meets the bowl again (its second crossing of the sphere lies in z >= 0), 2 when it
/// leaves through the opening, 0 when the light is behind or grazing (cos < 0.15): there the far
/// wall is met at a height 2 cos^2 above the tangent plane, which approaches the tessellation's
/// resolution (2 max_error + 2e, docs/occlusion.md).
int bowl_visibility(float sx, float sy, const Vec3f& light_point) {
    const Vec3f x(sx, sy, std::sqrt(std::max(0.0f, 1.0f - sx * sx - sy * sy)));
    const Vec3f d = glm::normalize(light_point - (x + Vec3f(0.0f, 0.0f, k_bowl_z)));
    const float xd = glm::dot(x, d);
    if (-xd < 0.15f) return 0;  // the inner normal is -x
    const Vec3f exit = x - 2.0f * xd * d;
    return exit.z >= 0.0f ? 1 : 2;
}

/// 1 when every light corner is hidden from every point within 1.5 pixels, 2 when every one is
/// seen, 0 otherwise or near the rim (grazing views).
int classify_bowl(int px, int py) {
    const float pixel = 2.0f / 48;
    bool all_hidden = true, all_seen = true;
    for (int j = 0; j <= 4; ++j)
        for (int i = 0; i <= 4; ++i) {
            const float sx = -1.0f + (px + 0.5f + 0.75f * (i - 2)) * pixel;
            const float sy = 1.0f - (py + 0.5f + 0.75f * (j - 2)) * pixel;
            if (sx * sx + sy * sy > 0.8f) return 0;
            for (float a : {-1.0f, 1.0f})
                for (float b : {-1.0f, 1.0f}) {
                    const Vec3f corner =
                        bowl_light_centre() + k_bowl_light_half * Vec3f(a, b, 0.0f);
                    const int v = bowl_visibility(sx, sy, corner);
                    all_hidden = all_hidden && v == 1;
                    all_seen = all_seen && v == 2;
                }
        }
    return all_hidden ? 1 : all_seen ? 2 : 0;
}

TEST(Shadows, AConcaveTessellatedSurfaceShadowsItselfWithoutAcne) {
    // Where the analytic bowl sees the whole light, every shadow ray must get through its own
    // inscribed triangles (bitwise the render without shadows); where the far wall hides the
    // light, every ray must be blocked (exactly 0).
    const Image shadowed = render_rib(bowl_scene(""));
    const Image no_cast = render_rib(bowl_scene("Attribute \"visibility\" \"int transmission\" [0]\n"));
    int hidden = 0, seen = 0;
    for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
            const int cls = classify_bowl(x, y);
            hidden += cls == 1, seen += cls == 2;
            for (int c = 0; c < 3; ++c) {
                if (cls == 1) {
                    EXPECT_EQ(shadowed.at(x, y, c), 0.0f) << "shadowed pixel " << x << " " << y;
                    EXPECT_GT(no_cast.at(x, y, c), 0.05f) << x << " " << y;
                } else if (cls == 2) {
                    EXPECT_EQ(shadowed.at(x, y, c), no_cast.at(x, y, c))
                        << "lit pixel " << x << " " << y;
                    EXPECT_GT(no_cast.at(x, y, c), 0.05f) << x << " " << y;
                }
            }
        }
    EXPECT_GT(hidden, 150);
    EXPECT_GT(seen, 400);
}

TEST(Shadows, AConcaveSubdivisionDishLitAlongItsAxisIsNowhereShadowed) {
    // A height-field dish z = -0.4 (x^2 + y^2) opening toward the camera, as a Catmull-Clark mesh
    // of 3 x 3 faces, lit by a small distant light on its axis (on the camera's side). No ray
    // toward the light can meet this height field again, so the image must equal the one without
    // shadows, although the faces' triangles lie in front of the concave limit surface.
    std::string points;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
            const float x = -1.5f + i, y = -1.5f + j;
            points += fmt::format("{} {} {} ", x, y, -0.4f * (x * x + y * y));
        }
    std::string indices;
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) {
            const int a = j * 4 + i;
            indices += fmt::format("{} {} {} {} ", a, a + 1, a + 5, a + 4);
        }
    auto scene = [&](const std::string& attrs) {
        return fmt::format(
            "Format 40 40 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\n"
            "PixelSamples 2 2\nPixelFilter \"box\" 1 1\n{}WorldBegin\n"
            "AttributeBegin\nTranslate 0 0 -15\nScale 0.6 0.6 1\nLight \"PxrRectLight\" \"key\" "
            "\"float intensity\" [3000] \"int twoSided\" [1] \"int camera\" [0]\nAttributeEnd\n"
            "Attribute \"tress\" \"int lightsamples\" [4] \"int bsdfsamples\" [4]\n"
            "AttributeBegin\n{}Surface \"matte\" \"Kd\" [1]\nTranslate 0 0 5\n"
            "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4 4 4 4] [{}] [\"interpolateboundary\"] "
            "[0 0] [] [] \"P\" [{}]\nAttributeEnd\nWorldEnd\n",
            k_exact_visibility, attrs, indices, points);
    };
    const Image shadowed = render_rib(scene(""));
    const Image no_cast = render_rib(scene("Attribute \"visibility\" \"int transmission\" [0]\n"));
    ASSERT_EQ(shadowed.pixels.size(), no_cast.pixels.size());
    int covered = 0, differ = 0;
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 40; ++x) {
            if (no_cast.at(x, y, 3) < 1.0f) continue;
            ++covered;
            for (int c = 0; c < 3; ++c) {
                EXPECT_GT(no_cast.at(x, y, c), 0.02f) << x << " " << y;
                differ += shadowed.at(x, y, c) != no_cast.at(x, y, c);
            }
        }
    EXPECT_GT(covered, 1000);
    EXPECT_EQ(differ, 0);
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
