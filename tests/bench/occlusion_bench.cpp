// Shadow-ray throughput of the occlusion scene on a dense hair occluder: a unit-sphere head (an
// exact sphere) with 50,000 strands of 5 cubic Bezier segments (length ~1, width 3 mm at the root
// tapering to 0.9 mm, droop and a small wave), built through CurveData and
// CurvesPrimitive::add_occluders like a render. Rays start on fibre surfaces (make_shadow_ray
// with the hair width and the segment's skip key). Incoherent: every ray its own uniform
// direction. Grid-coherent: REYES order, grids of 16 vertices along one strand all toward the
// same 16 light directions, traced per light sample (16 vertices, one direction). Each is traced
// one rtcOccluded1 call at a time, as rtcOccluded1M streams (incoherent / coherent flag) and as
// rtcOccluded8 packets (path 0..3), with and without skip keys (skip 1/0), on scene variants
// (argument "scene", the label names it): linear chords at several chord tolerances, flat Bezier
// curves at fixed and adaptive tessellation rates, and Embree's build quality / COMPACT / ROBUST
// flags. Reports rays/s per thread (CPU time of the tracing thread), the fraction of rays whose
// occlusion differs from the reference scene's (chords within 0.1 radius of the curve), and for
// the builds the Embree memory and curve primitive count.
// Run: build/tests/occlusion_bench (--benchmark_filter=... to pick; OCC_BENCH_STRANDS overrides
// the strand count).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "reyes/basis.h"
#include "reyes/curves.h"
#include "reyes/quadrics.h"
#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"
#include "shading/occlusion.h"

