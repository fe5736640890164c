// Tests of the shared mis pilot (shading/mis.h, "Shared pilot"; Integrator::choose_splits): grids
// whose middle vertex lies in one cell (light, material, tangent and view directions, and the
// position for lights not at infinity) share one pilot, computed once from the cell's canonical
// inputs, so a grid's split does not depend on which grid asked first, on the order of the calls
// or on the thread; a cell's pilot still chooses what the light calls for (BSDF samples alone under
// a constant dome, light samples alone under a small sun); the position separates cells under an
// area light and not under the environment; and degenerate vertices (NaN, zero vectors, the camera
// position) give a valid split of the budget without crashing. The batched environment queries
// of the pilot (EnvironmentLight::lookup_n) are eval() and pdf() bit for bit.
#include "lights/environment.h"
#include "lights/light_list.h"
#include "lights/rect.h"
#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"
#include "reyes/util/stats.h"
#include "reyes/util/transform.h"
#include "shading/integrator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

namespace tress {
namespace {

constexpr int k_vertices = 6;  ///< the stage scene's lit grids have ~6.3 vertices

constexpr int k_map_width = 64, k_map_height = 32;
constexpr int k_sun_x = 21, k_sun_y = 8, k_sun_texels = 4;

/// A 64 x 32 lat-long map: `background` everywhere and, when `sun` > 0, a 4 x 4 texel sun (22
/// degrees across) of radiance `sun` at 45 degrees from the +Z pole.
RgbImage make_map(float background, float sun) {
    RgbImage m;
    m.width = k_map_width, m.height = k_map_height;
    m.rgb.assign(size_t(3) * m.width * m.height, background);
    if (sun > 0.0f)
        for (int y = k_sun_y; y < k_sun_y + k_sun_texels; ++y)
            for (int x = k_sun_x; x < k_sun_x + k_sun_texels; ++x)
                for (int c = 0; c < 3; ++c) m.rgb[3 * (size_t(y) * m.width + x) + c] = sun;
    return m;
}

/// The direction to the sun's centre (light space is render space here).
Vec3f sun_direction() {
    return glm::normalize(LatLongGrid(k_map_width, k_map_height)
                              .direction(k_sun_x + k_sun_texels / 2, k_sun_y + k_sun_texels / 2,
                                         Vec2f(0.0f)));
}

LightList environment(RgbImage map) {
    std::vector<std::unique_ptr<Light>> lights;
    lights.push_back(
        std::make_unique<EnvironmentLight>(Mat3f(1.0f), std::move(map), Color3f(1.0f), true));
    return LightList(std::move(lights));
}

/// A one-sided 2 x 2 rectangle at z = 30 facing the camera's side (-z).
LightList rect() {
    std::vector<std::unique_ptr<Light>> lights;
    lights.push_back(std::make_unique<RectLight>(Vec3f(-1.0f, -1.0f, 30.0f), Vec3f(2, 0, 0),
                                                 Vec3f(0, 2, 0), Vec3f(0, 0, -1),
                                                 Color3f(5.0f), false));
    return LightList(std::move(lights));
}

/// One grid's vertices, kept alive with the batch that views them.
struct Grid {
    std::vector<Vec3f> P, T, wo;
    std::vector<float> width;
    std::vector<Color3f> tint;
    std::vector<uint64_t> id;
    ShadingBatch batch;

