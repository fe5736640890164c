// Procedural hair strands written as RIB Curves (see groom.h for the model and guarantees).
#include "reyes/groom.h"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <numeric>

#include "reyes/rib/reader.h"
#include "reyes/util/hash.h"

namespace tress {

namespace {

constexpr Vec3f k_up{0.0f, 1.0f, 0.0f};
/// Stream id of the per-strand random sequence ("groom").
constexpr uint64_t k_strand_stream = 0x67726f6f6dull;

/// The style's wave amplitude (fraction of length) and count when the options leave them 0.
float style_amplitude(const GroomOptions& o) {
    if (o.amplitude > 0.0f) return o.amplitude;
    return o.style == GroomStyle::wavy ? 0.04f : o.style == GroomStyle::curly ? 0.025f : 0.0f;
}
float style_frequency(const GroomOptions& o) {
    if (o.frequency > 0.0f) return o.frequency;
    return o.style == GroomStyle::wavy ? 3.0f : o.style == GroomStyle::curly ? 4.0f : 0.0f;
}

/// Waves and curls grow in over the first 15% of the strand so the root stays on the scalp.
float ramp(float t) {
    const float x = std::clamp(t / 0.15f, 0.0f, 1.0f);
    return x * x * (3.0f - 2.0f * x);
}

const char* basis_rib_name(GroomBasis basis) {
    switch (basis) {
        case GroomBasis::bezier:
            return "bezier";
        case GroomBasis::b_spline:
            return "b-spline";
        case GroomBasis::catmull_rom:
            return "catmull-rom";
        case GroomBasis::linear:
            return "linear";
    }
    return "?";
}

const char* style_name(GroomStyle style) {
    switch (style) {
        case GroomStyle::straight:
            return "straight";
        case GroomStyle::wavy:
            return "wavy";
        case GroomStyle::curly:
            return "curly";
    }
    return "?";
}

/// Collects the triangles of PointsPolygons and Polygon requests.
class ScalpHandler : public rib::RequestHandler {
  public:
    explicit ScalpHandler(ScalpMesh& mesh) : m_mesh(mesh) {}
    void handle(const rib::Request& r) override {
        if (r.name != "PointsPolygons" && r.name != "Polygon") return;
        const rib::Param* p = r.params.find("P");
        if (p == nullptr || p->floats.size() % 3 != 0) return;  // the reader reported it
        const int base = static_cast<int>(m_mesh.positions.size());
        const int npoints = static_cast<int>(p->floats.size() / 3);
        for (int i = 0; i < npoints; ++i)
            m_mesh.positions.emplace_back(p->floats[3 * i], p->floats[3 * i + 1],
                                          p->floats[3 * i + 2]);
        if (r.name == "Polygon") {
            std::vector<int> all(static_cast<size_t>(npoints));
            std::iota(all.begin(), all.end(), 0);
            fan(base, all, npoints, r);
            return;
        }
        const std::vector<int>& counts = r.args[0].ints;
        const std::vector<int>& indices = r.args[1].ints;
        if (counts.size() != r.args[0].numbers.size() ||
            indices.size() != r.args[1].numbers.size()) {
            m_error = fmt::format("{}: polygon counts and indices must be integers", r.loc.str());
            return;
        }
        size_t next = 0;
        for (int n : counts) {
            if (n < 3 || next + static_cast<size_t>(n) > indices.size()) {
                m_error = fmt::format("{}: bad polygon vertex count {}", r.loc.str(), n);
                return;
            }
            fan(base, std::vector<int>(indices.begin() + next, indices.begin() + next + n), npoints,
                r);
            next += static_cast<size_t>(n);
        }
    }
    const std::string& error() const { return m_error; }

  private:
    /// Triangulates one polygon as a fan; `local` holds its indices into the request's P.
    void fan(int base, const std::vector<int>& local, int npoints, const rib::Request& r) {
        for (int v : local) {
            if (v < 0 || v >= npoints) {
                m_error = fmt::format("{}: vertex index {} out of range (0..{})", r.loc.str(), v,
                                      npoints - 1);
                return;
            }
        }
        for (size_t i = 1; i + 1 < local.size(); ++i)
            for (int v : {local[0], local[i], local[i + 1]}) m_mesh.triangles.push_back(base + v);
    }

