// Tests of EnvironmentLight::sample_n, the batched sampler (lights/environment.h): for every u it
// returns bit for bit what sample() returns, across the batch's chunk boundaries (k_batch), for
// both tables, on maps whose width is not a multiple of the 16-texel block, with black texels
// (refused samples must come back as LightSample{} and not be counted), under a mirroring
// transform, and for the constant and all-black environments.
#include "lights/environment.h"
#include "lights/light_factory.h"
#include "reyes/util/hash.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <vector>

namespace tress {
namespace {

std::unique_ptr<EnvironmentLight> make_env(RgbImage image, const Mat4f& render_from_light) {
    EnvironmentLightDesc d;
    d.render_from_light = render_from_light;
    auto b = make_environment_light(d, std::move(image), "synthetic");
    EXPECT_TRUE(b) << b.error;
    return std::move(b.light);
}

// White noise with a black band and scattered black texels: neighbouring texels differ, the
// compensated table refuses samples that round into a texel below the mean, and the full table
// has zero-weight texels next to lit ones.
RgbImage noisy_map(int w, int h) {
    RgbImage img{w, h, RgbImage::Texels(size_t(w) * h * 3)};
    Pcg32 rng(11);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool black = (y >= h / 3 && y < h / 3 + 2) || rng.next_float() < 0.1f;
            for (int k = 0; k < 3; ++k)
                img.rgb[3 * (size_t(y) * w + x) + k] = black ? 0.0f : rng.next_float();
        }
    return img;
}

bool same(const LightSample& a, const LightSample& b) {
    return a.wi == b.wi && a.Li == b.Li && a.pdf == b.pdf && a.distance == b.distance;
}

// Compares sample_n, over batches of sizes around k_batch, with sample() one by one; counts the
// samples that sample() refuses.
void expect_batches_match(const EnvironmentLight& env, LightTable table, uint64_t seed,
                          int64_t& refused) {
    Pcg32 rng(seed);
    const LightPoint lp{};
    for (const int n : {0, 1, 7, 15, 16, 17, 33, 64}) {
        std::vector<Vec2f> u(n);
        for (Vec2f& v : u) v = {rng.next_float(), rng.next_float()};
        if (n > 2) u[1] = {0.0f, k_one_minus_epsilon};
        if (n > 3) u[2] = {k_one_minus_epsilon, 0.0f};
        std::vector<LightSample> batch(n);
        // Garbage in the output, which sample_n must overwrite everywhere.
        for (LightSample& s : batch) s.pdf = -1.0f;
        const int drawn = env.sample_n(lp, u, table, batch);
        int expected = 0;
        for (int i = 0; i < n; ++i) {
            LightSample one;
            if (env.sample(lp, u[i], table, one)) {
                ++expected;
                EXPECT_TRUE(same(batch[i], one)) << "n " << n << " sample " << i;
            } else {
                ++refused;
                EXPECT_TRUE(same(batch[i], LightSample{})) << "n " << n << " sample " << i;
            }
        }
        EXPECT_EQ(drawn, expected) << "n " << n;
    }
}

TEST(EnvironmentBatch, SampleNMatchesSampleBitForBit) {
    const Mat4f dome = glm::rotate(Mat4f(1.0f), radians(-90.0f), Vec3f(1.0f, 0.0f, 0.0f));
    const Mat4f mirror = glm::scale(dome, Vec3f(1.0f, -1.0f, 1.0f));
    int64_t refused = 0;
    uint64_t seed = 40;
    for (const Vec2i size : {Vec2i(100, 50), Vec2i(37, 5), Vec2i(1, 1)})
        for (const Mat4f& m : {dome, mirror}) {
            const auto env = make_env(noisy_map(size.x, size.y), m);
            ASSERT_TRUE(env->has_map());
            for (LightTable t : {LightTable::full, LightTable::mis_compensated})
                for (int rep = 0; rep < 200; ++rep) expect_batches_match(*env, t, ++seed, refused);
        }
    // The refusal path is exercised (texels below the mean at the edge of the compensated
    // table's support), so the LightSample{} branch of sample_n is compared too.
    EXPECT_GT(refused, 0);
}

TEST(EnvironmentBatch, ConstantAndBlackEnvironments) {
    EnvironmentLightDesc d;
    d.color = Color3f(0.5f, 1.0f, 2.0f);
    auto constant = make_environment_light(d);
    ASSERT_TRUE(constant) << constant.error;
    ASSERT_FALSE(constant.light->has_map());
    int64_t refused = 0;
    expect_batches_match(*constant.light, LightTable::full, 3, refused);
    EXPECT_EQ(refused, 0);

    RgbImage black{8, 4, RgbImage::Texels(8 * 4 * 3, 0.0f)};
    const auto env = make_env(std::move(black), Mat4f(1.0f));
    const std::vector<Vec2f> u(20, Vec2f(0.3f, 0.6f));
    std::vector<LightSample> out(20);
    for (LightSample& s : out) s.pdf = 1.0f;
    EXPECT_EQ(env->sample_n({}, u, LightTable::full, out), 0);
    for (const LightSample& s : out) EXPECT_TRUE(same(s, LightSample{}));
}

}  // namespace
}  // namespace tress
