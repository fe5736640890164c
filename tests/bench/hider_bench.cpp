// The hider and the film of one bucket on hair, without dicing or shading: a 16x16 bucket with a
// one-pixel filter pad (18x18 sampled pixels, PixelSamples 4x4, gaussian 2x2 like the pipeline
// benchmark) under a few hundred opaque ribbons (grids two vertices across, 17 rows, 0.6-2.4
// pixels wide, about a pixel per row, random directions and depths), sampled nearest first as
// the bucket loop does (Cook et al. 1987 stochastic sampling; the per-pixel depth early-outs
// of reyes/hider.h). BM_HiderSample: construct the hider, sample every grid, resolve (counters:
// micropolygons per second). BM_FilterPixels: filter_pixels of the resolved bucket. Only public
// API, so the same file builds against an older library for an A/B run.
// Run: build/tests/hider_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "reyes/film.h"
#include "reyes/hider.h"
#include "reyes/shade.h"
#include "reyes/util/hash.h"

namespace {

using namespace tress;

constexpr int k_x0 = 100, k_y0 = 200, k_size = 16, k_pad = 1;
constexpr int k_rows = 16;

/// Ribbons whose centre lines cross the bucket's sample region, sorted nearest first.
std::vector<std::unique_ptr<ShadedGrid>> make_ribbons(int count, uint64_t seed) {
    Pcg32 rng(seed);
    std::vector<std::unique_ptr<ShadedGrid>> grids;
    for (int n = 0; n < count; ++n) {
        auto g = std::make_unique<ShadedGrid>();
        g->nu = 2;
        g->nv = k_rows + 1;
        g->grid_id = uint64_t(n);
        const float angle = 6.2831853f * rng.next_float();
        const Vec2f dir(std::cos(angle), std::sin(angle)), side(-dir.y, dir.x);
        // The centre passes through the region; the ribbon runs k_rows pixels along dir.
        const Vec2f mid(k_x0 - k_pad + (k_size + 2 * k_pad) * rng.next_float(),
                        k_y0 - k_pad + (k_size + 2 * k_pad) * rng.next_float());
        const float z = 5.0f + 2.0f * rng.next_float();
        const float root = 2.4f, tip = 0.6f;
        for (int j = 0; j <= k_rows; ++j) {
            const float t = float(j) / k_rows;
            const float half = 0.5f * (root + (tip - root) * t);
            const float wave = 0.8f * std::sin(6.0f * t + angle);
            const Vec2f c = mid + dir * (float(j) - 0.5f * k_rows) + side * wave;
            const float zj = z + 0.01f * float(j);
            g->raster.push_back(Vec3f(c - side * half, zj));
            g->raster.push_back(Vec3f(c + side * half, zj));
        }
        g->Ci.assign(g->raster.size(), Color3f(0.35f, 0.22f, 0.12f));
        g->zmin = z;
        compute_band_bounds(*g);
        grids.push_back(std::move(g));
    }
    std::sort(grids.begin(), grids.end(),
              [](const auto& a, const auto& b) { return a->zmin < b->zmin; });
    return grids;
}

HiderSettings settings() {
    HiderSettings hs;
    hs.samples_x = hs.samples_y = 4;
    hs.seed = 7;
    hs.near_clip = 1e-3f;
    return hs;
}

void BM_HiderSample(benchmark::State& state) {
    const auto grids = make_ribbons(static_cast<int>(state.range(0)), 11);
    const HiderSettings hs = settings();
    for (auto _ : state) {
        BucketHider hider(hs, k_x0 - k_pad, k_y0 - k_pad, k_x0 + k_size + k_pad,
                          k_y0 + k_size + k_pad);
        uint64_t order = 0;
        for (const auto& g : grids) hider.sample(*g, order++);
        hider.resolve();
        benchmark::DoNotOptimize(hider.sample_value(k_x0, k_y0, 0));
    }
    state.counters["micropolygons"] = benchmark::Counter(
        double(grids.size()) * k_rows * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HiderSample)->Arg(200)->Arg(800);

void BM_FilterPixels(benchmark::State& state) {
    const auto grids = make_ribbons(200, 11);
    const HiderSettings hs = settings();
    BucketHider hider(hs, k_x0 - k_pad, k_y0 - k_pad, k_x0 + k_size + k_pad,
                      k_y0 + k_size + k_pad);
    uint64_t order = 0;
    for (const auto& g : grids) hider.sample(*g, order++);
    hider.resolve();
    FilmSettings film;
    film.filter = PixelFilter{FilterKind::gaussian, 2.0f, 2.0f};
    film.table = std::make_shared<const FilterTable>(film.filter);
    film.crop_x0 = k_x0;
    film.crop_y0 = k_y0;
    Image image;
    image.allocate(k_size, k_size, {"R", "G", "B", "A"});
    for (auto _ : state) {
        filter_pixels(hider, film, k_x0, k_y0, k_x0 + k_size, k_y0 + k_size, image);
        benchmark::DoNotOptimize(image.pixels.data());
    }
    state.counters["pixels"] = benchmark::Counter(
        double(k_size) * k_size * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FilterPixels);

}  // namespace

BENCHMARK_MAIN();
