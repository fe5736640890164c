// Light selection: probabilities follow importance (power, distance, orientation), sum to one,
// are exactly zero for lights that cannot reach the point (which are then never chosen), a
// single light needs no table, and per-grid culling keeps only lights that can reach a bound.
#include "lights/light_list.h"
#include "lights_test_common.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

std::unique_ptr<Light> rect_at(float z, float intensity, bool facing_down) {
    AreaLightDesc d;
    d.intensity = intensity;
    d.render_from_light = test::light_frame({0.0f, 0.0f, z}, {0.0f, 0.0f, facing_down ? -1.0f : 1.0f},
                                            {1.0f, 1.0f, 1.0f});
    return make_area_light(d).light;
}

LightList three_lights() {
    std::vector<std::unique_ptr<Light>> v;
    v.push_back(rect_at(2.0f, 1.0f, true));   // above the origin, facing it
    v.push_back(rect_at(4.0f, 2.0f, true));   // farther, brighter
    v.push_back(rect_at(1.0f, 100.0f, false));  // faces away from the origin: cannot reach it
    EnvironmentLightDesc e;
    e.intensity = 0.01f;
    v.push_back(std::move(make_environment_light(e).light));
    return LightList(std::move(v));
}

TEST(LightList, ProbabilitiesFollowImportanceAndExcludeUnreachableLights) {
    const LightList lights = three_lights();
    ASSERT_EQ(lights.size(), 4);
    ASSERT_NE(lights.environment(), nullptr);
    LightSelector sel;
    const Vec3f p(0.1f, 0.0f, 0.0f);
    ASSERT_TRUE(sel.prepare(lights, p));
    EXPECT_EQ(sel.pmf(2), 0.0f);
    double total = 0.0;
    for (int i = 0; i < lights.size(); ++i) total += lights.light(i).importance(p);
    double sum = 0.0;
    for (int i = 0; i < lights.size(); ++i) {
        EXPECT_NEAR(sel.pmf(i), lights.light(i).importance(p) / total, 1e-6);
        sum += sel.pmf(i);
    }
    EXPECT_NEAR(sum, 1.0, 1e-6);
    // Distance counts: the nearer light (L = 1 at d = 2) outweighs the brighter (2 at d = 4).
    EXPECT_GT(sel.pmf(0), sel.pmf(1));
    EXPECT_GT(sel.pmf(1), 0.0f);

    // A sweep of u chooses each light in proportion to its pmf, never light 2.
    std::vector<int> count(lights.size(), 0);
    const int n = 100000;
    for (int k = 0; k < n; ++k) {
        float pmf, remapped;
        const int i = sel.choose((k + 0.5f) / n, pmf, &remapped);
        ASSERT_GE(i, 0);
        ASSERT_NE(i, 2);
        ASSERT_EQ(pmf, sel.pmf(i));
        ASSERT_GE(remapped, 0.0f);
        ASSERT_LT(remapped, 1.0f);
        ++count[i];
    }
    for (int i = 0; i < lights.size(); ++i) EXPECT_NEAR(count[i] / double(n), sel.pmf(i), 1e-4);
}

TEST(LightList, SingleCandidateNeedsNoTableAndUnreachableMeansNoLight) {
    std::vector<std::unique_ptr<Light>> v;
    v.push_back(rect_at(2.0f, 1.0f, true));
    const LightList one(std::move(v));
    LightSelector sel;
    ASSERT_TRUE(sel.prepare(one, {0.0f, 0.0f, 0.0f}));
    float pmf;
    EXPECT_EQ(sel.choose(0.7f, pmf), 0);
    EXPECT_EQ(pmf, 1.0f);
    EXPECT_FALSE(sel.prepare(one, {0.0f, 0.0f, 3.0f}));  // behind the one-sided rectangle
    EXPECT_EQ(sel.choose(0.3f, pmf), -1);
    EXPECT_EQ(pmf, 0.0f);
    EXPECT_EQ(sel.pmf(0), 0.0f);
}

TEST(LightList, CullingByBoundsAndCandidateSubsets) {
    const LightList lights = three_lights();
    std::vector<int> reach;
    lights.reachable(Bounds3f({-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 0.5f}), reach);
    EXPECT_EQ(reach, (std::vector<int>{0, 1, 3}));  // light 2 faces away from the whole box
    reach.clear();
    lights.reachable(Bounds3f({-1.0f, -1.0f, 1.5f}, {1.0f, 1.0f, 3.0f}), reach);
    EXPECT_EQ(reach, (std::vector<int>{0, 1, 2, 3}));
    LightSelector sel;
    const std::vector<int> subset = {1, 3};
    ASSERT_TRUE(sel.prepare(lights, {0.0f, 0.0f, 0.0f}, subset));
    EXPECT_EQ(sel.pmf(0), 0.0f);
    EXPECT_NEAR(sel.pmf(1) + sel.pmf(3), 1.0f, 1e-6f);
    // Reuse: a later point sees fresh probabilities.
    ASSERT_TRUE(sel.prepare(lights, {0.0f, 0.0f, 0.0f}));
    EXPECT_GT(sel.pmf(0), 0.0f);
}

}  // namespace
}  // namespace tress
