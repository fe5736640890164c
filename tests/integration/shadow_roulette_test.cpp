// Shadow-ray Russian roulette (shading/shadow_roulette.h, IntegratorSettings::shadow_roulette,
// Option "tress" "float shadowroulette"). At the integrator: hair vertices under two rect lights
// behind a comb of strands (partial shadows), the same samples with the roulette off and on
// (same seed, so only the roulette differs): the paired differences average to zero within a
// bound derived from their own spread (a missing 1/p weight, or p = y/t not clamped to 1, biases
// the estimate down by many of those bounds), the unshadowed AOV is bit for bit unchanged, the
// lobe and per-light AOVs still sum to the beauty, and traced + skipped rays = the rays without
// the roulette. In renders: the image is the same for 1 and 2 threads and with deferred or whole-
// grid lighting, and differs from roulette off; the option's bad values are located errors.
#include "integration_helpers.h"

#include "lights/light_list.h"
#include "lights/rect.h"
#include "reyes/util/hash.h"
#include "shading/integrator.h"
#include "shading/occlusion.h"
#include "shading/shadow_roulette.h"

#include "reyes/util/sampling.h"

#include <cstring>
#include <map>
#include <random>

namespace tress::test {
namespace {

int64_t counter(const std::string& name) {
    const auto s = stats::snapshot();
    const auto it = s.find(name);
    return it == s.end() ? 0 : it->second.value;
}

constexpr const char* k_rays = "integrator/shadow rays cast";
constexpr const char* k_skipped = "integrator/shadow rays skipped: russian roulette";

IntegratorSettings roulette_settings(uint64_t seed, float roulette = 1.0f) {
    IntegratorSettings s;
    s.seed = seed;
    s.shadow_roulette = roulette;
    return s;
}

/// Two rect lights above the plane y = 0 and a comb of opaque strands between (y = 1.2) that
/// shadows part of every light's solid angle; N hair vertices on the plane.
struct Bench {
    LightList lights;
    std::unique_ptr<OcclusionScene> occlusion;
    std::vector<Vec3f> P, T, wo;
    std::vector<float> width;
    std::vector<uint64_t> ids;
    std::vector<int> light_indices{0, 1};
    AovLayout layout;
    LitMaterial material;

