// Parameters of the Sadeghi et al. 2010 hair model as an artist types them (degrees, colours),
// their documented defaults and ranges, and their resolution into the radians the model uses.
// `Surface "hair"`, `Bxdf "hair"`, per-strand primitive variables and `tress bsdf --set` all go
// through set_hair_param(), so every entry point accepts the same names and units.
#pragma once

#include "reyes/util/math.h"

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace tress {

/// Artist units. Defaults lie inside Sadeghi's suggested ranges (see hair_params.cpp).
struct HairArtistParams {
    Color3f color_r{1.0f};        ///< colorR: I_R
    Color3f color_tt{1.0f};       ///< colorTT: I_TT
    Color3f color_trt{1.0f};      ///< colorTRT: I_TRT
    float glint = 1.0f;           ///< glint: I_g (scalar)
    float alpha_r_deg = -7.5f;    ///< alphaR: longitudinal shift of R, [-10, -5]
    float beta_r_deg = 7.5f;      ///< betaR: longitudinal width of R, [5, 10]
    float gamma_tt_deg = 15.0f;   ///< gammaTT: azimuthal width of TT
    float gamma_g_deg = 15.0f;    ///< gammaG: azimuthal width of the glints
    float phi_g_deg = 37.5f;      ///< phiG: azimuth of the glints, [30, 45]
    std::optional<float> alpha_tt_deg, alpha_trt_deg;  ///< default -alphaR/2, -3 alphaR/2
    std::optional<float> beta_tt_deg, beta_trt_deg;    ///< default betaR/2, 2 betaR
};

/// Resolution floors and ceilings (see resolve()): widths in radians, intensities unitless.
inline constexpr float k_hair_min_width = 1e-4f;      ///< beta and gamma floor (0.0057 deg)
inline constexpr float k_hair_max_width = 3.14159265f; ///< beta and gamma ceiling (180 deg)
inline constexpr float k_hair_max_intensity = 1e6f;   ///< ceiling of colour components and glint

/// Radians, every derived value resolved, widths clamped to [k_hair_min_width, k_hair_max_width],
/// shifts to [-pi/2, pi/2], phi_g to [0, pi/2], colours and glint to [0, k_hair_max_intensity]
/// (a NaN becomes the floor), so the model never sees a value that can produce NaN or Inf.
struct HairParams {
    Color3f color_r, color_tt, color_trt;
    float glint;
    float alpha_r, alpha_tt, alpha_trt;
    float beta_r, beta_tt, beta_trt;
    float gamma_tt, gamma_g, phi_g;
};

/// Converts degrees to radians, derives the TT/TRT shifts and widths that were not set, clamps.
HairParams resolve(const HairArtistParams& artist);

/// Sets one parameter by its RIB name (colorR, colorTT, colorTRT, glint, alphaR, betaR, gammaTT,
/// gammaG, phiG, alphaTT, alphaTRT, betaTT, betaTRT). Colours take 3 values (or 1, replicated),
/// the rest 1. Returns an error message, or nothing on success.
std::optional<std::string> set_hair_param(HairArtistParams& p, std::string_view name,
                                          std::span<const float> values);

/// True when `name` is one of the names set_hair_param() accepts.
bool is_hair_param(std::string_view name);

/// Messages for values outside their documented ranges ("betaR = 40 is outside [0.01, 30]").
std::vector<std::string> check_ranges(const HairArtistParams& p);

}  // namespace tress
