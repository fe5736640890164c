// The pipeline side of shadow-ray occlusion: Primitive::add_occluders for curves, parametric
// surfaces and quadrics, turning render-space primitives into the plain OccluderSet of
// shading/occlusion.h. Curves pass their converted Bezier controls straight through (radius =
// width / 2; per-CV normals give normal-oriented ribbons; segment opacity is the mean of its four
// Os controls, which is exactly the mean of the Bezier polynomial over the segment). Surfaces
// become triangles of a regular (nu x nv) lattice of eval() over their range, with nu, nv chosen
// from second differences on a 17 x 17 sample so that the chord-error estimate
//   |Puu| du^2 / 8 + |Pvv| dv^2 / 8 + |Puv| du dv / 4
// stays under 5e-4 of the surface's box diagonal (clamped to 1..256 per direction); the estimate
// is stored as Mesh::max_error. Full spheres under a similarity transform are exact spheres.
// Primitives with casts_shadows == false, emitter materials (an area light's own geometry) and
// fully transparent ones add nothing.
#include "reyes/curves.h"
#include "reyes/quadrics.h"
#include "reyes/surface.h"
#include "reyes/util/transform.h"
#include "shading/occlusion.h"

namespace tress {

namespace {

/// Chord-error target relative to the surface's box diagonal.
constexpr float k_tessellation_tolerance = 5e-4f;
constexpr int k_max_tessellation = 256;
constexpr int k_sample_cells = 16;

bool casts_shadows(const Primitive& p) {
    const Attributes& a = p.attributes();
    if (!a.casts_shadows) return false;
    return !(a.material && a.material->kind == SurfaceKind::emitter);
}

// The surface's opacity at the centre of its range (Os variable or the constant).
Color3f surface_opacity(const ParametricSurface& s) {
    if (s.variables())
        for (const SurfaceVariable& var : *s.variables())
            if (var.name == "Os" && var.components == 3) {
                Color3f o;
                const Vec2f c = s.range().centre();
                s.eval_variable(var, c.x, c.y, &o.x);
                return o;
            }
    return s.constant_Os;
}

// Appends a run of consecutive segments [s0, s1) of one kind as one Curves entry.
void add_curve_run(const CurveData& d, uint64_t id, int s0, int s1, bool oriented,
                   OccluderSet& set) {
    if (s0 >= s1) return;
    OccluderSet::Curves out;
    out.id = id;
    out.first_segment = static_cast<uint32_t>(s0);
    const int stride = d.stride();
    out.cvs.reserve(size_t(s1 - s0) * 4);
    bool per_segment_opacity = d.ch_Os >= 0;
    for (int s = s0; s < s1; ++s) {
        const float* q = d.controls(s);
        Color3f os_sum(0.0f);
        for (int k = 0; k < 4; ++k) {
            const float* c = q + k * stride;
            out.cvs.emplace_back(c[0], c[1], c[2], 0.5f * std::abs(c[d.ch_width]));
            if (oriented) out.normals.emplace_back(c[d.ch_N], c[d.ch_N + 1], c[d.ch_N + 2]);
            if (per_segment_opacity) os_sum += Color3f(c[d.ch_Os], c[d.ch_Os + 1], c[d.ch_Os + 2]);
        }
        if (per_segment_opacity) out.opacity.push_back(0.25f * os_sum);
    }
    if (!per_segment_opacity && d.constant_Os != Color3f(1.0f)) out.opacity = {d.constant_Os};
    set.curves.push_back(std::move(out));
}

// True when every normal control of the segment makes a usable ribbon (not zero, not along the
// curve's chord).
bool has_usable_normals(const CurveData& d, int segment) {
    const float* q = d.controls(segment);
    const int stride = d.stride();
    const Vec3f chord(q[3 * stride] - q[0], q[3 * stride + 1] - q[1], q[3 * stride + 2] - q[2]);
    for (int k = 0; k < 4; ++k) {
        const float* c = q + k * stride;
        const Vec3f n(c[d.ch_N], c[d.ch_N + 1], c[d.ch_N + 2]);
        if (!(glm::dot(n, n) > 1e-20f)) return false;
        const Vec3f side = glm::cross(n, chord);
        if (glm::dot(chord, chord) > 0.0f &&
            !(glm::dot(side, side) > 1e-6f * glm::dot(n, n) * glm::dot(chord, chord)))
            return false;
    }
    return true;
}

}  // namespace

void CurvesPrimitive::add_occluders(OccluderSet& set) const {
    if (!casts_shadows(*this)) return;
    const CurveData& d = *m_data;
    if (d.ch_Os < 0 && is_black(d.constant_Os)) return;
    // The curves' segments are consecutive in CurveData: one entry for the whole range, split
    // into runs where segments with usable normals (oriented) and without (flat, which is also how
    // dicing falls back to camera-facing ribbons) alternate.
    const int first = d.first_segment(m_first);
    const int end = d.first_segment(m_end);  // first_segment(curve_count()) is the total
    if (first >= end) return;
    int run_start = first;
    bool run_oriented = d.ch_N >= 0 && has_usable_normals(d, first);
    for (int s = first + 1; s <= end; ++s) {
        const bool oriented = s < end && d.ch_N >= 0 && has_usable_normals(d, s);
        if (s == end || oriented != run_oriented) {
            add_curve_run(d, id(), run_start, s, run_oriented, set);
            run_start = s;
            run_oriented = oriented;
        }
    }
}

void ParametricSurface::add_occluders(OccluderSet& set) const {
    if (!casts_shadows(*this)) return;
    const Color3f opacity = surface_opacity(*this);
    if (is_black(opacity)) return;
    const Bounds2f& r = range();
    auto at = [&](float a, float b) {
        return eval(glm::mix(r.min.x, r.max.x, a), glm::mix(r.min.y, r.max.y, b)).P;
    };
    // Second differences over a lattice, in units of the range-local parameter.
    constexpr int n = k_sample_cells;
    std::vector<Vec3f> lattice(size_t(n + 1) * (n + 1));
    Bounds3f box;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const Vec3f p = at(float(i) / n, float(j) / n);
            lattice[size_t(j) * (n + 1) + i] = p;
            if (is_finite(p)) box.extend(p);
        }
    if (box.empty()) return;
    auto L = [&](int i, int j) { return lattice[size_t(j) * (n + 1) + i]; };
    float puu = 0.0f, pvv = 0.0f, puv = 0.0f;
    const float inv_h2 = float(n * n);
    auto len = [](const Vec3f& v) { return is_finite(v) ? glm::length(v) : 0.0f; };
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            if (i > 0 && i < n)
                puu = std::max(puu, len(L(i - 1, j) - 2.0f * L(i, j) + L(i + 1, j)) * inv_h2);
            if (j > 0 && j < n)
                pvv = std::max(pvv, len(L(i, j - 1) - 2.0f * L(i, j) + L(i, j + 1)) * inv_h2);
            if (i < n && j < n)
                puv = std::max(puv,
                               len(L(i + 1, j + 1) - L(i + 1, j) - L(i, j + 1) + L(i, j)) * inv_h2);
        }
    const float tol = std::max(k_tessellation_tolerance * glm::length(box.diagonal()), 1e-30f);
    // Each of the three error terms gets a third of the tolerance.
    float fu = std::sqrt(3.0f * puu / (8.0f * tol)), fv = std::sqrt(3.0f * pvv / (8.0f * tol));
    fu = std::max(fu, 1.0f);
    fv = std::max(fv, 1.0f);
    const float twist = 3.0f * puv / (4.0f * tol * fu * fv);
    if (twist > 1.0f) {
        fu *= std::sqrt(twist);
        fv *= std::sqrt(twist);
    }
    const int nu =
        std::clamp(static_cast<int>(std::ceil(std::min(fu, 1e6f))), 1, k_max_tessellation);
    const int nv =
        std::clamp(static_cast<int>(std::ceil(std::min(fv, 1e6f))), 1, k_max_tessellation);

    OccluderSet::Mesh mesh;
    mesh.id = id();
    mesh.opacity = opacity;
    mesh.max_error = puu / (8.0f * nu * nu) + pvv / (8.0f * nv * nv) + puv / (4.0f * nu * nv);
    mesh.positions.reserve(size_t(nu + 1) * (nv + 1));
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i <= nu; ++i) mesh.positions.push_back(at(float(i) / nu, float(j) / nv));
    auto vertex = [&](int i, int j) { return static_cast<uint32_t>(j * (nu + 1) + i); };
    auto add_triangle = [&](uint32_t a, uint32_t b, uint32_t c) {
        const Vec3f &pa = mesh.positions[a], &pb = mesh.positions[b], &pc = mesh.positions[c];
        if (!is_finite(pa) || !is_finite(pb) || !is_finite(pc)) return;
        const Vec3f area = glm::cross(pb - pa, pc - pa);
        if (!(glm::dot(area, area) > 0.0f)) return;  // collapsed (poles, degenerate patches)
        mesh.indices.insert(mesh.indices.end(), {a, b, c});
    };
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            add_triangle(vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1));
            add_triangle(vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1));
        }
    if (!mesh.indices.empty()) set.meshes.push_back(std::move(mesh));
}