    explicit Bench(int n) {
        std::vector<std::unique_ptr<Light>> ls;
        ls.push_back(std::make_unique<RectLight>(Vec3f(-1.5f, 3.0f, -1.0f), Vec3f(2, 0, 0),
                                                 Vec3f(0, 0, 2), Vec3f(0, -1, 0),
                                                 Color3f(4.0f, 3.5f, 3.0f), false));
        ls.push_back(std::make_unique<RectLight>(Vec3f(1.0f, 2.0f, -0.5f), Vec3f(1, 0, 0),
                                                 Vec3f(0, 0, 1), Vec3f(0, -1, 0),
                                                 Color3f(1.0f, 2.0f, 6.0f), false));
        ls[0]->set_name("a");
        ls[1]->set_name("b");
        lights = LightList(std::move(ls));
        OccluderSet set;
        for (int s = 0; s < 12; ++s) {
            OccluderSet::Curves c;
            c.id = uint64_t(s + 1);
            const float z = -1.2f + 0.2f * float(s);
            for (int k = 0; k < 4; ++k)
                c.cvs.emplace_back(-2.0f + 4.0f * float(k) / 3.0f, 1.2f, z, 0.04f);
            set.curves.push_back(std::move(c));
        }
        std::string error;
        occlusion = OcclusionScene::build(set, &error);
        EXPECT_TRUE(error.empty()) << error;
        Pcg32 rng(7);
        for (int v = 0; v < n; ++v) {
            P.emplace_back(2.0f * rng.next_float() - 1.0f, 0.0f, 2.0f * rng.next_float() - 1.0f);
            const float a = 6.2831853f * rng.next_float();
            T.emplace_back(std::cos(a), 0.3f * rng.next_float(), std::sin(a));
            T.back() = glm::normalize(T.back());
            wo.push_back(glm::normalize(Vec3f(0.2f, 0.5f, -1.0f)));
            width.push_back(0.01f);
            ids.push_back(mix64(uint64_t(v) + 1000));
        }
        material.kind = LitMaterial::Kind::hair;
        material.hair = resolve(HairArtistParams{});
        // Lobes 0..3, unshadowed, per light a and b.
        layout.stride = 21;
        layout.lobe = {0, 3, 6, 9};
        layout.unshadowed = 12;
        layout.per_light = {15, 18};
    }
    ShadingBatch batch() const {
        ShadingBatch b;
        b.count = static_cast<int>(P.size());
        b.P = P.data(), b.T = T.data(), b.wo = wo.data(), b.width = width.data();
        b.id = ids.data();
        b.lights = light_indices;
        b.light_samples = b.bsdf_samples = 8;
        return b;
    }
    struct Result {
        std::vector<Color3f> Ci;
        std::vector<float> aov;
        int64_t rays = 0, skipped = 0;
    };
    Result shade(uint64_t seed, float roulette) const {
        const Integrator integrator(lights, occlusion.get(), roulette_settings(seed, roulette));
        const ShadingBatch b = batch();
        Result r;
        r.Ci.assign(size_t(b.count), Color3f(0.0f));
        r.aov.assign(size_t(b.count) * layout.stride, 0.0f);
        stats::reset();
        integrator.shade(material, b, layout, r.Ci.data(), r.aov.data());
        r.rays = counter(k_rays);
        r.skipped = counter(k_skipped);
        return r;
    }
};

Color3f at(const std::vector<float>& aov, int stride, int v, int offset) {
    const float* p = &aov[size_t(v) * stride + offset];
    return {p[0], p[1], p[2]};
}

TEST(ShadowRoulette, ProbabilityIsClampedAndOffIsOne) {
    EXPECT_EQ(roulette_threshold(0.0, 10.0, 4), 0.0);
    EXPECT_DOUBLE_EQ(roulette_threshold(0.5, 10.0, 4), 1.25);
    EXPECT_EQ(roulette_probability(0.3, 0.0), 1.0);   // off
    EXPECT_EQ(roulette_probability(2.0, 1.0), 1.0);   // above the threshold: always traced
    EXPECT_DOUBLE_EQ(roulette_probability(0.25, 1.0), 0.25);
    EXPECT_EQ(roulette_probability(0.0, 1.0), 1.0);   // cannot be ranked: traced
    EXPECT_EQ(roulette_probability(1e-30, 1.0), k_roulette_min_probability);
    // The per-vertex offset: in [0, 1), uniform (mean and the fraction below 1/4 over 10^5
    // vertices).
    double sum = 0.0;
    int below = 0;
    for (uint32_t i = 0; i < 100000; ++i) {
        const double u = roulette_offset(3, 12345 + uint64_t(i) * 7919);
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
        below += u < 0.25;
    }
    EXPECT_NEAR(sum / 1e5, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / 1e5));
    EXPECT_NEAR(below / 1e5, 0.25, 5.0 * std::sqrt(0.25 * 0.75 / 1e5));
}

TEST(ShadowRoulette, SystematicSelectionTracesEachSampleWithItsProbability) {
    // A chain of tiny, middling, near-one and certain probabilities. Over a grid of K offsets the
    // offsets that trace sample j form one interval (mod 1) of length p_j, so their count is
    // within one of p_j K; and each offset traces floor or ceil of the sum.
    std::vector<double> p;
    for (int j = 0; j < 40; ++j)
        p.push_back(j % 5 == 0   ? 1e-4 * (j + 1)
                    : j % 5 == 1 ? 0.37
                    : j % 5 == 2 ? 0.999
                    : j % 5 == 3 ? 1.0
                                 : 0.05 + 0.02 * j);
    double total = 0.0;
    for (double x : p) total += x;
    constexpr int k_offsets = 1 << 16;
    std::vector<int> traced_count(p.size(), 0);
    std::vector<uint8_t> traced(p.size());
    for (int k = 0; k < k_offsets; ++k) {
        systematic_selection(p, (k + 0.5) / k_offsets, traced);
        int n = 0;
        for (size_t j = 0; j < p.size(); ++j) traced_count[j] += traced[j], n += traced[j];
        ASSERT_TRUE(n == int(std::floor(total)) || n == int(std::ceil(total)))
            << "offset " << k << ": " << n << " traced of a sum " << total;
    }
    for (size_t j = 0; j < p.size(); ++j)
        EXPECT_NEAR(double(traced_count[j]) / k_offsets, p[j], 1.0 / k_offsets + 1e-12)
            << "sample " << j;
}

TEST(ShadowRoulette, OrderKeyIsTheMortonCodeOfTheOctahedralMap) {
    // Directions in one cell of a 2^L x 2^L octahedral grid share the key's top 2L bits (so the
    // chain visits a cell's directions together), and the cell's index interleaves x and y.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    constexpr int k_level = 5;
    for (int i = 0; i < 20000; ++i) {
        const Vec3f d = sample_uniform_sphere(Vec2f(u(rng), u(rng)));
        const Vec2f o = octahedral(d);
        auto cell = [](float c) {
            return std::min(uint32_t((c * 0.5f + 0.5f) * float(1 << k_level)), (1u << k_level) - 1);
        };
        const uint32_t cx = cell(o.x), cy = cell(o.y);
        uint32_t expected = 0;
        for (int b = 0; b < k_level; ++b)
            expected |= ((cx >> b) & 1u) << (2 * b) | ((cy >> b) & 1u) << (2 * b + 1);
        ASSERT_EQ(roulette_order_key(d) >> (32 - 2 * k_level), expected) << "direction " << i;
    }
    // Not-a-number directions (a bug upstream) still get a key instead of undefined behaviour.
    EXPECT_EQ(roulette_order_key(Vec3f(std::nanf(""), 0.0f, 0.0f)), 0u);
}

TEST(ShadowRoulette, UnbiasedAgainstRouletteOffWithTheSameSamples) {
    const Bench bench(1500);
    for (float fraction : {0.25f, 1.0f, 4.0f}) {
        double sum = 0.0, sum2 = 0.0, reference = 0.0;
        int64_t n = 0, rays_on = 0, rays_off = 0, skipped = 0;
        for (uint64_t seed = 0; seed < 6; ++seed) {
            const Bench::Result off = bench.shade(seed, 0.0f);
            const Bench::Result on = bench.shade(seed, fraction);
            EXPECT_EQ(off.skipped, 0);
            EXPECT_EQ(on.rays + on.skipped, off.rays) << "seed " << seed;
            rays_on += on.rays, rays_off += off.rays, skipped += on.skipped;
            for (size_t v = 0; v < off.Ci.size(); ++v) {
                ASSERT_TRUE(is_finite(on.Ci[v]));
                const double d = double(luminance(on.Ci[v])) - double(luminance(off.Ci[v]));
                sum += d, sum2 += d * d, reference += luminance(off.Ci[v]);
                ++n;
                // The shadow-free estimate does not see the roulette.
                const Color3f u_on = at(on.aov, bench.layout.stride, int(v), 12);
                const Color3f u_off = at(off.aov, bench.layout.stride, int(v), 12);
                ASSERT_EQ(std::memcmp(&u_on, &u_off, sizeof(Color3f)), 0) << "vertex " << v;
            }
        }
        const double mean = sum / double(n);
        const double sd = std::sqrt(std::max(sum2 / double(n) - mean * mean, 0.0));
        const double bound = 4.5 * sd / std::sqrt(double(n));
        EXPECT_LT(std::abs(mean), bound) << "fraction " << fraction << ": mean difference " << mean
                                         << " (estimate " << reference / double(n) << ")";
        // The roulette did something, and the bound is tight beside the estimate.
        EXPECT_GT(skipped, rays_off / 10) << "fraction " << fraction;
        EXPECT_LT(bound, 0.03 * reference / double(n)) << "fraction " << fraction;
        EXPECT_GT(rays_on, 0);
    }
}

TEST(ShadowRoulette, AovsSumToTheBeauty) {
    const Bench bench(400);
    const Bench::Result r = bench.shade(11, 1.0f);
    ASSERT_GT(r.skipped, 0);
    const int stride = bench.layout.stride;
    for (size_t v = 0; v < r.Ci.size(); ++v) {
        Color3f lobes(0.0f);
        for (int k = 0; k < k_hair_lobe_count; ++k)
            lobes += at(r.aov, stride, int(v), bench.layout.lobe[k]);
        const Color3f lights = at(r.aov, stride, int(v), 15) + at(r.aov, stride, int(v), 18);
        for (int c = 0; c < 3; ++c) {
            const float tol = 1e-5f * std::max(1.0f, r.Ci[v][c]);
            EXPECT_NEAR(lights[c], r.Ci[v][c], tol) << "vertex " << v;
            EXPECT_NEAR(lobes[c], r.Ci[v][c], 1e-4f * std::max(1.0f, r.Ci[v][c]))
                << "vertex " << v;
        }
    }
}

TEST(ShadowRoulette, RangesAndBatchingGiveTheSameColours) {
    // shade_ranges over pieces and per-vertex ray batching write shade()'s colours bit for bit.
    const Bench bench(64);
    const IntegratorSettings s = roulette_settings(5);
    const Integrator integrator(bench.lights, bench.occlusion.get(), s);
    const ShadingBatch b = bench.batch();
    std::vector<Color3f> whole(64), pieces(64);
    integrator.shade(bench.material, b, AovLayout{}, whole.data(), nullptr);
    std::vector<MisAllocation> splits;
    integrator.choose_splits(bench.material, b, splits);
    const std::vector<Integrator::Range> ranges{{0, 5}, {9, 30}, {31, 64}};
    integrator.shade_ranges(bench.material, b, splits, ranges, AovLayout{}, pieces.data(),
                            nullptr);
    int k = 0;
    for (const Integrator::Range& r : ranges)
        for (int v = r.begin; v < r.end; ++v, ++k)
            EXPECT_EQ(std::memcmp(&pieces[k], &whole[v], sizeof(Color3f)), 0) << "vertex " << v;
    IntegratorSettings per_vertex_settings = s;
    per_vertex_settings.batching = RayBatching::vertex;
    const Integrator per_vertex(bench.lights, bench.occlusion.get(), per_vertex_settings);
    std::vector<Color3f> pv(64);
    per_vertex.shade(bench.material, b, AovLayout{}, pv.data(), nullptr);
    EXPECT_EQ(std::memcmp(pv.data(), whole.data(), 64 * sizeof(Color3f)), 0);
}

TEST(ShadowRoulette, JobsOfSeveralBatchesGiveEachBatchItsOwnColoursAndAovs) {
    // shade_jobs: a lambert batch (no lobes), hair pieces and more hair pieces without an AOV
    // record, in one call with one ray stream, write what shade_ranges() writes for each job
    // alone, bit for bit: colours and every AOV (lobes, unshadowed, per light, diffuse, samples).
    const Bench bench(64);
    const Integrator integrator(bench.lights, bench.occlusion.get(), roulette_settings(9));
    AovLayout layout = bench.layout;
    layout.diffuse = 21;
    layout.samples = 24;
    layout.stride = 27;
    const ShadingBatch hair = bench.batch();
    const std::vector<Vec3f> up(hair.count, Vec3f(0.0f, 1.0f, 0.0f));
    ShadingBatch matte = hair;
    matte.N = up.data();
    matte.T = nullptr;
    matte.width = nullptr;
    LitMaterial lambert;
    lambert.kind = LitMaterial::Kind::lambert;
    lambert.albedo = Color3f(0.7f, 0.5f, 0.3f);
    std::vector<MisAllocation> hair_splits, matte_splits;
    integrator.choose_splits(bench.material, hair, hair_splits);
    integrator.choose_splits(lambert, matte, matte_splits);
    const std::vector<Integrator::Range> first{{0, 5}, {9, 30}}, all{{0, 64}}, last{{31, 64}};
    struct Expected {
        std::vector<Color3f> Ci;
        std::vector<float> aov;
    };
    auto alone = [&](const LitMaterial& m, const ShadingBatch& b,
                     const std::vector<MisAllocation>& splits,
                     const std::vector<Integrator::Range>& ranges, bool with_aov) {
        int n = 0;
        for (const Integrator::Range& r : ranges) n += r.end - r.begin;
        Expected e{std::vector<Color3f>(size_t(n)),
                   std::vector<float>(with_aov ? size_t(n) * layout.stride : 0, 0.0f)};
        integrator.shade_ranges(m, b, splits, ranges, layout, e.Ci.data(),
                                with_aov ? e.aov.data() : nullptr);
        return e;
    };
    const Expected a = alone(bench.material, hair, hair_splits, first, true);
    const Expected b = alone(lambert, matte, matte_splits, all, true);
    const Expected c = alone(bench.material, hair, hair_splits, last, false);
    Expected ja{std::vector<Color3f>(a.Ci.size()), std::vector<float>(a.aov.size(), 0.0f)};
    Expected jb{std::vector<Color3f>(b.Ci.size()), std::vector<float>(b.aov.size(), 0.0f)};
    Expected jc{std::vector<Color3f>(c.Ci.size()), {}};
    // The lambert job first: the hair job's lobes then start at a later sample than its own.
    const std::vector<Integrator::Job> jobs{
        {&lambert, &matte, matte_splits, all, jb.Ci.data(), jb.aov.data()},
        {&bench.material, &hair, hair_splits, first, ja.Ci.data(), ja.aov.data()},
        {&bench.material, &hair, hair_splits, last, jc.Ci.data(), nullptr}};
    integrator.shade_jobs(jobs, layout);
    auto same = [](const Expected& want, const Expected& got) {
        return want.Ci.size() == got.Ci.size() && want.aov.size() == got.aov.size() &&
               std::memcmp(want.Ci.data(), got.Ci.data(), want.Ci.size() * sizeof(Color3f)) == 0 &&
               (want.aov.empty() ||  // (memcmp of an empty vector's null data is undefined)
                std::memcmp(want.aov.data(), got.aov.data(), want.aov.size() * sizeof(float)) == 0);
    };
    EXPECT_TRUE(same(a, ja));
    EXPECT_TRUE(same(b, jb));
    EXPECT_TRUE(same(c, jc));
    // The lobes are there, and the lambert job wrote its diffuse AOV.
    EXPECT_GT(luminance(at(ja.aov, layout.stride, 3, 0)), 0.0f);
    EXPECT_GT(luminance(at(jb.aov, layout.stride, 3, 21)), 0.0f);
}

Image render_with(const std::string& rib, int threads, bool defer) {
    Diagnostics diag;
    diag.set_print(false);
    Scene scene;
    EXPECT_TRUE(load_scene_string(rib, "roulette.rib", {}, diag, scene));
    RenderSettings settings;
    settings.threads = threads;
    settings.defer_lighting = defer;
    return render(scene, settings);
}

bool identical(const Image& a, const Image& b) {
    return a.pixels.size() == b.pixels.size() &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)) == 0;
}

