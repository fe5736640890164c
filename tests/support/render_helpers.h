// Test helpers for the folders that link tress_reyes: render a RIB string straight to an Image.
#pragma once

#include "reyes/image.h"
#include "reyes/render.h"
#include "reyes/scene_builder.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

namespace tress::test {

/// A RIB string loaded without printing: whether it loaded, the scene and each diagnostic as
/// printed (`file:line:col: error: ... [Request]`).
struct LoadedRib {
    bool ok = false;
    Scene scene;
    std::vector<std::string> messages;
};

inline LoadedRib load_rib(const std::string& rib, const std::string& name = "t.rib") {
    LoadedRib l;
    Diagnostics diag;
    diag.set_print(false);
    l.ok = load_scene_string(rib, name, SceneOverrides{}, diag, l.scene);
    for (const Diagnostic& d : diag.all()) l.messages.push_back(d.str());
    return l;
}

/// `world` (requests inside WorldBegin / WorldEnd, from line 2 of "t.rib") fails to load, and its
/// first diagnostic is `message` (`t.rib:line:col: error: ... [Request]`).
inline void expect_load_error(const std::string& world, const std::string& message) {
    const LoadedRib l = load_rib("WorldBegin\n" + world + "\nWorldEnd\n");
    EXPECT_FALSE(l.ok) << world;
    ASSERT_FALSE(l.messages.empty()) << world;
    EXPECT_EQ(l.messages[0], message) << world;
}

/// Renders the RIB with the given settings (the scene loaded with `overrides`).
inline Image render_rib_with(const std::string& rib, const RenderSettings& settings,
                             SceneOverrides overrides = {}) {
    Diagnostics diag;
    diag.set_print(false);
    Scene scene;
    const bool ok = load_scene_string(rib, "test.rib", overrides, diag, scene);
    EXPECT_TRUE(ok) << (diag.all().empty() ? std::string("?") : diag.all().front().str());
    return render(scene, settings);
}

inline Image render_rib(const std::string& rib, int threads = 1, SceneOverrides overrides = {}) {
    RenderSettings settings;
    settings.threads = threads;
    return render_rib_with(rib, settings, overrides);
}

/// True when the two images have the same size, channels and bits.
inline bool identical(const Image& a, const Image& b) {
    return a.width == b.width && a.height == b.height && a.pixels.size() == b.pixels.size() &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)) == 0;
}

/// Sum over pixels of channel c (e.g. alpha = coverage in pixels).
inline double channel_sum(const Image& image, int c) {
    double sum = 0.0;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) sum += image.at(x, y, c);
    return sum;
}

/// An orthographic camera looking down +z at the square [-1,1]^2 on a res x res image.
inline std::string ortho_header(int res, int samples, const std::string& filter = "box 1 1") {
    return "Format " + std::to_string(res) + " " + std::to_string(res) +
           " 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\nPixelSamples " +
           std::to_string(samples) + " " + std::to_string(samples) + "\nPixelFilter \"" +
           filter.substr(0, filter.find(' ')) + "\" " + filter.substr(filter.find(' ') + 1) + "\n";
}

/// n short horizontal linear strands (4 segments each, constant width 0.01) stacked evenly from
/// top to bottom of the ortho_header(128, 2) frame, in 16x8 buckets: geometry spread over every
/// band, for tests of the band-by-band split stage.
inline std::string stacked_strands_rib(int n) {
    std::string rib = ortho_header(128, 2) + "Option \"limits\" \"bucketsize\" [16 8]\nWorldBegin\n"
                      "Surface \"constant\"\nTranslate 0 0 5\nCurves \"linear\" [";
    for (int i = 0; i < n; ++i) rib += "5 ";
    rib += "] \"nonperiodic\" \"P\" [";
    for (int i = 0; i < n; ++i) {
        const float y = -0.95f + 1.9f * i / (n - 1);
        for (int k = 0; k < 5; ++k) rib += fmt::format("{} {} 0 ", -0.5f + 0.25f * k, y);
    }
    return rib + "] \"constantwidth\" 0.01\nWorldEnd\n";
}

}  // namespace tress::test
