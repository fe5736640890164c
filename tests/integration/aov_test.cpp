// Lighting AOVs and robustness of the whole lit pipeline (reyes/shade.cpp feeding
// shading/integrator.h): every pixel and AOV of every test scene is finite for every strategy,
// including strands seen end-on (tangent almost along the view direction) and semi-transparent
// hair, with the integrator's non-finite counter at 0; the lobe AOVs plus diffuse, and the
// per-light AOVs, each sum to the beauty on covered pixels up to float rounding; and the lit image
// is bitwise the same for 1 and 2 threads.
#include <cstring>
#include <optional>

#include "integration_helpers.h"

namespace tress::test {
namespace {

const std::vector<std::string> k_aovs = {"lobe_R",  "lobe_TT",      "lobe_TRT",
                                         "lobe_G",  "diffuse",      "unshadowed",
                                         "samples", "light_studio", "light_key"};

/// Strands leaving the head straight at the camera (the central one exactly along the view ray)
/// and strands at a few degrees from it, opaque.
std::string end_on_scene(const std::string& lights) {
    std::string rib =
        "Format 32 32 1\nProjection \"perspective\" \"fov\" 20\nPixelSamples 2 2\nWorldBegin\n" +
        lights +
        "Attribute \"tress\" \"int lightsamples\" [4] \"int bsdfsamples\" [4]\n"
        "AttributeBegin\nTranslate 0 0 4\nSurface \"matte\"\nSphere 0.8 -0.8 0.8 "
        "360\nAttributeEnd\n"
        "AttributeBegin\nBxdf \"hair\" \"h\"\nCurves \"cubic\" [4 4 4 4 4] \"nonperiodic\" \"P\" [";
    const float offsets[5][2] = {{0, 0}, {0.01f, 0}, {0, -0.02f}, {0.1f, 0.05f}, {-0.15f, 0.1f}};
    for (const auto& o : offsets)
        for (int k = 0; k < 4; ++k) {
            // Along the ray through (o.x, o.y) at depth 1: exactly end-on for the first strand.
            const float z = 3.2f - 0.3f * k;
            rib += fmt::format("{} {} {} ", o[0] * z * (1.0f + 0.01f * k), o[1] * z, z);
        }
    rib += "] \"constantwidth\" 0.02\nAttributeEnd\nWorldEnd\n";
    return rib;
}

std::vector<std::pair<std::string, std::string>> all_scenes() {
    const std::string both = studio_dome() + rect_light(6.0f, 1.5f);
    return {
        {"hair studio+rect", hair_scene(both, 32, 24, 4)},
        {"hair constant dome", hair_scene(constant_dome(1.0f), 32, 24, 4)},
        {"semi-transparent hair", hair_scene(both, 32, 24, 4, 2, "Opacity [0.5 0.5 0.5]\n")},
        {"end-on strands", end_on_scene(both)},
        {"end-on strands, constant dome", end_on_scene(constant_dome(1.0f, false))},
    };
}

SceneOverrides with_aovs(const std::string& strategy) {
    SceneOverrides o;
    o.strategy = strategy;
    for (const std::string& a : k_aovs) o.aovs.push_back(a);
    return o;
}

int channel(const Image& img, const std::string& name) {
    const int c = img.find_channel(name);
    EXPECT_GE(c, 0) << "missing channel " << name;
    return c;
}

TEST(Robustness, NoNonFiniteValueInAnyPixelOrAov) {
    const int64_t before = nonfinite_contributions();
    for (const auto& [name, rib] : all_scenes())
        for (const char* s : {"mis", "light", "bsdf", "uniform"}) {
            SceneOverrides o = with_aovs(s);
            // Scenes without the named lights simply lack those AOVs; the builder ignores nothing.
            if (rib.find("\"studio\"") == std::string::npos) std::erase(o.aovs, "light_studio");
            if (rib.find("\"key\"") == std::string::npos) std::erase(o.aovs, "light_key");
            const Image img = render_rib(rib, 1, o);
            ASSERT_GT(img.pixels.size(), 0u);
            int bad = 0;
            for (size_t i = 0; i < img.pixels.size(); ++i)
                if (!std::isfinite(img.pixels[i])) {
                    if (bad++ == 0)
                        ADD_FAILURE() << name << " / " << s << ": non-finite in channel "
                                      << img.channels[i % img.channels.size()];
                }
            EXPECT_EQ(bad, 0) << name << " / " << s;
            EXPECT_GT(channel_sum(img, 3), 50.0) << name << ": too little is covered";
        }
    EXPECT_EQ(nonfinite_contributions(), before);
}

TEST(Aovs, LobesPlusDiffuseAndPerLightSumToBeauty) {
    const std::string both = studio_dome() + rect_light(6.0f, 1.5f);
    const std::vector<std::pair<std::string, std::string>> scenes = {
        {"opaque", hair_scene(both, 32, 24, 4)},
        {"semi-transparent", hair_scene(both, 32, 24, 4, 2, "Opacity [0.5 0.5 0.5]\n")}};
    for (const auto& [name, rib] : scenes)
        for (const char* s : {"mis", "uniform"}) {
            const Image img = render_rib(rib, 1, with_aovs(s));
            const char* rgb = "RGB";
            int covered = 0;
            for (int y = 0; y < img.height; ++y)
                for (int x = 0; x < img.width; ++x) {
                    if (!(img.at(x, y, 3) > 0.0f)) continue;
                    ++covered;
                    for (int c = 0; c < 3; ++c) {
                        const float beauty = img.at(x, y, c);
                        double lobes = 0.0, lobes_abs = 0.0, lights = 0.0, lights_abs = 0.0;
                        for (const char* a :
                             {"lobe_R", "lobe_TT", "lobe_TRT", "lobe_G", "diffuse"}) {
                            const float v =
                                img.at(x, y, channel(img, fmt::format("{}.{}", a, rgb[c])));
                            lobes += v, lobes_abs += std::abs(v);
                        }
                        for (const char* a : {"light_studio", "light_key"}) {
                            const float v =
                                img.at(x, y, channel(img, fmt::format("{}.{}", a, rgb[c])));
                            lights += v, lights_abs += std::abs(v);
                        }
                        // Float rounding: a few ulps of the summands, accumulated over the
                        // filter and compositing.
                        EXPECT_NEAR(lobes, beauty, 2e-5 * (lobes_abs + std::abs(beauty)) + 1e-7)
                            << name << " " << s << " lobes at " << x << " " << y << " " << rgb[c];
                        EXPECT_NEAR(lights, beauty, 2e-5 * (lights_abs + std::abs(beauty)) + 1e-7)
                            << name << " " << s << " lights at " << x << " " << y << " " << rgb[c];
                    }
                }
            EXPECT_GT(covered, 200) << name;
            // Both lights and both kinds of material contribute (the test is not vacuous).
            for (const char* a :
                 {"lobe_R.R", "lobe_TT.R", "diffuse.R", "light_studio.R", "light_key.R"})
                EXPECT_GT(channel_sum(img, channel(img, a)), 1e-3) << a;
        }
}

TEST(Aovs, LightsOfOneNameShareTheirAov) {
    // A per-light AOV is a light group: "light_key" holds every light named key (here the
    // handle given twice, and a LightSource's number handle 1 beside a string handle "1", which
    // are two lights), so the per-light AOVs still sum to the beauty; with distinct names each
    // light has its own.
    const std::string second =
        "AttributeBegin\nTranslate 1.5 1.0 2.5\nRotate -45 0 1 0\nRotate 30 1 0 0\n"
        "Light \"PxrRectLight\" \"key\" \"float intensity\" [4] \"int twoSided\" [1] "
        "\"int camera\" [0]\nAttributeEnd\n"
        "LightSource \"pointlight\" 1 \"float intensity\" [20] \"point from\" [0 2.5 3]\n"
        "AttributeBegin\nTranslate 0 -2.5 3\nRotate -90 1 0 0\nLight \"PxrRectLight\" \"1\" "
        "\"float intensity\" [3] \"int twoSided\" [1] \"int camera\" [0]\nAttributeEnd\n";
    const std::string rib = hair_scene(rect_light(6.0f, 1.5f) + second, 32, 24, 4);
    SceneOverrides o;
    o.aovs = {"light_key", "light_1"};
    const Image img = render_rib(rib, 1, o);
    for (int c = 0; c < 3; ++c) {
        const char* rgb = "RGB";
        const int key = channel(img, fmt::format("light_key.{}", rgb[c]));
        const int one = channel(img, fmt::format("light_1.{}", rgb[c]));
        double beauty = 0.0, lights = 0.0;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                beauty += img.at(x, y, c);
                lights += img.at(x, y, key) + img.at(x, y, one);
            }
        EXPECT_GT(beauty, 1.0);
        EXPECT_NEAR(lights, beauty, 1e-5 * beauty) << rgb[c];
    }
    // Renamed apart, the first "key" alone is less than the pair.
    std::string apart = rib;
    const std::string first_key = "\"PxrRectLight\" \"key\"";
    apart.replace(apart.find(first_key), first_key.size(), "\"PxrRectLight\" \"fill\"");
    const Image img2 = render_rib(apart, 1, o);
    EXPECT_LT(channel_sum(img2, channel(img2, "light_key.R")),
              0.99 * channel_sum(img, channel(img, "light_key.R")));
}

TEST(Determinism, OneAndTwoThreadsGiveBitwiseIdenticalLitImages) {
    const std::string rib = hair_scene(studio_dome() + rect_light(6.0f, 1.5f), 48, 40, 4);
    for (const char* s : {"mis", "uniform"}) {
        const Image a = render_rib(rib, 1, with_aovs(s));
        const Image b = render_rib(rib, 2, with_aovs(s));
        ASSERT_EQ(a.pixels.size(), b.pixels.size());
        EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)))
            << s;
        EXPECT_GT(channel_sum(a, 0), 1.0) << "the scene is lit";
    }
}

