// The dicing stage on hair, without splitting, hiding or filtering: curve segments of wavy
// Bezier strands (8 segments each) seen by the pipeline benchmark's camera (1920x1080, fov 30,
// 6 units away, shading rate 1), split until diceable as the render splits them, then diced
// into ribbons (CurveSegment::dice into one reused Grid, as a worker does) and, in
// BM_DiceShade, shaded for the hider (shade_grid of a hair material without lights, as on the
// constant frame, into one reused ShadedGrid: a pooled grid's steady state). Counters: vertices
// per second. Only public API, so the same file builds against an older library for an A/B run.
// Run: build/tests/dice_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "reyes/attributes.h"
#include "reyes/basis.h"
#include "reyes/curves.h"
#include "reyes/grid.h"
#include "reyes/scene.h"
#include "reyes/shade.h"
#include "reyes/util/hash.h"

namespace {

using namespace tress;

struct Leaf {
    std::unique_ptr<Primitive> piece;
    Vec2i rate;
};

/// The strands, their diceable leaves and what dicing and shading read.
struct Setup {
    Scene scene;
    std::shared_ptr<Attributes> attributes = std::make_shared<Attributes>();
    std::shared_ptr<const CurveData> data;
    std::unique_ptr<CurvesPrimitive> root;
    DiceContext ctx;
    ShadeContext sctx;
    std::vector<Leaf> leaves;
    int64_t vertices = 0;

    explicit Setup(int strands) {
        CameraDesc cd;
        cd.xres = 1920, cd.yres = 1080;
        cd.projection = ProjectionKind::perspective;
        cd.fov_deg = 30.0f;
        scene.camera = std::make_unique<Camera>(cd);
        auto hair = std::make_shared<Material>();
        hair->kind = SurfaceKind::hair;
        attributes->material = hair;
        attributes->shading_rate = 1.0f;
        CurvesDesc d;
        d.cubic = true;
        d.basis = *named_basis("bezier");
        Pcg32 rng(17);
        for (int c = 0; c < strands; ++c) {
            d.nvertices.push_back(25);
            const Vec3f root(2.4f * rng.next_float() - 1.2f, 1.4f * rng.next_float() - 0.7f,
                             6.0f + rng.next_float());
            const Vec3f dir = glm::normalize(
                Vec3f(rng.next_float() - 0.5f, -1.0f, rng.next_float() - 0.5f));
            const float phase = 6.2831853f * rng.next_float();
            for (int k = 0; k < 25; ++k) {
                const float s = float(k) / 24.0f;
                d.P.push_back(root + 0.5f * s * dir +
                              Vec3f(0.02f * std::sin(phase + 12.0f * s), 0.0f,
                                    0.02f * std::cos(phase + 12.0f * s)));
            }
        }
        d.width = {0.003f};
        std::string error;
        data = CurveData::build(d, &error);
        root = std::make_unique<CurvesPrimitive>(attributes, 1, data, 0, strands);
        ctx.camera = scene.camera.get();
        ctx.max_grid_size = 256;
        sctx.scene = &scene;
        // Split to diceable leaves, as the render does (no culling: every strand is in view).
        std::vector<std::unique_ptr<Primitive>> todo, children;
        root->split(ctx, todo);
        while (!todo.empty()) {
            std::unique_ptr<Primitive> p = std::move(todo.back());
            todo.pop_back();
            if (const std::optional<Vec2i> rate = p->dice_rate(ctx)) {
                vertices += int64_t(rate->x + 1) * (rate->y + 1);
                leaves.push_back({std::move(p), *rate});
                continue;
            }
            children.clear();
            p->split(ctx, children);
            for (auto& c : children) todo.push_back(std::move(c));
        }
    }
};

const Setup& setup() {
    static const Setup s(2000);
    return s;
}

void BM_Dice(benchmark::State& state) {
    const Setup& s = setup();
    Grid grid;
    for (auto _ : state) {
        for (const Leaf& leaf : s.leaves) {
            grid.recycle();
            leaf.piece->dice(s.ctx, leaf.rate, grid);
            benchmark::DoNotOptimize(grid.P.data());
        }
    }
    state.counters["vertices/s"] = benchmark::Counter(
        double(s.vertices) * double(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["grids"] = double(s.leaves.size());
}
BENCHMARK(BM_Dice)->Unit(benchmark::kMillisecond);

void BM_DiceShade(benchmark::State& state) {
    const Setup& s = setup();
    Grid grid;
    ShadedGrid shaded;
    for (auto _ : state) {
        for (const Leaf& leaf : s.leaves) {
            grid.recycle();
            leaf.piece->dice(s.ctx, leaf.rate, grid);
            shade_grid(grid, s.sctx, shaded);
            benchmark::DoNotOptimize(shaded.raster.data());
        }
    }
    state.counters["vertices/s"] = benchmark::Counter(
        double(s.vertices) * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DiceShade)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
