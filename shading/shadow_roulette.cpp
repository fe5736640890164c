// Russian roulette of shadow rays by unshadowed contribution: the threshold, the probability and
// the hashed random number (shading/shadow_roulette.h has the rule and its references).
#include "shading/shadow_roulette.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"

#include <algorithm>
#include <cmath>

namespace tress {

namespace {
/// Distinguishes the roulette's hash from the sample streams' (shading/sampler.h).
constexpr uint64_t k_roulette_stream = 0x726f756c65747465ull;  // "roulette"
}  // namespace

double roulette_threshold(double fraction, double sum, int count) {
    if (!(fraction > 0.0) || count <= 0 || !(sum > 0.0)) return 0.0;
    return fraction * (sum / double(count));
}

double roulette_probability(double y, double t) {
    if (!(t > 0.0) || !(y > 0.0) || y >= t) return 1.0;
    return std::max(y / t, k_roulette_min_probability);
}

double roulette_offset(uint64_t seed, uint64_t vertex_id) {
    const uint64_t h = hash_combine({k_roulette_stream, seed, vertex_id});
    return static_cast<double>(h >> 11) * 0x1p-53;
}

uint32_t roulette_order_key(const Vec3f& direction) {
    const Vec2f p = octahedral(direction);
    auto quantise = [](float c) {
        const float f = (c * 0.5f + 0.5f) * 65536.0f;
        return !(f >= 0.0f) ? 0u : f < 65535.0f ? uint32_t(f) : 65535u;  // NaN: 0
    };
    // Bits of x and y interleaved (x in the even bits).
    auto spread = [](uint32_t v) {
        v = (v | (v << 8)) & 0x00ff00ffu;
        v = (v | (v << 4)) & 0x0f0f0f0fu;
        v = (v | (v << 2)) & 0x33333333u;
        v = (v | (v << 1)) & 0x55555555u;
        return v;
    };
    return spread(quantise(p.x)) | (spread(quantise(p.y)) << 1);
}

void systematic_selection(std::span<const double> probability, double offset,
                          std::span<uint8_t> traced) {
    double end = offset;  // offset + the sum so far
    for (size_t j = 0; j < probability.size(); ++j) {
        const double begin = end;
        end += probability[j];
        traced[j] = std::floor(end) > std::floor(begin);
    }
}

}  // namespace tress