namespace {

using namespace tress;

constexpr int k_segments = 5;
constexpr int k_rays = 1 << 16;
constexpr int k_grid_vertices = 16, k_grid_samples = 16;

int strand_count() {
    const char* env = std::getenv("OCC_BENCH_STRANDS");
    return env ? std::max(1, std::atoi(env)) : 50000;
}

// The occlusion scene variants compared (the benchmarks' "scene" argument).
struct Variant {
    const char* name;
    OcclusionBuildOptions options;
};

OcclusionBuildOptions linear_options(float tolerance, int max_chords = 16) {
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::linear;
    o.chord_tolerance = tolerance;
    o.max_chords = max_chords;
    return o;
}

OcclusionBuildOptions bezier_options() {
    OcclusionBuildOptions o;
    o.curves = CurveOccluders::bezier;
    return o;
}

template <typename F>
OcclusionBuildOptions with(OcclusionBuildOptions o, F f) {
    f(o);
    return o;
}

OcclusionBuildOptions bezier_rate(int rate) {
    OcclusionBuildOptions o = bezier_options();
    o.bezier_rate = rate;
    return o;
}

OcclusionBuildOptions bezier_adaptive(float tolerance) {
    OcclusionBuildOptions o = bezier_options();
    o.bezier_rate = 0;
    o.chord_tolerance = tolerance;
    return o;
}

// Variant 1 (linear chords within 0.1 radius of the curve, up to 64 per segment) is the accuracy
// reference.
constexpr int k_reference = 1;
// The scene of the default OcclusionBuildOptions.
constexpr int k_default = 11;

const std::vector<Variant>& variants() {
    static const std::vector<Variant> v = {
        {"bezier rate 4 (session 2)", bezier_rate(4)},
        {"linear tol 0.1, <= 64 chords (reference)", linear_options(0.1f, 64)},
        {"linear tol 0.5", linear_options(0.5f)},
        {"linear 4 chords", linear_options(0.0f, 4)},
        {"bezier rate 2", bezier_rate(2)},
        {"bezier rate 8", bezier_rate(8)},
        {"bezier rate 16", bezier_rate(16)},
        {"bezier adaptive tol 0.25", bezier_adaptive(0.25f)},
        {"bezier adaptive tol 0.5", bezier_adaptive(0.5f)},
        {"bezier adaptive tol 1", bezier_adaptive(1.0f)},
        {"linear tol 1", linear_options(1.0f)},
        {"default options", OcclusionBuildOptions{}},
        {"bezier quality low", with(bezier_options(), [](auto& o) {
             o.quality = OcclusionBuildQuality::low; })},
        {"bezier quality high", with(bezier_options(), [](auto& o) {
             o.quality = OcclusionBuildQuality::high; })},
        {"bezier compact", with(bezier_options(), [](auto& o) { o.compact = true; })},
        {"bezier robust", with(bezier_options(), [](auto& o) { o.robust = true; })},
    };
    return v;
}

struct HairScene {
    std::shared_ptr<const CurveData> data;
    uint64_t id = 1;
    OccluderSet set;
    std::vector<std::unique_ptr<OcclusionScene>> scenes;  // by variant
    std::vector<ShadowRay> incoherent, coherent;
    // Occlusion (transmittance == 0) of every ray in the reference scene, for agreement counts.
    std::vector<bool> reference_incoherent, reference_coherent;
};

Vec3f uniform_direction(Pcg32& rng) {
    const float z = 1.0f - 2.0f * rng.next_float(), phi = k_two_pi * rng.next_float();
    const float s = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return Vec3f(s * std::cos(phi), s * std::sin(phi), z);
}

// A point on the surface of segment `seg` at parameter t, with its width and skip key.
struct FibrePoint {
    Vec3f p;
    float width;
    uint64_t key;
};

FibrePoint fibre_point(const HairScene& h, int seg, float t, Pcg32& rng) {
    const float* q = h.data->controls(seg);
    const int stride = h.data->stride();
    const float s = 1.0f - t;
    const float w[4] = {s * s * s, 3 * t * s * s, 3 * t * t * s, t * t * t};
    Vec3f p(0.0f);
    float width = 0.0f;
    for (int k = 0; k < 4; ++k) {
        p += w[k] * Vec3f(q[k * stride], q[k * stride + 1], q[k * stride + 2]);
        width += w[k] * q[k * stride + 3];
    }
    // Somewhere across the fibre, as a diced ribbon vertex is.
    const Vec3f chord =
        Vec3f(q[3 * stride], q[3 * stride + 1], q[3 * stride + 2]) - Vec3f(q[0], q[1], q[2]);
    Vec3f b1, b2;
    coordinate_system(glm::normalize(chord), b1, b2);
    const float a = k_two_pi * rng.next_float();
    p += 0.5f * width * rng.next_float() * (std::cos(a) * b1 + std::sin(a) * b2);
    return {p, width, occluder_key(h.id, static_cast<uint32_t>(seg))};
}

const HairScene& hair_scene() {
    static const HairScene scene = [] {
        HairScene h;
        const int strands = strand_count();
        Pcg32 rng(2024);
        CurvesDesc d;
        d.cubic = true;
        d.basis = *named_basis("bezier");
        d.width_varying = true;
        const int ncv = 3 * k_segments + 1;
        for (int s = 0; s < strands; ++s) {
            d.nvertices.push_back(ncv);
            Vec3f n;
            do n = uniform_direction(rng);
            while (n.y < 0.1f);
            const Vec3f root = n;
            const float length = 0.8f + 0.6f * rng.next_float();
            Vec3f b1, b2;
            coordinate_system(n, b1, b2);
            const float phase = k_two_pi * rng.next_float();
            for (int k = 0; k < ncv; ++k) {
                const float t = k / float(ncv - 1);
                const Vec3f wave = 0.02f * std::sin(phase + 18.0f * t) * b1;
                d.P.push_back(root + length * (t * n - Vec3f(0, 0.5f * t * t, 0)) + wave);
            }
            for (int k = 0; k <= k_segments; ++k)
                d.width.push_back(glm::mix(0.003f, 0.0009f, k / float(k_segments)));
        }
        std::string error;
        h.data = CurveData::build(d, &error);
        if (!h.data) std::abort();
        auto attributes = std::make_shared<Attributes>();
        CurvesPrimitive(attributes, h.id, h.data, 0, strands).add_occluders(h.set);
        make_sphere(attributes, 2, Mat4f(1.0f), 1.0f, -1.0f, 1.0f, 360, {})->add_occluders(h.set);
        for (const Variant& v : variants()) {
            h.scenes.push_back(OcclusionScene::build(h.set, &error, v.options));
            if (!h.scenes.back()) std::abort();
        }

        const int total = h.data->total_segments();
        for (int k = 0; k < k_rays; ++k) {
            const FibrePoint f =
                fibre_point(h, static_cast<int>(rng.next_u32() % total), rng.next_float(), rng);
            h.incoherent.push_back(make_shadow_ray(f.p, uniform_direction(rng), k_infinity, f.width,
                                                   Vec3f(0.0f), f.key));
        }
        // Grids: 16 vertices along one strand; 16 shared light directions (an area light seen
        // from the grid); traced sample-major (all vertices toward sample 0, then sample 1...).
        while (static_cast<int>(h.coherent.size()) < k_rays) {
            const int strand = static_cast<int>(rng.next_u32() % strands);
            Vec3f dirs[k_grid_samples];
            const Vec3f light_centre = 4.0f * uniform_direction(rng);
            for (Vec3f& dir : dirs)
                dir =
                    glm::normalize(light_centre + Vec3f(rng.next_float(), rng.next_float(), 0.0f) -
                                   Vec3f(0.0f, 0.5f, 0.0f));
            FibrePoint pts[k_grid_vertices];
            for (int v = 0; v < k_grid_vertices; ++v) {
                const float along = (v + 0.5f) / k_grid_vertices * k_segments;
                const int seg =
                    h.data->first_segment(strand) + std::min(int(along), k_segments - 1);
                pts[v] = fibre_point(h, seg, along - std::floor(along), rng);
            }
            for (int sm = 0; sm < k_grid_samples; ++sm)
                for (int v = 0; v < k_grid_vertices; ++v)
                    h.coherent.push_back(make_shadow_ray(pts[v].p, dirs[sm], k_infinity,
                                                         pts[v].width, Vec3f(0.0f), pts[v].key));
        }
        h.coherent.resize(k_rays);
        auto occluded = [&](const std::vector<ShadowRay>& rays) {
            std::vector<Color3f> out(rays.size());
            h.scenes[k_reference]->transmittance_stream(rays.data(), static_cast<int>(rays.size()),
                                              out.data());
            std::vector<bool> o(rays.size());
            for (size_t k = 0; k < rays.size(); ++k) o[k] = out[k] == Color3f(0.0f);
            return o;
        };
        h.reference_incoherent = occluded(h.incoherent);
        h.reference_coherent = occluded(h.coherent);
        return h;
    }();
    return scene;
}

enum Path { single = 0, stream_incoherent = 1, stream_coherent = 2, packets = 3 };

void trace(benchmark::State& state, std::vector<ShadowRay> rays,
           const std::vector<bool>& reference_occluded) {
    const HairScene& h = hair_scene();
    const int variant = static_cast<int>(state.range(2));
    const OcclusionScene& scene = *h.scenes[variant];
    state.SetLabel(variants()[variant].name);
    // Without skip keys (range 1 == 0) opaque scenes trace without the occlusion filter.
    if (state.range(1) == 0)
        for (ShadowRay& r : rays) r.has_skip = false;
    enable_flush_to_zero();
    std::vector<Color3f> out(rays.size());
    const int n = static_cast<int>(rays.size());
    // Batches as the integrator would send them: one grid's worth (256 rays) at a time.
    constexpr int k_batch = k_grid_vertices * k_grid_samples;
    for (auto _ : state) {
        for (int b = 0; b < n; b += k_batch) {
            const int m = std::min(k_batch, n - b);
            switch (static_cast<Path>(state.range(0))) {
                case single:
                    scene.transmittance_single(&rays[b], m, &out[b]);
                    break;
                case stream_incoherent:
                    scene.transmittance_stream(&rays[b], m, &out[b]);
                    break;
                case stream_coherent:
                    scene.transmittance_stream(&rays[b], m, &out[b], RayCoherence::coherent);
                    break;
                case packets:
                    scene.transmittance_packets(&rays[b], m, &out[b], RayCoherence::coherent);
                    break;
            }
        }
        benchmark::DoNotOptimize(out.data());
    }
    int blocked = 0, disagree = 0;
    for (int k = 0; k < n; ++k) {
        const bool b = out[k] == Color3f(0.0f);
        blocked += b;
        disagree += b != reference_occluded[k];
    }
    state.counters["rays/s"] =
        benchmark::Counter(double(n) * state.iterations(), benchmark::Counter::kIsRate);
    state.counters["occluded"] = double(blocked) / n;
    // Rays whose occlusion differs from the reference scene's (chords within 0.1 fibre radius
    // of the true curve).
    state.counters["differs"] = double(disagree) / n;
    state.counters["segments"] = double(h.set.curve_segment_count());
}

void BM_Incoherent(benchmark::State& state) {
    trace(state, hair_scene().incoherent, hair_scene().reference_incoherent);
}
void BM_GridCoherent(benchmark::State& state) {
    trace(state, hair_scene().coherent, hair_scene().reference_coherent);
}

void BM_Build(benchmark::State& state) {
    const HairScene& h = hair_scene();
    const Variant& v = variants()[state.range(0)];
    state.SetLabel(v.name);
    int64_t bytes = 0;
    size_t prims = 0;
    for (auto _ : state) {
        std::string error;
        auto scene = OcclusionScene::build(h.set, &error, v.options);
        bytes = scene->embree_bytes();
        prims = scene->curve_primitive_count();
        benchmark::DoNotOptimize(scene.get());
    }
    state.counters["segments"] = double(h.set.curve_segment_count());
    state.counters["curve_prims"] = double(prims);
    state.counters["embree_MB"] = double(bytes) / (1 << 20);
}

// Paths 0..3 on the session-2 Bezier scene and the default one, with and without skip keys; the
// other variants on the 1M incoherent stream (the integrator's path) with skip keys.
void path_args(benchmark::internal::Benchmark* b) {
    b->ArgNames({"path", "skip", "scene"});
    const int last = static_cast<int>(variants().size()) - 1;
    for (int scene : {0, k_default})
        for (int skip : {1, 0})
            for (int path : {single, stream_incoherent, stream_coherent, packets})
                b->Args({path, skip, scene});
    for (int scene = 1; scene <= last; ++scene)
        if (scene != k_default) b->Args({stream_incoherent, 1, scene});
    b->Unit(benchmark::kMillisecond);
}

void build_args(benchmark::internal::Benchmark* b) {
    b->ArgNames({"scene"});
    for (int scene = 0; scene < static_cast<int>(variants().size()); ++scene) b->Arg(scene);
    b->Unit(benchmark::kMillisecond)->Iterations(3);
}

BENCHMARK(BM_Incoherent)->Apply(path_args);
BENCHMARK(BM_GridCoherent)->Apply(path_args);
BENCHMARK(BM_Build)->Apply(build_args);

}  // namespace

BENCHMARK_MAIN();
