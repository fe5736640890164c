// Coverage against analytic answers: the hider and dicing together must cover exactly the
// projected area of a shape (measured as the sum of alpha over the image, in pixels).
#include "support/render_helpers.h"

#include "reyes/util/math.h"
#include "reyes/util/stats.h"

#include <cmath>

namespace tress::test {
namespace {

// 200 x 200 pixels over [-1,1]^2: 100 pixels per unit.
constexpr double k_pixels_per_unit = 100.0;

TEST(Coverage, DiskCoversItsArea) {
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\nTranslate 0.03 -0.02 5\n"
                            "Disk 0 0.6 360\nWorldEnd\n";
    const Image img = render_rib(rib);
    const double expected = k_pi * 0.36 * sqr(k_pixels_per_unit);
    EXPECT_NEAR(channel_sum(img, 3), expected, 0.005 * expected);
}

TEST(Coverage, SphereCoversItsProjectedDisk) {
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\nTranslate -0.05 0.04 5\n"
                            "Sphere 0.7 -0.7 0.7 360\nWorldEnd\n";
    const Image img = render_rib(rib);
    const double expected = k_pi * 0.49 * sqr(k_pixels_per_unit);
    EXPECT_NEAR(channel_sum(img, 3), expected, 0.005 * expected);
}

TEST(Coverage, StraightCurveCoversWidthTimesLength) {
    // A linear curve of length 1.2 and width 0.08, tilted in the image plane.
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\nRotate 23 0 0 1\n"
                            "Curves \"linear\" [2] \"nonperiodic\" \"P\" [-0.6 0 0 0.6 0 0] "
                            "\"constantwidth\" 0.08\nWorldEnd\n";
    const Image img = render_rib(rib);
    const double expected = 1.2 * 0.08 * sqr(k_pixels_per_unit);
    EXPECT_NEAR(channel_sum(img, 3), expected, 0.005 * expected);
}

TEST(Coverage, CubicCurveCoversWidthTimesLength) {
    // A straight cubic Bezier (collinear CVs) must cover the same as the line.
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\nRotate -31 0 0 1\n"
                            "Curves \"cubic\" [4] \"nonperiodic\" \"P\" [-0.6 0 0 -0.2 0 0 0.2 0 0 0.6 0 0] "
                            "\"width\" [0.08 0.08]\nWorldEnd\n";
    const Image img = render_rib(rib);
    const double expected = 1.2 * 0.08 * sqr(k_pixels_per_unit);
    EXPECT_NEAR(channel_sum(img, 3), expected, 0.005 * expected);
}

TEST(Coverage, SubpixelCurveConvergesToItsTrueCoverage) {
    // Width 0.001 units = 0.1 pixel, length 1.5 units = 150 pixels: 15 pixels of coverage.
    const double expected = 1.5 * 0.001 * sqr(k_pixels_per_unit);
    double previous_error = 1e9;
    for (int samples : {1, 4, 16}) {
        double error = 0.0;
        constexpr int seeds = 4;
        for (int seed = 0; seed < seeds; ++seed) {
            SceneOverrides o;
            o.seed_set = true;
            o.seed = seed;
            const std::string rib = ortho_header(200, samples) +
                                    "WorldBegin\nSurface \"constant\"\nTranslate 0.0123 0.0071 5\n"
                                    "Rotate 37 0 0 1\nCurves \"linear\" [2] \"nonperiodic\" \"P\" "
                                    "[-0.75 0 0 0.75 0 0] \"constantwidth\" 0.001\nWorldEnd\n";
            error += sqr(channel_sum(render_rib(rib, 1, o), 3) - expected);
        }
        error = std::sqrt(error / seeds) / expected;
        EXPECT_LT(error, previous_error) << samples << "x" << samples << " samples";
        previous_error = error;
    }
    EXPECT_LT(previous_error, 0.01);
}

TEST(Coverage, OpaqueOccludesTransparentCompositesFrontToBack) {
    // A 50% opaque red square in front of an opaque blue one: 0.5 red + 0.5 blue.
    const std::string rib = ortho_header(20, 2) +
                            "WorldBegin\nSurface \"constant\"\n"
                            "AttributeBegin\nColor [0 0 1]\nTranslate 0 0 6\n"
                            "Polygon \"P\" [-2 -2 0 2 -2 0 2 2 0 -2 2 0]\nAttributeEnd\n"
                            "AttributeBegin\nColor [1 0 0]\nOpacity [0.5 0.5 0.5]\nTranslate 0 0 5\n"
                            "Polygon \"P\" [-2 -2 0 2 -2 0 2 2 0 -2 2 0]\nAttributeEnd\nWorldEnd\n";
    const Image img = render_rib(rib);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            EXPECT_NEAR(img.at(x, y, 0), 0.5f, 1e-5f);
            EXPECT_NEAR(img.at(x, y, 1), 0.0f, 1e-5f);
            EXPECT_NEAR(img.at(x, y, 2), 0.5f, 1e-5f);
            EXPECT_NEAR(img.at(x, y, 3), 1.0f, 1e-5f);
        }
}

TEST(Coverage, MicropolygonsBehindOpaqueSamplesAreSkippedExactly) {
    // An opaque red rectangle over x < 0.3 in front of a blue plane over everything, in one
    // bucket: the plane's grids straddling the rectangle's edge are sampled, but their
    // micropolygons under the rectangle are skipped by the hider's depth test. The image must
    // still be red left of the edge and blue right of it (to the film's float rounding).
    const std::string rib = ortho_header(32, 3) +
                            "Option \"limits\" \"bucketsize\" [32 32]\nWorldBegin\n"
                            "Surface \"constant\"\nAttributeBegin\nColor [0 0 1]\nTranslate 0 0 6\n"
                            "Polygon \"P\" [-2 -2 0 2 -2 0 2 2 0 -2 2 0]\nAttributeEnd\n"
                            "AttributeBegin\nColor [1 0 0]\nTranslate 0 0 5\n"
                            "Polygon \"P\" [-2 -2 0 0.3 -2 0 0.3 2 0 -2 2 0]\nAttributeEnd\n"
                            "WorldEnd\n";
    stats::reset();
    const Image img = render_rib(rib);
    EXPECT_GT(stats::snapshot().at("hider/micropolygons behind every sample under them").value, 0);
    // The edge x = 0.3 is raster x = 20.8.
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            ASSERT_NEAR(img.at(x, y, 3), 1.0f, 1e-5f) << x << "," << y;
            if (x == 20) continue;
            ASSERT_NEAR(img.at(x, y, 0), x < 20 ? 1.0f : 0.0f, 1e-5f) << x << "," << y;
            ASSERT_NEAR(img.at(x, y, 2), x < 20 ? 0.0f : 1.0f, 1e-5f) << x << "," << y;
        }
    EXPECT_NEAR(channel_sum(img, 0), 20.8 * 32, 0.01 * 20.8 * 32);
}

}  // namespace
}  // namespace tress::test
