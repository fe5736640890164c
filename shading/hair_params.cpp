// The artist parameters of the Sadeghi et al. 2010 hair model (Sec. 4, Table 1: intensities I_x,
// longitudinal shifts alpha_x and widths beta_x, azimuthal widths gamma_TT and gamma_g, glint
// azimuth phi_g): one table of names, units and documented ranges, the setter every entry point
// uses, the range checks, and resolution to radians with the Marschner et al. 2003 relations
// alpha_TT = -alpha_R / 2, alpha_TRT = -3 alpha_R / 2, beta_TT = beta_R / 2, beta_TRT = 2 beta_R.
#include "shading/hair_params.h"

#include <fmt/format.h>

#include <array>
#include <cmath>

namespace tress {

namespace {

enum class Kind { colour, scalar, angle };

/// One parameter: RIB name, kind, documented range (degrees for angles).
struct ParamInfo {
    const char* name;
    Kind kind;
    float lo, hi;
};

constexpr std::array<ParamInfo, 13> k_params = {{
    {"colorR", Kind::colour, 0.0f, 100.0f},
    {"colorTT", Kind::colour, 0.0f, 100.0f},
    {"colorTRT", Kind::colour, 0.0f, 100.0f},
    {"glint", Kind::scalar, 0.0f, 100.0f},
    {"alphaR", Kind::angle, -30.0f, 30.0f},
    {"betaR", Kind::angle, 0.01f, 30.0f},
    {"gammaTT", Kind::angle, 0.01f, 180.0f},
    {"gammaG", Kind::angle, 0.01f, 90.0f},
    {"phiG", Kind::angle, 0.0f, 90.0f},
    {"alphaTT", Kind::angle, -45.0f, 45.0f},
    {"alphaTRT", Kind::angle, -45.0f, 45.0f},
    {"betaTT", Kind::angle, 0.01f, 30.0f},
    {"betaTRT", Kind::angle, 0.01f, 60.0f},
}};

const ParamInfo* find_param(std::string_view name) {
    for (const ParamInfo& info : k_params)
        if (name == info.name) return &info;
    return nullptr;
}

/// Clamps to [lo, hi]; NaN goes to lo.
float clamp_finite(float x, float lo, float hi) {
    if (!(x >= lo)) return lo;
    return x > hi ? hi : x;
}

Color3f clamp_colour(const Color3f& c) {
    return {clamp_finite(c.x, 0.0f, k_hair_max_intensity),
            clamp_finite(c.y, 0.0f, k_hair_max_intensity),
            clamp_finite(c.z, 0.0f, k_hair_max_intensity)};
}

float width(float degrees_value) {
    return clamp_finite(radians(degrees_value), k_hair_min_width, k_hair_max_width);
}

float shift(float degrees_value) {
    return clamp_finite(radians(degrees_value), -k_pi_over_2, k_pi_over_2);
}

std::string format_value(float v) { return fmt::format("{:g}", v); }

}  // namespace

HairParams resolve(const HairArtistParams& a) {
    HairParams p;
    p.color_r = clamp_colour(a.color_r);
    p.color_tt = clamp_colour(a.color_tt);
    p.color_trt = clamp_colour(a.color_trt);
    p.glint = clamp_finite(a.glint, 0.0f, k_hair_max_intensity);
    p.alpha_r = shift(a.alpha_r_deg);
    p.alpha_tt = shift(a.alpha_tt_deg.value_or(-0.5f * a.alpha_r_deg));
    p.alpha_trt = shift(a.alpha_trt_deg.value_or(-1.5f * a.alpha_r_deg));
    p.beta_r = width(a.beta_r_deg);
    p.beta_tt = width(a.beta_tt_deg.value_or(0.5f * a.beta_r_deg));
    p.beta_trt = width(a.beta_trt_deg.value_or(2.0f * a.beta_r_deg));
    p.gamma_tt = width(a.gamma_tt_deg);
    p.gamma_g = width(a.gamma_g_deg);
    p.phi_g = clamp_finite(radians(a.phi_g_deg), 0.0f, k_pi_over_2);
    return p;
}

bool is_hair_param(std::string_view name) { return find_param(name) != nullptr; }

std::optional<std::string> set_hair_param(HairArtistParams& p, std::string_view name,
                                          std::span<const float> values) {
    const ParamInfo* info = find_param(name);
    if (!info) return fmt::format("unknown hair parameter \"{}\"", name);
    for (float v : values)
        if (!std::isfinite(v))
            return fmt::format("hair parameter \"{}\" has a non-finite value", name);
    if (info->kind == Kind::colour) {
        if (values.size() != 1 && values.size() != 3)
            return fmt::format("hair parameter \"{}\" takes 3 values (or 1), got {}", name,
                               values.size());
        const Color3f c = values.size() == 1 ? Color3f(values[0])
                                             : Color3f(values[0], values[1], values[2]);
        if (name == "colorR") p.color_r = c;
        else if (name == "colorTT") p.color_tt = c;
        else p.color_trt = c;
        return std::nullopt;
    }
    if (values.size() != 1)
        return fmt::format("hair parameter \"{}\" takes 1 value, got {}", name, values.size());
    const float v = values[0];
    if (name == "glint") p.glint = v;
    else if (name == "alphaR") p.alpha_r_deg = v;
    else if (name == "betaR") p.beta_r_deg = v;
    else if (name == "gammaTT") p.gamma_tt_deg = v;
    else if (name == "gammaG") p.gamma_g_deg = v;
    else if (name == "phiG") p.phi_g_deg = v;
    else if (name == "alphaTT") p.alpha_tt_deg = v;
    else if (name == "alphaTRT") p.alpha_trt_deg = v;
    else if (name == "betaTT") p.beta_tt_deg = v;
    else p.beta_trt_deg = v;
    return std::nullopt;
}

std::vector<std::string> check_ranges(const HairArtistParams& p) {
    std::vector<std::string> messages;
    auto check = [&](const char* name, float v) {
        const ParamInfo* info = find_param(name);
        if (!(v >= info->lo && v <= info->hi))
            messages.push_back(fmt::format("{} = {} is outside [{}, {}]", name, format_value(v),
                                           format_value(info->lo), format_value(info->hi)));
    };
    auto check_colour = [&](const char* name, const Color3f& c) {
        const ParamInfo* info = find_param(name);
        for (int i = 0; i < 3; ++i) {
            if (!(c[i] >= info->lo && c[i] <= info->hi)) {
                messages.push_back(fmt::format("{} = {},{},{} is outside [{}, {}]", name,
                                               format_value(c.x), format_value(c.y),
                                               format_value(c.z), format_value(info->lo),
                                               format_value(info->hi)));
                return;
            }
        }
    };
    check_colour("colorR", p.color_r);
    check_colour("colorTT", p.color_tt);
    check_colour("colorTRT", p.color_trt);
    check("glint", p.glint);
    check("alphaR", p.alpha_r_deg);
    check("betaR", p.beta_r_deg);
    check("gammaTT", p.gamma_tt_deg);
    check("gammaG", p.gamma_g_deg);
    check("phiG", p.phi_g_deg);
    if (p.alpha_tt_deg) check("alphaTT", *p.alpha_tt_deg);
    if (p.alpha_trt_deg) check("alphaTRT", *p.alpha_trt_deg);
    if (p.beta_tt_deg) check("betaTT", *p.beta_tt_deg);
    if (p.beta_trt_deg) check("betaTRT", *p.beta_trt_deg);
    return messages;
}

}  // namespace tress
