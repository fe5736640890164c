#include "reyes/nurbs.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "reyes/basis.h"

namespace tress {

namespace {

using Vec4d = glm::dvec4;

// Control records of a tensor-product net: nu x nv records of `stride` doubles, u fastest.
struct RecordGrid {
    int nu = 0, nv = 0, stride = 0;
    std::vector<double> values;
    double* at(int i, int j) { return &values[(size_t(j) * nu + i) * stride]; }
};

// One Bezier segment of a direction after knot insertion: its first control index, its
// parameter interval [a, b], the original knot span it lies in (RISpec's span index, empty
// spans counted) and where a and b fall in that span (fractions, for varying values).
struct Segment {
    int first = 0;
    double a = 0.0, b = 0.0;
    int span = 0;
    double fa = 0.0, fb = 1.0;
};

RecordGrid transposed(const RecordGrid& g) {
    RecordGrid t{g.nv, g.nu, g.stride, std::vector<double>(g.values.size())};
    for (int j = 0; j < g.nv; ++j)
        for (int i = 0; i < g.nu; ++i)
            std::copy_n(&g.values[(size_t(j) * g.nu + i) * g.stride], g.stride, t.at(j, i));
    return t;
}

// Inserts t once into the knots U (degree p) of every u row of g (Boehm; The NURBS Book §5.2).
// Precondition: U[p] <= t <= U[nu].
void insert_knot(std::vector<double>& U, int p, RecordGrid& g, double t) {
    const int n = g.nu;
    // The span k with U[k] <= t < U[k+1] (at the domain's end, the last non-empty one).
    int k = p;
    for (int i = p; i <= n - 1; ++i)
        if (t < U[n] ? U[i] <= t : U[i] < t) k = i;
    RecordGrid out{n + 1, g.nv, g.stride, std::vector<double>(size_t(n + 1) * g.nv * g.stride)};
    for (int j = 0; j < g.nv; ++j)
        for (int i = 0; i <= n; ++i) {
            double* q = out.at(i, j);
            if (i <= k - p) {
                std::copy_n(g.at(i, j), g.stride, q);
            } else if (i > k) {
                std::copy_n(g.at(i - 1, j), g.stride, q);
            } else {
                // U[i] <= U[k] <= t and U[i+p] >= U[k+1] >= t, one of them strictly: no 0/0.
                const double a = (t - U[i]) / (U[i + p] - U[i]);
                const double *q0 = g.at(i - 1, j), *q1 = g.at(i, j);
                for (int c = 0; c < g.stride; ++c) q[c] = (1.0 - a) * q0[c] + a * q1[c];
            }
        }
    U.insert(U.begin() + k + 1, t);
    g = std::move(out);
}

// Cuts direction u of g (knots U, order) into its Bezier segments over [lo, hi]: inserts lo, hi
// and every knot between them until each has multiplicity order - 1.
std::vector<Segment> decompose(RecordGrid& g, std::vector<double> U, int order, double lo,
                               double hi) {
    const int p = order - 1;
    const std::vector<double> U0 = U;
    const int n0 = g.nu;
    std::vector<double> breaks = {lo};
    for (double t : U0)
        if (t > lo && t < hi && t != breaks.back()) breaks.push_back(t);
    breaks.push_back(hi);
    for (double t : breaks) {
        int m = static_cast<int>(std::count(U.begin(), U.end(), t));
        for (; m < p; ++m) insert_knot(U, p, g, t);
    }
    std::vector<Segment> segments;
    for (int k = p; k <= g.nu - 1; ++k) {
        if (!(U[k] < U[k + 1]) || U[k] < lo || U[k + 1] > hi) continue;
        Segment s;
        s.first = k - p;
        s.a = U[k];
        s.b = U[k + 1];
        const double mid = 0.5 * (s.a + s.b);
        int k0 = p;
        for (int i = p; i <= n0 - 1; ++i)
            if (U0[i] <= mid) k0 = i;
        s.span = k0 - p;
        const double width = U0[k0 + 1] - U0[k0];
        s.fa = (s.a - U0[k0]) / width;
        s.fb = (s.b - U0[k0]) / width;
        segments.push_back(s);
    }
    return segments;
}

// Bernstein weights of the given order (degree order - 1) at t and their derivatives; order 4
// is basis.h's cubic, so a cubic span evaluates exactly like BicubicPatch.
void bernstein_weights(int order, float t, float* w, float* dw) {
    if (order == 4) {
        bernstein(t, w, dw);
        return;
    }
    const int n = order - 1;
    if (n == 0) {
        w[0] = 1.0f, dw[0] = 0.0f;
        return;
    }
    // Degree n - 1 first (for the derivative), by repeated degree raising from 1.
    float b[k_max_nurbs_order] = {1.0f};
    for (int d = 1; d < n; ++d)
        for (int i = d; i >= 0; --i)
            b[i] = (i < d ? (1.0f - t) * b[i] : 0.0f) + (i > 0 ? t * b[i - 1] : 0.0f);
    for (int i = 0; i <= n; ++i) {
        const float lo = i > 0 ? b[i - 1] : 0.0f, hi = i < n ? b[i] : 0.0f;
        dw[i] = float(n) * (lo - hi);
        w[i] = (1.0f - t) * hi + t * lo;
    }
}

// Control point k of the restriction of a degree-n Bezier curve c[0..n] to [a, b]: its blossom
// at (a repeated n - k times, b repeated k times).
Vec4d restricted_point(const Vec4d* c, int n, int k, double a, double b) {
    Vec4d t[k_max_nurbs_order];
    std::copy_n(c, n + 1, t);
    for (int r = 1; r <= n; ++r) {
        const double s = r <= n - k ? a : b;
        for (int i = 0; i + r <= n; ++i) t[i] = (1.0 - s) * t[i] + s * t[i + 1];
    }
    return t[0];
}

bool is_geometry(const std::string& name) {
    return name == "P" || name == "Pw" || name == "Pz" || name == "Np";
}

}  // namespace

std::optional<NurbsError> check_nurbs(const NurbsDesc& d) {
    auto direction = [](char dir, int first_arg, int n, int order, const std::vector<float>& knots,
                        float lo, float hi) -> std::optional<NurbsError> {
        if (order < 1 || order > k_max_nurbs_order)
            return NurbsError{first_arg + 1, fmt::format("{}order {} is outside 1..{}", dir, order,
                                                         k_max_nurbs_order)};
        if (n < order)
            return NurbsError{first_arg + 1,
                              fmt::format("{}order {} exceeds n{} {}", dir, order, dir, n)};
        if (knots.size() != size_t(n) + size_t(order))
            return NurbsError{first_arg + 2,
                              fmt::format("{}knot needs n{} + {}order = {} values, given {}", dir,
                                          dir, dir, n + order, knots.size())};
        for (size_t i = 0; i < knots.size(); ++i) {
            if (!std::isfinite(knots[i]))
                return NurbsError{first_arg + 2, fmt::format("{}knot {} is not finite", dir, i)};
            if (i > 0 && knots[i] < knots[i - 1])
                return NurbsError{first_arg + 2,
                                  fmt::format("{}knot decreases at position {} ({} after {})", dir,
                                              i, knots[i], knots[i - 1])};
        }
        const float start = knots[size_t(order) - 1], end = knots[size_t(n)];
        if (!(lo < hi))
            return NurbsError{first_arg + 3,
                              fmt::format("{}min {} must be less than {}max {}", dir, lo, dir, hi)};
        if (lo < start)
            return NurbsError{
                first_arg + 3,
                fmt::format("{}min {} is before the knots' domain [{}, {}]", dir, lo, start, end)};
        if (hi > end)
            return NurbsError{
                first_arg + 4,
                fmt::format("{}max {} is after the knots' domain [{}, {}]", dir, hi, start, end)};
        return std::nullopt;
    };
    if (auto e = direction('u', 0, d.nu, d.uorder, d.uknot, d.umin, d.umax)) return e;
    return direction('v', 5, d.nv, d.vorder, d.vknot, d.vmin, d.vmax);
}

NurbsPatch::NurbsPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                       std::shared_ptr<const NurbsSpan> span, Bounds2f uv_range)
    : ParametricSurface(std::move(attributes), id, uv_range), m_span(std::move(span)) {}

