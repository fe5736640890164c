// The pool of shaded grids (reyes/grid_pool.h): a released grid is handed out again for its own
// vertex count only, keeps no lighting state or opacities, is reinitialised by shade_grid() to
// exactly what a fresh grid gets (every field and memory_bytes(), after serving a lit,
// transparent grid with AOVs), the pool never holds more than its bounds (and counts the bytes it
// holds), and concurrent acquire/release from TBB workers, with grids released on other threads
// than the one that took them, never hands one grid out twice.
#include "reyes/grid_pool.h"
#include "reyes/scene.h"
#include "reyes/scene_builder.h"
#include "reyes/util/diagnostics.h"

#include <gtest/gtest.h>
#include <tbb/concurrent_queue.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cstring>
#include <limits>
#include <mutex>
#include <unordered_set>

namespace tress::test {
namespace {

/// A grid as shade_grid() leaves it for n vertices (arrays sized exactly, two bands).
std::unique_ptr<ShadedGrid> sized(ShadedGridPool& pool, int n) {
    std::unique_ptr<ShadedGrid> g = pool.acquire(n);
    g->nu = 2;
    g->nv = n / 2;
    g->raster.resize(size_t(n));
    g->Ci.resize(size_t(n));
    compute_band_bounds(*g);
    return g;
}

TEST(GridPool, ReusesAReleasedGridForItsOwnVertexCountOnly) {
    ShadedGridPool pool;
    std::unique_ptr<ShadedGrid> a = sized(pool, 40);
    const ShadedGrid* address = a.get();
    pool.release(std::move(a));
    EXPECT_EQ(pool.size(), 1u);
    std::unique_ptr<ShadedGrid> other = pool.acquire(42);
    EXPECT_NE(other.get(), address);
    EXPECT_EQ(pool.size(), 1u);
    std::unique_ptr<ShadedGrid> again = pool.acquire(40);
    EXPECT_EQ(again.get(), address);
    EXPECT_EQ(again->raster.capacity(), 40u);
    EXPECT_EQ(pool.size(), 0u);
    EXPECT_EQ(pool.bytes(), 0);
}

TEST(GridPool, IsBoundedAndCountsTheBytesItHolds) {
    ShadedGridPool pool(4, 8);
    std::vector<std::unique_ptr<ShadedGrid>> grids;
    for (int i = 0; i < 30; ++i) grids.push_back(sized(pool, 64));
    const int64_t each = static_cast<int64_t>(grids[0]->memory_bytes());
    for (auto& g : grids) pool.release(std::move(g));
    EXPECT_EQ(pool.size(), 12u);  // 4 on this thread, 8 shared; the rest were deleted
    EXPECT_EQ(pool.bytes(), 12 * each);
    EXPECT_EQ(pool.peak_bytes(), 12 * each);
    // Handed out again: first this thread's, then the shared ones.
    std::unordered_set<const ShadedGrid*> out;
    for (int i = 0; i < 12; ++i) out.insert(pool.acquire(64).release());
    EXPECT_EQ(out.size(), 12u);
    EXPECT_EQ(pool.size(), 0u);
    EXPECT_EQ(pool.bytes(), 0);
    for (const ShadedGrid* g : out) delete g;
    // Grids too large or with arrays of other sizes are not kept.
    pool.release(sized(pool, ShadedGridPool::k_max_vertices + 2));
    auto odd = std::make_unique<ShadedGrid>();
    odd->raster.resize(10);
    odd->Ci.resize(12);
    pool.release(std::move(odd));
    pool.release(std::make_unique<ShadedGrid>());
    EXPECT_EQ(pool.size(), 0u);
    pool.release(sized(pool, 64));
    pool.clear();
    EXPECT_EQ(pool.size(), 0u);
    EXPECT_EQ(pool.bytes(), 0);
}

/// A scene with a camera and one light, and attributes for a lit hair and a constant material.
struct Fixture {
    Scene scene;
    std::unique_ptr<Integrator> integrator;
    Attributes lit, constant;
    ShadeContext ctx;

    Fixture() {
        Diagnostics diag;
        diag.set_print(false);
        const bool ok = load_scene_string(
            "Format 64 64 1\nProjection \"perspective\" \"fov\" 40\nWorldBegin\n"
            "Translate 0 0 1\nLight \"PxrRectLight\" \"key\" \"float intensity\" [10] "
            "\"int twoSided\" [1]\nWorldEnd\n",
            "pool.rib", {}, diag, scene);
        EXPECT_TRUE(ok);
        integrator = std::make_unique<Integrator>(scene.lights, nullptr, IntegratorSettings{});
        auto hair = std::make_shared<Material>();
        hair->kind = SurfaceKind::hair;
        lit.material = hair;
        lit.lights = {0};
        lit.light_samples = lit.bsdf_samples = 1;
        constant.material = std::make_shared<Material>();
        ctx.scene = &scene;
        ctx.integrator = integrator.get();
        ctx.chunk_rows = 3;
        for (const char* name : {"P", "lobe_R", "gridid"}) {
            AovSpec spec;
            EXPECT_TRUE(make_aov_spec(name, scene.lights, spec));
            ctx.aov_floats += static_cast<int>(spec.channels.size());
            ctx.aovs.push_back(spec);
        }
        ctx.layout_aovs(scene.lights);
    }

