// Shaded grids from the pool (reyes/grid_pool.h) against a new ShadedGrid per grid (the path
// before the pool, kept here for the comparison): ribbon grids of the sizes the 100k-strand frame
// dices (2 x 9 to 2 x 120 vertices), shaded into a grid taken from the pool or allocated, held in
// flight in a ring of 8192 (the frame holds ~14 k) and handed back (released or deleted) oldest
// first, as buckets free them. Arg 1: pooled, 0: allocated. Counter: grids per second.
// Run: build/tests/grid_pool_bench --benchmark_repetitions=5
//      --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "reyes/attributes.h"
#include "reyes/grid_pool.h"
#include "reyes/scene.h"
#include "reyes/util/hash.h"

namespace {

using namespace tress;

struct Setup {
    Scene scene;
    Attributes attributes;
    ShadeContext ctx;
    std::vector<Grid> grids;

    Setup() {
        CameraDesc cd;
        cd.xres = 1920, cd.yres = 1080;
        cd.projection = ProjectionKind::perspective;
        cd.fov_deg = 30.0f;
        scene.camera = std::make_unique<Camera>(cd);
        auto hair = std::make_shared<Material>();
        hair->kind = SurfaceKind::hair;
        attributes.material = hair;
        ctx.scene = &scene;
        Pcg32 rng(3);
        for (int n = 0; n < 4096; ++n) {
            // Row counts spread like the frame's (mean ~57 rows).
            const int nv = 9 + static_cast<int>(111.0f * rng.next_float() * rng.next_float());
            Grid g;
            g.allocate(2, nv, GridKind::hair);
            g.attributes = &attributes;
            g.grid_id = uint64_t(n);
            const Vec3f start(rng.next_float() - 0.5f, rng.next_float() - 0.5f, 6.0f);
            for (int k = 0; k < g.vertex_count(); ++k) {
                g.P[k] = start + Vec3f(0.001f * float(k % 2), 0.002f * float(k / 2), 0.0f);
                g.Os[k] = Color3f(1.0f);
                g.Cs[k] = Color3f(0.3f);
            }
            grids.push_back(std::move(g));
        }
    }
};

void BM_ShadeInFlight(benchmark::State& state) {
    static const Setup s;
    const bool pooled = state.range(0) != 0;
    constexpr size_t k_ring = 8192;
    ShadedGridPool pool;
    std::vector<const ShadedGrid*> ring(k_ring, nullptr);
    size_t next = 0;
    int64_t grids = 0;
    for (auto _ : state) {
        for (const Grid& g : s.grids) {
            std::unique_ptr<ShadedGrid> shaded =
                pooled ? pool.acquire(g.vertex_count()) : std::make_unique<ShadedGrid>();
            shade_grid(g, s.ctx, *shaded);
            const ShadedGrid*& slot = ring[next++ % k_ring];
            if (pooled) pool.release(slot);
            else delete slot;
            slot = shaded.release();
        }
        grids += static_cast<int64_t>(s.grids.size());
    }
    for (const ShadedGrid* g : ring) delete g;
    state.counters["grids/s"] = benchmark::Counter(double(grids), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ShadeInFlight)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
