// Pipeline properties: filters, crop windows, determinism across threads, exposure.
#include "support/render_helpers.h"

#include "reyes/film.h"
#include "reyes/filter.h"
#include "reyes/hider.h"
#include "reyes/util/stats.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>

namespace tress::test {
namespace {

// A small hair scene with opaque and semi-transparent strands over a sphere.
std::string hair_scene(int res) {
    std::string rib = "Format " + std::to_string(res) + " " + std::to_string(res) +
                      " 1\nProjection \"perspective\" \"fov\" 40\nPixelSamples 3 3\n"
                      "Option \"limits\" \"bucketsize\" [8 8]\nTranslate 0 0 4\nWorldBegin\n"
                      "Surface \"constant\"\nAttributeBegin\nColor [0.2 0.3 0.8]\nSphere 0.8 -0.8 0.8 360\n"
                      "AttributeEnd\nAttributeBegin\nOpacity [0.6 0.6 0.6]\n";
    // Strands fanning out over the sphere, deterministic.
    rib += "Curves \"cubic\" [";
    const int n = 60;
    for (int i = 0; i < n; ++i) rib += "4 ";
    rib += "] \"nonperiodic\" \"P\" [";
    for (int i = 0; i < n; ++i) {
        const float a = 6.2831853f * i / n;
        const float c = std::cos(a), s = std::sin(a);
        rib += fmt::format("{} {} -0.9 {} {} -1.1 {} {} -1.2 {} {} -1.1 ", 0.1f * c, 0.1f * s, 0.5f * c,
                           0.5f * s, 0.9f * c, 0.9f * s, 1.2f * c, 1.3f * s);
    }
    rib += "] \"constantwidth\" 0.02 \"uniform color Cs\" [";
    for (int i = 0; i < n; ++i) rib += fmt::format("{} 0.5 0.2 ", float(i) / n);
    rib += "]\nAttributeEnd\nWorldEnd\n";
    return rib;
}

TEST(Filter, IntegralsMatchClosedForms) {
    PixelFilter box{FilterKind::box, 2.0f, 3.0f};
    EXPECT_NEAR(box.integral(), 6.0, 1e-6);
    PixelFilter tri{FilterKind::triangle, 2.0f, 2.0f};
    EXPECT_NEAR(tri.integral(), 1.0, 1e-5);
    // RISpec gaussian exp(-2 (x/r)^2) over [-r, r]: r sqrt(pi/2) erf(sqrt 2) per axis.
    PixelFilter gauss{FilterKind::gaussian, 2.0f, 2.0f};
    const double g1 = std::sqrt(M_PI / 2.0) * std::erf(std::sqrt(2.0));
    EXPECT_NEAR(gauss.integral(), g1 * g1, 1e-5);
    // Catmull-Rom integrates to one (a partition of unity) at width 4.
    PixelFilter cr{FilterKind::catmull_rom, 4.0f, 4.0f};
    EXPECT_NEAR(cr.integral(), 1.0, 1e-4);
}

TEST(Filter, EveryFilterReproducesAFlatField) {
    // The film divides by the summed weights, so a constant image must come out exactly constant.
    for (const char* f : {"box 1 1", "triangle 2 2", "gaussian 2 2", "catmull-rom 4 4", "sinc 4 4"}) {
        const std::string rib = ortho_header(24, 3, f) +
                                "WorldBegin\nSurface \"constant\"\nColor [0.25 0.5 1]\nTranslate 0 0 5\n"
                                "Polygon \"P\" [-3 -3 0 3 -3 0 3 3 0 -3 3 0]\nWorldEnd\n";
        const Image img = render_rib(rib);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                ASSERT_NEAR(img.at(x, y, 0), 0.25f, 1e-5f) << f;
                ASSERT_NEAR(img.at(x, y, 2), 1.0f, 1e-5f) << f;
            }
    }
}

TEST(Filter, FilmMatchesADirectWeightedSumOverEverySample) {
    // One opaque quad with varying colour over part of a 12x10 sample region; the film's tables
    // (only the offsets that reach the bucket's pixels) must give the plain double-precision
    // weighted sum over all samples of the region.
    ShadedGrid g;
    g.nu = g.nv = 2;
    g.raster = {Vec3f(1.3f, 0.7f, 5.0f), Vec3f(10.2f, 1.1f, 5.0f), Vec3f(1.1f, 9.4f, 5.0f),
                Vec3f(9.8f, 8.9f, 6.0f)};
    g.Ci = {Color3f(1, 0, 0), Color3f(0, 1, 0), Color3f(0, 0, 1), Color3f(1, 1, 0.5f)};
    g.Oi.assign(4, Color3f(1.0f));
    HiderSettings hs;
    hs.samples_x = 3, hs.samples_y = 2, hs.seed = 7;
    BucketHider hider(hs, 0, 0, 12, 10);
    hider.sample(g, 0);
    hider.resolve();
    const int x0 = 2, y0 = 3, x1 = 10, y1 = 8;
    for (const PixelFilter f : {PixelFilter{FilterKind::gaussian, 2.0f, 2.0f},
                                PixelFilter{FilterKind::catmull_rom, 4.0f, 3.0f},
                                PixelFilter{FilterKind::triangle, 3.0f, 2.0f},
                                PixelFilter{FilterKind::box, 1.0f, 1.0f}}) {
        Image img;
        img.allocate(x1 - x0, y1 - y0, {"R", "G", "B", "A"});
        FilmSettings fs;
        fs.filter = f;
        fs.crop_x0 = x0, fs.crop_y0 = y0;
        filter_pixels(hider, fs, x0, y0, x1, y1, img);
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                double acc[4] = {0, 0, 0, 0}, weight = 0.0;
                for (int py = 0; py < 10; ++py)
                    for (int px = 0; px < 12; ++px)
                        for (int s = 0; s < hider.samples_per_pixel(); ++s) {
                            const Vec2f p = hider.sample_position(px, py, s);
                            const double w = f.eval(p.x - (x + 0.5f), p.y - (y + 0.5f));
                            const float* v = hider.sample_value(px, py, s);
                            for (int c = 0; c < 4; ++c) acc[c] += w * v[c];
                            weight += w;
                        }
                for (int c = 0; c < 4; ++c)
                    ASSERT_NEAR(img.at(x - x0, y - y0, c), acc[c] / weight, 1e-5)
                        << int(f.kind) << " pixel " << x << "," << y << " channel " << c;
            }
    }
}