    /// A hair ribbon of nv rows at depth z, half transparent or opaque.
    Grid ribbon(const Attributes& attrs, int nv, float z, float size, bool transparent,
                uint64_t id) const {
        Grid g;
        g.allocate(2, nv, GridKind::hair);
        g.attributes = &attrs;
        g.primitive_id = g.grid_id = id;
        for (int j = 0; j < nv; ++j)
            for (int i = 0; i < 2; ++i) {
                const int k = g.index(i, j);
                g.P[k] = Vec3f(size * (0.02f * float(i) - 0.3f + 0.01f * float(j)),
                               size * (0.04f * float(j) - 0.2f), z + 0.01f * float(j));
                g.N[k] = Vec3f(0, 0, -1);
                g.T[k] = Vec3f(0, 1, 0);
                g.u[k] = float(i), g.v[k] = float(j) / float(nv - 1);
                g.width[k] = 0.02f * size;
                g.Cs[k] = Color3f(0.1f * float(j % 7), 0.5f, 0.9f);
                g.Os[k] = Color3f(transparent ? 0.5f : 1.0f);
                g.id[k] = id * 1000 + uint64_t(k);
            }
        return g;
    }
};

template <typename T>
void expect_same(const std::vector<T>& a, const std::vector<T>& b, const char* what) {
    ASSERT_EQ(a.size(), b.size()) << what;
    if (a.empty()) return;  // data() may be null: memcmp must not see it
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(T)), 0) << what;
}

void expect_same_grid(const ShadedGrid& a, const ShadedGrid& b) {
    EXPECT_EQ(a.nu, b.nu);
    EXPECT_EQ(a.nv, b.nv);
    EXPECT_EQ(a.grid_id, b.grid_id);
    expect_same(a.raster, b.raster, "raster");
    expect_same(a.Ci, b.Ci, "Ci");
    expect_same(a.Oi, b.Oi, "Oi");
    EXPECT_EQ(std::memcmp(&a.Ci_shared, &b.Ci_shared, sizeof(Color3f)), 0);
    EXPECT_EQ(std::memcmp(&a.Oi_shared, &b.Oi_shared, sizeof(Color3f)), 0);
    EXPECT_EQ(a.Ci.capacity(), b.Ci.capacity());
    expect_same(a.aov, b.aov, "aov");
    expect_same(a.band_bounds, b.band_bounds, "band_bounds");
    EXPECT_EQ(a.aov_stride, b.aov_stride);
    EXPECT_EQ(a.opaque, b.opaque);
    EXPECT_EQ(std::memcmp(&a.raster_bound, &b.raster_bound, sizeof(Bounds2f)), 0);
    EXPECT_EQ(a.zmin, b.zmin);
    EXPECT_EQ(a.deferred == nullptr, b.deferred == nullptr);
    EXPECT_EQ(a.chunk_rows, b.chunk_rows);
    EXPECT_EQ(a.memory_bytes(), b.memory_bytes());
    EXPECT_EQ(a.Oi.capacity(), b.Oi.capacity());
    // And by definition (a stale value could equal a fresh grid's default).
    float zmin = k_infinity;
    Bounds2f bound;
    for (const Vec3f& r : a.raster) zmin = std::min(zmin, r.z), bound.extend(Vec2f(r));
    EXPECT_EQ(a.zmin, zmin);
    EXPECT_EQ(std::memcmp(&a.raster_bound, &bound, sizeof(Bounds2f)), 0);
}

