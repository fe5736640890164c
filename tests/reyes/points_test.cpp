// The RIB Points primitive (reyes/points.h): camera-facing discs whose polar grids cover exactly
// their projected area, sub-pixel points by stochastic coverage, per-point colours, the width
// parameters, located errors, the shadow fan and thread-count independence.
#include "support/render_helpers.h"
#include "surface_test_helpers.h"

#include "reyes/points.h"
#include "reyes/util/math.h"
#include "shading/occlusion.h"

#include <fmt/format.h>

#include <cmath>
#include <functional>

namespace tress::test {
namespace {

// ortho_header(200, n): 200 x 200 pixels over [-1,1]^2, 100 pixels per unit.
constexpr double k_pixels_per_unit = 100.0;

double disc_pixels(double width) { return k_pi * sqr(0.5 * width * k_pixels_per_unit); }

std::string points_scene(int samples, const std::string& points) {
    return ortho_header(200, samples) + "WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n" +
           points + "\nWorldEnd\n";
}

TEST(Points, ConstantPointCoversItsDiscArea) {
    // Width 1.2 units = 120 pixels, off the pixel grid: split into sectors and rings.
    const Image img =
        render_rib(points_scene(4, "Points \"P\" [0.031 -0.017 0] \"constantwidth\" 1.2"));
    const double expected = disc_pixels(1.2);
    EXPECT_NEAR(channel_sum(img, 3), expected, 0.005 * expected);
}

TEST(Points, PerspectivePointFacesTheEye) {
    // Off axis under perspective the disc is perpendicular to the ray from the eye; on axis at
    // depth 5 with fov 90 a unit of width at depth 5 is 200 / (2 * 5) = 20 pixels.
    const std::string rib = "Format 200 200 1\nProjection \"perspective\" \"fov\" 90\n"
                            "PixelSamples 4 4\nPixelFilter \"box\" 1 1\nWorldBegin\n"
                            "Surface \"constant\"\n"
                            "Points \"P\" [0.013 0.021 5] \"constantwidth\" 2\nWorldEnd\n";
    // Nearly on axis the disc is nearly parallel to the image plane: a circle of f r / z = 20
    // pixels (f = 100 pixels at fov 90), up to the tilt's second-order change.
    const double expected = k_pi * sqr(20.0);
    EXPECT_NEAR(channel_sum(render_rib(rib), 3), expected, 0.01 * expected);

    const LoadedRib l = load_rib(rib);
    ASSERT_TRUE(l.ok);
    ASSERT_EQ(l.scene.primitives.size(), 1u);
    const auto* p = dynamic_cast<const PointsPrimitive*>(l.scene.primitives[0].get());
    ASSERT_NE(p, nullptr);
    Grid g;
    p->dice(DiceContext{}, Vec2i(16, 3), g);
    const Vec3f centre(0.013f, 0.021f, 5.0f), n = -glm::normalize(centre);
    const float rim = 1.0f * points_rim_scale(k_two_pi / 16.0f);
    for (int k = 0; k < g.vertex_count(); ++k) {
        EXPECT_NEAR(glm::dot(g.N[k], n), 1.0f, 1e-6f);
        EXPECT_NEAR(glm::dot(g.P[k] - centre, n), 0.0f, 1e-5f);
        EXPECT_NEAR(glm::length(g.P[k] - centre), rim * (1.0f - g.v[k]), 1e-5f);
    }
}

TEST(Points, DicedPiecesTileTheDiscExactly) {
    // A point far larger than one grid: every piece dices inside its bound and the pieces'
    // micropolygons add up to pi r^2 (the area-preserving rim), whatever the split.
    CameraDesc cd;
    cd.xres = cd.yres = 200;
    cd.screen_window = Bounds2f(Vec2f(-1.0f), Vec2f(1.0f));
    const Camera camera(cd);
    DiceContext ctx;
    ctx.camera = &camera;
    ctx.max_grid_size = 64;
    PointsDesc d;
    d.P = {Vec3f(0.1f, 0.2f, 3.0f)};
    d.width = {1.5f};
    d.perspective = false;
    const auto root = make_points(std::make_shared<Attributes>(), 7, d, nullptr);
    ASSERT_NE(root, nullptr);
    double area = 0.0;
    int grids = 0, outside = 0;
    std::function<void(const Primitive&)> visit = [&](const Primitive& p) {
        if (const auto rate = p.dice_rate(ctx)) {
            EXPECT_LE(rate->x * rate->y, ctx.max_grid_size);
            Grid g;
            p.dice(ctx, *rate, g);
            area += grid_area(g);
            ++grids;
            const Bounds3f b = p.bound();
            for (const Vec3f& q : g.P)
                outside += !(q.x >= b.min.x && q.x <= b.max.x && q.y >= b.min.y &&
                             q.y <= b.max.y && q.z >= b.min.z && q.z <= b.max.z);
            return;
        }
        std::vector<std::unique_ptr<Primitive>> kids;
        p.split(ctx, kids);
        ASSERT_EQ(kids.size(), 2u);
        for (const auto& k : kids) visit(*k);
    };
    visit(*root);
    EXPECT_GT(grids, 20);  // 75 pixels of radius at rate 1 is ~470 x 75 micropolygons
    EXPECT_EQ(outside, 0);
    EXPECT_NEAR(area, k_pi * 0.75 * 0.75, 1e-5 * k_pi * 0.75 * 0.75);
}

TEST(Points, SubpixelPointsConvergeToTheirTrueCoverage) {
    // 400 points of width 0.002 units = 0.2 pixels: 400 pi 0.1^2 = 12.57 pixels of coverage.
    std::string P;
    for (int j = 0; j < 20; ++j)
        for (int i = 0; i < 20; ++i)
            P += fmt::format("{} {} 0 ", -0.9 + 0.0913 * i + 0.0037 * j, -0.9 + 0.0917 * j);
    const double expected = 400.0 * disc_pixels(0.002);
    double previous_error = 1e9;
    for (int samples : {1, 4, 16}) {
        double error = 0.0;
        constexpr int seeds = 4;
        for (int seed = 0; seed < seeds; ++seed) {
            SceneOverrides o;
            o.seed_set = true;
            o.seed = seed;
            const std::string rib =
                points_scene(samples, "Points \"P\" [" + P + "] \"constantwidth\" 0.002");
            error += sqr(channel_sum(render_rib(rib, 1, o), 3) - expected);
        }
        error = std::sqrt(error / seeds) / expected;
        EXPECT_LT(error, previous_error) << samples << "x" << samples << " samples";
        previous_error = error;
    }
    EXPECT_LT(previous_error, 0.02);
}

TEST(Points, VertexColourLandsOnItsPoint) {
    for (const char* cls : {"vertex", "varying"}) {
        const Image img = render_rib(points_scene(
            2, fmt::format("Points \"P\" [-0.5 0.25 0  0.5 -0.25 0] \"{} color Cs\" [1 0 0  0 0 1] "
                           "\"constantwidth\" 0.3",
                           cls)));
        // Point 0 is at raster (50, 75), point 1 at (150, 125). The pipeline's colour arithmetic
        // (as for a Disk) is within 1e-4 of the value; alpha is exact.
        EXPECT_NEAR(img.at(50, 75, 0), 1.0f, 1e-3f) << cls;
        EXPECT_EQ(img.at(50, 75, 2), 0.0f) << cls;
        EXPECT_EQ(img.at(50, 75, 3), 1.0f) << cls;
        EXPECT_EQ(img.at(150, 125, 0), 0.0f) << cls;
        EXPECT_NEAR(img.at(150, 125, 2), 1.0f, 1e-3f) << cls;
        EXPECT_EQ(img.at(150, 125, 3), 1.0f) << cls;
        EXPECT_EQ(img.at(100, 100, 3), 0.0f) << cls;
    }
    // Constant and uniform colours (one value) and Os (alpha = coverage x opacity).
    const Image img = render_rib(points_scene(
        2, "Points \"P\" [0 0 0] \"uniform color Cs\" [0 1 0] \"constant color Os\" [0.5 0.5 "
           "0.5] \"constantwidth\" 0.3"));
    EXPECT_NEAR(img.at(100, 100, 1), 0.5f, 1e-3f);
    EXPECT_NEAR(img.at(100, 100, 3), 0.5f, 1e-3f);
    EXPECT_EQ(img.at(100, 100, 0), 0.0f);
}

TEST(Points, WidthConstantWidthAndTheDefault) {
    auto coverage = [](const std::string& points) {
        return channel_sum(render_rib(points_scene(4, points)), 3);
    };
    const std::string two = "Points \"P\" [-0.5 0 0  0.5 0 0] ";
    const double per_point = disc_pixels(0.2) + disc_pixels(0.4);
    EXPECT_NEAR(coverage(two + "\"width\" [0.2 0.4]"), per_point, 0.005 * per_point);
    EXPECT_NEAR(coverage(two + "\"varying float width\" [0.2 0.4]"), per_point, 0.005 * per_point);
    // A per-point width wins over constantwidth, in either order.
    EXPECT_NEAR(coverage(two + "\"constantwidth\" 0.6 \"width\" [0.2 0.4]"), per_point,
                0.005 * per_point);
    EXPECT_NEAR(coverage(two + "\"width\" [0.2 0.4] \"constantwidth\" 0.6"), per_point,
                0.005 * per_point);
    const double one = disc_pixels(0.2);
    EXPECT_NEAR(coverage("Points \"P\" [0 0 0] \"width\" [0.2] \"constantwidth\" 0.6"), one,
                0.005 * one);
    const double constant = 2.0 * disc_pixels(0.3);
    EXPECT_NEAR(coverage(two + "\"constantwidth\" 0.3"), constant, 0.005 * constant);
    // The default width is 1 object unit; Scale shrinks it with the point.
    const double unit = disc_pixels(1.0);
    EXPECT_NEAR(coverage("Points \"P\" [0 0 0]"), unit, 0.005 * unit);
    const double scaled = disc_pixels(0.5);
    EXPECT_NEAR(coverage("Scale 0.5 0.5 0.5\nPoints \"P\" [0 0 0]"), scaled, 0.005 * scaled);
}

TEST(Points, BadCountIsALocatedErrorAndEmptyPointsRenderNothing) {
    const LoadedRib bad = load_rib("WorldBegin\nPoints \"P\" [0 0 0 1 1 1] \"width\" [1 2 3]\n"
                                   "WorldEnd\n");
    EXPECT_FALSE(bad.ok);
    ASSERT_EQ(bad.messages.size(), 1u);
    // Located at the parameter's name; "width" is declared varying by the standard.
    EXPECT_EQ(bad.messages[0], "t.rib:2:26: error: parameter \"width\" (varying float) has 3 "
                               "values, expected 2 (2 varying elements of 1) [Points]");
    EXPECT_TRUE(bad.scene.primitives.empty());

    const LoadedRib empty = load_rib("WorldBegin\nPoints \"P\" []\nWorldEnd\n");
    EXPECT_TRUE(empty.ok) << (empty.messages.empty() ? "" : empty.messages[0]);
    EXPECT_TRUE(empty.scene.primitives.empty());
    EXPECT_EQ(channel_sum(render_rib(points_scene(2, "Points \"P\" []")), 3), 0.0);
    // Points is no longer on the list of ignored requests.
    const LoadedRib one = load_rib("WorldBegin\nPoints \"P\" [0 0 5]\nWorldEnd\n");
    EXPECT_TRUE(one.ok);
    EXPECT_TRUE(one.messages.empty()) << one.messages[0];
    EXPECT_EQ(one.scene.primitives.size(), 1u);
}

TEST(Points, ShadowFanHasTheDiscAreaPerOpacity) {
    PointsDesc d;
    d.P = {Vec3f(0.0f, 0.0f, 4.0f), Vec3f(1.0f, 0.0f, 4.0f), Vec3f(0.0f, 1.0f, 4.0f)};
    d.width = {0.2f, 0.4f, 0.6f};
    d.primvars.push_back({"Os", Interp::vertex, 3, {1, 1, 1, 0.5f, 0.5f, 0.5f, 1, 1, 1}});
    const auto p = make_points(std::make_shared<Attributes>(), 3, d, nullptr);
    ASSERT_NE(p, nullptr);
    OccluderSet set;
    p->add_occluders(set);
    ASSERT_EQ(set.meshes.size(), 2u);  // opaque points 0 and 2, half-opaque point 1
    auto area = [](const OccluderSet::Mesh& m) {
        double a = 0.0;
        for (size_t t = 0; t < m.indices.size(); t += 3) {
            const Vec3d a0(m.positions[m.indices[t]]), a1(m.positions[m.indices[t + 1]]);
            const Vec3d a2(m.positions[m.indices[t + 2]]);
            a += 0.5 * glm::length(glm::cross(a1 - a0, a2 - a0));
        }
        return a;
    };
    EXPECT_EQ(set.meshes[0].opacity, Color3f(1.0f));
    EXPECT_NEAR(area(set.meshes[0]), k_pi * (0.01 + 0.09), 1e-5);
    EXPECT_EQ(set.meshes[1].opacity, Color3f(0.5f));
    EXPECT_NEAR(area(set.meshes[1]), k_pi * 0.04, 1e-5);
    auto shadowless = std::make_shared<Attributes>();
    shadowless->casts_shadows = false;
    OccluderSet none;
    make_points(shadowless, 3, d, nullptr)->add_occluders(none);
    EXPECT_TRUE(none.meshes.empty());
}

TEST(Points, OneAndTwoThreadsAreIdentical) {
    // Points of every size: sub-pixel, a few pixels and one that splits into many grids.
    std::string P, widths;
    for (int i = 0; i < 300; ++i) {
        P += fmt::format("{} {} {} ", std::sin(i * 1.7) * 0.9, std::cos(i * 2.3) * 0.9, 0.01 * i);
        widths += fmt::format("{} ", i == 0 ? 0.9 : 0.002 + 0.0004 * (i % 50));
    }
    const std::string rib = ortho_header(200, 3) +
                            "Option \"limits\" \"bucketsize\" [16 16]\nWorldBegin\n"
                            "Surface \"constant\"\nTranslate 0 0 5\nPoints \"P\" [" + P +
                            "] \"width\" [" + widths + "] \"vertex float u_id\" [" + widths +
                            "]\nWorldEnd\n";
    EXPECT_TRUE(identical(render_rib(rib, 1), render_rib(rib, 2)));
}

}  // namespace
}  // namespace tress::test