TEST(Pipeline, GeometryIsSplitBandByBand) {
    // 128 short horizontal strands stacked from top to bottom, 4 segments each: pieces below the
    // band of buckets being rendered wait unsplit, so far fewer than all the leaves (and the
    // pieces still waiting) are held at once.
    constexpr int n = 128;
    const std::string rib = stacked_strands_rib(n);
    stats::reset();
    const Image img = render_rib(rib, 2);
    const auto st = stats::snapshot();
    const int64_t leaves = st.at("geometry/diceable pieces").value;
    const int64_t peak = st.at("memory/peak leaves and waiting pieces in flight").value;
    EXPECT_GE(leaves, 4 * n);
    EXPECT_GT(peak, 0);
    EXPECT_LT(peak * 4, leaves);
    // Every strand is still there: 1 x 0.01 units = 64 x 0.64 pixels each.
    EXPECT_NEAR(channel_sum(img, 3), n * 64 * 0.64, 0.01 * n * 64 * 0.64);
}

TEST(Pipeline, OneAndTwoThreadsGiveIdenticalImages) {
    const std::string rib = hair_scene(96);
    const Image a = render_rib(rib, 1);
    const Image b = render_rib(rib, 2);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)));
    EXPECT_GT(channel_sum(a, 3), 100.0);  // something was rendered
}

TEST(Pipeline, CropWindowIsExactlyThePartOfTheFullImage) {
    const std::string rib = hair_scene(64);
    const Image full = render_rib(rib);
    SceneOverrides o;
    o.crop_set = true;
    o.crop[0] = 0.25f, o.crop[1] = 0.625f, o.crop[2] = 0.125f, o.crop[3] = 0.75f;
    const Image crop = render_rib(rib, 2, o);
    ASSERT_EQ(crop.width, 24);
    ASSERT_EQ(crop.height, 40);
    for (int y = 0; y < crop.height; ++y)
        for (int x = 0; x < crop.width; ++x)
            for (int c = 0; c < 4; ++c)
                ASSERT_EQ(crop.at(x, y, c), full.at(x + 16, y + 8, c)) << x << "," << y;
}

TEST(Pipeline, BucketSizeDoesNotChangeTheImage) {
    std::string rib = hair_scene(64);
    const Image a = render_rib(rib);
    rib.replace(rib.find("[8 8]"), 5, "[13 5]");
    const Image b = render_rib(rib, 2);
    EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)));
}

TEST(Pipeline, OcclusionCullingSkipsHiddenGrids) {
    // A big opaque plane in front of many small spheres: the spheres are never diced.
    std::string rib = ortho_header(64, 2) + "Option \"limits\" \"bucketsize\" [16 16]\nWorldBegin\n"
                      "Surface \"constant\"\nAttributeBegin\nTranslate 0 0 2\n"
                      "Polygon \"P\" [-2 -2 0 2 -2 0 2 2 0 -2 2 0]\nAttributeEnd\n";
    for (int i = 0; i < 50; ++i)
        rib += fmt::format("AttributeBegin\nTranslate {} {} 6\nSphere 0.05 -0.05 0.05 360\nAttributeEnd\n",
                           -0.9 + 0.036 * i, 0.5 - 0.02 * i);
    rib += "WorldEnd\n";
    stats::reset();
    render_rib(rib);
    const auto with_spheres = stats::snapshot();
    stats::reset();
    const std::string plane_only = rib.substr(0, rib.find("AttributeBegin\nTranslate -0.9")) + "WorldEnd\n";
    render_rib(plane_only);
    const auto without = stats::snapshot();
    EXPECT_EQ(with_spheres.at("grids/diced").value, without.at("grids/diced").value)
        << "the hidden spheres must not be diced";
    EXPECT_GE(with_spheres.at("grids/never diced (hidden in every bucket)").value, 50);
}

TEST(Pipeline, ExposureAppliesGainAndGamma) {
    const std::string base = ortho_header(8, 1) + "WorldBegin\nSurface \"constant\"\nColor [0.25 0.25 0.25]\n"
                             "Translate 0 0 5\nPolygon \"P\" [-3 -3 0 3 -3 0 3 3 0 -3 3 0]\nWorldEnd\n";
    const Image img = render_rib("Exposure 2 2\n" + base);
    EXPECT_NEAR(img.at(3, 3, 0), std::sqrt(0.5f), 1e-5f);
    EXPECT_NEAR(img.at(3, 3, 3), 1.0f, 1e-6f);
}

}  // namespace
}  // namespace tress::test