TEST(GridPool, ARecycledGridIsShadedExactlyAsAFreshOne) {
    const Fixture f;
    ShadedGridPool pool;
    // First a lit, transparent, near, large grid, lit (its lighting AOVs written) ...
    const Grid first = f.ribbon(f.lit, 20, 2.0f, 1.0f, true, 1);
    std::unique_ptr<ShadedGrid> g = pool.acquire(first.vertex_count());
    shade_grid(first, f.ctx, *g);
    ASSERT_TRUE(g->deferred);
    ASSERT_FALSE(g->opaque);
    light_all_chunks(*g);
    // The light reaches it: the lighting AOV is written (and must not survive into the next).
    const int lobe_r = f.ctx.lighting.lobe[0];
    ASSERT_GE(lobe_r, 0);
    float lit_sum = 0.0f;
    for (int k = 0; k < first.vertex_count(); ++k)
        lit_sum += g->aov[size_t(k) * g->aov_stride + lobe_r] + g->colour(k).y;
    ASSERT_GT(lit_sum, 0.0f);
    const std::weak_ptr<DeferredLighting> lighting = g->deferred;
    const ShadedGrid* address = g.get();
    pool.release(std::move(g));
    // ... whose lighting state and opacities the pool does not keep.
    EXPECT_TRUE(lighting.expired());
    // Then a constant, opaque, far, small grid of the same vertex count in the same object.
    const Grid second = f.ribbon(f.constant, 20, 6.0f, 0.3f, false, 2);
    std::unique_ptr<ShadedGrid> recycled = pool.acquire(second.vertex_count());
    ASSERT_EQ(recycled.get(), address);
    shade_grid(second, f.ctx, *recycled);
    ShadedGrid fresh;
    shade_grid(second, f.ctx, fresh);
    expect_same_grid(*recycled, fresh);
    // And back: a lit grid in the recycled object equals a fresh one too.
    pool.release(std::move(recycled));
    std::unique_ptr<ShadedGrid> third = pool.acquire(first.vertex_count());
    ASSERT_EQ(third.get(), address);
    shade_grid(first, f.ctx, *third);
    ShadedGrid fresh_lit;
    shade_grid(first, f.ctx, fresh_lit);
    expect_same_grid(*third, fresh_lit);
}

TEST(GridPool, OpacityFollowsItsDefinitionInEveryGrid) {
    // A grid is opaque when every vertex's opacity clamped to [0, 1] is (1, 1, 1): components
    // of 1, above 1 and +inf are opaque; below 1, -inf, 0 and NaN are not.
    const Fixture f;
    ShadedGridPool pool;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    for (const float o : {1.0f, 1.5f, inf, 0.99f, 0.0f, -inf, nan})
        for (int c = 0; c < 3; ++c) {
            Grid g = f.ribbon(f.constant, 6, 4.0f, 1.0f, false, 9);
            g.Os[7][c] = o;
            g.Os[3] = Color3f(2.0f);
            std::unique_ptr<ShadedGrid> s = pool.acquire(g.vertex_count());
            shade_grid(g, f.ctx, *s);
            const Color3f clamped = glm::clamp(g.Os[7], Color3f(0.0f), Color3f(1.0f));
            const bool opaque = clamped == Color3f(1.0f);
            EXPECT_EQ(s->opaque, opaque) << o << " in component " << c;
            if (!opaque) {
                ASSERT_EQ(s->Oi.size(), size_t(g.vertex_count()));
                EXPECT_EQ(std::memcmp(&s->Oi[7], &clamped, sizeof(Color3f)), 0);
                EXPECT_EQ(s->Oi[3], Color3f(1.0f));
            } else {
                EXPECT_TRUE(s->Oi.empty());
            }
            pool.release(std::move(s));
        }
}

TEST(GridPool, ConcurrentAcquireAndReleaseAcrossThreads) {
    ShadedGridPool pool(8, 32);
    std::mutex mutex;
    std::unordered_set<const ShadedGrid*> in_use;
    std::atomic<int> twice{0}, wrong_size{0};
    tbb::concurrent_queue<ShadedGrid*> handed;  // released by whichever task pops them
    {
        tbb::parallel_for(0, 20000, [&](int i) {
            const int n = 2 * (8 + i % 5);
            std::unique_ptr<ShadedGrid> g = pool.acquire(n);
            if (g->raster.capacity() != 0 && g->raster.capacity() != size_t(n)) ++wrong_size;
            {
                const std::lock_guard lock(mutex);
                if (!in_use.insert(g.get()).second) ++twice;
            }
            g->nu = 2, g->nv = n / 2;
            g->raster.assign(size_t(n), Vec3f(float(i)));
            g->Ci.assign(size_t(n), Color3f(float(i)));
            compute_band_bounds(*g);
            ShadedGrid* other = nullptr;
            const bool keep = i % 3 != 0;
            if (keep) handed.push(g.release());
            if (!keep || handed.try_pop(other)) {
                ShadedGrid* done = keep ? other : g.release();
                {
                    const std::lock_guard lock(mutex);
                    in_use.erase(done);
                }
                pool.release(done);
            }
        });
    }
    EXPECT_EQ(twice.load(), 0);
    EXPECT_EQ(wrong_size.load(), 0);
    for (ShadedGrid* g = nullptr; handed.try_pop(g);) pool.release(g);
    // At most 8 per thread that touched the pool and 32 shared.
    const size_t threads = size_t(tbb::this_task_arena::max_concurrency());
    EXPECT_LE(pool.size(), threads * 8 + 32);
    EXPECT_GT(pool.size(), 0u);
    EXPECT_GT(pool.bytes(), 0);
    pool.clear();
    EXPECT_EQ(pool.bytes(), 0);
}

}  // namespace
}  // namespace tress::test