TEST(ShadowRoulette, RenderIsDeterministicForThreadsAndDeferral) {
    const std::string base = hair_scene(rect_light(6.0f, 1.0f) + studio_dome(), 32, 40, 4, 2);
    auto with = [&](const char* fraction) {
        std::string rib = base;
        rib.insert(rib.find("WorldBegin"),
                   fmt::format("Option \"tress\" \"float shadowroulette\" [{}]\n", fraction));
        return rib;
    };
    const std::string rib = with("1");
    stats::reset();
    const Image one = render_with(rib, 1, true);
    const int64_t skipped = counter(k_skipped);
    EXPECT_GT(skipped, 0);
    EXPECT_EQ(nonfinite_contributions(), 0);
    stats::reset();
    const Image two = render_with(rib, 2, true);
    EXPECT_EQ(counter(k_skipped), skipped);
    EXPECT_TRUE(identical(one, two));
    EXPECT_TRUE(identical(one, render_with(rib, 2, false)));
    // Without the option: the default (RenderOptions::k_default_shadow_roulette).
    stats::reset();
    render_with(base, 1, true);
    if (RenderOptions::k_default_shadow_roulette > 0.0f) EXPECT_GT(counter(k_skipped), 0);
    else EXPECT_EQ(counter(k_skipped), 0);
    stats::reset();
    const Image off = render_with(with("0"), 2, true);
    EXPECT_EQ(counter(k_skipped), 0);
    EXPECT_FALSE(identical(one, off));
    EXPECT_NEAR(channel_sum(one, 0), channel_sum(off, 0), 0.02 * channel_sum(off, 0));
}

