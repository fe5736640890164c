// Russian roulette of shadow rays by unshadowed contribution (issue #5). Once a vertex's samples
// are drawn, each sample that needs a shadow ray has a known unshadowed contribution c (luminance
// y = Y(c), MIS weight and 1/(pdf n) included). With a threshold t set from the vertex's own
// estimate, t = fraction * (mean y over the vertex's shadowed samples), a sample with y < t is
// traced with probability p = y / t and then weighted 1 / p; otherwise it contributes 0 and
// casts no ray. Samples with y >= t are always traced (p = 1). The estimator stays unbiased:
// E[V c / p * [u < p]] = V c for the sample's transmittance V (Arvo and Kirk 1990, "Particle
// transport and image synthesis"; Pharr, Jakob and Humphreys, pbrt 3rd ed., section 13.7
// "Russian roulette and splitting"). A surviving sample's weighted luminance is exactly t, so the
// rule adds at most V (y t - y^2) <= t^2 / 4 of luminance variance per sample. The random number
// is a hash of (seed, vertex id, light, sample), never of the thread, so images are the same for
// any thread count.
#pragma once

#include <cstdint>

namespace tress {

/// The threshold for one vertex: `fraction` times the mean luminance of its shadowed samples'
/// unshadowed contributions (`sum` over `count` samples, radiance units). 0 when the roulette is
/// off (fraction <= 0) or there is nothing to trace.
double roulette_threshold(double fraction, double sum, int count);

/// The probability of tracing a sample whose unshadowed contribution has luminance `y` under
/// threshold `t`: clamp(y / t, k_roulette_min_probability, 1); 1 when t <= 0 (off) or y is not
/// positive (a sample the threshold cannot rank is always traced). The floor keeps the weight
/// 1 / p finite in float (any p in (0, 1] is unbiased) and costs one ray per ~10^6 such samples.
double roulette_probability(double y, double t);
constexpr double k_roulette_min_probability = 0x1p-20;

/// The roulette's uniform number in [0, 1) (53 bits) for sample `sample` of light `light` at the
/// vertex with stable id `vertex_id`, under the render seed `seed`.
double roulette_uniform(uint64_t seed, uint64_t vertex_id, int light, uint32_t sample);

}  // namespace tress