TEST(Determinism, PixelSeedFixesThePixelSamplesAndSeedOnlyTheLighting) {
    const std::string lit = hair_scene(studio_dome(), 32, 20, 4);
    // The same geometry under Surface "constant": only pixel-sample positions can change it.
    std::string flat = lit;
    for (const char* m : {"Surface \"matte\" \"Kd\" [0.7]", "Bxdf \"hair\" \"h\""}) {
        const size_t at = flat.find(m);
        ASSERT_NE(at, std::string::npos) << m;
        const size_t end = flat.find('\n', at);
        flat.replace(at, end - at, "Surface \"constant\"");
    }
    auto overrides = [](uint64_t seed, std::optional<uint64_t> pixel_seed) {
        SceneOverrides o;
        o.seed_set = true;
        o.seed = seed;
        o.pixel_seed = pixel_seed;
        return o;
    };
    auto same = [](const Image& a, const Image& b) {
        return a.pixels.size() == b.pixels.size() &&
               std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)) == 0;
    };
    // A fixed pixel seed: the seed changes the lit image, not the unlit one.
    EXPECT_TRUE(same(render_rib(flat, 1, overrides(1, 9)), render_rib(flat, 1, overrides(2, 9))));
    EXPECT_FALSE(same(render_rib(lit, 1, overrides(1, 9)), render_rib(lit, 1, overrides(2, 9))));
    // Without it the seed moves the pixel samples too; a pixel seed equal to the seed is the
    // default; another pixel seed moves them.
    EXPECT_FALSE(same(render_rib(flat, 1, overrides(1, {})), render_rib(flat, 1, overrides(2, {}))));
    EXPECT_TRUE(same(render_rib(lit, 1, overrides(3, {})), render_rib(lit, 1, overrides(3, 3))));
    EXPECT_FALSE(same(render_rib(flat, 1, overrides(3, 3)), render_rib(flat, 1, overrides(3, 4))));
}

}  // namespace
}  // namespace tress::test