std::vector<std::string> load_messages(const std::string& option, float* fraction) {
    Diagnostics diag;
    diag.set_print(false);
    Scene scene;
    load_scene_string("Option \"tress\" " + option + "\nWorldBegin\nWorldEnd\n", "t.rib", {},
                      diag, scene);
    *fraction = scene.options.shadow_roulette;
    std::vector<std::string> out;
    for (const Diagnostic& d : diag.all()) out.push_back(d.str());
    return out;
}

TEST(ShadowRoulette, OptionParsesAndBadValuesAreLocatedErrors) {
    float f = -1.0f;
    EXPECT_TRUE(load_messages("\"float shadowroulette\" [0.5]", &f).empty());
    EXPECT_EQ(f, 0.5f);
    EXPECT_TRUE(load_messages("\"float shadowroulette\" [0]", &f).empty());
    EXPECT_EQ(f, 0.0f);
    const float d = RenderOptions::k_default_shadow_roulette;
    std::vector<std::string> m = load_messages("\"float shadowroulette\" [-0.5]", &f);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0],
              "t.rib:1:16: error: shadowroulette -0.5 must be a non-negative fraction of the "
              "vertex's mean unshadowed sample contribution (0: off) [Option]");
    EXPECT_EQ(f, d);
    m = load_messages("\"float shadowroulette\" [1 2]", &f);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0], "t.rib:1:16: error: \"shadowroulette\" must be one number [Option]");
    EXPECT_EQ(f, d);
    m = load_messages("\"string shadowroulette\" [\"on\"]", &f);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0], "t.rib:1:16: error: \"shadowroulette\" must be one number [Option]");
}

}  // namespace
}  // namespace tress::test
