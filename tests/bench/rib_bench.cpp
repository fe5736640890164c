// RIB reading throughput on a groom-sized file: one Curves request with 100,000 b-spline strands
// of 10 CVs (P, varying width, uniform ids), as ASCII, gzip-compressed ASCII and binary RIB.
// Reports bytes of RIB text (or file bytes) per second. BM_LoadGroomScene is the whole load of
// tests/bench/pipeline_bench.sh's scene (the 100,000-strand `tress groom` fragment read from a
// file, scene builder and curve conversion included): what `tress render --stats` reports as
// time/load. Run: build/tests/bench/rib_bench (CPU time is the number to compare).
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <zlib.h>

#include <unistd.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <string>

#include "reyes/groom.h"
#include "reyes/rib/reader.h"
#include "reyes/scene_builder.h"

namespace {

using namespace tress;

constexpr int k_strands = 100000;
constexpr int k_cvs = 10;

uint32_t next_random(uint32_t& s) {
    s = s * 1664525u + 1013904223u;
    return s;
}

float random_coordinate(uint32_t& s) {
    return static_cast<float>(next_random(s) >> 8) * (2.0f / 16777216.0f) - 1.0f;
}

const std::string& ascii_groom() {
    static const std::string text = [] {
        std::string s = "Basis \"b-spline\" 1 \"b-spline\" 1\nCurves \"cubic\" [";
        for (int i = 0; i < k_strands; ++i) s += fmt::format("{} ", k_cvs);
        s += "] \"nonperiodic\" \"P\" [";
        uint32_t r = 1;
        for (int i = 0; i < k_strands * k_cvs; ++i) {
            s += fmt::format("{:.6f} {:.6f} {:.6f}\n", random_coordinate(r), random_coordinate(r),
                             random_coordinate(r));
        }
        s += "] \"width\" [";
        for (int i = 0; i < k_strands * (k_cvs - 2); ++i) s += "0.002 ";
        s += "] \"uniform float id\" [";
        for (int i = 0; i < k_strands; ++i) s += fmt::format("{} ", i);
        s += "]\n";
        return s;
    }();
    return text;
}

const std::string& gzip_groom() {
    static const std::string gz = [] {
        const std::string& in = ascii_groom();
        z_stream z{};
        deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
        std::string out(deflateBound(&z, in.size()), '\0');
        z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
        z.avail_in = static_cast<uInt>(in.size());
        z.next_out = reinterpret_cast<Bytef*>(out.data());
        z.avail_out = static_cast<uInt>(out.size());
        deflate(&z, Z_FINISH);
        out.resize(z.total_out);
        deflateEnd(&z);
        return out;
    }();
    return gz;
}

void put_be32(std::string& s, uint32_t v) {
    for (int i = 3; i >= 0; --i) s += static_cast<char>((v >> (8 * i)) & 0xff);
}

// Binary RIB: the same request with the arrays as 0313 float arrays (4-byte counts).
const std::string& binary_groom() {
    static const std::string bin = [] {
        auto array = [](std::string& s, size_t n, auto value) {
            s += static_cast<char>(0313);
            put_be32(s, static_cast<uint32_t>(n));
            for (size_t i = 0; i < n; ++i) put_be32(s, std::bit_cast<uint32_t>(value(i)));
        };
        std::string s = "Basis \"b-spline\" 1 \"b-spline\" 1\nCurves \"cubic\" ";
        array(s, k_strands, [](size_t) { return float(k_cvs); });
        s += " \"nonperiodic\" \"P\" ";
        uint32_t r = 1;
        array(s, size_t(k_strands) * k_cvs * 3, [&](size_t) { return random_coordinate(r); });
        s += " \"width\" ";
        array(s, size_t(k_strands) * (k_cvs - 2), [](size_t) { return 0.002f; });
        s += " \"uniform float id\" ";
        array(s, k_strands, [](size_t i) { return float(i); });
        return s;
    }();
    return bin;
}

struct CountingHandler : rib::RequestHandler {
    size_t floats = 0;
    void handle(const rib::Request& r) override {
        for (const rib::Param& p : r.params.all()) floats += p.floats.size();
    }
};

void read(benchmark::State& state, const std::string& bytes) {
    Diagnostics diagnostics;
    size_t floats = 0;
    for (auto _ : state) {
        rib::Reader reader(diagnostics);
        CountingHandler handler;
        if (!reader.read_string(bytes, "groom.rib", handler)) state.SkipWithError("errors");
        floats = handler.floats;
        benchmark::DoNotOptimize(floats);
    }
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                            static_cast<int64_t>(bytes.size()));
    state.counters["file_MB"] = static_cast<double>(bytes.size()) / 1e6;
    state.counters["floats"] = static_cast<double>(floats);
}

void BM_ReadAsciiGroom(benchmark::State& state) {
    read(state, ascii_groom());
}
void BM_ReadGzipGroom(benchmark::State& state) {
    read(state, gzip_groom());
}
void BM_ReadBinaryGroom(benchmark::State& state) {
    read(state, binary_groom());
}

// The pipeline benchmark's scene, written once to a temporary directory: `tress groom --strands
// 100000 --style wavy --length 1.1 --root-width 0.004 --tip-width 0.001 --seed 3 --sphere 1
// --cap-angle 75` (8 bezier segments, 1000 curves per request) read by a scene file.
const std::string& pipeline_scene() {
    static const std::string path = [] {
        const auto dir = std::filesystem::temp_directory_path() /
                         fmt::format("tress_rib_bench_{}", static_cast<long>(getpid()));
        std::filesystem::create_directories(dir);
        GroomOptions o;
        o.strands = 100000;
        o.style = GroomStyle::wavy;
        o.length = 1.1f;
        o.root_width = 0.004f;
        o.tip_width = 0.001f;
        o.seed = 3;
        o.sphere_radius = 1.0f;
        o.cap_angle_deg = 75.0f;
        o.segments = 8;
        if (auto err = write_groom(o, (dir / "hair.rib").string(), false)) {
            fmt::print(stderr, "{}\n", *err);
            std::exit(1);
        }
        const std::string scene = (dir / "scene.rib").string();
        std::FILE* f = std::fopen(scene.c_str(), "w");
        std::fputs("Format 1920 1080 1\nProjection \"perspective\" \"fov\" 30\n"
                   "Translate 0 -0.2 6\nRotate -12 1 0 0\nWorldBegin\nSurface \"constant\"\n"
                   "Sphere 0.98 -0.98 0.98 360\nReadArchive \"hair.rib\"\nWorldEnd\n",
                   f);
        std::fclose(f);
        std::atexit([] {
            std::error_code ec;
            std::filesystem::remove_all(std::filesystem::path(pipeline_scene()).parent_path(), ec);
        });
        return scene;
    }();
    return path;
}

void BM_LoadGroomScene(benchmark::State& state) {
    const std::string& path = pipeline_scene();
    size_t primitives = 0;
    for (auto _ : state) {
        Diagnostics diagnostics;
        Scene scene;
        if (!load_scene(path, SceneOverrides{}, diagnostics, scene)) state.SkipWithError("errors");
        primitives = scene.primitives.size();
        benchmark::DoNotOptimize(primitives);
    }
    state.counters["primitives"] = static_cast<double>(primitives);
}

BENCHMARK(BM_ReadAsciiGroom)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadGzipGroom)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadBinaryGroom)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LoadGroomScene)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