    /// k_vertices vertices around p; the middle one has tangent t and view wo_mid exactly, the
    /// others directions and tints of their own (drawn from `seed`).
    Grid(const Vec3f& p, const Vec3f& t, const Vec3f& wo_mid, uint64_t seed,
         std::span<const int> lights) {
        Pcg32 rng(seed);
        for (int v = 0; v < k_vertices; ++v) {
            const Vec3f jitter(rng.next_float(), rng.next_float(), rng.next_float());
            P.push_back(p + 0.01f * jitter);
            T.push_back(glm::normalize(jitter - Vec3f(0.5f)));
            wo.push_back(glm::normalize(Vec3f(0.5f) - jitter));
            width.push_back(0.005f);
            tint.push_back(Color3f(rng.next_float(), rng.next_float(), rng.next_float()));
            id.push_back(hash_combine({seed, uint64_t(v)}));
        }
        T[k_vertices / 2] = t;
        wo[k_vertices / 2] = wo_mid;
        batch.count = k_vertices;
        batch.P = P.data(), batch.T = T.data(), batch.wo = wo.data();
        batch.width = width.data(), batch.tint = tint.data(), batch.id = id.data();
        batch.lights = lights;
        batch.light_samples = batch.bsdf_samples = 8;
    }
};

LitMaterial hair() {
    LitMaterial m;
    m.kind = LitMaterial::Kind::hair;
    m.hair = resolve(HairArtistParams{});
    return m;
}

int64_t pilots_run() {
    const auto snap = stats::snapshot();
    const auto it = snap.find("integrator/mis pilots run");
    return it == snap.end() ? 0 : it->second.value;
}

std::vector<MisAllocation> splits_of(const Integrator& integrator, const Grid& g) {
    std::vector<MisAllocation> s;
    integrator.choose_splits(hair(), g.batch, s);
    return s;
}

const int k_light[] = {0};
const Vec3f k_t = glm::normalize(Vec3f(0.2f, 1.0f, 0.1f));
const Vec3f k_wo = glm::normalize(Vec3f(0.1f, -0.2f, -1.0f));

// Every cell's centre lies in its own cell, at unit length, and neighbouring directions on the
// sphere share cells only with their neighbours: 10^4 random directions land within one cell's
// diagonal (2 pi / 16 rad is generous for 16 x 16 cells) of their cell's centre.
TEST(SharedPilot, OctahedralCellsContainTheirCentres) {
    for (const int bins : {8, 16}) {
        for (uint32_t c = 0; c < uint32_t(bins * bins); ++c) {
            const Vec3f d = octahedral_cell_centre(c, bins);
            EXPECT_NEAR(glm::length(d), 1.0f, 1e-6f);
            EXPECT_EQ(octahedral_cell(d, bins), c) << bins << " " << c;
        }
    }
    Pcg32 rng(3);
    for (int i = 0; i < 10000; ++i) {
        const Vec3f d = sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float()));
        const Vec3f centre = octahedral_cell_centre(octahedral_cell(d, 16), 16);
        EXPECT_GT(glm::dot(d, centre), std::cos(2.0f * k_pi / 16.0f)) << i;
    }
    EXPECT_EQ(octahedral_cell(Vec3f(std::numeric_limits<float>::quiet_NaN()), 16), 0u);
    EXPECT_EQ(octahedral_cell(Vec3f(0.0f), 16), 0u);
}

TEST(SharedPilot, GridsOfOneCellShareOnePilotWhateverTheOrderAndThread) {
    const LightList lights = environment(make_map(0.05f, 2000.0f));
    // Grids far apart whose middle vertices share tangent and view: one cell under the map.
    std::vector<std::unique_ptr<Grid>> grids;
    for (int i = 0; i < 24; ++i)
        grids.push_back(std::make_unique<Grid>(Vec3f(float(i), -2.0f * float(i), 5.0f), k_t,
                                               k_wo, 100 + i, k_light));
    stats::reset();
    const Integrator forward(lights, nullptr, {});
    std::vector<std::vector<MisAllocation>> first;
    for (const auto& g : grids) first.push_back(splits_of(forward, *g));
    EXPECT_EQ(pilots_run(), 1);
    for (const auto& s : first) {
        ASSERT_EQ(s.size(), 1u);
        EXPECT_EQ(s[0], first[0][0]) << to_string(s[0]);
    }
    // Another integrator, the grids in reverse order on two threads at once.
    const Integrator backward(lights, nullptr, {});
    std::vector<std::vector<MisAllocation>> second(grids.size());
    auto run = [&](int parity) {
        for (int i = int(grids.size()) - 1; i >= 0; --i)
            if (i % 2 == parity) second[i] = splits_of(backward, *grids[i]);
    };
    std::thread a(run, 0), b(run, 1);
    a.join(), b.join();
    EXPECT_EQ(pilots_run(), 2);
    for (size_t i = 0; i < grids.size(); ++i) EXPECT_EQ(second[i], first[i]) << i;
}

TEST(SharedPilot, ChoosesBsdfSamplesUnderAConstantDomeAndLightSamplesUnderASun) {
    // Seen against the sun, across the tangent: the sun lies in the TT lobe (forward
    // scattering), which the cell's canonical directions (within ~7 degrees) still meet.
    const Vec3f s = sun_direction();
    const Vec3f t = glm::normalize(glm::cross(s, Vec3f(0.3f, 0.9f, 0.1f)));
    const Grid g(Vec3f(0.0f, 0.0f, 5.0f), t, -s, 7, k_light);
    {
        // Light sampling is uniform sphere sampling under a constant dome: ISHair wins.
        const LightList lights = environment(make_map(1.0f, 0.0f));
        const Integrator integrator(lights, nullptr, {});
        EXPECT_EQ(splits_of(integrator, g)[0], (MisAllocation{0, 16, LightTable::full}));
    }
    {
        // A sun 10^5 times the sky: BSDF samples seldom find it.
        const LightList lights = environment(make_map(0.01f, 1000.0f));
        const Integrator integrator(lights, nullptr, {});
        EXPECT_EQ(splits_of(integrator, g)[0], (MisAllocation{16, 0, LightTable::full}));
    }
}

