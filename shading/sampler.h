// Sample sequences for shading: 2-D Owen-scrambled Sobol points (the first two Sobol dimensions
// form a (0,2)-sequence, so any power-of-two prefix is stratified in every elementary interval),
// scrambled with Burley's hash-based nested uniform scramble (Burley 2020, "Practical Hash-based
// Owen Scrambling", JCGT 9(4)). Every stream is seeded from stable ids (vertex, light, technique,
// frame seed), so all strategies draw from the same generator and the image does not depend on
// threads. sobol_2d() computes exactly sobol_2d_reference() with fewer operations (byte tables for
// the second dimension). Stateless and thread-safe.
#pragma once

#include "reyes/util/hash.h"
#include "reyes/util/math.h"

#include <cstdint>

namespace tress {

/// Reverses the bits of a 32-bit word.
inline uint32_t reverse_bits(uint32_t x) {
    x = (x << 16) | (x >> 16);
    x = ((x & 0x00ff00ffu) << 8) | ((x & 0xff00ff00u) >> 8);
    x = ((x & 0x0f0f0f0fu) << 4) | ((x & 0xf0f0f0f0u) >> 4);
    x = ((x & 0x33333333u) << 2) | ((x & 0xccccccccu) >> 2);
    x = ((x & 0x55555555u) << 1) | ((x & 0xaaaaaaaau) >> 1);
    return x;
}

/// Burley's Laine-Karras-style permutation: each bit is flipped by a hash of the bits below it.
inline uint32_t laine_karras_permutation(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

/// Owen's nested uniform scramble of a 32-bit fixed-point number in [0, 1).
inline uint32_t nested_uniform_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits(laine_karras_permutation(reverse_bits(x), seed));
}

/// Sobol dimension 1 (dimension 0 is the bit-reversed index) as 32-bit fixed point: the XOR of
/// the generator columns v_0 = 2^31, v_j+1 = v_j ^ (v_j >> 1) selected by the set bits of
/// `index`. The reference definition; sobol_2d uses the table-driven sobol_dimension1_reversed().
inline uint32_t sobol_dimension1(uint32_t index) {
    uint32_t x = 0;
    for (uint32_t v = 1u << 31; index; index >>= 1, v ^= v >> 1)
        if (index & 1u) x ^= v;
    return x;
}

namespace sampler_detail {

/// reverse_bits(sobol_dimension1(b << 8k)) for every byte b and byte position k. The map is
/// linear over GF(2) (an XOR of columns), so the value of any index is the XOR of its four
/// bytes' entries: 4 look-ups in 4 KiB instead of a loop over up to 32 bits.
struct SobolDimension1Tables {
    uint32_t byte[4][256];
    constexpr SobolDimension1Tables() : byte{} {
        for (int k = 0; k < 4; ++k)
            for (uint32_t b = 0; b < 256; ++b) {
                uint32_t x = 0, index = b << (8 * k);
                for (uint32_t v = 1u << 31; index; index >>= 1, v ^= v >> 1)
                    if (index & 1u) x ^= v;
                // reverse_bits, written out: constexpr evaluation needs no call.
                uint32_t r = 0;
                for (int bit = 0; bit < 32; ++bit) r |= ((x >> bit) & 1u) << (31 - bit);
                byte[k][b] = r;
            }
    }
};
inline constexpr SobolDimension1Tables k_sobol_dimension1_tables{};

}  // namespace sampler_detail

/// reverse_bits(sobol_dimension1(index)), bit for bit, from the byte tables.
inline uint32_t sobol_dimension1_reversed(uint32_t index) {
    const auto& t = sampler_detail::k_sobol_dimension1_tables.byte;
    return t[0][index & 0xffu] ^ t[1][(index >> 8) & 0xffu] ^ t[2][(index >> 16) & 0xffu] ^
           t[3][index >> 24];
}

/// Point `index` of the 2-D Owen-scrambled Sobol stream `seed`, in [0, 1)^2, as the definition
/// reads (7 bit reversals and a loop over the bits of the index): what sobol_2d() must return
/// bit for bit. For tests and benchmarks.
inline Vec2f sobol_2d_reference(uint32_t index, uint64_t seed) {
    const uint32_t s = static_cast<uint32_t>(seed) ^ static_cast<uint32_t>(seed >> 32);
    const uint32_t i = nested_uniform_scramble(index, s);
    const uint32_t x = nested_uniform_scramble(reverse_bits(i), s ^ 0xa511e9b3u);
    const uint32_t y = nested_uniform_scramble(sobol_dimension1(i), s ^ 0x63d83595u);
    return {static_cast<float>(x >> 8) * 0x1p-24f, static_cast<float>(y >> 8) * 0x1p-24f};
}

/// Point `index` of the 2-D Owen-scrambled Sobol stream `seed`, in [0, 1)^2.
/// Dimension 0 is nested_uniform_scramble(reverse_bits(i)) and dimension 1
/// nested_uniform_scramble(sobol_dimension1(i)) for the scrambled index i; the code drops the
/// reversal pairs those expressions contain (reverse_bits is an involution), so it is
/// sobol_2d_reference() bit for bit (tests/shading/sampler_test.cpp) with 4 bit reversals
/// instead of 7 and 4 table look-ups instead of a loop over the index's bits (~24 ns less per
/// point, measured with hair_bench's bm_sobol_2d).
inline Vec2f sobol_2d(uint32_t index, uint64_t seed) {
    const uint32_t s = static_cast<uint32_t>(seed) ^ static_cast<uint32_t>(seed >> 32);
    const uint32_t i = nested_uniform_scramble(index, s);
    const uint32_t x = reverse_bits(laine_karras_permutation(i, s ^ 0xa511e9b3u));
    const uint32_t y =
        reverse_bits(laine_karras_permutation(sobol_dimension1_reversed(i), s ^ 0x63d83595u));
    // 24 bits: exactly representable, strictly below one.
    return {static_cast<float>(x >> 8) * 0x1p-24f, static_cast<float>(y >> 8) * 0x1p-24f};
}

/// The seed of the stream used at one vertex for one light and one technique.
inline uint64_t sample_stream(uint64_t frame_seed, uint64_t vertex_id, uint64_t light, uint64_t technique) {
    return hash_combine({frame_seed, vertex_id, light, technique});
}

}  // namespace tress
