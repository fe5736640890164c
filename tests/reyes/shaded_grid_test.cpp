// The layout shade_grid() gives a ShadedGrid (reyes/shade.h): a grid that needs no lighting
// stores its colour once when every vertex's is equal bit for bit (Ci empty, Ci_shared), and
// likewise its opacity (Oi empty, Oi_shared), which saves 12 bytes per vertex each (counted by
// memory_bytes()); one differing vertex, or colours equal only as numbers (-0 and +0), keep one
// per vertex; lit grids keep one per shading point (the deferred lighting writes them: a ribbon
// lit along its centre line one per row, deferred or not); emitters and unlit grids share
// theirs. The hider reads every layout with the same arithmetic
// (tests/reyes/hider_reference_test.cpp checks the values bit for bit). Lighting several grids
// at once that throws fails the chunks it claimed of every one of them.
#include "lights/light_list.h"
#include "reyes/chunk_claims.h"
#include "reyes/grid_pool.h"
#include "reyes/scene.h"
#include "reyes/scene_builder.h"
#include "reyes/shade.h"
#include "reyes/util/diagnostics.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <stdexcept>

namespace tress::test {
namespace {

bool same_bits(const Color3f& a, const Color3f& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

/// A camera, one light, and attributes for constant, emitter and lit hair materials.
struct Fixture {
    Scene scene;
    std::unique_ptr<Integrator> integrator;
    Attributes constant, emitter, lit;
    ShadeContext ctx;

    Fixture() {
        Diagnostics diag;
        diag.set_print(false);
        const bool ok = load_scene_string(
            "Format 64 64 1\nProjection \"perspective\" \"fov\" 40\nWorldBegin\n"
            "Translate 0 0 1\nLight \"PxrRectLight\" \"key\" \"float intensity\" [10]\nWorldEnd\n",
            "shaded.rib", {}, diag, scene);
        EXPECT_TRUE(ok);
        integrator = std::make_unique<Integrator>(scene.lights, nullptr, IntegratorSettings{});
        constant.material = std::make_shared<Material>();
        auto glow = std::make_shared<Material>();
        glow->kind = SurfaceKind::emitter;
        glow->emission = Color3f(2.0f, 0.5f, 0.25f);
        emitter.material = glow;
        auto hair = std::make_shared<Material>();
        hair->kind = SurfaceKind::hair;
        lit.material = hair;
        lit.lights = {0};
        lit.light_samples = lit.bsdf_samples = 1;
        ctx.scene = &scene;
        ctx.integrator = integrator.get();
    }

    /// A ribbon of nv rows whose every vertex has colour `cs` and opacity `os`.
    static Grid ribbon(const Attributes& attrs, int nv, Color3f cs, Color3f os) {
        Grid g;
        g.allocate(2, nv, GridKind::hair);
        g.attributes = &attrs;
        g.primitive_id = g.grid_id = 3;
        for (int j = 0; j < nv; ++j)
            for (int i = 0; i < 2; ++i) {
                const int k = g.index(i, j);
                g.P[k] = Vec3f(0.02f * float(i) - 0.1f, 0.04f * float(j) - 0.2f, 3.0f);
                g.N[k] = Vec3f(0, 0, -1);
                g.T[k] = Vec3f(0, 1, 0);
                g.u[k] = float(i), g.v[k] = float(j) / float(nv - 1);
                g.width[k] = 0.02f;
                g.Cs[k] = cs;
                g.Os[k] = os;
                g.id[k] = uint64_t(k);
            }
        return g;
    }
};

constexpr int k_rows = 12, k_vertices = 2 * k_rows;

TEST(ShadedGrid, EqualColoursAreStoredOnceAndADifferingVertexKeepsThemPerVertex) {
    const Fixture f;
    const Color3f c(0.35f, 0.22f, 0.12f);
    const Grid same = Fixture::ribbon(f.constant, k_rows, c, Color3f(1.0f));
    ShadedGrid once;
    shade_grid(same, f.ctx, once);
    EXPECT_TRUE(once.Ci.empty());
    EXPECT_EQ(once.Ci.capacity(), 0u);
    EXPECT_TRUE(same_bits(once.Ci_shared, c));
    EXPECT_EQ(once.colour_mask(), 0u);
    EXPECT_TRUE(same_bits(once.colours()[17 & once.colour_mask()], c));
    EXPECT_TRUE(once.opaque);
    EXPECT_TRUE(once.Oi.empty());

    // One vertex differs (in the last component, by one ulp): every colour is kept.
    Grid differ = same;
    differ.Cs[k_vertices - 1].z = std::nextafter(c.z, 1.0f);
    ShadedGrid each;
    shade_grid(differ, f.ctx, each);
    ASSERT_EQ(each.Ci.size(), size_t(k_vertices));
    for (int k = 0; k < k_vertices; ++k)
        EXPECT_TRUE(same_bits(each.colours()[size_t(k) & each.colour_mask()], differ.Cs[k])) << k;
    // The one stored colour is what the grid saves: 12 bytes a vertex.
    EXPECT_EQ(each.memory_bytes(), once.memory_bytes() + k_vertices * sizeof(Color3f));

    // Equal as numbers is not enough: -0 and +0 differ in their bits.
    Grid zeros = Fixture::ribbon(f.constant, k_rows, Color3f(0.0f), Color3f(1.0f));
    zeros.Cs[5].y = -0.0f;
    ShadedGrid signed_zero;
    shade_grid(zeros, f.ctx, signed_zero);
    EXPECT_EQ(signed_zero.Ci.size(), size_t(k_vertices));
}

TEST(ShadedGrid, EqualOpacitiesAreStoredOnce) {
    const Fixture f;
    const Color3f c(0.5f), o(0.25f, 0.5f, 2.0f);  // clamped to (0.25, 0.5, 1)
    const Grid same = Fixture::ribbon(f.constant, k_rows, c, o);
    ShadedGrid once;
    shade_grid(same, f.ctx, once);
    EXPECT_FALSE(once.opaque);
    EXPECT_TRUE(once.Oi.empty());
    EXPECT_TRUE(same_bits(once.Oi_shared, Color3f(0.25f, 0.5f, 1.0f)));
    EXPECT_EQ(once.opacity_mask(), 0u);

    Grid differ = same;
    differ.Os[0] = Color3f(0.75f);
    ShadedGrid each;
    shade_grid(differ, f.ctx, each);
    ASSERT_EQ(each.Oi.size(), size_t(k_vertices));
    EXPECT_TRUE(same_bits(each.Oi[0], Color3f(0.75f)));
    EXPECT_TRUE(same_bits(each.Oi[1], Color3f(0.25f, 0.5f, 1.0f)));
    EXPECT_EQ(each.memory_bytes(), once.memory_bytes() + k_vertices * sizeof(Color3f));
}

TEST(ShadedGrid, EmittersAndUnlitGridsShareTheirColourLitGridsKeepOnePerVertex) {
    Fixture f;
    const Color3f c(0.3f);
    ShadedGrid glow;
    shade_grid(Fixture::ribbon(f.emitter, k_rows, c, Color3f(1.0f)), f.ctx, glow);
    EXPECT_TRUE(glow.Ci.empty());
    EXPECT_TRUE(same_bits(glow.Ci_shared, Color3f(2.0f, 0.5f, 0.25f)));

    // Lit: a colour per shading point, though every Cs is equal: a ribbon lit along its centre
    // line has one per row, which both vertices of the row read, black until lit.
    const Grid ribbon = Fixture::ribbon(f.lit, k_rows, c, Color3f(1.0f));
    ShadedGrid lit;
    shade_grid(ribbon, f.ctx, lit);
    ASSERT_TRUE(lit.deferred);
    ASSERT_EQ(lit.Ci.size(), size_t(k_rows));
    EXPECT_EQ(lit.Ci.capacity(), size_t(k_rows));
    EXPECT_EQ(lit.colour_shift, 1);
    EXPECT_EQ(lit.colour_mask(), ~size_t(0));
    for (const Color3f& ci : lit.Ci) EXPECT_TRUE(same_bits(ci, Color3f(0.0f)));
    light_all_chunks(lit);
    float sum = 0.0f;
    for (const Color3f& ci : lit.Ci) sum += ci.x + ci.y + ci.z;
    EXPECT_GT(sum, 0.0f);
    for (int j = 0; j < k_rows; ++j) {
        EXPECT_EQ(&lit.colour(2 * j), &lit.Ci[size_t(j)]);
        EXPECT_EQ(&lit.colour(2 * j + 1), &lit.Ci[size_t(j)]);
    }
    // Lit whole at dicing (the pipeline before deferral): the same colours, the same layout.
    f.ctx.defer_lighting = false;
    ShadedGrid whole;
    shade_grid(ribbon, f.ctx, whole);
    f.ctx.defer_lighting = true;
    EXPECT_FALSE(whole.deferred);
    ASSERT_EQ(whole.Ci.size(), size_t(k_rows));
    EXPECT_EQ(whole.colour_shift, 1);
    EXPECT_EQ(std::memcmp(whole.Ci.data(), lit.Ci.data(), k_rows * sizeof(Color3f)), 0);

    // A lit material without an integrator is black: one shared colour.
    f.ctx.integrator = nullptr;
    ShadedGrid dark;
    shade_grid(Fixture::ribbon(f.lit, k_rows, c, Color3f(1.0f)), f.ctx, dark);
    EXPECT_FALSE(dark.deferred);
    EXPECT_TRUE(dark.Ci.empty());
    EXPECT_TRUE(same_bits(dark.Ci_shared, Color3f(0.0f)));
}

/// A light whose per-point set-up throws, as an allocation that fails while lighting would.
struct ThrowingLight final : Light {
    LightKind kind() const override { return LightKind::rect; }
    bool prepare(const Vec3f&, LightPoint&) const override {
        throw std::runtime_error("lighting failed");
    }
    bool sample(const LightPoint&, Vec2f, LightTable, LightSample&) const override { return false; }
    float pdf(const LightPoint&, const Vec3f&, LightTable) const override { return 0.0f; }
    bool eval(const LightPoint&, const Vec3f&, LightTable, LightHit&) const override {
        return false;
    }
    float power() const override { return 1.0f; }
    float importance(const Vec3f&) const override { return 1.0f; }
};

TEST(ShadedGrid, LightingSeveralGridsThatThrowsFailsTheChunksOfEveryGrid) {
    // light_chunks() of two grids whose lighting throws: the exception propagates and every
    // chunk it claimed, of both grids, is failed, so a later caller that needs one throws
    // ChunkLightingFailed instead of waiting for ever (a chunk left "lighting" would hang it).
    Fixture f;
    std::vector<std::unique_ptr<Light>> ls;
    ls.push_back(std::make_unique<ThrowingLight>());
    const LightList throwing_lights(std::move(ls));
    const Integrator throwing(throwing_lights, nullptr, IntegratorSettings{});
    f.ctx.integrator = &throwing;
    ShadedGrid a, b;
    shade_grid(Fixture::ribbon(f.lit, k_rows, Color3f(0.3f), Color3f(1.0f)), f.ctx, a);
    shade_grid(Fixture::ribbon(f.lit, k_rows, Color3f(0.5f), Color3f(1.0f)), f.ctx, b);
    ASSERT_TRUE(a.deferred && b.deferred);
    ASSERT_GT(lighting_chunk_count(a), 0);
    const std::vector<int> chunks_a = {0}, chunks_b = {lighting_chunk_count(b) - 1};
    const std::vector<GridChunks> both = {{&a, chunks_a}, {&b, chunks_b}};
    EXPECT_THROW(light_chunks(both), std::runtime_error);
    for (const ShadedGrid* g : {&a, &b}) {
        const std::vector<int>& wanted = g == &a ? chunks_a : chunks_b;
        auto later = std::async(std::launch::async, [&] {
            try {
                light_chunks(*g, wanted);
            } catch (const ChunkLightingFailed&) {
                return true;
            }
            return false;
        });
        if (later.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
            std::fprintf(stderr, "a chunk of a failed lighting call was left claimed\n");
            std::abort();
        }
        EXPECT_TRUE(later.get());
    }
}

TEST(ShadedGrid, ARecycledGridStoresASharedColourAsAFreshOne) {
    // A pooled grid that held per-vertex colours (a lit grid) shading one whose colours are
    // equal frees them: it holds, and counts, what a fresh grid does.
    const Fixture f;
    ShadedGridPool pool;
    std::unique_ptr<ShadedGrid> g = pool.acquire(k_vertices);
    shade_grid(Fixture::ribbon(f.lit, k_rows, Color3f(0.3f), Color3f(1.0f)), f.ctx, *g);
    ASSERT_EQ(g->Ci.capacity(), size_t(k_rows));  // one per row of its centre line
    const ShadedGrid* address = g.get();
    pool.release(std::move(g));
    const Grid same = Fixture::ribbon(f.constant, k_rows, Color3f(0.3f), Color3f(0.5f));
    std::unique_ptr<ShadedGrid> recycled = pool.acquire(k_vertices);
    ASSERT_EQ(recycled.get(), address);
    shade_grid(same, f.ctx, *recycled);
    ShadedGrid fresh;
    shade_grid(same, f.ctx, fresh);
    EXPECT_EQ(recycled->Ci.capacity(), 0u);
    EXPECT_EQ(recycled->Oi.capacity(), 0u);
    EXPECT_TRUE(same_bits(recycled->Ci_shared, fresh.Ci_shared));
    EXPECT_TRUE(same_bits(recycled->Oi_shared, fresh.Oi_shared));
    EXPECT_EQ(recycled->memory_bytes(), fresh.memory_bytes());
    // And back to per-vertex colours in the same object.
    pool.release(std::move(recycled));
    Grid differ = same;
    differ.Cs[3] = Color3f(0.9f);
    std::unique_ptr<ShadedGrid> again = pool.acquire(k_vertices);
    ASSERT_EQ(again.get(), address);
    shade_grid(differ, f.ctx, *again);
    ShadedGrid fresh_each;
    shade_grid(differ, f.ctx, fresh_each);
    ASSERT_EQ(again->Ci.size(), size_t(k_vertices));
    EXPECT_EQ(std::memcmp(again->Ci.data(), fresh_each.Ci.data(), k_vertices * sizeof(Color3f)), 0);
    EXPECT_EQ(again->memory_bytes(), fresh_each.memory_bytes());
}

}  // namespace
}  // namespace tress::test
