// Helpers of the lighting integration tests (rendering a RIB string is in
// tests/support/render_helpers.h): a tiny "hair on a head"
// scene generator with a pluggable light block, per-pixel statistics over independent seeds,
// and the integrator's non-finite counter.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "support/render_helpers.h"
#include "reyes/util/stats.h"

namespace tress::test {

inline int64_t nonfinite_contributions() {
    const auto s = stats::snapshot();
    const auto it = s.find("integrator/non-finite contributions (bugs)");
    return it == s.end() ? 0 : it->second.value;
}

/// The studio HDR map shipped with the scenes.
inline std::string studio_map() {
    return std::string(TRESS_SCENES) + "/assets/hdri/studio.exr";
}

/// Light blocks for hair_scene(). `shadows` false sets "int shadows" [0] on the light.
inline std::string constant_dome(float intensity, bool shadows = true) {
    return fmt::format(
        "Light \"PxrDomeLight\" \"dome\" \"float intensity\" [{}] \"color lightColor\" "
        "[1 1 1] \"int camera\" [0] \"int shadows\" [{}]\n",
        intensity, shadows ? 1 : 0);
}
inline std::string studio_dome(bool shadows = true) {
    return fmt::format(
        "AttributeBegin\nRotate -90 1 0 0\nLight \"PxrDomeLight\" \"studio\" \"string "
        "lightColorMap\" \"{}\" \"int camera\" [0] \"int shadows\" [{}]\nAttributeEnd\n",
        studio_map(), shadows ? 1 : 0);
}
/// A size x size rectangle light at `pos` (camera space), aimed at the origin's side (-Z of the
/// camera space turned to face the head), invisible to the camera.
inline std::string rect_light(float intensity, float size, bool shadows = true) {
    // Up and to the left of the head, facing it: light-space +Z points from the light to (0,0,4).
    return fmt::format(
        "AttributeBegin\nTranslate -1.5 1.5 2.5\nRotate 45 0 1 0\nRotate 35 1 0 0\n"
        "Scale {} {} 1\nLight \"PxrRectLight\" \"key\" \"float intensity\" [{}] "
        "\"int twoSided\" [1] \"int camera\" [0] \"int shadows\" [{}]\nAttributeEnd\n",
        size, size, intensity, shadows ? 1 : 0);
}

/// `strands` cubic curves growing out of a matte head sphere (radius 0.8 at z = 4, camera space)
/// in a fan over its front and top, under the given light block; perspective camera, res x res.
/// `hair_extra` is RIB inserted in the hair's attribute block (e.g. visibility, Opacity).
inline std::string hair_scene(const std::string& lights, int res, int strands, int samples = 4,
                              int pixel_samples = 2, const std::string& hair_extra = "") {
    std::string rib = fmt::format(
        "Format {0} {0} 1\nProjection \"perspective\" \"fov\" 32\n"
        "PixelSamples {1} {1}\nPixelFilter \"box\" 1 1\n"
        "Option \"limits\" \"bucketsize\" [16 16]\nWorldBegin\n",
        res, pixel_samples);
    rib += lights;
    rib += fmt::format("Attribute \"tress\" \"int lightsamples\" [{0}] \"int bsdfsamples\" [{0}]\n",
                       samples);
    rib +=
        "AttributeBegin\nTranslate 0 0 4\nSurface \"matte\" \"Kd\" [0.7]\nColor [0.8 0.6 0.5]\n"
        "Sphere 0.8 -0.8 0.8 360\nAttributeEnd\n";
    rib +=
        "AttributeBegin\nTranslate 0 0 4\nBxdf \"hair\" \"h\" \"color colorR\" [0.9 0.8 0.7] "
        "\"color colorTT\" [0.8 0.5 0.3] \"color colorTRT\" [0.7 0.4 0.2] \"float glint\" [1.5]\n";
    rib += hair_extra;
    rib += "Curves \"cubic\" [";
    for (int i = 0; i < strands; ++i) rib += "4 ";
    rib += "] \"nonperiodic\" \"P\" [";
    for (int i = 0; i < strands; ++i) {
        // Roots on the upper front of the sphere, strands flowing outwards and down.
        const float a = 3.14159265f * (0.1f + 0.8f * (i + 0.5f) / strands);
        const float c = std::cos(a), s = std::sin(a);
        const Vec3f root(0.8f * 0.6f * c, 0.8f * 0.6f * s, -0.8f * 0.8f);
        const Vec3f dir(c, s, -0.2f);
        for (int k = 0; k < 4; ++k) {
            const float t = 0.25f * k;
            const Vec3f p = root + t * Vec3f(0.9f * dir.x, 0.9f * dir.y - 0.5f * t, dir.z);
            rib += fmt::format("{} {} {} ", p.x, p.y, p.z);
        }
    }
    rib += "] \"constantwidth\" 0.02\nAttributeEnd\nWorldEnd\n";
    return rib;
}

/// Per-pixel mean and variance of the R, G, B channels over K renders (Welford).
struct PixelStats {
    int width = 0, height = 0, count = 0;
    std::vector<double> mean, m2;  // 3 per pixel
    std::vector<double> alpha;     // mean coverage
    std::vector<double> totals;    // per render: sum of R + G + B over the image
    void add(const Image& img) {
        if (count == 0) {
            width = img.width, height = img.height;
            mean.assign(size_t(width) * height * 3, 0.0);
            m2 = mean;
            alpha.assign(size_t(width) * height, 0.0);
        }
        ++count;
        totals.push_back(channel_sum(img, 0) + channel_sum(img, 1) + channel_sum(img, 2));
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
                const size_t p = size_t(y) * width + x;
                alpha[p] += (img.at(x, y, 3) - alpha[p]) / count;
                for (int c = 0; c < 3; ++c) {
                    const double v = img.at(x, y, c), d = v - mean[3 * p + c];
                    mean[3 * p + c] += d / count;
                    m2[3 * p + c] += d * (v - mean[3 * p + c]);
                }
            }
    }
    double variance(size_t i) const { return count > 1 ? m2[i] / (count - 1) : 0.0; }
};

}  // namespace tress::test
