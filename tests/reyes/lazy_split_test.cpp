// Pieces culled unsplit in the buckets (reyes/split.h PieceNode, reyes/render.cpp): the image, and
// which grids are diced, are exactly those of the pipeline that splits every piece down to leaves
// before the buckets (RenderSettings::defer_piece_buckets = 0), for any deferral threshold, thread
// count, bucket size and crop window; a culled piece's children never poke out of its bound; and
// the statistics say what was culled unsplit.
#include "support/render_helpers.h"

#include "reyes/split.h"
#include "reyes/util/stats.h"

#include <fmt/format.h>

#include <cmath>

namespace tress::test {
namespace {

int64_t stat(const std::map<std::string, stats::Value>& st, const char* name) {
    const auto it = st.find(name);
    return it == st.end() ? 0 : it->second.value;
}

// Cubic strands (three Bezier segments each) behind an opaque card that hides most of them: some
// poke out above it or beside it, every fifth crosses the card's plane (part in front), and half
// are semi-transparent. `bucket` is written "[8 8]" so tests can change it.
std::string hidden_strands_rib(int res, int n, int gridsize) {
    std::string rib = fmt::format(
        "Format {0} {0} 1\nProjection \"perspective\" \"fov\" 40\nPixelSamples 2 2\n"
        "Option \"limits\" \"bucketsize\" [8 8]\nOption \"limits\" \"gridsize\" [{1}]\n"
        "Translate 0 0 4\nWorldBegin\nSurface \"constant\"\n"
        "AttributeBegin\nColor [0.8 0.1 0.1]\n"
        "Polygon \"P\" [-0.7 -1.5 -0.3 0.7 -1.5 -0.3 0.7 0.35 -0.3 -0.7 0.35 -0.3]\n"
        "AttributeEnd\n",
        res, gridsize);
    for (int half = 0; half < 2; ++half) {
        rib += half ? "AttributeBegin\nOpacity [0.5 0.5 0.5]\nColor [0.2 0.4 0.9]\n"
                    : "AttributeBegin\nColor [0.9 0.8 0.3]\n";
        rib += "Curves \"cubic\" [";
        for (int i = half; i < n; i += 2) rib += "10 ";
        rib += "] \"nonperiodic\" \"P\" [";
        for (int i = half; i < n; i += 2) {
            const float x = -1.0f + 2.0f * (i + 0.5f) / n;
            const float top = 0.1f + 0.8f * std::fmod(i * 0.618f, 1.0f);
            const bool crosses = i % 5 == 0;
            for (int k = 0; k < 10; ++k) {
                const float t = k / 9.0f;
                const float z = crosses ? 0.3f - 0.9f * t : 0.1f + 0.3f * t;
                rib += fmt::format("{} {} {} ", x + 0.05f * std::sin(7.0f * t + i),
                                   -0.9f + (top + 0.9f) * t, z);
            }
        }
        rib += "] \"constantwidth\" 0.015\nAttributeEnd\n";
    }
    return rib + "WorldEnd\n";
}

struct Rendered {
    Image image;
    std::map<std::string, stats::Value> st;
};

Rendered run(const std::string& rib, int defer, int threads, SceneOverrides overrides = {}) {
    RenderSettings settings;
    settings.threads = threads;
    settings.defer_piece_buckets = defer;
    stats::reset();
    Rendered r;
    r.image = render_rib_with(rib, settings, overrides);
    r.st = stats::snapshot();
    return r;
}

TEST(LazySplit, SameImageAndGridsAsSplittingEverything) {
    const std::string rib = hidden_strands_rib(96, 60, 256);
    const Rendered eager = run(rib, 0, 1);
    EXPECT_GT(channel_sum(eager.image, 3), 500.0);  // the card and the strands were rendered
    EXPECT_EQ(stat(eager.st, "geometry/pieces waiting unsplit in the bucket lists"), 0);
    for (const int defer : {1, 4, RenderSettings::k_default_defer_piece_buckets, 1 << 20}) {
        for (const int threads : {1, 2}) {
            const Rendered lazy = run(rib, defer, threads);
            SCOPED_TRACE(fmt::format("defer {} threads {}", defer, threads));
            EXPECT_TRUE(identical(eager.image, lazy.image));
            // A leaf is diced when some bucket finds it visible, in both pipelines alike.
            EXPECT_EQ(stat(lazy.st, "grids/diced"), stat(eager.st, "grids/diced"));
            EXPECT_EQ(stat(lazy.st, "grids/vertices"), stat(eager.st, "grids/vertices"));
            EXPECT_EQ(stat(lazy.st, "geometry/children outside their piece's bound"), 0);
            const int64_t waiting =
                stat(lazy.st, "geometry/pieces waiting unsplit in the bucket lists");
            const int64_t opened = stat(lazy.st, "geometry/pieces opened in the buckets");
            if (defer >= RenderSettings::k_default_defer_piece_buckets) {
                EXPECT_GT(waiting, 0);
            }
            EXPECT_EQ(stat(lazy.st, "geometry/pieces never opened (hidden in every bucket)"),
                      waiting - opened);
        }
    }
}

TEST(LazySplit, HiddenStrandsAreCulledWithoutTheirLeaves) {
    const std::string rib = hidden_strands_rib(96, 60, 256);
    const Rendered eager = run(rib, 0, 2);
    const Rendered lazy = run(rib, RenderSettings::k_default_defer_piece_buckets, 2);
    ASSERT_TRUE(identical(eager.image, lazy.image));
    EXPECT_GT(stat(lazy.st, "geometry/pieces culled unsplit (bucket visits)"), 0);
    EXPECT_GT(stat(lazy.st, "geometry/pieces never opened (hidden in every bucket)"), 0);
    // Hidden pieces are never split: fewer leaves made and fewer splits, fewer leaf visits culled.
    EXPECT_LT(stat(lazy.st, "geometry/diceable pieces"),
              stat(eager.st, "geometry/diceable pieces"));
    EXPECT_LT(stat(lazy.st, "geometry/splits"), stat(eager.st, "geometry/splits"));
    EXPECT_LT(stat(lazy.st, "grids/culled by occlusion (bucket visits)"),
              stat(eager.st, "grids/culled by occlusion (bucket visits)"));
    EXPECT_LT(stat(lazy.st, "grids/never diced (hidden in every bucket)"),
              stat(eager.st, "grids/never diced (hidden in every bucket)"));
}

TEST(LazySplit, ThreadsBucketSizeAndCropDoNotChangeTheImage) {
    std::string rib = hidden_strands_rib(64, 40, 256);
    const int defer = RenderSettings::k_default_defer_piece_buckets;
    const Rendered one = run(rib, defer, 1);
    const Rendered two = run(rib, defer, 2);
    EXPECT_TRUE(identical(one.image, two.image));
    SceneOverrides o;
    o.crop_set = true;
    o.crop[0] = 0.25f, o.crop[1] = 0.625f, o.crop[2] = 0.125f, o.crop[3] = 0.75f;
    const Rendered crop = run(rib, defer, 2, o);
    ASSERT_EQ(crop.image.width, 24);
    ASSERT_EQ(crop.image.height, 40);
    for (int y = 0; y < crop.image.height; ++y)
        for (int x = 0; x < crop.image.width; ++x)
            for (int c = 0; c < 4; ++c)
                ASSERT_EQ(crop.image.at(x, y, c), one.image.at(x + 16, y + 8, c)) << x << "," << y;
    rib.replace(rib.find("[8 8]"), 5, "[13 5]");
    EXPECT_TRUE(identical(one.image, run(rib, defer, 2).image));
    EXPECT_TRUE(identical(one.image, run(rib, 0, 1).image));
}

TEST(LazySplit, ATipPokingOutFromBehindTheCardIsDrawn) {
    // One strand hidden by the card but for its tip (a small grid size splits its segments into
    // pieces): the buckets that see only the card in front of it cull its pieces whole; the
    // buckets over the tip open them and draw it.
    const std::string card =
        fmt::format("Format 64 64 1\nProjection \"perspective\" \"fov\" 40\nPixelSamples 2 2\n"
                    "Option \"limits\" \"bucketsize\" [8 8]\nOption \"limits\" \"gridsize\" [4]\n"
                    "Translate 0 0 4\nWorldBegin\n"
                    "Surface \"constant\"\n"
                    "Polygon \"P\" [-1 -1.5 -0.3 1 -1.5 -0.3 1 0.3 -0.3 -1 0.3 -0.3]\n");
    const std::string strand =
        "Curves \"cubic\" [10] \"nonperiodic\" \"P\" [0 -1 0  0.05 -0.8 0  -0.05 -0.6 0  "
        "0 -0.4 0  0.05 -0.2 0  -0.05 0 0  0 0.2 0  0.05 0.5 0  -0.05 0.8 0  0 1.2 0] "
        "\"constantwidth\" 0.03\n";
    const int defer = RenderSettings::k_default_defer_piece_buckets;
    const Rendered with_card = run(card + strand + "WorldEnd\n", defer, 2);
    const Rendered eager = run(card + strand + "WorldEnd\n", 0, 2);
    EXPECT_TRUE(identical(eager.image, with_card.image));
    EXPECT_GT(stat(with_card.st, "geometry/pieces culled unsplit (bucket visits)"), 0);
    EXPECT_GT(stat(with_card.st, "geometry/pieces opened in the buckets"), 0);
    // The card covers the image up to y = 0.3 (raster row ~25 of 64, from the top; the filter
    // reaches a pixel further): the tip's coverage above it is the strand's own, as without it.
    const Rendered alone = run(
        fmt::format("Format 64 64 1\nProjection \"perspective\" \"fov\" 40\nPixelSamples 2 2\n"
                    "Option \"limits\" \"bucketsize\" [8 8]\nOption \"limits\" \"gridsize\" [4]\n"
                    "Translate 0 0 4\nWorldBegin\n"
                    "Surface \"constant\"\n") +
            strand + "WorldEnd\n",
        defer, 2);
    double tip = 0.0, tip_alone = 0.0;
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < 64; ++x) {
            tip += with_card.image.at(x, y, 3);
            tip_alone += alone.image.at(x, y, 3);
        }
    EXPECT_GT(tip_alone, 1.0);
    EXPECT_EQ(tip, tip_alone);
}

TEST(LazySplit, SplitSegmentsNestInsideTheirPieces) {
    // A tiny grid size splits every segment many times along t (de Casteljau sub-controls):
    // their bounds still lie inside their pieces' padded bounds, and the image is the same.
    const std::string rib = hidden_strands_rib(96, 30, 2);
    const Rendered eager = run(rib, 0, 2);
    const Rendered lazy = run(rib, RenderSettings::k_default_defer_piece_buckets, 2);
    EXPECT_GT(stat(eager.st, "geometry/diceable pieces"), 30 * 3 * 8);
    EXPECT_TRUE(identical(eager.image, lazy.image));
    EXPECT_EQ(stat(lazy.st, "geometry/children outside their piece's bound"), 0);
    EXPECT_GT(stat(lazy.st, "geometry/pieces culled unsplit (bucket visits)"), 0);
}

TEST(LazySplit, PieceBoundsArePaddedOutwardAndNearer) {
    const Bounds2f r(Vec2f(10.0f, -20.0f), Vec2f(1900.0f, 1079.5f));
    const Bounds2f p = piece_cull_raster(r);
    EXPECT_LT(p.min.x, r.min.x);
    EXPECT_LT(p.min.y, r.min.y);
    EXPECT_GT(p.max.x, r.max.x);
    EXPECT_GT(p.max.y, r.max.y);
    // More than a few rounding steps of the largest coordinate, less than a pixel.
    EXPECT_GT(p.max.x - r.max.x, 16.0f * 1900.0f * 0x1p-24f);
    EXPECT_LT(p.max.x - r.max.x, 0.1f);
    for (const float z : {0.0f, 1e-3f, 1.0f, 6.0f, 1e4f}) {
        EXPECT_LT(piece_cull_depth(z), z);
        EXPECT_LT(piece_cull_depth(z), std::nextafter(z, -1.0f) - 8.0f * z * 0x1p-24f);
    }
}

TEST(LazySplit, OnlyPiecesKnownToNestWaitUnsplit) {
    // Quadrics and polygons are split to leaves before the buckets (their pieces' bounds are not
    // known to nest in their parents'): nothing of theirs waits in the bucket lists.
    std::string rib = ortho_header(64, 2) + "Option \"limits\" \"bucketsize\" [16 16]\nWorldBegin\n"
                      "Surface \"constant\"\nAttributeBegin\nTranslate 0 0 2\n"
                      "Polygon \"P\" [-2 -2 0 2 -2 0 2 2 0 -2 2 0]\nAttributeEnd\n";
    for (int i = 0; i < 20; ++i)
        rib += fmt::format("AttributeBegin\nTranslate {} {} 6\nSphere 0.3 -0.3 0.3 360\n"
                           "AttributeEnd\n", -0.9 + 0.09 * i, 0.5 - 0.05 * i);
    rib += "WorldEnd\n";
    const Rendered lazy = run(rib, 1 << 20, 2);
    EXPECT_EQ(stat(lazy.st, "geometry/pieces waiting unsplit in the bucket lists"), 0);
    EXPECT_TRUE(identical(lazy.image, run(rib, 0, 2).image));
}

}  // namespace
}  // namespace tress::test