SurfacePoint NurbsPatch::eval(float u, float v) const {
    const NurbsSpan& s = *m_span;
    float wu[k_max_nurbs_order], dwu[k_max_nurbs_order], wv[k_max_nurbs_order],
        dwv[k_max_nurbs_order];
    bernstein_weights(s.order_u, u, wu, dwu);
    bernstein_weights(s.order_v, v, wv, dwv);
    SurfacePoint sp;
    if (!s.rational) {
        // The same sums in the same order as BicubicPatch::eval.
        for (int j = 0; j < s.order_v; ++j)
            for (int i = 0; i < s.order_u; ++i) {
                const float* c = &s.controls[size_t(j * s.order_u + i) * s.stride];
                const Vec3f p(c[0], c[1], c[2]);
                sp.P += wu[i] * wv[j] * p;
                sp.dPdu += dwu[i] * wv[j] * p;
                sp.dPdv += wu[i] * dwv[j] * p;
            }
        return sp;
    }
    Vec4f a(0.0f), au(0.0f), av(0.0f);
    for (int j = 0; j < s.order_v; ++j)
        for (int i = 0; i < s.order_u; ++i) {
            const float* c = &s.controls[size_t(j * s.order_u + i) * s.stride];
            const Vec4f p(c[0], c[1], c[2], c[3]);
            a += wu[i] * wv[j] * p;
            au += dwu[i] * wv[j] * p;
            av += wu[i] * dwv[j] * p;
        }
    // a.w >= the least weight > 0: the Bernstein weights are a partition of unity.
    sp.P = Vec3f(a) / a.w;
    sp.dPdu = (Vec3f(au) - au.w * sp.P) / a.w;
    sp.dPdv = (Vec3f(av) - av.w * sp.P) / a.w;
    return sp;
}

