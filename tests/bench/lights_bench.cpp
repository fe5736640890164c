// Benchmarks of the lights: environment table build time for 1k, 4k and 8k lat-long maps (both
// tables, rows in parallel), and the cost per sample / per pdf of every light after its per-point
// set-up, plus the set-up itself and light selection. The environment is sampled with uniformly
// random u (the worst case: every sample a random row of a 130 MB table) and in the integrator's
// pattern (shading points of 16 stratified samples, one by one and through sample_n, as
// throughput and as latency). Run:
//   build-lights/tests/lights_bench --benchmark_min_time=0.2
#include "lights/disk.h"
#include "lights/environment.h"
#include "lights/light_factory.h"
#include "lights/light_list.h"
#include "lights/rect.h"
#include "lights/sphere.h"
#include "reyes/util/hash.h"
#include "shading/sampler.h"

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>

#include <array>
#include <bit>
#include <span>
#include <vector>

namespace tress {
namespace {

// A sky gradient with noise and a small sun (the measured case of research/sampling_perf.md 1.7).
RgbImage sky_with_sun(int w, int h) {
    RgbImage img{w, h, RgbImage::Texels(size_t(w) * h * 3)};
    Pcg32 rng(1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float v = (y + 0.5f) / h, u = (x + 0.5f) / w;
            const float n = 1.0f + 0.2f * rng.next_float();
            float* c = &img.rgb[3 * (size_t(y) * w + x)];
            c[0] = (0.3f + 1.5f * (1.0f - v)) * n;
            c[1] = (0.4f + 1.2f * (1.0f - v)) * n;
            c[2] = (0.6f + 0.5f * v) * n;
            const float du = (u - 0.3f) * 2.0f, dv = v - 0.35f;
            if (du * du + dv * dv < sqr(3.0f / h)) c[0] = c[1] = c[2] = 5e4f;
        }
    return img;
}

std::unique_ptr<EnvironmentLight> make_env(int w) {
    EnvironmentLightDesc d;
    d.render_from_light = glm::rotate(Mat4f(1.0f), radians(-90.0f), Vec3f(1, 0, 0));
    return std::move(make_environment_light(d, sky_with_sun(w, w / 2), "bench").light);
}

const std::vector<Vec2f>& random_u() {
    static const std::vector<Vec2f> u = [] {
        std::vector<Vec2f> v(1 << 16);
        Pcg32 rng(7);
        for (Vec2f& x : v) x = {rng.next_float(), rng.next_float()};
        return v;
    }();
    return u;
}

void BM_EnvironmentTableBuild(benchmark::State& state) {
    const int w = static_cast<int>(state.range(0));
    const RgbImage img = sky_with_sun(w, w / 2);
    EnvironmentLightDesc d;
    for (auto _ : state) {
        state.PauseTiming();
        RgbImage copy = img;
        state.ResumeTiming();
        auto env = make_environment_light(d, std::move(copy), "bench");
        benchmark::DoNotOptimize(env.light.get());
        state.PauseTiming();
        env.light.reset();  // freeing 0.7 GB at 8k is not part of the build
        state.ResumeTiming();
    }
    state.SetLabel(fmt::format("{}x{}", w, w / 2));
}
BENCHMARK(BM_EnvironmentTableBuild)->Arg(1024)->Arg(4096)->Arg(8192)->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(3);

void env_sample(benchmark::State& state, LightTable table, bool with_pdf) {
    const auto env = make_env(static_cast<int>(state.range(0)));
    const auto& u = random_u();
    size_t i = 0;
    LightPoint lp;
    env->prepare(Vec3f(0.0f), lp);
    for (auto _ : state) {
        LightSample s;
        env->sample(lp, u[i++ & (u.size() - 1)], table, s);
        benchmark::DoNotOptimize(s);
        if (with_pdf) benchmark::DoNotOptimize(env->pdf(lp, s.wi, table));
    }
}
void BM_EnvironmentSample(benchmark::State& s) { env_sample(s, LightTable::full, false); }
void BM_EnvironmentSampleAndPdf(benchmark::State& s) { env_sample(s, LightTable::full, true); }
void BM_EnvironmentSampleAndPdfMis(benchmark::State& s) {
    env_sample(s, LightTable::mis_compensated, true);
}
BENCHMARK(BM_EnvironmentSample)->Arg(1024)->Arg(4096);
BENCHMARK(BM_EnvironmentSampleAndPdf)->Arg(1024)->Arg(4096);
BENCHMARK(BM_EnvironmentSampleAndPdfMis)->Arg(4096);

// The integrator's access pattern: shading point after shading point (each its own stream of
// Owen-scrambled Sobol points, shading/sampler.h), a handful of stratified samples each.
// Counters: `per_sample` is the time per sample (an iteration is one shading point).
constexpr int k_samples_per_point = 16;

// All the samples of one shading point through sample_n.
int draw_n(const EnvironmentLight& env, const LightPoint& lp, std::span<const Vec2f> u,
           LightTable table, std::span<LightSample> out) {
    return env.sample_n(lp, u, table, out);
}

std::array<Vec2f, k_samples_per_point> point_u(uint64_t point) {
    std::array<Vec2f, k_samples_per_point> u;
    const uint64_t seed = sample_stream(17, point, 0, 1);
    for (int i = 0; i < k_samples_per_point; ++i) u[i] = sobol_2d(uint32_t(i), seed);
    return u;
}

// batch: sample_n for the point's samples, else sample() one by one. dependent: the next
// point's u waits for this point's last pdf (the integrator's BSDF work between samples leaves
// the CPU no room to run ahead into the next sample's misses), so the time is a latency.
void env_points(benchmark::State& state, LightTable table, bool batch, bool dependent) {
    const auto env = make_env(static_cast<int>(state.range(0)));
    LightPoint lp;
    env->prepare(Vec3f(0.0f), lp);
    uint64_t point = 0;
    uint32_t carry = 0;
    for (auto _ : state) {
        std::array<Vec2f, k_samples_per_point> u = point_u(point++ & 0xffff);
        std::array<LightSample, k_samples_per_point> s;
        if (batch) {
            if (dependent)
                for (Vec2f& v : u) v.x = std::bit_cast<float>(std::bit_cast<uint32_t>(v.x) | carry);
            benchmark::DoNotOptimize(draw_n(*env, lp, u, table, s));
        } else {
            for (int i = 0; i < k_samples_per_point; ++i) {
                s[i] = LightSample{};
                if (dependent)
                    u[i].x = std::bit_cast<float>(std::bit_cast<uint32_t>(u[i].x) | carry);
                env->sample(lp, u[i], table, s[i]);
                carry = std::bit_cast<uint32_t>(s[i].pdf) >> 31;  // 0: pdf >= 0
            }
        }
        benchmark::DoNotOptimize(s);
        carry = std::bit_cast<uint32_t>(s[k_samples_per_point - 1].pdf) >> 31;
    }
    state.counters["per_sample"] = benchmark::Counter(
        k_samples_per_point, benchmark::Counter::kIsIterationInvariantRate |
                                 benchmark::Counter::kInvert);
}
void BM_EnvironmentPointsSample(benchmark::State& s) {
    env_points(s, LightTable(s.range(1)), false, false);
}
void BM_EnvironmentPointsSampleN(benchmark::State& s) {
    env_points(s, LightTable(s.range(1)), true, false);
}
void BM_EnvironmentPointsSampleLatency(benchmark::State& s) {
    env_points(s, LightTable(s.range(1)), false, true);
}
void BM_EnvironmentPointsSampleNLatency(benchmark::State& s) {
    env_points(s, LightTable(s.range(1)), true, true);
}
// Args: map width, table (0 full, 1 MIS-compensated).
BENCHMARK(BM_EnvironmentPointsSample)->Args({1024, 0})->Args({4096, 0})->Args({4096, 1});
BENCHMARK(BM_EnvironmentPointsSampleN)->Args({1024, 0})->Args({4096, 0})->Args({4096, 1});
BENCHMARK(BM_EnvironmentPointsSampleLatency)->Args({4096, 0})->Args({4096, 1});
BENCHMARK(BM_EnvironmentPointsSampleNLatency)->Args({4096, 0})->Args({4096, 1});

// sample_n over uniformly random u, 16 at a time (the random-u benchmark, batched).
void BM_EnvironmentSampleNRandom(benchmark::State& state) {
    const auto env = make_env(static_cast<int>(state.range(0)));
    const auto& u = random_u();
    LightPoint lp;
    env->prepare(Vec3f(0.0f), lp);
    size_t i = 0;
    for (auto _ : state) {
        std::array<LightSample, k_samples_per_point> s;
        benchmark::DoNotOptimize(draw_n(
            *env, lp, std::span<const Vec2f>(&u[i], k_samples_per_point), LightTable::full, s));
        benchmark::DoNotOptimize(s);
        i = (i + k_samples_per_point) & (u.size() - 1);
    }
    state.counters["per_sample"] = benchmark::Counter(
        k_samples_per_point, benchmark::Counter::kIsIterationInvariantRate |
                                 benchmark::Counter::kInvert);
}
BENCHMARK(BM_EnvironmentSampleNRandom)->Arg(4096);

void BM_EnvironmentPdf(benchmark::State& state) {
    const auto env = make_env(4096);
    std::vector<Vec3f> dirs;
    Pcg32 rng(3);
    for (int k = 0; k < 4096; ++k) {
        const float z = 1.0f - 2.0f * rng.next_float(), phi = k_two_pi * rng.next_float();
        dirs.push_back({safe_sqrt(1 - z * z) * std::cos(phi), safe_sqrt(1 - z * z) * std::sin(phi), z});
    }
    size_t i = 0;
    for (auto _ : state) benchmark::DoNotOptimize(env->pdf({}, dirs[i++ & 4095], LightTable::full));
}
BENCHMARK(BM_EnvironmentPdf);

void BM_EnvironmentRadiance(benchmark::State& state) {
    const auto env = make_env(4096);
    Vec3f d = glm::normalize(Vec3f(0.3f, 0.4f, 0.5f));
    for (auto _ : state) {
        benchmark::DoNotOptimize(env->radiance(d));
        d.x += 1e-4f;
    }
}
BENCHMARK(BM_EnvironmentRadiance);

std::unique_ptr<Light> area(LightKind kind) {
    AreaLightDesc d;
    d.shape = kind;
    d.render_from_light = glm::translate(Mat4f(1.0f), Vec3f(0.3f, -0.2f, 2.0f)) *
                          glm::scale(Mat4f(1.0f), Vec3f(1.5f, 0.8f, kind == LightKind::sphere ? 1.5f : 1.0f));
    d.render_from_light = d.render_from_light * glm::rotate(Mat4f(1.0f), k_pi, Vec3f(1, 0, 0));
    if (kind == LightKind::sphere)
        d.render_from_light = glm::translate(Mat4f(1.0f), Vec3f(0.3f, -0.2f, 2.0f));
    return std::move(make_area_light(d).light);
}

void area_prepare(benchmark::State& state, LightKind kind) {
    const auto light = area(kind);
    Vec3f p(0.0f);
    for (auto _ : state) {
        LightPoint lp;
        benchmark::DoNotOptimize(light->prepare(p, lp));
        benchmark::DoNotOptimize(lp);
        p.x += 1e-6f;
    }
}
void area_sample(benchmark::State& state, LightKind kind) {
    const auto light = area(kind);
    LightPoint lp;
    light->prepare(Vec3f(0.0f), lp);
    const auto& u = random_u();
    size_t i = 0;
    for (auto _ : state) {
        LightSample s;
        benchmark::DoNotOptimize(light->sample(lp, u[i++ & (u.size() - 1)], LightTable::full, s));
        benchmark::DoNotOptimize(s);
    }
}
// A shading point's 16 samples through sample_n (what the integrator calls); `per_sample`.
void area_sample_n(benchmark::State& state, LightKind kind) {
    const auto light = area(kind);
    LightPoint lp;
    light->prepare(Vec3f(0.0f), lp);
    const auto& u = random_u();
    std::array<LightSample, k_samples_per_point> out;
    size_t i = 0;
    for (auto _ : state) {
        const std::span<const Vec2f> numbers(&u[i], k_samples_per_point);
        i = (i + k_samples_per_point) & (u.size() - 1);
        benchmark::DoNotOptimize(light->sample_n(lp, numbers, LightTable::full, out));
        benchmark::DoNotOptimize(out);
    }
    state.counters["per_sample"] = benchmark::Counter(
        k_samples_per_point, benchmark::Counter::kIsIterationInvariantRate |
                                 benchmark::Counter::kInvert);
}
void area_pdf(benchmark::State& state, LightKind kind) {
    const auto light = area(kind);
    LightPoint lp;
    light->prepare(Vec3f(0.0f), lp);
    std::vector<Vec3f> dirs;
    for (const Vec2f& u : random_u()) {
        LightSample s;
        if (light->sample(lp, u, LightTable::full, s)) dirs.push_back(s.wi);
        if (dirs.size() == 4096) break;
    }
    size_t i = 0;
    for (auto _ : state) benchmark::DoNotOptimize(light->pdf(lp, dirs[i++ & 4095], LightTable::full));
}
void BM_RectPrepare(benchmark::State& s) { area_prepare(s, LightKind::rect); }
void BM_RectSample(benchmark::State& s) { area_sample(s, LightKind::rect); }
void BM_RectSampleN(benchmark::State& s) { area_sample_n(s, LightKind::rect); }
void BM_RectPdf(benchmark::State& s) { area_pdf(s, LightKind::rect); }
void BM_DiskPrepare(benchmark::State& s) { area_prepare(s, LightKind::disk); }
void BM_DiskSample(benchmark::State& s) { area_sample(s, LightKind::disk); }
void BM_DiskPdf(benchmark::State& s) { area_pdf(s, LightKind::disk); }
void BM_SpherePrepare(benchmark::State& s) { area_prepare(s, LightKind::sphere); }
void BM_SphereSample(benchmark::State& s) { area_sample(s, LightKind::sphere); }
void BM_SpherePdf(benchmark::State& s) { area_pdf(s, LightKind::sphere); }
BENCHMARK(BM_RectPrepare);
BENCHMARK(BM_RectSample);
BENCHMARK(BM_RectSampleN);
BENCHMARK(BM_RectPdf);
BENCHMARK(BM_DiskPrepare);
BENCHMARK(BM_DiskSample);
BENCHMARK(BM_DiskPdf);
BENCHMARK(BM_SpherePrepare);
BENCHMARK(BM_SphereSample);
BENCHMARK(BM_SpherePdf);

void BM_LightSelection(benchmark::State& state) {
    std::vector<std::unique_ptr<Light>> v;
    for (int k = 0; k < state.range(0); ++k) {
        AreaLightDesc d;
        d.shape = k % 3 == 0 ? LightKind::rect : k % 3 == 1 ? LightKind::disk : LightKind::sphere;
        d.render_from_light = glm::translate(Mat4f(1.0f), Vec3f(float(k % 4), float(k / 4), 3.0f)) *
                              glm::rotate(Mat4f(1.0f), k_pi, Vec3f(1, 0, 0));
        v.push_back(std::move(make_area_light(d).light));
    }
    const LightList lights(std::move(v));
    LightSelector sel;
    Vec3f p(0.0f);
    for (auto _ : state) {
        sel.prepare(lights, p);
        float pmf;
        benchmark::DoNotOptimize(sel.choose(0.37f, pmf));
        p.x += 1e-6f;
    }
}
BENCHMARK(BM_LightSelection)->Arg(1)->Arg(8)->Arg(32);

}  // namespace
}  // namespace tress

BENCHMARK_MAIN();
