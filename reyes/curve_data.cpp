#include "reyes/curve_data.h"

#include "reyes/util/stats.h"

#include <fmt/format.h>
#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdlib>
#include <new>

namespace tress {

namespace {

const stats::Counter s_curves("geometry/curves");
const stats::Counter s_curve_segments("geometry/curve segments");
// What the converted curves of the scene hold (the scene description's share of the memory):
// the control values and the per-curve arrays, without the blocks' unused tails.
const stats::Counter s_curve_bytes("memory/curve data", stats::Kind::bytes);

// Raises a line a -> b to cubic Bezier control values: a, a + (b-a)/3, a + 2(b-a)/3, b.
inline void elevate_line(float a, float b, float* q, int stride) {
    q[0] = a;
    q[stride] = a + (b - a) / 3.0f;
    q[2 * stride] = a + 2.0f * (b - a) / 3.0f;
    q[3 * stride] = b;
}

// Where one curve's data starts in the request's arrays, and how much of it there is.
struct Layout {
    int nsegs, nvarying;
    size_t first_vertex, first_varying;
    int first_segment;
};

// Spreads the low 10 bits of v to every third bit (bit i -> bit 3i).
inline uint32_t spread_bits3(uint32_t v) {
    v &= 0x3ffu;
    v = (v | (v << 16)) & 0x030000ffu;
    v = (v | (v << 8)) & 0x0300f00fu;
    v = (v | (v << 4)) & 0x030c30c3u;
    v = (v | (v << 2)) & 0x09249249u;
    return v;
}

// The request indices of the curves in the order of the 3-D Morton code (10 bits per axis) of
// the centre of each curve's control-point box, within the box of all centres; ties (and curves
// with non-finite points, put first) keep the request order, so the order is deterministic.
std::vector<int> spatial_order(const CurvesDesc& d, const std::vector<Layout>& layout) {
    const size_t n = layout.size();
    std::vector<Vec3f> centre(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t c = r.begin(); c != r.end(); ++c) {
                              Bounds3f b;
                              const size_t v0 = layout[c].first_vertex;
                              for (size_t i = v0; i < v0 + size_t(d.nvertices[c]); ++i)
                                  b.extend(d.P[i]);
                              centre[c] = b.centre();
                          }
                      });
    Bounds3f all;
    for (const Vec3f& c : centre)
        if (is_finite(c)) all.extend(c);
    const Vec3f lo = all.empty() ? Vec3f(0.0f) : all.min;
    const Vec3f extent = all.empty() ? Vec3f(0.0f) : all.diagonal();
    std::vector<std::pair<uint32_t, int>> keyed(n);
    for (size_t c = 0; c < n; ++c) {
        uint32_t code = 0;
        if (is_finite(centre[c]))
            for (int a = 0; a < 3; ++a) {
                const float t = extent[a] > 0.0f ? (centre[c][a] - lo[a]) / extent[a] : 0.0f;
                const auto q = static_cast<uint32_t>(std::clamp(t, 0.0f, 1.0f) * 1023.0f);
                code |= spread_bits3(q) << a;
            }
        keyed[c] = {code, static_cast<int>(c)};
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<int> order(n);
    for (size_t k = 0; k < n; ++k) order[k] = keyed[k].second;
    return order;
}

}  // namespace

float* ControlArena::allocate(size_t count, std::shared_ptr<void>& owner) {
    constexpr size_t k_huge_page = size_t(2) << 20;
    constexpr size_t k_block_floats = (size_t(32) << 20) / sizeof(float);
    auto new_block = [](size_t floats) {
        const size_t bytes = (floats * sizeof(float) + k_huge_page - 1) / k_huge_page * k_huge_page;
        void* p = std::aligned_alloc(k_huge_page, bytes);
        if (!p) throw std::bad_alloc();
        madvise(p, bytes, MADV_HUGEPAGE);  // a hint: without THP these are ordinary pages
        return std::shared_ptr<void>(p, [](void* q) { std::free(q); });
    };
    if (count > k_block_floats / 4) {  // large: a block of its own
        owner = new_block(count);
        return static_cast<float*>(owner.get());
    }
    if (count > m_left) {
        m_block = new_block(k_block_floats);
        m_next = static_cast<float*>(m_block.get());
        m_left = k_block_floats;
    }
    // 64-byte steps keep each CurveData's controls on their own cache lines.
    const size_t step = (count + 15) / 16 * 16;
    float* out = m_next;
    m_next += std::min(step, m_left);
    m_left -= std::min(step, m_left);
    owner = m_block;
    return out;
}

