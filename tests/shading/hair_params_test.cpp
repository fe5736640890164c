// Hair parameters (shading/hair_params): names and units shared by RIB and `tress bsdf`, degrees
// converted once, the Marschner/Sadeghi derived shifts and widths, range messages, and resolution
// clamps that keep zero, negative or non-finite input away from the model.
#include "shading/hair_params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tress {
namespace {

TEST(HairParams, DefaultsLieInSadeghisRanges) {
    const HairArtistParams a;
    EXPECT_GE(a.alpha_r_deg, -10.0f);
    EXPECT_LE(a.alpha_r_deg, -5.0f);
    EXPECT_GE(a.beta_r_deg, 5.0f);
    EXPECT_LE(a.beta_r_deg, 10.0f);
    EXPECT_GE(a.phi_g_deg, 30.0f);
    EXPECT_LE(a.phi_g_deg, 45.0f);
    EXPECT_TRUE(check_ranges(a).empty());
}

TEST(HairParams, ResolveConvertsDegreesAndDerivesLobes) {
    HairArtistParams a;
    ASSERT_FALSE(set_hair_param(a, "alphaR", std::vector<float>{-8.0f}));
    ASSERT_FALSE(set_hair_param(a, "betaR", std::vector<float>{6.0f}));
    ASSERT_FALSE(set_hair_param(a, "phiG", std::vector<float>{35.0f}));
    ASSERT_FALSE(set_hair_param(a, "gammaTT", std::vector<float>{20.0f}));
    ASSERT_FALSE(set_hair_param(a, "gammaG", std::vector<float>{12.0f}));
    ASSERT_FALSE(set_hair_param(a, "glint", std::vector<float>{2.5f}));
    ASSERT_FALSE(set_hair_param(a, "colorR", std::vector<float>{0.9f, 0.8f, 0.7f}));
    ASSERT_FALSE(set_hair_param(a, "colorTT", std::vector<float>{0.5f}));
    const HairParams p = resolve(a);
    const float d = 3.14159265358979f / 180.0f;
    EXPECT_FLOAT_EQ(p.alpha_r, -8.0f * d);
    EXPECT_FLOAT_EQ(p.alpha_tt, 4.0f * d);    // -alpha_R / 2
    EXPECT_FLOAT_EQ(p.alpha_trt, 12.0f * d);  // -3 alpha_R / 2
    EXPECT_FLOAT_EQ(p.beta_r, 6.0f * d);
    EXPECT_FLOAT_EQ(p.beta_tt, 3.0f * d);     // beta_R / 2
    EXPECT_FLOAT_EQ(p.beta_trt, 12.0f * d);   // 2 beta_R
    EXPECT_FLOAT_EQ(p.phi_g, 35.0f * d);
    EXPECT_FLOAT_EQ(p.gamma_tt, 20.0f * d);
    EXPECT_FLOAT_EQ(p.gamma_g, 12.0f * d);
    EXPECT_FLOAT_EQ(p.glint, 2.5f);
    EXPECT_EQ(p.color_r, Color3f(0.9f, 0.8f, 0.7f));
    EXPECT_EQ(p.color_tt, Color3f(0.5f));
    // Explicit per-lobe values override the derived ones.
    ASSERT_FALSE(set_hair_param(a, "alphaTT", std::vector<float>{1.0f}));
    ASSERT_FALSE(set_hair_param(a, "alphaTRT", std::vector<float>{2.0f}));
    ASSERT_FALSE(set_hair_param(a, "betaTT", std::vector<float>{7.0f}));
    ASSERT_FALSE(set_hair_param(a, "betaTRT", std::vector<float>{9.0f}));
    const HairParams q = resolve(a);
    EXPECT_FLOAT_EQ(q.alpha_tt, 1.0f * d);
    EXPECT_FLOAT_EQ(q.alpha_trt, 2.0f * d);
    EXPECT_FLOAT_EQ(q.beta_tt, 7.0f * d);
    EXPECT_FLOAT_EQ(q.beta_trt, 9.0f * d);
}

TEST(HairParams, SetterRejectsBadInputWithMessages) {
    HairArtistParams a;
    EXPECT_EQ(set_hair_param(a, "betaQ", std::vector<float>{1.0f}).value_or(""),
              "unknown hair parameter \"betaQ\"");
    EXPECT_EQ(set_hair_param(a, "betaR", std::vector<float>{1.0f, 2.0f}).value_or(""),
              "hair parameter \"betaR\" takes 1 value, got 2");
    EXPECT_EQ(set_hair_param(a, "colorR", std::vector<float>{1.0f, 2.0f}).value_or(""),
              "hair parameter \"colorR\" takes 3 values (or 1), got 2");
    EXPECT_EQ(set_hair_param(a, "glint", std::vector<float>{NAN}).value_or(""),
              "hair parameter \"glint\" has a non-finite value");
    EXPECT_EQ(a.beta_r_deg, HairArtistParams{}.beta_r_deg);  // unchanged on error
    EXPECT_TRUE(is_hair_param("gammaG"));
    EXPECT_FALSE(is_hair_param("gammag"));
}

TEST(HairParams, RangeMessages) {
    HairArtistParams a;
    a.beta_r_deg = 40.0f;
    a.phi_g_deg = -5.0f;
    a.color_tt = Color3f(1.0f, -0.5f, 1.0f);
    a.beta_trt_deg = 0.0f;
    const std::vector<std::string> m = check_ranges(a);
    ASSERT_EQ(m.size(), 4u);
    EXPECT_EQ(m[0], "colorTT = 1,-0.5,1 is outside [0, 100]");
    EXPECT_EQ(m[1], "betaR = 40 is outside [0.01, 30]");
    EXPECT_EQ(m[2], "phiG = -5 is outside [0, 90]");
    EXPECT_EQ(m[3], "betaTRT = 0 is outside [0.01, 60]");
}

TEST(HairParams, ResolveClampsDegenerateValues) {
    HairArtistParams a;
    a.beta_r_deg = 0.0f;
    a.gamma_tt_deg = -3.0f;
    a.gamma_g_deg = NAN;
    a.phi_g_deg = 120.0f;
    a.alpha_r_deg = 1e9f;
    a.color_r = Color3f(-1.0f, NAN, INFINITY);
    a.glint = 1e30f;
    const HairParams p = resolve(a);
    EXPECT_EQ(p.beta_r, k_hair_min_width);
    EXPECT_EQ(p.beta_tt, k_hair_min_width);
    EXPECT_EQ(p.beta_trt, k_hair_min_width);
    EXPECT_EQ(p.gamma_tt, k_hair_min_width);
    EXPECT_EQ(p.gamma_g, k_hair_min_width);
    EXPECT_FLOAT_EQ(p.phi_g, k_pi_over_2);
    EXPECT_FLOAT_EQ(p.alpha_r, k_pi_over_2);
    EXPECT_FLOAT_EQ(p.alpha_tt, -k_pi_over_2);
    EXPECT_EQ(p.color_r, Color3f(0.0f, 0.0f, k_hair_max_intensity));
    EXPECT_EQ(p.glint, k_hair_max_intensity);
}

}  // namespace
}  // namespace tress
