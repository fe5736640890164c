// The BSDF interface and the conventions every shading model in Tress follows. Other files refer
// to this block instead of restating it.
//
// Conventions
// - Directions are unit vectors in render (world) space pointing AWAY from the shading point:
//   `wo` (w_r) towards the viewer, `wi` (w_i) towards the light.
// - f() returns the BSDF value S WITHOUT any cosine. Reflected radiance is
//       L_o(wo) = integral over the sphere of f(wo, wi) L_i(wi) cos_term(wi) dw_i
//   where cos_term is given by the model: for hair it is cos(theta_i) (the angle to the normal
//   plane), for surfaces |n . wi|. A BsdfSample carries that term so the integrator never has to
//   know which model it is using.
// - Every pdf is a density per unit solid angle over the whole sphere.
// - sample() returns wi, f(wo, wi), the cosine term and the FULL pdf of the strategy (the mixture
//   over lobes, the same function pdf() evaluates), never just the chosen lobe's density. f and
//   pdf are those of the sampled angles; pdf(wi) and f(wo, wi) may differ from them only by what
//   rounding wi to floats moves (about 1e-7 rad, a relative 1e-5 on the steepest lobe tails).
//   A sample with pdf == 0 is invalid and must be ignored.
//
// Hair frame (Sadeghi et al. 2010, Ou et al. 2012):
// - u is the fibre tangent, from root to tip. For a direction w, theta = asin(dot(w, u)) in
//   [-pi/2, pi/2] is measured from the normal plane; phi is the azimuth of w in the normal plane.
// - The relative azimuth phi = phi_r - phi_i is wrapped to (-pi, pi]; phi = 0 is backscatter
//   (the R peak), |phi| = pi is forward scatter (the TT peak).
// - theta_h = (theta_r + theta_i) / 2, theta_d = (theta_r - theta_i) / 2.
// - The solid angle element is dw = cos(theta) dtheta dphi, so a density over (theta_i, phi)
//   becomes a solid-angle pdf by dividing by cos(theta_i).
// - Gaussians are unnormalised: g(x; mu, s) = exp(-(x - mu)^2 / (2 s^2)).
#pragma once

#include "reyes/util/math.h"

#include <array>

namespace tress {

/// The hair lobes of Sadeghi et al. 2010, in the order of every per-lobe array.
enum class HairLobe : int { r = 0, tt = 1, trt = 2, glint = 3 };
inline constexpr int k_hair_lobe_count = 4;
inline constexpr std::array<const char*, k_hair_lobe_count> k_hair_lobe_names = {"R", "TT", "TRT",
                                                                                 "G"};

/// One direction drawn by a sampling strategy.
struct BsdfSample {
    Vec3f wi{0.0f};        ///< sampled incident direction (towards the light), unit length
    Color3f f{0.0f};       ///< f(wo, wi), no cosine
    float cos_term = 0.0f; ///< the model's cosine factor at wi (see conventions)
    float pdf = 0.0f;      ///< full strategy pdf per unit solid angle; 0 means invalid
    int lobe = -1;         ///< the lobe that produced it (model-specific), or -1
};

}  // namespace tress
