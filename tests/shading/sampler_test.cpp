// The shading sample sequences (shading/sampler.h): the table-driven fast path of sobol_2d is
// bit for bit the Owen-scrambled Sobol definition it replaced (every image depends on it), and
// the sequence keeps the (0,2)-sequence stratification that the integrator relies on.
#include "shading/sampler.h"

#include "reyes/util/hash.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <set>
#include <utility>

namespace tress {
namespace {

TEST(Sampler, Dimension1TablesMatchTheBitLoop) {
    // Every single bit (the generator columns), the extremes, and hashed words.
    for (int bit = 0; bit < 32; ++bit) {
        const uint32_t index = 1u << bit;
        EXPECT_EQ(sobol_dimension1_reversed(index), reverse_bits(sobol_dimension1(index))) << bit;
    }
    EXPECT_EQ(sobol_dimension1_reversed(0u), 0u);
    EXPECT_EQ(sobol_dimension1_reversed(0xffffffffu), reverse_bits(sobol_dimension1(0xffffffffu)));
    Pcg32 rng(7, 3);
    for (int k = 0; k < 200000; ++k) {
        const uint32_t index = rng.next_u32();
        ASSERT_EQ(sobol_dimension1_reversed(index), reverse_bits(sobol_dimension1(index)))
            << index;
    }
}

TEST(Sampler, Sobol2dIsTheReferenceDefinitionBitForBit) {
    // The integrator's use: indices 0..n-1 of many streams (seeded like sample_stream), plus
    // large indices.
    int64_t compared = 0;
    for (uint64_t vertex = 0; vertex < 2000; ++vertex) {
        const uint64_t seed = sample_stream(1, vertex * 0x9e3779b97f4a7c15ull, vertex % 3, 1);
        for (uint32_t i = 0; i < 64; ++i) {
            const Vec2f a = sobol_2d(i, seed), b = sobol_2d_reference(i, seed);
            ASSERT_EQ(a.x, b.x) << vertex << " " << i;
            ASSERT_EQ(a.y, b.y) << vertex << " " << i;
            ++compared;
        }
    }
    Pcg32 rng(11, 5);
    for (int k = 0; k < 100000; ++k) {
        const uint32_t index = rng.next_u32();
        const uint64_t seed = (uint64_t(rng.next_u32()) << 32) | rng.next_u32();
        const Vec2f a = sobol_2d(index, seed), b = sobol_2d_reference(index, seed);
        ASSERT_EQ(a.x, b.x) << index << " " << seed;
        ASSERT_EQ(a.y, b.y) << index << " " << seed;
        ++compared;
    }
    EXPECT_EQ(compared, 228000);
}

TEST(Sampler, EveryPowerOfTwoPrefixIsStratified) {
    // A (0,2)-sequence: the first 2^m points put exactly one point in every elementary interval
    // of area 2^-m (here all 2^a x 2^(m-a) grids), whatever the scramble seed.
    for (uint64_t seed : {uint64_t{0}, uint64_t{1}, uint64_t{0x123456789abcdefull}}) {
        for (int m = 0; m <= 8; ++m) {
            const uint32_t n = 1u << m;
            for (int a = 0; a <= m; ++a) {
                const uint32_t nx = 1u << a, ny = 1u << (m - a);
                std::set<std::pair<uint32_t, uint32_t>> cells;
                for (uint32_t i = 0; i < n; ++i) {
                    const Vec2f u = sobol_2d(i, seed);
                    ASSERT_GE(u.x, 0.0f);
                    ASSERT_LT(u.x, 1.0f);
                    ASSERT_GE(u.y, 0.0f);
                    ASSERT_LT(u.y, 1.0f);
                    cells.insert({uint32_t(u.x * float(nx)), uint32_t(u.y * float(ny))});
                }
                EXPECT_EQ(cells.size(), n) << "seed " << seed << " m " << m << " a " << a;
            }
        }
    }
}

}  // namespace
}  // namespace tress