    ScalpMesh& m_mesh;
    std::string m_error;
};

/// Appends a number with 6 significant digits, as %g does.
inline void put(fmt::memory_buffer& out, float v) {
    fmt::format_to(std::back_inserter(out), "{:.6g}", v);
}

/// One Curves request for strands [begin, end).
void format_batch(const GroomOptions& o, const GroomRoots& roots, int begin, int end,
                  fmt::memory_buffer& out) {
    std::vector<Strand> strands;
    strands.reserve(static_cast<size_t>(end - begin));
    for (int i = begin; i < end; ++i) strands.push_back(make_strand(o, roots, i));
    auto it = std::back_inserter(out);
    const int ncv = static_cast<int>(strands.front().cvs.size());
    fmt::format_to(it, "Curves \"{}\" [", o.basis == GroomBasis::linear ? "linear" : "cubic");
    for (size_t s = 0; s < strands.size(); ++s) {
        if (s > 0) out.push_back(' ');
        fmt::format_to(it, "{}", ncv);
    }
    fmt::format_to(it, "] \"nonperiodic\"\n  \"P\" [\n");
    for (const Strand& s : strands) {
        out.append(std::string_view("   "));
        for (const Vec3f& p : s.cvs) {
            for (int c = 0; c < 3; ++c) {
                out.push_back(' ');
                put(out, p[c]);
            }
        }
        out.push_back('\n');
    }
    fmt::format_to(it, "  ]\n  \"width\" [\n");
    for (const Strand& s : strands) {
        out.append(std::string_view("   "));
        for (float w : s.widths) {
            out.push_back(' ');
            put(out, w);
        }
        out.push_back('\n');
    }
    out.append(std::string_view("  ]"));
    if (o.color_variation > 0.0f) {
        fmt::format_to(it, "\n  \"uniform color Cs\" [");
        for (const Strand& s : strands)
            for (int c = 0; c < 3; ++c) {
                out.push_back(' ');
                put(out, s.color[c]);
            }
        out.append(std::string_view(" ]"));
    }
    if (o.phi_g_variation_deg > 0.0f) {
        fmt::format_to(it, "\n  \"uniform float phiG\" [");
        for (const Strand& s : strands) {
            out.push_back(' ');
            put(out, s.phi_g_deg);
        }
        out.append(std::string_view(" ]"));
    }
    out.push_back('\n');
}

std::string header(const GroomOptions& o) {
    std::string command = o.command.empty() ? std::string("(library call)") : o.command;
    std::replace(command.begin(), command.end(), '\n', ' ');
    const int k = o.segments;
    std::string text = fmt::format(
        "## tress groom {}: procedural hair as RIB Curves, a fragment for ReadArchive\n"
        "## command: {}\n"
        "## {} strands, style {}, basis {}, {} segments ({} CVs each), seed {}\n"
        "AttributeBegin\n",
        TRESS_VERSION, command, o.strands, style_name(o.style), basis_rib_name(o.basis), k,
        groom_cv_count(o.basis, k), o.seed);
    if (o.basis != GroomBasis::linear)
        text += fmt::format("Basis \"{0}\" {1} \"{0}\" {1}\n", basis_rib_name(o.basis),
                            o.basis == GroomBasis::bezier ? 3 : 1);
    return text;
}

constexpr const char* k_footer = "AttributeEnd\n";

}  // namespace

int groom_cv_count(GroomBasis basis, int segments) {
    switch (basis) {
        case GroomBasis::bezier:
            return 3 * segments + 1;
        case GroomBasis::b_spline:
        case GroomBasis::catmull_rom:
            return segments + 3;
        case GroomBasis::linear:
            return segments + 1;
    }
    return 0;
}

int groom_varying_count(GroomBasis, int segments) {
    return segments + 1;
}

Vec3f groom_curve_start(GroomBasis basis, const std::vector<Vec3f>& cvs) {
    switch (basis) {
        case GroomBasis::bezier:
        case GroomBasis::linear:
            return cvs[0];
        case GroomBasis::catmull_rom:
            return cvs[1];
        case GroomBasis::b_spline:
            return (cvs[0] + 4.0f * cvs[1] + cvs[2]) / 6.0f;
    }
    return cvs[0];
}

std::optional<std::string> validate_groom_options(const GroomOptions& o) {
    if (o.strands < 0) return fmt::format("--strands must be >= 0 (got {})", o.strands);
    if (!(o.length > 0.0f)) return fmt::format("--length must be > 0 (got {})", o.length);
    if (!(o.length_variation >= 0.0f && o.length_variation < 1.0f))
        return fmt::format("--length-variation must be in [0, 1) (got {})", o.length_variation);
    if (!(o.root_width >= 0.0f) || !(o.tip_width >= 0.0f))
        return fmt::format("widths must be >= 0 (got root {}, tip {})", o.root_width, o.tip_width);
    if (o.segments < 1) return fmt::format("--segments must be >= 1 (got {})", o.segments);
    if (!(o.sphere_radius > 0.0f))
        return fmt::format("--sphere radius must be > 0 (got {})", o.sphere_radius);
    if (!(o.cap_angle_deg > 0.0f && o.cap_angle_deg <= 180.0f))
        return fmt::format("--cap-angle must be in (0, 180] degrees (got {})", o.cap_angle_deg);
    if (!(o.gravity >= 0.0f && o.gravity <= 1.0f))
        return fmt::format("--gravity must be in [0, 1] (got {})", o.gravity);
    if (!(o.tilt >= 0.0f && o.tilt <= 1.0f))
        return fmt::format("--tilt must be in [0, 1] (got {})", o.tilt);
    if (!(o.amplitude >= 0.0f) || !(o.frequency >= 0.0f))
        return fmt::format("--amplitude and --frequency must be >= 0");
    if (!(o.color_variation >= 0.0f && o.color_variation <= 1.0f))
        return fmt::format("--color-variation must be in [0, 1] (got {})", o.color_variation);
    if (!(o.phi_g_variation_deg >= 0.0f && o.phi_g_variation_deg <= 180.0f))
        return fmt::format("--phi-g-variation must be in [0, 180] degrees (got {})",
                           o.phi_g_variation_deg);
    if (!is_finite(o.color) || min_component(o.color) < 0.0f)
        return fmt::format("--color must be finite and >= 0");
    if (o.curves_per_request < 1)
        return fmt::format("--batch must be >= 1 (got {})", o.curves_per_request);
    return std::nullopt;
}

std::optional<std::string> load_scalp(const std::string& path, ScalpMesh& mesh) {
    mesh = ScalpMesh{};
    Diagnostics diagnostics;
    diagnostics.set_print(false);
    rib::Reader reader(diagnostics);
    ScalpHandler handler(mesh);
    const bool ok = reader.read_file(path, handler);
    if (!ok || diagnostics.error_count() > 0) {
        std::string message = fmt::format("cannot read scalp '{}'", path);
        for (const Diagnostic& d : diagnostics.all())
            if (d.severity == Severity::error) message += "\n  " + d.str();
        return message;
    }
    if (!handler.error().empty()) return fmt::format("bad scalp '{}': {}", path, handler.error());
    for (const Vec3f& p : mesh.positions)
        if (!is_finite(p)) return fmt::format("bad scalp '{}': non-finite vertex position", path);
    double area = 0.0;
    for (size_t t = 0; t + 2 < mesh.triangles.size(); t += 3) {
        const Vec3f a = mesh.positions[mesh.triangles[t]],
                    b = mesh.positions[mesh.triangles[t + 1]],
                    c = mesh.positions[mesh.triangles[t + 2]];
        area += glm::length(glm::cross(b - a, c - a));
    }
    if (!(area > 0.0) || !std::isfinite(area))
        return fmt::format("bad scalp '{}': no PointsPolygons or Polygon with area", path);
    return std::nullopt;
}

GroomRoots::GroomRoots(const GroomOptions& options, const ScalpMesh* scalp)
    : m_scalp(scalp),
      m_radius(options.sphere_radius),
      m_cos_cap(std::cos(radians(options.cap_angle_deg))) {
    if (m_scalp == nullptr) return;
    // Face normals point away from the area-weighted centroid: what RIB winding means depends on
    // the orientation and handedness state, which a scalp file may not set.
    const size_t ntri = m_scalp->triangles.size() / 3;
    Vec3d centroid(0.0);
    double total = 0.0;
    std::vector<double> areas(ntri);
    for (size_t t = 0; t < ntri; ++t) {
        const Vec3f a = m_scalp->positions[m_scalp->triangles[3 * t]];
        const Vec3f b = m_scalp->positions[m_scalp->triangles[3 * t + 1]];
        const Vec3f c = m_scalp->positions[m_scalp->triangles[3 * t + 2]];
        const Vec3f n = glm::cross(b - a, c - a);
        areas[t] = 0.5 * glm::length(n);
        total += areas[t];
        centroid += areas[t] * Vec3d((a + b + c) / 3.0f);
        m_normals.push_back(areas[t] > 0.0 ? glm::normalize(n) : k_up);
    }
    centroid /= total;
    double running = 0.0;
    for (size_t t = 0; t < ntri; ++t) {
        const Vec3f a = m_scalp->positions[m_scalp->triangles[3 * t]];
        const Vec3f b = m_scalp->positions[m_scalp->triangles[3 * t + 1]];
        const Vec3f c = m_scalp->positions[m_scalp->triangles[3 * t + 2]];
        const Vec3f outward = (a + b + c) / 3.0f - Vec3f(centroid);
        // A face in the plane of the centroid (a flat scalp) keeps its right-handed winding normal.
        if (glm::dot(m_normals[t], outward) < -1e-4f * glm::length(outward))
            m_normals[t] = -m_normals[t];
        running += areas[t];
        m_cdf.push_back(static_cast<float>(running / total));
    }
    m_cdf.back() = 1.0f;
}

GroomRoot GroomRoots::sample(float u0, float u1, float u2) const {
    if (m_scalp == nullptr) {
        const float cos_theta = 1.0f - u0 * (1.0f - m_cos_cap);
        const float sin_theta = safe_sqrt(1.0f - cos_theta * cos_theta);
        const float phi = k_two_pi * u1;
        const Vec3f n(sin_theta * std::cos(phi), cos_theta, sin_theta * std::sin(phi));
        return {m_radius * n, n};
    }
    // Zero-area triangles have zero width in the CDF and are never chosen.
    const size_t t = std::min<size_t>(
        static_cast<size_t>(std::upper_bound(m_cdf.begin(), m_cdf.end(), u0) - m_cdf.begin()),
        m_cdf.size() - 1);
    const float s = std::sqrt(u1);
    const float b0 = 1.0f - s, b1 = s * (1.0f - u2), b2 = s * u2;
    const Vec3f a = m_scalp->positions[m_scalp->triangles[3 * t]];
    const Vec3f b = m_scalp->positions[m_scalp->triangles[3 * t + 1]];
    const Vec3f c = m_scalp->positions[m_scalp->triangles[3 * t + 2]];
    return {b0 * a + b1 * b + b2 * c, m_normals[t]};
}

Strand make_strand(const GroomOptions& o, const GroomRoots& roots, int index) {
    Pcg32 rng(hash_combine({o.seed, static_cast<uint64_t>(index)}), k_strand_stream);
    // Draw every number in a fixed order so each strand depends only on (seed, index).
    float u[11];
    for (float& x : u) x = rng.next_float();
    const GroomRoot root = roots.sample(u[0], u[1], u[2]);

    Vec3f b1, b2;
    coordinate_system(root.normal, b1, b2);
    const float tilt = o.tilt * std::sqrt(u[3]), tilt_phi = k_two_pi * u[4];
    const Vec3f d0 =
        glm::normalize(root.normal + tilt * (std::cos(tilt_phi) * b1 + std::sin(tilt_phi) * b2));
    const float length = o.length * (1.0f + o.length_variation * (2.0f * u[5] - 1.0f));

    // Growth direction turns from d0 towards gravity (-y) in the plane of both, by the
    // fraction `gravity * t` of the angle between them: d(t) = d0 cos(beta t) + g sin(beta t).
    Vec3f g = -k_up - glm::dot(-k_up, d0) * d0;
    const float g_len = glm::length(g);
    if (g_len > 1e-6f) {
        g /= g_len;
    } else {  // growing straight up or down: any perpendicular will do
        Vec3f unused;
        coordinate_system(d0, g, unused);
    }
    const float beta = o.gravity * safe_acos(-d0.y);
    const Vec3f axis = glm::cross(d0, g);  // unit, perpendicular to d(t) for every t

    const float spin = k_two_pi * u[6], phase = k_two_pi * u[7];
    const float amplitude = style_amplitude(o) * length;
    const float waves = style_frequency(o) * (1.0f + 0.2f * (2.0f * u[8] - 1.0f));

    const int k = o.segments;
    std::vector<Vec3f> samples(static_cast<size_t>(k) + 1);
    for (int j = 0; j <= k; ++j) {
        const float t = static_cast<float>(j) / static_cast<float>(k);
        const float bt = beta * t;
        // Centre line: length * integral of d from 0 to t, in closed form (series for small beta).
        const Vec3f centre =
            beta > 1e-4f
                ? root.position + (length / beta) * (std::sin(bt) * d0 + (1.0f - std::cos(bt)) * g)
                : root.position + length * (t * d0 + 0.5f * bt * t * g);
        const Vec3f d = std::cos(bt) * d0 + std::sin(bt) * g;
        const Vec3f e2 = glm::cross(axis, d);
        const Vec3f w1 = std::cos(spin) * axis + std::sin(spin) * e2;
        const Vec3f w2 = -std::sin(spin) * axis + std::cos(spin) * e2;
        const float angle = k_two_pi * waves * t + phase;
        Vec3f offset(0.0f);
        if (o.style == GroomStyle::wavy)
            offset = std::sin(angle) * w1;
        else if (o.style == GroomStyle::curly)
            offset = std::cos(angle) * w1 + std::sin(angle) * w2;
        samples[static_cast<size_t>(j)] = centre + amplitude * ramp(t) * offset;
    }

    Strand s;
    s.widths.resize(samples.size());
    for (int j = 0; j <= k; ++j)
        s.widths[static_cast<size_t>(j)] =
            o.root_width + (o.tip_width - o.root_width) * (static_cast<float>(j) / k);
    // Ends extended by reflection: the curve's end tangents follow the last chord.
    const auto at = [&](int j) {
        if (j < 0) return 2.0f * samples[0] - samples[1];
        if (j > k)
            return 2.0f * samples[static_cast<size_t>(k)] - samples[static_cast<size_t>(k - 1)];
        return samples[static_cast<size_t>(j)];
    };
    switch (o.basis) {
        case GroomBasis::bezier:
            // Catmull-Rom through the samples, written as Bezier segments (C1, interpolating).
            s.cvs.push_back(samples[0]);
            for (int j = 0; j < k; ++j) {
                s.cvs.push_back(at(j) + (at(j + 1) - at(j - 1)) / 6.0f);
                s.cvs.push_back(at(j + 1) - (at(j + 2) - at(j)) / 6.0f);
                s.cvs.push_back(at(j + 1));
            }
            break;
        case GroomBasis::b_spline:
        case GroomBasis::catmull_rom:
            for (int j = -1; j <= k + 1; ++j) s.cvs.push_back(at(j));
            break;
        case GroomBasis::linear:
            s.cvs = samples;
            break;
    }
    s.color = o.color * (1.0f + o.color_variation * (2.0f * u[9] - 1.0f));
    s.phi_g_deg = o.phi_g_variation_deg * (2.0f * u[10] - 1.0f);
    return s;
}

std::string groom_rib(const GroomOptions& o, const GroomRoots& roots) {
    std::string text = header(o);
    fmt::memory_buffer buffer;
    for (int begin = 0; begin < o.strands; begin += o.curves_per_request) {
        buffer.clear();
        format_batch(o, roots, begin, std::min(o.strands, begin + o.curves_per_request), buffer);
        text.append(buffer.data(), buffer.size());
    }
    return text + k_footer;
}

std::optional<std::string> write_groom(const GroomOptions& o, const std::string& path, bool gzip) {
    if (auto err = validate_groom_options(o)) return *err;
    ScalpMesh scalp;
    if (!o.scalp.empty())
        if (auto err = load_scalp(o.scalp, scalp)) return *err;
    const GroomRoots roots(o, o.scalp.empty() ? nullptr : &scalp);

    std::FILE* file = nullptr;
    gzFile gz = nullptr;
    if (gzip)
        gz = gzopen(path.c_str(), "wb1");  // fast: the text is very redundant anyway
    else
        file = std::fopen(path.c_str(), "wb");
    if (file == nullptr && gz == nullptr)
        return fmt::format("cannot write '{}': {}", path, std::strerror(errno));
    bool ok = true;
    const auto put_text = [&](const char* data, size_t size) {
        if (!ok || size == 0) return;
        ok = gz ? gzwrite(gz, data, static_cast<unsigned>(size)) == static_cast<int>(size)
                : std::fwrite(data, 1, size, file) == size;
    };
    const std::string head = header(o);
    put_text(head.data(), head.size());

    // Batches are formatted in parallel a chunk at a time (bounded memory) and written in order.
    const int nbatches = (o.strands + o.curves_per_request - 1) / o.curves_per_request;
    constexpr int k_chunk = 64;
    std::vector<fmt::memory_buffer> buffers(k_chunk);
    for (int first = 0; first < nbatches && ok; first += k_chunk) {
        const int count = std::min(k_chunk, nbatches - first);
        tbb::parallel_for(0, count, [&](int i) {
            const int begin = (first + i) * o.curves_per_request;
            buffers[static_cast<size_t>(i)].clear();
            format_batch(o, roots, begin, std::min(o.strands, begin + o.curves_per_request),
                         buffers[static_cast<size_t>(i)]);
        });
        for (int i = 0; i < count; ++i)
            put_text(buffers[static_cast<size_t>(i)].data(),
                     buffers[static_cast<size_t>(i)].size());
    }
    put_text(k_footer, std::strlen(k_footer));
    std::string err = ok ? "" : (gz ? "compression or write failed" : std::strerror(errno));
    const bool closed = gz ? gzclose(gz) == Z_OK : std::fclose(file) == 0;
    if (ok && !closed) err = "close failed (disk full?)";
    if (!err.empty()) return fmt::format("cannot write '{}': {}", path, err);
    return std::nullopt;
}

}  // namespace tress