void NurbsPatch::eval_custom_variable(const SurfaceVariable& var, float u, float v,
                                      float* out) const {
    const NurbsSpan& s = *m_span;
    float wu[k_max_nurbs_order], dwu[k_max_nurbs_order], wv[k_max_nurbs_order],
        dwv[k_max_nurbs_order];
    bernstein_weights(s.order_u, u, wu, dwu);
    bernstein_weights(s.order_v, v, wv, dwv);
    std::fill(out, out + var.components, 0.0f);
    float w = 0.0f;
    for (int j = 0; j < s.order_v; ++j)
        for (int i = 0; i < s.order_u; ++i) {
            const float* c = &s.controls[size_t(j * s.order_u + i) * s.stride];
            const float b = wu[i] * wv[j];
            w += b * c[3];
            for (int k = 0; k < var.components; ++k) out[k] += b * c[var.selector + k];
        }
    if (s.rational)
        for (int k = 0; k < var.components; ++k) out[k] /= w;
}

std::unique_ptr<ParametricSurface> NurbsPatch::with_range(const Bounds2f& uv, uint64_t id) const {
    auto p = std::make_unique<NurbsPatch>(shared_attributes(), id, m_span, uv);
    copy_base_to(*p);
    return p;
}

Bounds3f NurbsPatch::bound() const {
    const NurbsSpan& s = *m_span;
    const int nu = s.order_u, nv = s.order_v;
    // Restrict every u row to [u0, u1], then every column of the result to [v0, v1].
    std::vector<Vec4d> rows(size_t(nu) * nv);
    Vec4d line[k_max_nurbs_order];
    for (int j = 0; j < nv; ++j) {
        for (int i = 0; i < nu; ++i) {
            const float* c = &s.controls[size_t(j * nu + i) * s.stride];
            line[i] = Vec4d(c[0], c[1], c[2], c[3]);
        }
        for (int i = 0; i < nu; ++i)
            rows[size_t(j) * nu + i] =
                restricted_point(line, nu - 1, i, range().min.x, range().max.x);
    }
    Bounds3f b;
    for (int i = 0; i < nu; ++i) {
        for (int j = 0; j < nv; ++j) line[j] = rows[size_t(j) * nu + i];
        for (int j = 0; j < nv; ++j) {
            const Vec4d q = restricted_point(line, nv - 1, j, range().min.y, range().max.y);
            b.extend(Vec3f(Vec3d(q) / q.w));
        }
    }
    return pad_for_rounding(b);
}

