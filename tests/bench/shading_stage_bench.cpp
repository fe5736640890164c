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
//   embree1, embree1M, tress_query     the same rays replayed: plain Embree, the scene's query
//   shading/embree                     the ratio (target <= 1.7), against the faster
//                                      plain replay
//   Mrays/s                            shadow rays cast per second of shading
// The first benchmark argument picks the integrator's ray batching: 0 grid (default), 1 one call
// per vertex, 2 one rtcOccluded1 per ray (those two only with SHADING_BENCH_ALL_BATCHING=1); the
// second the occlusion scene: 0 the session-2 flat Bezier curves at Embree's fixed rate of 4, 1
// the default OcclusionBuildOptions (each variant records its own rays). Run:
//   build-occ/tests/shading_stage_bench --benchmark_repetitions=3
// SHADING_BENCH_RES overrides the image size (default 200), SHADING_BENCH_SAMPLES the light and
// BSDF samples per light (default 8 each).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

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
    return "Format " + std::to_string(res) + " " + std::to_string(res) + " 1\n" +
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
// (flat Bezier curves at Embree's fixed rate of 4 quads), 1 the default OcclusionBuildOptions.
OcclusionBuildOptions occluder_options(int variant) {
    OcclusionBuildOptions o;
    if (variant == 0) {
        o.curves = CurveOccluders::bezier;
        o.bezier_rate = 4;
    }
    return o;
}

struct Bench {
    ShadowRayRecorder recorder;
};

Bench& bench(bool environment, int variant) {
    static Bench* benches[2][2] = {{nullptr, nullptr}, {nullptr, nullptr}};
    Bench*& b = benches[environment ? 1 : 0][variant];
    if (b) return *b;
    b = new Bench;
    const Scene scene = load(environment);
    // The recorded render uses the default batching: the rays are the same for every batching.
    OcclusionScene::override_build_options(occluder_options(variant));
    ShadowRayRecorder::install(&b->recorder);
    RenderSettings rs;
    rs.threads = 1;
    render(scene, rs);
    ShadowRayRecorder::install(nullptr);
    OcclusionScene::override_build_options(std::nullopt);
    if (!b->recorder.has_scene() || b->recorder.rays().empty()) std::abort();
    return *b;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double stat_seconds(const std::map<std::string, stats::Value>& snap, const char* name) {
    auto it = snap.find(name);
    return it == snap.end() ? 0.0 : it->second.value * 1e-9;
}

void BM_ShadingStage(benchmark::State& state, bool environment) {
    const int variant = static_cast<int>(state.range(1));
    Bench& b = bench(environment, variant);
    const auto batching = static_cast<RayBatching>(state.range(0));
    state.SetLabel(variant == 0 ? "bezier rate 4 (session 2)" : "default occluders");
    double shading = 0, integrator = 0, rays_time = 0, embree1 = 0, embree1m = 0, query = 0;
    int64_t rays = 0, occluded_plain = 0;
    std::vector<Color3f> results(b.recorder.rays().size());
    for (auto _ : state) {
        state.PauseTiming();
        const Scene scene = load(environment);
        state.ResumeTiming();
        Integrator::override_batching(batching);
        OcclusionScene::override_build_options(occluder_options(variant));
        stats::reset();
        RenderSettings rs;
        rs.threads = 1;
        render(scene, rs);
        OcclusionScene::override_build_options(std::nullopt);
        Integrator::override_batching(std::nullopt);
        const auto snap = stats::snapshot();
        shading += stat_seconds(snap, "time/shading");
        integrator += stat_seconds(snap, "time/integrator");
        rays_time += stat_seconds(snap, "time/shadow rays");
        rays += snap.at("integrator/shadow rays cast").value;
        // The same rays through Embree alone, then through the scene's own query.
        auto t0 = std::chrono::steady_clock::now();
        occluded_plain = b.recorder.trace_embree_single();
        embree1 += seconds_since(t0);
        t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(b.recorder.trace_embree_stream());
        embree1m += seconds_since(t0);
        t0 = std::chrono::steady_clock::now();
        b.recorder.trace_scene(results.data());
        query += seconds_since(t0);
    }
    const double n = double(state.iterations());
    auto avg = [&](double x) { return benchmark::Counter(x / n); };
    state.counters["shading"] = avg(shading);
    state.counters["integrator"] = avg(integrator);
    state.counters["rays_traced"] = avg(rays_time);
    state.counters["embree1"] = avg(embree1);
    state.counters["embree1M"] = avg(embree1m);
    state.counters["tress_query"] = avg(query);
    state.counters["shading/embree"] = shading / std::min(embree1, embree1m);
    state.counters["Mrays/s"] = rays / std::max(shading, 1e-9) * 1e-6;
    state.counters["rays"] = double(rays) / n;
    state.counters["recorded"] = double(b.recorder.rays().size());
    state.counters["occluded_plain"] =
        double(occluded_plain) / std::max<double>(1.0, double(b.recorder.rays().size()));
}

// Grid batching with both occluder variants; SHADING_BENCH_ALL_BATCHING=1 adds per-vertex and
// per-ray batching (default occluders).
void stage_args(benchmark::internal::Benchmark* b) {
    b->ArgNames({"batching", "occluders"});
    b->Args({0, 0})->Args({0, 1});
    if (std::getenv("SHADING_BENCH_ALL_BATCHING")) b->Args({1, 1})->Args({2, 1});
    b->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
}

BENCHMARK_CAPTURE(BM_ShadingStage, environment, true)->Apply(stage_args);
BENCHMARK_CAPTURE(BM_ShadingStage, rect, false)->Apply(stage_args);

// SHADING_BENCH_IMAGES=dir with SHADING_BENCH_IMAGE_SCENES=a.rib:b.rib renders each scene (its
// own settings, all threads) with both occluder variants into dir/<name>_bezier4.exr and
// dir/<name>_default.exr, for `tress compare`, instead of running the benchmarks.
int render_images(const std::string& dir, const std::string& scenes) {
    int failures = 0;
    size_t start = 0;
    while (start < scenes.size()) {
        const size_t end = std::min(scenes.find(':', start), scenes.size());
        const std::filesystem::path rib = scenes.substr(start, end - start);
        start = end + 1;
        for (int variant : {0, 1}) {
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
            OcclusionScene::override_build_options(occluder_options(variant));
            const Image image = render(scene, RenderSettings{});
            OcclusionScene::override_build_options(std::nullopt);
            std::filesystem::current_path(cwd);
            const std::string out = (std::filesystem::path(dir) /
                                     (rib.stem().string() +
                                      (variant == 0 ? "_bezier4.exr" : "_default.exr")))
                                        .string();
            if (auto err = write_image(image, out, OutputOptions{})) {
                std::fprintf(stderr, "%s\n", err->c_str());
                ++failures;
            } else {
                std::printf("%s\n", out.c_str());
            }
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
