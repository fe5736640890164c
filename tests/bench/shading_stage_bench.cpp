// The direct-lighting stage against Embree alone (issue #5's benchmark). Two scenes: the default
// look-dev groom (4000 wavy strands, scenes/assets/default_hair.rib.gz) on the exact head sphere,
// lit by the studio dome (environment) or by one rectangle light, both with shadows and mis.
// Setup renders each once on one thread with a ShadowRayRecorder installed, which keeps every
// shadow ray the integrator cast and the Embree scene it cast them into. Each benchmark then
// renders again (recorder off) on one thread and reads the per-stage times of --stats
// (time/shading contains time/integrator, which contains time/shadow rays), and replays the
// recorded rays through plain rtcOccluded1 and rtcOccluded1M calls (no filter) and through the
// occlusion scene's own query (filter, skip keys). Counters, seconds per render unless named:
//   shading, integrator, rays_traced   the render's stage times (one thread)
//   pilot                              time/mis pilot: choosing the mis splits (in integrator)
//   pilots_run, pilot_lookups          shared pilots computed, and grid-light pairs that asked
//   embree1, embree1M, tress_query     the same rays replayed: plain Embree, the scene's query
//   shading/embree                     the ratio (target <= 1.7), against the faster
//                                      plain replay
//   Mrays/s                            shadow rays cast per second of shading
//   cpu_shading, cpu_embree, cpu_ratio the same ratio in process CPU seconds (for a loaded
//                                      machine: the render's CPU time split by the wall-time
//                                      share of time/shading, the faster replay's CPU time)
// The first benchmark argument picks the integrator's ray batching: 0 grid (default), 1 one call
// per vertex, 2 one rtcOccluded1 per ray (those two only with SHADING_BENCH_ALL_BATCHING=1); the
// second the occlusion scene: 0 the session-2 flat Bezier curves at Embree's fixed rate of 4, 1
// the default OcclusionBuildOptions, 2 rate 8, 3-7 (with SHADING_BENCH_ALL_OCCLUDERS=1) build
// quality low / high, ROBUST, COMPACT, flat Bezier at rate 16 (the default of sessions 3-9; each
// variant records its own rays); the third the mis pilot: 1 shared between grids (default), 0 the
// session-4 pilot per grid. Run:
//   build-occ/tests/shading_stage_bench --benchmark_repetitions=3
// SHADING_BENCH_RES overrides the image size (default 200), SHADING_BENCH_SAMPLES the light and
// BSDF samples per light (default 8 each), SHADING_BENCH_ROULETTE the shadow-ray roulette's
// fraction (Option "tress" "float shadowroulette"; 0: off, every sample's ray traced, so that
// the ratio compares the shading stage with Embree on all the rays its estimate needs).
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "reyes/output.h"
#include "reyes/render.h"
#include "reyes/scene_builder.h"
#include "reyes/util/diagnostics.h"
#include "reyes/util/stats.h"
#include "shading/integrator.h"
#include "shading/occlusion.h"

