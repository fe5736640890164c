// Hashing and random numbers seeded from stable ids (primitive, vertex, sample, dimension),
// never from the thread, so every image is identical for any thread count.
#pragma once

#include <cstdint>
#include <cstring>
#include <initializer_list>

namespace tress {

/// A strong 64-bit finaliser (splitmix64 / Stafford variant 13).
inline constexpr uint64_t mix64(uint64_t v) {
    v ^= v >> 30;
    v *= 0xbf58476d1ce4e5b9ull;
    v ^= v >> 27;
    v *= 0x94d049bb133111ebull;
    v ^= v >> 31;
    return v;
}

/// Combines values into one well-mixed hash; order matters.
inline constexpr uint64_t hash_combine(std::initializer_list<uint64_t> values) {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (uint64_t v : values) h = mix64(h ^ (v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
    return h;
}

inline uint64_t hash_float(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    return mix64(bits);
}

/// PCG32 (O'Neill 2014): small, fast, statistically good; one stream per (seed, sequence).
class Pcg32 {
public:
    explicit Pcg32(uint64_t seed = 0x853c49e6748fea9bull, uint64_t sequence = 0xda3e39cb94b95bdbull) {
        m_state = 0;
        m_inc = (sequence << 1u) | 1u;
        next_u32();
        m_state += seed;
        next_u32();
    }
    uint32_t next_u32() {
        const uint64_t old = m_state;
        m_state = old * 0x5851f42d4c957f2dull + m_inc;
        const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = static_cast<uint32_t>(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31));
    }
    /// Uniform in [0, 1), 24 bits of precision, never 1.
    float next_float() { return static_cast<float>(next_u32() >> 8) * 0x1p-24f; }
    double next_double() {
        const uint64_t hi = next_u32(), lo = next_u32();
        return static_cast<double>(((hi << 32) | lo) >> 11) * 0x1p-53;
    }

private:
    uint64_t m_state;
    uint64_t m_inc;
};

}  // namespace tress