bool make_nurbs_patches(std::shared_ptr<const Attributes> attributes, const NurbsDesc& d,
                        const std::vector<Vec4f>& Pw, const PrimvarList& primvars,
                        const std::function<uint64_t()>& next_id,
                        std::vector<std::unique_ptr<Primitive>>& out, std::string* error) {
    auto fail = [&](std::string message) {
        if (error) *error = std::move(message);
        return false;
    };
    if (auto e = check_nurbs(d)) return fail(e->message);
    const size_t npoints = size_t(d.nu) * size_t(d.nv);
    if (Pw.size() != npoints)
        return fail(fmt::format("NuPatch {} x {} needs {} control points, got {}", d.nu, d.nv,
                                npoints, Pw.size()));
    bool rational = false;
    for (size_t i = 0; i < npoints; ++i) {
        if (!(Pw[i].w > 0.0f) || !std::isfinite(Pw[i].w) || !is_finite(Vec3f(Pw[i])))
            return fail(
                fmt::format("NuPatch: control point {} has weight {}; weights must be "
                            "positive and finite",
                            i, Pw[i].w));
        rational |= Pw[i].w != 1.0f;
    }
    // Which variables apply, and each vertex variable's offset in the control records.
    const int su = d.nu - d.uorder + 1, sv = d.nv - d.vorder + 1;  // RISpec spans
    std::string problems;
    std::vector<const PrimvarData*> used;
    std::vector<int> offsets;
    int stride = 4;
    for (const PrimvarData& pv : primvars) {
        if (is_geometry(pv.name) || pv.components <= 0) continue;
        size_t need = 1;
        if (pv.interp == Interp::uniform) need = size_t(su) * sv;
        if (pv.interp == Interp::varying || pv.interp == Interp::facevarying)
            need = size_t(su + 1) * size_t(sv + 1);
        if (pv.interp == Interp::vertex) need = npoints;
        if (pv.element_count() != need) {
            problems += fmt::format(
                "{}primitive variable \"{}\" has {} values, expected {}; "
                "ignored",
                problems.empty() ? "" : "; ", pv.name, pv.values.size(), need * pv.components);
            continue;
        }
        used.push_back(&pv);
        offsets.push_back(pv.interp == Interp::vertex ? stride : -1);
        if (pv.interp == Interp::vertex) stride += pv.components;
    }
    RecordGrid g{d.nu, d.nv, stride, std::vector<double>(npoints * stride)};
    for (size_t k = 0; k < npoints; ++k) {
        double* r = &g.values[k * stride];
        for (int c = 0; c < 4; ++c) r[c] = Pw[k][c];
        for (size_t v = 0; v < used.size(); ++v)
            for (int c = 0; offsets[v] >= 0 && c < used[v]->components; ++c)
                r[offsets[v] + c] = double(Pw[k].w) * used[v]->values[k * used[v]->components + c];
    }
    const std::vector<Segment> useg =
        decompose(g, std::vector<double>(d.uknot.begin(), d.uknot.end()), d.uorder, d.umin, d.umax);
    g = transposed(g);
    const std::vector<Segment> vseg =
        decompose(g, std::vector<double>(d.vknot.begin(), d.vknot.end()), d.vorder, d.vmin, d.vmax);
    g = transposed(g);

    for (const Segment& vs : vseg)
        for (const Segment& us : useg) {
            auto span = std::make_shared<NurbsSpan>();
            span->order_u = d.uorder;
            span->order_v = d.vorder;
            span->stride = stride;
            span->rational = rational;
            span->controls.resize(size_t(d.uorder) * d.vorder * stride);
            for (int b = 0; b < d.vorder; ++b)
                for (int a = 0; a < d.uorder; ++a)
                    for (int c = 0; c < stride; ++c)
                        span->controls[size_t(b * d.uorder + a) * stride + c] =
                            static_cast<float>(g.at(us.first + a, vs.first + b)[c]);
            SurfaceVariables vars;
            for (size_t v = 0; v < used.size(); ++v) {
                const PrimvarData& pv = *used[v];
                SurfaceVariable var;
                var.name = pv.name;
                var.components = pv.components;
                auto element = [&](size_t e, int c) { return pv.values[e * pv.components + c]; };
                switch (pv.interp) {
                    case Interp::constant:
                    case Interp::uniform: {
                        var.mode = SurfaceVariable::Mode::constant;
                        const size_t e = pv.interp == Interp::constant
                                             ? 0
                                             : size_t(vs.span) * su + size_t(us.span);
                        for (int c = 0; c < pv.components; ++c) var.values.push_back(element(e, c));
                        break;
                    }
                    case Interp::varying:
                    case Interp::facevarying: {
                        // The piece's corners, interpolated inside its RISpec span.
                        var.mode = SurfaceVariable::Mode::bilinear;
                        const size_t w = size_t(su + 1);
                        const size_t e00 = size_t(vs.span) * w + size_t(us.span);
                        const size_t e[4] = {e00, e00 + 1, e00 + w, e00 + w + 1};
                        for (double fv : {vs.fa, vs.fb})
                            for (double fu : {us.fa, us.fb})
                                for (int c = 0; c < pv.components; ++c) {
                                    const double lo = glm::mix(double(element(e[0], c)),
                                                               double(element(e[1], c)), fu);
                                    const double hi = glm::mix(double(element(e[2], c)),
                                                               double(element(e[3], c)), fu);
                                    var.values.push_back(static_cast<float>(glm::mix(lo, hi, fv)));
                                }
                        break;
                    }
                    case Interp::vertex:
                        var.mode = SurfaceVariable::Mode::custom;
                        var.selector = offsets[v];
                        break;
                }
                vars.push_back(std::move(var));
            }
            auto patch = std::make_unique<NurbsPatch>(attributes, next_id(), std::move(span));
            patch->set_variables(std::make_shared<const SurfaceVariables>(std::move(vars)));
            out.push_back(std::move(patch));
        }
    if (error) *error = problems;
    return true;
}

}  // namespace tress