namespace {

using namespace tress;

int env_int(const char* name, int fallback) {
    const char* v = std::getenv(name);
    return v ? std::max(1, std::atoi(v)) : fallback;
}

std::string scenes_dir() {
    return (std::filesystem::path(__FILE__).parent_path() / "../../scenes").lexically_normal();
}

std::string scene_rib(bool environment) {
    const std::string dir = scenes_dir();
    const int res = env_int("SHADING_BENCH_RES", 200);
    const int samples = env_int("SHADING_BENCH_SAMPLES", 8);
    const std::string light =
        environment ? "AttributeBegin\n Rotate -90 1 0 0\n Light \"PxrDomeLight\" \"studio\" "
                      "\"string lightColorMap\" \"" + dir + "/assets/hdri/studio.exr\"\n"
                      "AttributeEnd\n"
                    : "AttributeBegin\n Rotate 35 1 0 0\n Rotate -30 0 1 0\n Translate 0 0 -3\n"
                      " Scale 1.5 1.5 1\n Light \"PxrRectLight\" \"key\" \"float intensity\" [6] "
                      "\"int camera\" [0]\nAttributeEnd\n";
    const char* roulette = std::getenv("SHADING_BENCH_ROULETTE");
    const std::string option =
        roulette ? std::string("Option \"tress\" \"float shadowroulette\" [") + roulette + "]\n"
                 : "";
    return option + "Format " + std::to_string(res) + " " + std::to_string(res) + " 1\n" +
           "PixelSamples 4 4\nPixelFilter \"gaussian\" 2 2\nShadingRate 1\n"
           "Projection \"perspective\" \"fov\" 32\nTranslate 0 -0.15 6.5\nRotate -12 1 0 0\n"
           "Rotate 25 0 1 0\nWorldBegin\n" + light +
           "Attribute \"tress\" \"int lightsamples\" [" + std::to_string(samples) +
           "] \"int bsdfsamples\" [" + std::to_string(samples) + "]\n"
           "AttributeBegin\n Bxdf \"PxrDiffuse\" \"skin\" \"color diffuseColor\" [0.6 0.45 0.38]\n"
           " Sphere 0.98 -0.98 0.98 360\nAttributeEnd\n"
           "AttributeBegin\n Bxdf \"hair\" \"brown\" \"color colorR\" [0.9 0.8 0.7] "
           "\"color colorTT\" [0.8 0.5 0.3] \"color colorTRT\" [0.7 0.4 0.2] \"float glint\" [1.5]\n"
           " ReadArchive \"" + dir + "/assets/default_hair.rib.gz\"\nAttributeEnd\nWorldEnd\n";
}

// A freshly loaded scene per render (loading is not part of any stage time).
Scene load(bool environment) {
    Diagnostics diag;
    diag.set_print(false);
    Scene scene;
    if (!load_scene_string(scene_rib(environment), "shading_stage_bench.rib", {}, diag, scene))
        std::abort();
    return scene;
}

// The occlusion scene's build options (the benchmark's second argument): 0 the session-2 scene
// (flat Bezier curves at Embree's fixed rate of 4 quads), 1 the default OcclusionBuildOptions,
// 2 rate 8, and with SHADING_BENCH_ALL_OCCLUDERS=1 the build flags on the default: 3 quality
// low, 4 quality high, 5 RTC_SCENE_FLAG_ROBUST, 6 RTC_SCENE_FLAG_COMPACT, 7 flat Bezier curves
// at rate 16 (the default until session 10, when linear chords replaced it).
constexpr int k_variants = 8;
OcclusionBuildOptions occluder_options(int variant) {
    OcclusionBuildOptions o;
    switch (variant) {
    case 0: o.curves = CurveOccluders::bezier; o.bezier_rate = 4; break;
    case 2: o.curves = CurveOccluders::bezier; o.bezier_rate = 8; break;
    case 3: o.quality = OcclusionBuildQuality::low; break;
    case 4: o.quality = OcclusionBuildQuality::high; break;
    case 5: o.robust = true; break;
    case 6: o.compact = true; break;
    case 7: o.curves = CurveOccluders::bezier; break;
    default: break;
    }
    return o;
}

const char* variant_name(int variant) {
    static const char* names[k_variants] = {"bezier rate 4 (session 2)", "default occluders",
                                            "bezier rate 8", "build quality low",
                                            "build quality high", "robust", "compact",
                                            "bezier rate 16"};
    return variant >= 0 && variant < k_variants ? names[variant] : "?";
}

struct Bench {
    ShadowRayRecorder recorder;
};

Bench& bench(bool environment, int variant, bool shared_pilot) {
    static Bench* benches[2][k_variants][2] = {};
    Bench*& b = benches[environment ? 1 : 0][variant][shared_pilot ? 1 : 0];
    if (b) return *b;
    b = new Bench;
    Scene scene = load(environment);
    // The recorded render uses the default batching: the rays are the same for every batching
    // (not for every pilot: each pilot records its own).
    scene.options.occlusion = occluder_options(variant);
    ShadowRayRecorder::install(&b->recorder);
    RenderSettings rs;
    rs.threads = 1;
    rs.shared_mis_pilot = shared_pilot;
    render(scene, rs);
    ShadowRayRecorder::install(nullptr);
    if (!b->recorder.has_scene() || b->recorder.rays().empty()) std::abort();
    return *b;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// CPU seconds of the whole process (the one-thread render runs on a TBB worker).
double process_cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double stat_seconds(const std::map<std::string, stats::Value>& snap, const char* name) {
    auto it = snap.find(name);
    return it == snap.end() ? 0.0 : it->second.value * 1e-9;
}

void BM_ShadingStage(benchmark::State& state, bool environment) {
    const int variant = static_cast<int>(state.range(1));
    const bool shared_pilot = state.range(2) != 0;
    Bench& b = bench(environment, variant, shared_pilot);
    const auto batching = static_cast<RayBatching>(state.range(0));
    state.SetLabel(std::string(variant_name(variant)) +
                   (shared_pilot ? "" : ", session-4 pilot per grid"));
    double shading = 0, integrator = 0, pilot = 0, rays_time = 0, embree1 = 0, embree1m = 0, query = 0;
    double cpu_shading = 0, cpu_embree1 = 0, cpu_embree1m = 0;
    int64_t rays = 0, occluded_plain = 0, pilots_run = 0, pilot_lookups = 0;
    std::vector<Color3f> results(b.recorder.rays().size());
    for (auto _ : state) {
        state.PauseTiming();
        Scene scene = load(environment);
        scene.options.occlusion = occluder_options(variant);
        state.ResumeTiming();
        stats::reset();
        RenderSettings rs;
        rs.threads = 1;
        rs.ray_batching = batching;
        rs.shared_mis_pilot = shared_pilot;
        double c0 = process_cpu_seconds();
        const auto r0 = std::chrono::steady_clock::now();
        render(scene, rs);
        const double wall_render = seconds_since(r0);
        const double cpu_render = process_cpu_seconds() - c0;
        const auto snap = stats::snapshot();
        shading += stat_seconds(snap, "time/shading");
        // CPU seconds of shading: the render's CPU time split by the stage's share of its wall
        // time (preemption on a loaded machine falls on every stage alike).
        cpu_shading += cpu_render * stat_seconds(snap, "time/shading") /
                       std::max(wall_render, 1e-9);
        integrator += stat_seconds(snap, "time/integrator");
        pilot += stat_seconds(snap, "time/mis pilot");
        rays_time += stat_seconds(snap, "time/shadow rays");
        rays += snap.at("integrator/shadow rays cast").value;
        auto count = [&](const char* name) {
            auto it = snap.find(name);
            return it == snap.end() ? int64_t{0} : it->second.value;
        };
        pilots_run += count("integrator/mis pilots run");
        pilot_lookups += count("integrator/mis pilot look-ups (grid and light)");
        // The same rays through Embree alone, then through the scene's own query.
        auto t0 = std::chrono::steady_clock::now();
        c0 = process_cpu_seconds();
        occluded_plain = b.recorder.trace_embree_single();
        embree1 += seconds_since(t0);
        cpu_embree1 += process_cpu_seconds() - c0;
        t0 = std::chrono::steady_clock::now();
        c0 = process_cpu_seconds();
        benchmark::DoNotOptimize(b.recorder.trace_embree_stream());
        embree1m += seconds_since(t0);
        cpu_embree1m += process_cpu_seconds() - c0;
        t0 = std::chrono::steady_clock::now();
        b.recorder.trace_scene(results.data());
        query += seconds_since(t0);
    }
    const double n = double(state.iterations());
    auto avg = [&](double x) { return benchmark::Counter(x / n); };
    state.counters["shading"] = avg(shading);
    state.counters["integrator"] = avg(integrator);
    state.counters["pilot"] = avg(pilot);
    state.counters["rays_traced"] = avg(rays_time);
    state.counters["embree1"] = avg(embree1);
    state.counters["embree1M"] = avg(embree1m);
    state.counters["tress_query"] = avg(query);
    state.counters["shading/embree"] = shading / std::min(embree1, embree1m);
    state.counters["cpu_shading"] = avg(cpu_shading);
    state.counters["cpu_embree"] = avg(std::min(cpu_embree1, cpu_embree1m));
    state.counters["cpu_ratio"] = cpu_shading / std::max(std::min(cpu_embree1, cpu_embree1m), 1e-9);
    state.counters["Mrays/s"] = rays / std::max(shading, 1e-9) * 1e-6;
    state.counters["rays"] = double(rays) / n;
    state.counters["pilots_run"] = double(pilots_run) / n;
    state.counters["pilot_lookups"] = double(pilot_lookups) / n;
    state.counters["recorded"] = double(b.recorder.rays().size());
    state.counters["occluded_plain"] =
        double(occluded_plain) / std::max<double>(1.0, double(b.recorder.rays().size()));
}

// Grid batching with occluder variants 0-2 (3-7 with SHADING_BENCH_ALL_OCCLUDERS=1);
// SHADING_BENCH_ALL_BATCHING=1 adds per-vertex and per-ray batching (default occluders). The third
// argument is the mis pilot: 1 the shared pilots (default), 0 the session-4 pilot on each grid's
// own vertices (RenderSettings::shared_mis_pilot), run on the default occluders for the
// before/after ratio in one process.
void stage_args(benchmark::internal::Benchmark* b) {
    b->ArgNames({"batching", "occluders", "shared_pilot"});
    b->Args({0, 0, 1})->Args({0, 1, 0})->Args({0, 1, 1})->Args({0, 2, 1});
    if (std::getenv("SHADING_BENCH_ALL_OCCLUDERS"))
        for (int v = 3; v < k_variants; ++v) b->Args({0, v, 1});
    if (std::getenv("SHADING_BENCH_ALL_BATCHING")) b->Args({1, 1, 1})->Args({2, 1, 1});
    b->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
}

BENCHMARK_CAPTURE(BM_ShadingStage, environment, true)->Apply(stage_args);
BENCHMARK_CAPTURE(BM_ShadingStage, rect, false)->Apply(stage_args);

// SHADING_BENCH_IMAGES=dir with SHADING_BENCH_IMAGE_SCENES=a.rib:b.rib renders each scene (its
// own settings, all threads) with the occluder variants of SHADING_BENCH_IMAGE_VARIANTS (a
// comma-separated list of the second argument's values; default "0,1") into
// dir/<name>_bezier4.exr (0), dir/<name>_default.exr (1) and dir/<name>_v<N>.exr (others), for
// `tress compare`, instead of running the benchmarks. SHADING_BENCH_LIGHT_SAMPLES=n acts as
// `--light-samples n`. Each render prints its wall time and shadow-ray statistics (the lit frame
// of lighting_bench.sh, saved with KEEP=dir, measures the occluder variants this way).
int render_images(const std::string& dir, const std::string& scenes) {
    std::vector<int> variants;
    const char* list = std::getenv("SHADING_BENCH_IMAGE_VARIANTS");
    for (const char* c = list ? list : "0,1"; *c;) {
        char* end = nullptr;
        const long v = std::strtol(c, &end, 10);
        if (end == c || v < 0 || v >= k_variants) {
            std::fprintf(stderr, "SHADING_BENCH_IMAGE_VARIANTS: bad list \"%s\"\n", list);
            return 1;
        }
        variants.push_back(static_cast<int>(v));
        c = *end == ',' ? end + 1 : end;
    }
    const int light_samples = env_int("SHADING_BENCH_LIGHT_SAMPLES", 0);
    int failures = 0;
    size_t start = 0;
    while (start < scenes.size()) {
        const size_t end = std::min(scenes.find(':', start), scenes.size());
        const std::filesystem::path rib = scenes.substr(start, end - start);
        start = end + 1;
        for (int variant : variants) {
            Diagnostics diag;
            Scene scene;
            // Relative asset paths in the RIB are relative to its folder.
            const auto cwd = std::filesystem::current_path();
            std::filesystem::current_path(std::filesystem::absolute(rib).parent_path());
            const bool ok = load_scene(rib.filename().string(), {}, diag, scene);
            if (!ok) {
                std::filesystem::current_path(cwd);
                ++failures;
                break;
            }
            if (light_samples > 0) scene.options.light_samples_override = light_samples;
            scene.options.occlusion = occluder_options(variant);
            stats::reset();
            const auto t0 = std::chrono::steady_clock::now();
            const Image image = render(scene, RenderSettings{});
            const double wall = seconds_since(t0);
            std::filesystem::current_path(cwd);
            const auto snap = stats::snapshot();
            auto value = [&](const char* name) {
                auto it = snap.find(name);
                return it == snap.end() ? 0.0 : double(it->second.value);
            };
            const double rays = value("integrator/shadow rays cast");
            std::printf("%s [%s]: wall %.2f s, shading %.2f thread-s, shadow rays %.2f thread-s, "
                        "%.0f rays, %.3f us/ray\n",
                        rib.filename().c_str(), variant_name(variant), wall,
                        value("time/shading") * 1e-9, value("time/shadow rays") * 1e-9, rays,
                        value("time/shadow rays") * 1e-3 / std::max(rays, 1.0));
            const std::string suffix = variant == 0   ? "_bezier4.exr"
                                       : variant == 1 ? "_default.exr"
                                                      : "_v" + std::to_string(variant) + ".exr";
            const std::string out =
                (std::filesystem::path(dir) / (rib.stem().string() + suffix)).string();
            if (auto err = write_image(image, out, OutputOptions{})) {
                std::fprintf(stderr, "%s\n", err->c_str());
                ++failures;
            } else {
                std::printf("%s\n", out.c_str());
            }
            std::fflush(stdout);
        }
    }
    return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    const char* images = std::getenv("SHADING_BENCH_IMAGES");
    const char* scenes = std::getenv("SHADING_BENCH_IMAGE_SCENES");
    if (images && scenes) return render_images(images, scenes);
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
