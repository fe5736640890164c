// Deferred shading (issue #5, reyes/shade.h): lit grids are lit at bucket resolve, in fixed
// chunks of rows, only where a visible sample needs them. The image must be bit for bit the one
// of the pipeline that lights every diced grid whole with one Integrator::shade() call
// (RenderSettings::defer_lighting = false), for any thread count, chunk size and crop window, with
// semi-transparent hair and with the lighting and geometric AOVs; and it must light fewer
// vertices.
#include "integration_helpers.h"

#include <cstring>

namespace tress::test {
namespace {

struct Rendered {
    Image image;
    int64_t vertices_lit = 0, chunks_lit = 0, chunks_skipped = 0;
};

int64_t counter(const std::map<std::string, stats::Value>& s, const std::string& name) {
    const auto it = s.find(name);
    return it == s.end() ? 0 : it->second.value;
}

Rendered render_with(const std::string& rib, const SceneOverrides& overrides, bool defer,
                     int threads, int chunk_rows) {
    Diagnostics diag;
    diag.set_print(false);
    Scene scene;
    EXPECT_TRUE(load_scene_string(rib, "deferred.rib", overrides, diag, scene));
    RenderSettings settings;
    settings.threads = threads;
    settings.defer_lighting = defer;
    settings.lighting_chunk_rows = chunk_rows;
    stats::reset();
    Rendered r;
    r.image = render(scene, settings);
    const auto s = stats::snapshot();
    r.vertices_lit = counter(s, "integrator/vertices lit");
    r.chunks_lit = counter(s, "shading/lighting chunks lit");
    r.chunks_skipped = counter(s, "shading/lighting chunks never lit (hidden)");
    return r;
}

/// The first differing float, or "" when the pixels are identical bit for bit.
std::string first_difference(const Image& a, const Image& b) {
    if (a.width != b.width || a.height != b.height || a.channels != b.channels)
        return fmt::format("size {}x{}x{} vs {}x{}x{}", a.width, a.height, a.channel_count(),
                           b.width, b.height, b.channel_count());
    for (size_t i = 0; i < a.pixels.size(); ++i)
        if (std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(float)) != 0) {
            const size_t c = i % a.channels.size(), p = i / a.channels.size();
            return fmt::format("pixel ({}, {}) channel {}: {} vs {}", p % a.width, p / a.width,
                               a.channels[c], a.pixels[i], b.pixels[i]);
        }
    return "";
}

// Hair over a matte head under a shadowing rect light and the studio dome, with lighting and
// geometric AOVs; `hair_extra` goes into the hair's attributes.
std::string scene(const std::string& hair_extra) {
    return hair_scene(rect_light(6.0f, 1.0f) + studio_dome(), 40, 48, 2, 2, hair_extra);
}

SceneOverrides with_aovs() {
    SceneOverrides o;
    o.aovs = {"lobe_R", "lobe_TRT", "diffuse", "unshadowed", "samples", "light_key", "P", "Cs",
              "gridid", "depth"};
    return o;
}

void expect_identical_to_whole_grids(const std::string& rib, const SceneOverrides& o) {
    const Rendered whole = render_with(rib, o, false, 1, 0);
    ASSERT_GT(whole.vertices_lit, 0);
    ASSERT_GT(whole.image.pixels.size(), 0u);
    EXPECT_EQ(whole.chunks_lit, 0);  // nothing deferred
    for (int threads : {1, 2})
        for (int rows : {0, 1, 3, 1000}) {
            const Rendered d = render_with(rib, o, true, threads, rows);
            EXPECT_EQ(first_difference(d.image, whole.image), "")
                << "threads " << threads << ", chunk rows " << rows;
            EXPECT_GT(d.chunks_lit, 0);
            EXPECT_LE(d.vertices_lit, whole.vertices_lit) << "chunk rows " << rows;
        }
}

TEST(DeferredShading, OpaqueHairWithAovsIsIdenticalToLightingWholeGrids) {
    expect_identical_to_whole_grids(scene(""), with_aovs());
}

TEST(DeferredShading, SemiTransparentHairIsIdenticalToLightingWholeGrids) {
    expect_identical_to_whole_grids(scene("Opacity [0.4 0.5 0.6]\n"), with_aovs());
}

TEST(DeferredShading, CropWindowIsIdenticalToLightingWholeGrids) {
    SceneOverrides o = with_aovs();
    o.crop_set = true;
    o.crop[0] = 0.15f, o.crop[1] = 0.6f, o.crop[2] = 0.3f, o.crop[3] = 0.85f;
    expect_identical_to_whole_grids(scene("Opacity [0.5 0.5 0.5]\n"), o);
}

TEST(DeferredShading, HiddenVerticesAreNotLit) {
    // A large opaque card in front of the lower half of the hair and head: the grids behind it
    // that straddle its edge are diced (parts of them are visible) but only their visible
    // chunks are lit.
    std::string rib = scene("");
    const std::string card =
        "AttributeBegin\nSurface \"constant\"\nColor [0.1 0.2 0.3]\n"
        "Polygon \"P\" [-3 -3 2  3 -3 2  3 0.05 2  -3 0.05 2]\nAttributeEnd\n";
    rib.insert(rib.find("WorldEnd"), card);
    const Rendered whole = render_with(rib, {}, false, 2, 0);
    const Rendered deferred = render_with(rib, {}, true, 2, 1);
    EXPECT_EQ(first_difference(deferred.image, whole.image), "");
    EXPECT_GT(deferred.chunks_skipped, 0);
    EXPECT_LT(deferred.vertices_lit, whole.vertices_lit);
    // Chunks of one row light no more vertices than chunks of many.
    const Rendered coarse = render_with(rib, {}, true, 2, 1000);
    EXPECT_LE(deferred.vertices_lit, coarse.vertices_lit);
    EXPECT_LE(coarse.vertices_lit, whole.vertices_lit);
}

}  // namespace
}  // namespace tress::test
