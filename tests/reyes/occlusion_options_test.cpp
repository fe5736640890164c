// Option "tress" occlusion parameters (reyes/scene_builder.cpp, docs/occlusion.md "Build
// options"): each lands in RenderOptions::occlusion, each bad value is an error located at the
// parameter's name that stops the load and keeps the default, and the parsed options change the
// occlusion scene built with them (linear chords instead of Bezier segments, the rate reported),
// also the one a render builds.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "reyes/render.h"
#include "reyes/scene_builder.h"
#include "reyes/util/stats.h"
#include "support/render_helpers.h"

namespace tress {
namespace {

test::LoadedRib load_option(const std::string& params) {
    return test::load_rib("Option \"tress\" " + params + "\nWorldBegin\nWorldEnd\n");
}

void expect_default(const OcclusionBuildOptions& o) {
    const OcclusionBuildOptions d;
    EXPECT_EQ(o.curves, d.curves);
    EXPECT_EQ(o.bezier_rate, d.bezier_rate);
    EXPECT_EQ(o.chord_tolerance, d.chord_tolerance);
    EXPECT_EQ(o.max_chords, d.max_chords);
    EXPECT_EQ(o.chord_memory_limit_mb, d.chord_memory_limit_mb);
    EXPECT_EQ(o.quality, d.quality);
}

TEST(OcclusionOptions, DefaultsWithoutTheOption) {
    const test::LoadedRib l = test::load_rib("WorldBegin\nWorldEnd\n");
    ASSERT_TRUE(l.ok);
    expect_default(l.scene.options.occlusion);
    // Linear chords within a quarter of the radius, at most 16 a segment (session 10).
    EXPECT_EQ(l.scene.options.occlusion.curves, CurveOccluders::linear);
    EXPECT_EQ(l.scene.options.occlusion.chord_tolerance, 0.25f);
    EXPECT_EQ(l.scene.options.occlusion.max_chords, 16);
    EXPECT_EQ(l.scene.options.occlusion.chord_memory_limit_mb, 4096.0);
    EXPECT_EQ(l.scene.options.occlusion.bezier_rate, 16);
}

TEST(OcclusionOptions, EveryParameterLands) {
    const test::LoadedRib l = load_option(
        "\"string occlusioncurves\" \"linear\" \"int occlusionbezierrate\" 8 "
        "\"float occlusionchordtolerance\" 0.5 \"string occlusionquality\" \"high\" "
        "\"int occlusionmaxchords\" 40 \"float occlusionchordmemory\" 512");
    ASSERT_TRUE(l.ok);
    EXPECT_TRUE(l.messages.empty());
    const OcclusionBuildOptions& o = l.scene.options.occlusion;
    EXPECT_EQ(o.curves, CurveOccluders::linear);
    EXPECT_EQ(o.bezier_rate, 8);
    EXPECT_EQ(o.chord_tolerance, 0.5f);
    EXPECT_EQ(o.max_chords, 40);
    EXPECT_EQ(o.chord_memory_limit_mb, 512.0);
    EXPECT_EQ(o.quality, OcclusionBuildQuality::high);
    // Rate 0 (per segment) and the other names.
    const test::LoadedRib m = load_option(
        "\"int occlusionbezierrate\" 0 \"string occlusioncurves\" "
        "\"bezier\" \"string occlusionquality\" \"low\"");
    ASSERT_TRUE(m.ok);
    EXPECT_EQ(m.scene.options.occlusion.bezier_rate, 0);
    EXPECT_EQ(m.scene.options.occlusion.curves, CurveOccluders::bezier);
    EXPECT_EQ(m.scene.options.occlusion.quality, OcclusionBuildQuality::low);
    EXPECT_EQ(load_option("\"string occlusionquality\" \"medium\"").scene.options.occlusion.quality,
              OcclusionBuildQuality::medium);
}

TEST(OcclusionOptions, BadValuesAreLocatedErrorsThatKeepTheDefault) {
    struct Case {
        std::string params, message;
    };
    const std::vector<Case> cases = {
        {"\"string occlusioncurves\" \"spline\"",
         "t.rib:1:16: error: unknown occlusioncurves \"spline\" (expected bezier, linear) "
         "[Option]"},
        {"\"string occlusioncurves\" \"Bezier\"",
         "t.rib:1:16: error: unknown occlusioncurves \"Bezier\" (expected bezier, linear) "
         "[Option]"},
        {"\"float occlusioncurves\" 1",
         "t.rib:1:16: error: \"occlusioncurves\" must be one string: bezier, linear [Option]"},
        {"\"string occlusionquality\" \"best\"",
         "t.rib:1:16: error: unknown occlusionquality \"best\" (expected low, medium, high) "
         "[Option]"},
        {"\"int occlusionbezierrate\" 17",
         "t.rib:1:16: error: occlusionbezierrate 17 is outside 0..16 (0: per segment from "
         "occlusionchordtolerance) [Option]"},
        {"\"int occlusionbezierrate\" -1",
         "t.rib:1:16: error: occlusionbezierrate -1 is outside 0..16 (0: per segment from "
         "occlusionchordtolerance) [Option]"},
        {"\"float occlusionbezierrate\" 8",
         "t.rib:1:16: error: \"occlusionbezierrate\" must be one int [Option]"},
        {"\"int occlusionbezierrate\" [4 8]",
         "t.rib:1:16: error: \"occlusionbezierrate\" must be one int [Option]"},
        {"\"float occlusionchordtolerance\" 0",
         "t.rib:1:16: error: occlusionchordtolerance 0 must be a positive fraction of the fibre "
         "radius [Option]"},
        {"\"float occlusionchordtolerance\" -0.5",
         "t.rib:1:16: error: occlusionchordtolerance -0.5 must be a positive fraction of the "
         "fibre radius [Option]"},
        {"\"string occlusionchordtolerance\" \"fine\"",
         "t.rib:1:16: error: \"occlusionchordtolerance\" must be one number [Option]"},
        {"\"int occlusionmaxchords\" 0",
         "t.rib:1:16: error: occlusionmaxchords 0 is outside 1..64 [Option]"},
        {"\"int occlusionmaxchords\" 65",
         "t.rib:1:16: error: occlusionmaxchords 65 is outside 1..64 [Option]"},
        {"\"float occlusionmaxchords\" 8",
         "t.rib:1:16: error: \"occlusionmaxchords\" must be one int [Option]"},
        {"\"float occlusionchordmemory\" -1",
         "t.rib:1:16: error: occlusionchordmemory -1 must be a non-negative number of MB (0: no "
         "limit) [Option]"},
    };
    for (const Case& c : cases) {
        const test::LoadedRib l = load_option(c.params);
        EXPECT_FALSE(l.ok) << c.params;
        ASSERT_EQ(l.messages.size(), 1u) << c.params;
        EXPECT_EQ(l.messages[0], c.message);
        expect_default(l.scene.options.occlusion);
    }
    // The error names the parameter where it is, not the request: the second parameter here.
    const test::LoadedRib second =
        load_option("\"int occlusionbezierrate\" 4 \"float occlusionchordtolerance\" 0");
    ASSERT_EQ(second.messages.size(), 1u);
    EXPECT_EQ(second.messages[0].rfind("t.rib:1:44: error: occlusionchordtolerance 0", 0), 0u)
        << second.messages[0];
    EXPECT_EQ(second.scene.options.occlusion.bezier_rate, 4);  // the good one is kept
}

// Two bent strands as Bezier curves; built with the scene's options.
std::unique_ptr<OcclusionScene> build_with(const std::string& params, OcclusionBuildOptions* out) {
    const test::LoadedRib l =
        test::load_rib("Option \"tress\" " + params +
                       "\nWorldBegin\nCurves \"cubic\" [4 4] \"nonperiodic\" \"P\" "
                       "[0 0 0  1 2 0  2 -2 0  3 0 0   0 0 1  1 3 1  2 -3 1  3 0 1] "
                       "\"constantwidth\" [0.05]\nWorldEnd\n");
    EXPECT_TRUE(l.ok);
    for (const std::string& m : l.messages) ADD_FAILURE() << m;
    *out = l.scene.options.occlusion;
    OccluderSet set;
    for (const auto& p : l.scene.primitives) p->add_occluders(set);
    std::string error;
    auto scene = OcclusionScene::build(set, &error, l.scene.options.occlusion);
    EXPECT_TRUE(scene) << error;
    return scene;
}

TEST(OcclusionOptions, TheBuiltSceneFollowsTheOptions) {
    OcclusionBuildOptions o;
    const auto bezier =
        build_with("\"string occlusioncurves\" \"bezier\" \"int occlusionbezierrate\" 8", &o);
    ASSERT_TRUE(bezier);
    EXPECT_EQ(bezier->options().bezier_rate, 8);
    EXPECT_EQ(bezier->options().curves, CurveOccluders::bezier);
    EXPECT_EQ(bezier->curve_primitive_count(), 2u);  // one Bezier segment per strand
    const auto linear = build_with(
        "\"string occlusioncurves\" \"linear\" \"float occlusionchordtolerance\" 0.25", &o);
    ASSERT_TRUE(linear);
    EXPECT_EQ(linear->options().curves, CurveOccluders::linear);
    EXPECT_EQ(linear->options().chord_tolerance, 0.25f);
    // Strongly bent segments need several chords each at a quarter of the radius.
    EXPECT_GT(linear->curve_primitive_count(), 4u);
    const auto coarse = build_with(
        "\"string occlusioncurves\" \"linear\" \"float occlusionchordtolerance\" 100", &o);
    ASSERT_TRUE(coarse);
    EXPECT_LT(coarse->curve_primitive_count(), linear->curve_primitive_count());
    // The cap: one chord a segment, however bent.
    const auto capped = build_with("\"int occlusionmaxchords\" 1", &o);
    ASSERT_TRUE(capped);
    EXPECT_EQ(capped->options().max_chords, 1);
    EXPECT_EQ(capped->curve_primitive_count(), 2u);
}

int64_t stat(const std::string& name) {
    const auto s = stats::snapshot();
    const auto it = s.find(name);
    return it == s.end() ? 0 : it->second.value;
}

// What `tress render` builds: the render passes the scene's options to the occlusion scene, so
// linear chords (the default) appear in its statistics unless the RIB asks for Bezier curves.
TEST(OcclusionOptions, TheRenderBuildsWithTheSceneOptions) {
    auto chords_made = [](const std::string& option) {
        const test::LoadedRib l = test::load_rib(
            option +
            "Format 16 16 1\nProjection \"perspective\" \"fov\" 40\n"
            "Translate 0 0 6\nWorldBegin\n"
            "AttributeBegin\nTranslate 0 0 -2\nLight \"PxrRectLight\" \"key\"\n"
            "AttributeEnd\n"
            "Bxdf \"hair\" \"h\"\n"
            "Curves \"cubic\" [4] \"nonperiodic\" \"P\" [-1 0 0 -0.3 1 0 0.3 -1 0 1 0 0] "
            "\"constantwidth\" [0.05]\nWorldEnd\n");
        EXPECT_TRUE(l.ok);
        for (const std::string& m : l.messages) ADD_FAILURE() << m;
        const int64_t before = stat("occlusion/linear curve chords");
        RenderSettings rs;
        rs.threads = 1;
        render(l.scene, rs);
        return stat("occlusion/linear curve chords") - before;
    };
    EXPECT_GT(chords_made(""), 0);
    EXPECT_EQ(chords_made("Option \"tress\" \"string occlusioncurves\" \"bezier\"\n"), 0);
}

}  // namespace
}  // namespace tress