TEST(SharedPilot, PositionSeparatesCellsUnderAnAreaLightOnly) {
    const Grid near(Vec3f(0.0f, 0.0f, 5.0f), k_t, k_wo, 1, k_light);
    const Grid far(Vec3f(0.0f, 0.0f, 8.0f), k_t, k_wo, 2, k_light);
    const Grid turned(Vec3f(0.0f, 0.0f, 5.0f), Vec3f(1.0f, 0.0f, 0.0f), k_wo, 3, k_light);
    for (const bool area : {false, true}) {
        const LightList lights = area ? rect() : environment(make_map(0.05f, 2000.0f));
        const Integrator integrator(lights, nullptr, {});
        stats::reset();
        const auto s = splits_of(integrator, near);
        splits_of(integrator, far);
        // A small, distant rectangle (0.006 sr): BSDF samples seldom find it.
        if (area) {
            EXPECT_EQ(s[0], (MisAllocation{16, 0, LightTable::full}));
        }
        EXPECT_EQ(pilots_run(), area ? 2 : 1) << (area ? "rect" : "environment");
        splits_of(integrator, turned);  // another tangent cell: another pilot
        EXPECT_EQ(pilots_run(), area ? 3 : 2) << (area ? "rect" : "environment");
    }
}

TEST(SharedPilot, DegenerateVerticesGiveAValidSplit) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    for (const bool area : {false, true}) {
        const LightList lights = area ? rect() : environment(make_map(0.05f, 2000.0f));
        const Integrator integrator(lights, nullptr, {});
        for (const Vec3f& p : {Vec3f(0.0f), Vec3f(nan), Vec3f(inf, 0.0f, 1.0f)}) {
            for (const Vec3f& d : {Vec3f(0.0f), Vec3f(nan), k_t}) {
                Grid g(Vec3f(0.0f, 0.0f, 5.0f), d, d, 9, k_light);
                g.P[k_vertices / 2] = p;
                const auto s = splits_of(integrator, g);
                ASSERT_EQ(s.size(), 1u);
                EXPECT_EQ(s[0].light_samples + s[0].bsdf_samples, 16) << to_string(s[0]);
                EXPECT_TRUE(s[0].bsdf_samples > 0 || s[0].table == LightTable::full);
            }
        }
    }
}

// The batched pilot's environment queries: lookup_n() answers, bit for bit, what eval(full) and
// pdf(compensated) do, across batch boundaries (37 directions: 16 + 16 + 5), with and without a
// compensated table, and for a constant dome.
TEST(SharedPilot, EnvironmentLookupNIsEvalAndPdfBitForBit) {
    Pcg32 rng(11);
    std::vector<Vec3f> wi(37);
    for (Vec3f& w : wi) w = sample_uniform_sphere(Vec2f(rng.next_float(), rng.next_float()));
    wi[3] = Vec3f(0.0f, 0.0f, 1.0f), wi[4] = Vec3f(0.0f, 0.0f, -1.0f);  // the poles
    wi[5] = sun_direction();
    const Mat3f turned = Mat3f(glm::rotate(Mat4f(1.0f), 0.7f, glm::normalize(Vec3f(1, 2, 3))));
    for (const bool constant : {false, true}) {
        const EnvironmentLight env(turned, constant ? RgbImage{} : make_map(0.05f, 2000.0f),
                                   Color3f(0.5f, 1.0f, 2.0f), true);
        EXPECT_EQ(env.has_compensated_table(), !constant);
        LightPoint lp;
        ASSERT_TRUE(env.prepare(Vec3f(1.0f, 2.0f, 3.0f), lp));
        std::vector<EnvironmentLight::Lookup> out(wi.size());
        env.lookup_n(wi, out);
        for (size_t i = 0; i < wi.size(); ++i) {
            LightHit hit;
            ASSERT_TRUE(env.eval(lp, wi[i], LightTable::full, hit));
            EXPECT_EQ(out[i].Le, hit.Le) << i;
            EXPECT_EQ(out[i].pdf_full, hit.pdf) << i;
            EXPECT_EQ(out[i].pdf_compensated, env.pdf(lp, wi[i], LightTable::mis_compensated))
                << i;
            EXPECT_GT(out[i].pdf_full, 0.0f) << i;
        }
    }
}

}  // namespace
}  // namespace tress