void Quadric::add_occluders(OccluderSet& set) const {
    if (!casts_shadows(*this)) return;
    const QuadricDesc& d = m_desc;
    const Mat4f& m = m_render_from_object;
    const Bounds2f& r = range();
    const bool full_range = r.min == Vec2f(0.0f) && r.max == Vec2f(1.0f);
    const bool full_sphere = d.kind == QuadricKind::sphere && full_range &&
                             std::abs(d.thetamax) >= k_two_pi * (1.0f - 1e-6f) &&
                             d.phimin <= -k_pi_over_2 * (1.0f - 1e-6f) &&
                             d.phimax >= k_pi_over_2 * (1.0f - 1e-6f);
    // A similarity (rotation, reflection, uniform scale, translation) keeps a sphere a sphere.
    const Vec3f c0(m[0]), c1(m[1]), c2(m[2]);
    const float s0 = glm::length(c0), s1 = glm::length(c1), s2 = glm::length(c2);
    const float tol = 1e-5f * std::max(s0, std::max(s1, s2));
    const bool similarity = m[0][3] == 0.0f && m[1][3] == 0.0f && m[2][3] == 0.0f &&
                            m[3][3] == 1.0f && std::abs(s0 - s1) <= tol &&
                            std::abs(s0 - s2) <= tol && std::abs(glm::dot(c0, c1)) <= tol * s0 &&
                            std::abs(glm::dot(c0, c2)) <= tol * s0 &&
                            std::abs(glm::dot(c1, c2)) <= tol * s0;
    if (!full_sphere || !similarity) {
        ParametricSurface::add_occluders(set);
        return;
    }
    const Color3f opacity = surface_opacity(*this);
    if (is_black(opacity)) return;
    OccluderSet::Sphere s;
    s.centre = transform_point(m, Vec3f(0.0f));
    s.radius = std::abs(d.radius) * (s0 + s1 + s2) / 3.0f;
    s.opacity = opacity;
    s.id = id();
    set.spheres.push_back(s);
}

}  // namespace tress