std::shared_ptr<const CurveData> CurveData::build(const CurvesDesc& d, std::string* error,
                                                  ControlArena* arena) {
    auto fail = [&](std::string msg) {
        if (error) *error = std::move(msg);
        return nullptr;
    };
    const int vstep = d.cubic ? d.basis.step : 1;
    if (d.cubic && (vstep < 1 || vstep > 4)) return fail(fmt::format("basis step {} is not in 1..4", vstep));
    std::vector<Layout> layout;
    layout.reserve(d.nvertices.size());
    size_t total_vertices = 0, total_varying = 0;
    int total_segments = 0;
    for (size_t c = 0; c < d.nvertices.size(); ++c) {
        const int nv = d.nvertices[c];
        int nsegs;
        if (d.cubic) {
            if (d.periodic) {
                if (nv < 4 || nv % vstep != 0)
                    return fail(fmt::format("curve {} has {} vertices; a periodic cubic curve with "
                                            "step {} needs a multiple of {} (at least 4)",
                                            c, nv, vstep, vstep));
                nsegs = nv / vstep;
            } else {
                if (nv < 4 || (nv - 4) % vstep != 0)
                    return fail(fmt::format("curve {} has {} vertices; a cubic curve with step {} "
                                            "needs 4 + {}k",
                                            c, nv, vstep, vstep));
                nsegs = (nv - 4) / vstep + 1;
            }
        } else {
            if (nv < 2) return fail(fmt::format("curve {} has {} vertices; a linear curve needs 2", c, nv));
            nsegs = d.periodic ? nv : nv - 1;
        }
        layout.push_back({nsegs, d.periodic ? nsegs : nsegs + 1, total_vertices, total_varying,
                          total_segments});
        total_vertices += nv;
        total_varying += layout.back().nvarying;
        total_segments += nsegs;
    }
    if (d.P.size() != total_vertices)
        return fail(fmt::format("\"P\" has {} points; the curves need {}", d.P.size(), total_vertices));
    const size_t ncurves = d.nvertices.size();
    if (d.width_varying ? d.width.size() != total_varying : d.width.size() > 1)
        return fail(fmt::format("\"width\" has {} values; expected {}", d.width.size(), total_varying));
    if (!d.N.empty() && d.N.size() != total_varying)
        return fail(fmt::format("\"N\" has {} normals; expected {}", d.N.size(), total_varying));

    auto data = std::make_shared<CurveData>();
    int stride = 4;  // P, width
    if (!d.N.empty()) {
        data->ch_N = stride;
        stride += 3;
    }
    // Decide the layout of Cs, Os and extras: a channel unless constant.
    struct Source {
        const PrimvarData* pv;
        int channel;
    };
    std::vector<Source> sources;
    for (const PrimvarData& pv : d.primvars) {
        const size_t expected = pv.interp == Interp::constant  ? 1
                                : pv.interp == Interp::uniform ? ncurves
                                : pv.interp == Interp::vertex  ? total_vertices
                                                               : total_varying;
        if (pv.components <= 0 || pv.element_count() != expected)
            return fail(fmt::format("\"{}\" has {} values; expected {}", pv.name,
                                    pv.element_count(), expected));
        const bool is_color = pv.name == "Cs" || pv.name == "Os";
        if (is_color && pv.components != 3)
            return fail(fmt::format("\"{}\" must be a color", pv.name));
        if (pv.interp == Interp::constant) {
            if (pv.name == "Cs") data->constant_Cs = pv.vec3(0);
            else if (pv.name == "Os") data->constant_Os = pv.vec3(0);
            else data->extras.push_back({pv.name, pv.components, -1, pv.values});
            continue;
        }
        if (pv.name == "Cs") data->ch_Cs = stride;
        else if (pv.name == "Os") data->ch_Os = stride;
        else data->extras.push_back({pv.name, pv.components, stride, {}});
        sources.push_back({&pv, stride});
        stride += pv.components;
    }
    data->m_stride = stride;
    // Every channel of every control value is written below: no need to zero them first.
    const size_t control_count = size_t(total_segments) * 4 * stride;
    if (arena) {
        data->m_controls = arena->allocate(control_count, data->m_storage);
    } else {
        auto own = std::shared_ptr<float[]>(new float[std::max<size_t>(control_count, 1)]);
        data->m_controls = own.get();
        data->m_storage = std::move(own);
    }
    data->m_first_segment.resize(ncurves + 1);
    data->m_curve_bounds.resize(ncurves);
    // The stored order, and where each stored curve's segments start.
    if (ncurves > size_t(k_spatial_min_curves)) data->m_source = spatial_order(d, layout);
    int next_segment = 0;
    for (size_t k = 0; k < ncurves; ++k) {
        data->m_first_segment[k] = next_segment;
        next_segment += layout[size_t(data->source_curve(static_cast<int>(k)))].nsegs;
    }

    const std::array<float, 16> to_bezier =
        d.cubic ? to_bezier_matrix(d.basis.m) : std::array<float, 16>{};
    // Curves are independent (each writes its own segments and bound), so they convert in
    // parallel; the result does not depend on the thread count.
    // Stored curve k is request curve c.
    auto convert_curve = [&](size_t k) {
        const size_t c = size_t(data->source_curve(static_cast<int>(k)));
        const int nv = d.nvertices[c];
        const Layout& l = layout[c];
        const size_t vertex_base = l.first_vertex, varying_base = l.first_varying;
        const int seg_base = data->m_first_segment[k];
        Bounds3f bound;
        float max_width = 0.0f;
        for (int s = 0; s < l.nsegs; ++s) {
            float* q = &data->m_controls[size_t(seg_base + s) * 4 * stride];
            // Vertex-class data: 4 CVs through the basis (cubic) or a line (linear). Only
            // periodic curves wrap around (the modulo is not free: once per CV, not per value).
            size_t cv[4];
            for (int k = 0; k < 4; ++k) {
                const int i = d.cubic ? s * vstep + k : s + k;
                cv[k] = vertex_base + size_t(i < nv ? i : i % nv);
            }
            auto vertex_index = [&](int k) { return cv[k]; };
            const size_t va = varying_base + s;
            const size_t vb = varying_base + (d.periodic ? (s + 1) % l.nvarying : s + 1);
            // Only vertex-class data goes through the basis; varying and uniform data are
            // already Bezier controls of a line or a constant.
            auto fill_vertex = [&](auto get, int channel, int comps) {
                if (d.cubic) {
                    for (int k = 0; k < 4; ++k)
                        for (int m = 0; m < comps; ++m)
                            q[k * stride + channel + m] = get(vertex_index(k), m);
                    convert_controls(to_bezier, q + channel, stride, comps);
                } else {
                    for (int m = 0; m < comps; ++m)
                        elevate_line(get(vertex_index(0), m), get(vertex_index(1), m),
                                     q + channel + m, stride);
                }
            };
            fill_vertex([&](size_t i, int m) { return d.P[i][m]; }, 0, 3);
            const float wa = d.width_varying ? d.width[va] : (d.width.empty() ? 1.0f : d.width[0]);
            const float wb = d.width_varying ? d.width[vb] : wa;
            elevate_line(wa, wb, q + 3, stride);
            if (data->ch_N >= 0)
                for (int m = 0; m < 3; ++m)
                    elevate_line(d.N[va][m], d.N[vb][m], q + data->ch_N + m, stride);
            for (const Source& src : sources) {
                const PrimvarData& pv = *src.pv;
                const int comps = pv.components;
                if (pv.interp == Interp::uniform) {
                    for (int k = 0; k < 4; ++k)
                        for (int m = 0; m < comps; ++m)
                            q[k * stride + src.channel + m] = pv.values[c * comps + m];
                } else if (pv.interp == Interp::vertex) {
                    fill_vertex([&](size_t i, int m) { return pv.values[i * comps + m]; },
                                src.channel, comps);
                } else {
                    for (int m = 0; m < comps; ++m)
                        elevate_line(pv.values[va * comps + m], pv.values[vb * comps + m],
                                     q + src.channel + m, stride);
                }
            }
            for (int k = 0; k < 4; ++k) {
                bound.extend(Vec3f(q[k * stride], q[k * stride + 1], q[k * stride + 2]));
                max_width = std::max(max_width, std::abs(q[k * stride + 3]));
            }
        }
        bound.pad(0.5f * max_width);
        data->m_curve_bounds[k] = bound;
    };
    constexpr size_t k_grain = 256;  // curves per task: ~2k segments, far above the task cost
    tbb::parallel_for(tbb::blocked_range<size_t>(0, ncurves, k_grain),
                      [&](const tbb::blocked_range<size_t>& range) {
                          for (size_t c = range.begin(); c != range.end(); ++c) convert_curve(c);
                      });
    data->m_first_segment[ncurves] = total_segments;
    s_curves.add(static_cast<int64_t>(ncurves));
    s_curve_segments.add(total_segments);
    s_curve_bytes.add(static_cast<int64_t>(
        control_count * sizeof(float) + data->m_first_segment.size() * sizeof(int) +
        data->m_curve_bounds.size() * sizeof(Bounds3f) + data->m_source.size() * sizeof(int)));
    return data;
}

}  // namespace tress
