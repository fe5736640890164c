#include "reyes/util/hash.h"
#include "reyes/util/math.h"
#include "reyes/util/sampling.h"
#include "reyes/util/transform.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

TEST(Math, WrapAngleIsInHalfOpenRange) {
    EXPECT_FLOAT_EQ(wrap_angle(-k_pi), k_pi);
    EXPECT_FLOAT_EQ(wrap_angle(k_pi), k_pi);
    EXPECT_NEAR(wrap_angle(3.0f * k_pi + 0.1f), -k_pi + 0.1f, 1e-5f);
    EXPECT_NEAR(wrap_angle(0.25f), 0.25f, 1e-7f);
    for (float a = -20.0f; a < 20.0f; a += 0.37f) {
        const float w = wrap_angle(a);
        EXPECT_GT(w, -k_pi);
        EXPECT_LE(w, k_pi);
        EXPECT_NEAR(std::cos(w), std::cos(a), 1e-4f);
    }
}

TEST(Math, CoordinateSystemIsOrthonormal) {
    Pcg32 rng(7);
    for (int i = 0; i < 1000; ++i) {
        const Vec3f n = sample_uniform_sphere({rng.next_float(), rng.next_float()});
        Vec3f a, b;
        coordinate_system(n, a, b);
        EXPECT_NEAR(glm::dot(a, n), 0.0f, 1e-5f);
        EXPECT_NEAR(glm::dot(b, n), 0.0f, 1e-5f);
        EXPECT_NEAR(glm::dot(a, b), 0.0f, 1e-5f);
        EXPECT_NEAR(glm::length(a), 1.0f, 1e-5f);
        EXPECT_NEAR(glm::dot(glm::cross(a, b), n), 1.0f, 1e-5f);
    }
}

TEST(Transform, RibMatrixIsRowVectorConvention) {
    // RIB "Translate 1 2 3" is the row-vector matrix with the translation in elements 12..14.
    const std::array<float, 16> m = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1};
    const Vec3f p = transform_point(matrix_from_rib(m), Vec3f(0.5f));
    EXPECT_FLOAT_EQ(p.x, 1.5f);
    EXPECT_FLOAT_EQ(p.y, 2.5f);
    EXPECT_FLOAT_EQ(p.z, 3.5f);
}

TEST(Sampling, UniformSphereRoundTrip) {
    Pcg32 rng(3);
    for (int i = 0; i < 1000; ++i) {
        const Vec2f u(rng.next_float(), rng.next_float());
        const Vec2f v = invert_uniform_sphere(sample_uniform_sphere(u));
        EXPECT_NEAR(u.x, v.x, 1e-4f);
        EXPECT_NEAR(std::cos(k_two_pi * u.y), std::cos(k_two_pi * v.y), 1e-3f);
    }
}

TEST(Sampling, MisWeightsSumToOne) {
    const float pdfs[] = {0.0f, 1e-6f, 0.3f, 1.0f, 17.0f, 1e6f};
    const float counts[] = {1.0f, 4.0f, 16.0f};
    for (float pa : pdfs)
        for (float pb : pdfs)
            for (float na : counts)
                for (float nb : counts) {
                    if (pa == 0.0f && pb == 0.0f) continue;
                    EXPECT_NEAR(power_heuristic(na, pa, nb, pb) + power_heuristic(nb, pb, na, pa),
                                1.0f, 1e-5f);
                    EXPECT_NEAR(
                        balance_heuristic(na, pa, nb, pb) + balance_heuristic(nb, pb, na, pa),
                        1.0f, 1e-5f);
                }
}

}  // namespace
}  // namespace tress
