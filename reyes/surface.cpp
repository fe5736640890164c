#include "reyes/surface.h"

#include "reyes/util/hash.h"

#include <fmt/format.h>

namespace tress {

namespace {
constexpr int k_estimate_points = 5;  // per side, for dice-rate estimates

void append_error(std::string* error, const std::string& message) {
    if (!error) return;
    if (!error->empty()) *error += "; ";
    *error += message;
}

// Position variables are the surface itself; a user "N" stays a variable and replaces the
// geometric normal when diced (see ParametricSurface::dice).
bool is_geometry(const std::string& name) {
    return name == "P" || name == "Pw" || name == "Pz" || name == "Np";
}

bool is_user_normal(const SurfaceVariable& var) { return var.components == 3 && var.name == "N"; }

float cubic_bezier_weight(int i, float t) {
    const float s = 1.0f - t;
    switch (i) {
        case 0: return s * s * s;
        case 1: return 3.0f * t * s * s;
        case 2: return 3.0f * t * t * s;
        default: return t * t * t;
    }
}
}  // namespace

SurfaceVariables make_surface_variables(const PrimvarList& primvars, const VariableLayout& layout,
                                        std::string* error) {
    SurfaceVariables vars;
    for (const PrimvarData& pv : primvars) {
        if (is_geometry(pv.name) || pv.components <= 0) continue;
        SurfaceVariable var;
        var.name = pv.name;
        var.components = pv.components;
        const int count = static_cast<int>(pv.element_count());
        std::vector<int> elements;
        switch (pv.interp) {
            case Interp::constant:
                var.mode = SurfaceVariable::Mode::constant;
                elements = {0};
                break;
            case Interp::uniform:
                var.mode = SurfaceVariable::Mode::constant;
                elements = {layout.uniform};
                break;
            case Interp::varying:
                var.mode = SurfaceVariable::Mode::bilinear;
                elements.assign(layout.varying.begin(), layout.varying.end());
                break;
            case Interp::facevarying:
                var.mode = SurfaceVariable::Mode::bilinear;
                elements.assign(layout.facevarying.begin(), layout.facevarying.end());
                break;
            case Interp::vertex:
                var.mode = layout.vertex.size() == 16 ? SurfaceVariable::Mode::bezier
                                                      : SurfaceVariable::Mode::bilinear;
                elements = layout.vertex;
                if (elements.size() != 4 && elements.size() != 16) elements.clear();
                break;
        }
        bool ok = !elements.empty();
        for (int e : elements) ok = ok && e >= 0 && e < count;
        if (!ok) {
            append_error(error, fmt::format("primitive variable \"{}\" has {} values, too few for "
                                            "this primitive; ignored",
                                            pv.name, pv.values.size()));
            continue;
        }
        var.values.reserve(elements.size() * pv.components);
        for (int e : elements)
            for (int c = 0; c < pv.components; ++c)
                var.values.push_back(pv.values[size_t(e) * pv.components + c]);
        vars.push_back(std::move(var));
    }
    return vars;
}

void bilinear_blend(const float* corners, int n, float u, float v, float* out) {
    for (int c = 0; c < n; ++c) {
        const float a = glm::mix(corners[c], corners[n + c], u);
        const float b = glm::mix(corners[2 * n + c], corners[3 * n + c], u);
        out[c] = glm::mix(a, b, v);
    }
}

void bezier_blend(const float* controls, int n, float u, float v, float* out) {
    float wu[4], wv[4];
    for (int i = 0; i < 4; ++i) {
        wu[i] = cubic_bezier_weight(i, u);
        wv[i] = cubic_bezier_weight(i, v);
    }
    for (int c = 0; c < n; ++c) {
        float sum = 0.0f;
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 4; ++i) sum += wu[i] * wv[j] * controls[(j * 4 + i) * n + c];
        out[c] = sum;
    }
}

Bounds3f pad_for_rounding(Bounds3f b) {
    if (!(b.min.x <= b.max.x)) return b;  // empty
    const float scale = std::max(max_component(glm::abs(b.min)), max_component(glm::abs(b.max)));
    b.pad(scale * 1e-5f + 1e-30f);
    return b;
}

void ParametricSurface::eval_custom_variable(const SurfaceVariable& var, float, float,
                                             float* out) const {
    std::fill(out, out + var.components, 0.0f);
}

void ParametricSurface::eval_variable(const SurfaceVariable& var, float u, float v,
                                      float* out) const {
    switch (var.mode) {
        case SurfaceVariable::Mode::constant:
            std::copy(var.values.begin(), var.values.begin() + var.components, out);
            break;
        case SurfaceVariable::Mode::bilinear:
            bilinear_blend(var.values.data(), var.components, u, v, out);
            break;
        case SurfaceVariable::Mode::bezier:
            bezier_blend(var.values.data(), var.components, u, v, out);
            break;
        case SurfaceVariable::Mode::custom: eval_custom_variable(var, u, v, out); break;
    }
}

void ParametricSurface::copy_base_to(ParametricSurface& piece) const {
    piece.constant_Cs = constant_Cs;
    piece.constant_Os = constant_Os;
    piece.m_vars = m_vars;
}

Bounds3f ParametricSurface::bound() const {
    constexpr int n = 9;
    Bounds3f b;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const float u = glm::mix(m_range.min.x, m_range.max.x, i / float(n - 1));
            const float v = glm::mix(m_range.min.y, m_range.max.y, j / float(n - 1));
            b.extend(eval(u, v).P);
        }
    b.pad(glm::length(b.diagonal()) * 0.125f);
    return b;
}

bool ParametricSurface::raster_lengths(const Camera& camera, float& len_u, float& len_v) const {
    constexpr int n = k_estimate_points;
    Vec2f r[n][n];
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const float u = glm::mix(m_range.min.x, m_range.max.x, i / float(n - 1));
            const float v = glm::mix(m_range.min.y, m_range.max.y, j / float(n - 1));
            const Vec3f p = eval(u, v).P;
            if (camera.projection() == ProjectionKind::perspective && !(p.z > 1e-6f)) return false;
            r[j][i] = Vec2f(camera.raster_from_camera(p));
        }
    len_u = len_v = 0.0f;
    for (int j = 0; j < n; ++j) {
        float lu = 0.0f, lv = 0.0f;
        for (int i = 0; i + 1 < n; ++i) {
            lu += glm::length(r[j][i + 1] - r[j][i]);
            lv += glm::length(r[i + 1][j] - r[i][j]);
        }
        len_u = std::max(len_u, lu);
        len_v = std::max(len_v, lv);
    }
    return std::isfinite(len_u) && std::isfinite(len_v);
}

std::optional<Vec2i> ParametricSurface::dice_rate(const DiceContext& ctx) const {
    float len_u, len_v;
    if (!raster_lengths(*ctx.camera, len_u, len_v)) return std::nullopt;
    // ShadingRate is an area in pixels: a micropolygon edge is its square root.
    const float edge = std::sqrt(std::max(attributes().shading_rate, 1e-4f));
    const float fu = std::ceil(len_u / edge), fv = std::ceil(len_v / edge);
    // Compare in float first: a huge raster size must split, not overflow an int.
    if (std::max(fu, 1.0f) * std::max(fv, 1.0f) > float(ctx.max_grid_size)) return std::nullopt;
    return Vec2i(std::max(1, static_cast<int>(fu)), std::max(1, static_cast<int>(fv)));
}

void ParametricSurface::split(const DiceContext& ctx,
                              std::vector<std::unique_ptr<Primitive>>& out) const {
    float len_u = 1.0f, len_v = 1.0f;
    if (!ctx.camera || !raster_lengths(*ctx.camera, len_u, len_v)) {
        // Straddles the eye plane: alternate by parametric size.
        len_u = m_range.max.x - m_range.min.x;
        len_v = m_range.max.y - m_range.min.y;
    }
    const Vec2f mid = m_range.centre();
    Bounds2f a = m_range, b = m_range;
    if (len_u >= len_v) {
        a.max.x = mid.x;
        b.min.x = mid.x;
    } else {
        a.max.y = mid.y;
        b.min.y = mid.y;
    }
    out.push_back(with_range(a, child_id(0)));
    out.push_back(with_range(b, child_id(1)));
}

void ParametricSurface::dice(const DiceContext&, Vec2i rate, Grid& grid) const {
    const int nu = std::max(rate.x, 1) + 1, nv = std::max(rate.y, 1) + 1;
    grid.allocate(nu, nv, GridKind::surface);
    grid.attributes = &attributes();
    grid.primitive_id = id();
    grid.grid_id = id();
    grid.primvars.clear();
    const bool flip = attributes().reverse_orientation;
    const Vec2f extent = m_range.diagonal();
    for (int j = 0; j < nv; ++j) {
        const float v = glm::mix(m_range.min.y, m_range.max.y, j / float(nv - 1));
        for (int i = 0; i < nu; ++i) {
            const float u = glm::mix(m_range.min.x, m_range.max.x, i / float(nu - 1));
            const int k = grid.index(i, j);
            const SurfacePoint sp = eval(u, v);
            grid.P[k] = sp.P;
            Vec3f n = glm::cross(sp.dPdu, sp.dPdv);
            float len = glm::length(n);
            const float scale = glm::dot(sp.dPdu, sp.dPdu) + glm::dot(sp.dPdv, sp.dPdv);
            if (!(len > 1e-6f * scale) || !std::isfinite(len)) {
                // Collapsed derivative (sphere pole, triangle apex): the normal is the limit from
                // inside the domain, so take it a little towards the centre.
                const Vec2f c = m_range.centre();
                const float un = u + (c.x - u) * 1e-3f + (c.x >= u ? 1e-6f : -1e-6f) * extent.x;
                const float vn = v + (c.y - v) * 1e-3f + (c.y >= v ? 1e-6f : -1e-6f) * extent.y;
                const SurfacePoint sq = eval(un, vn);
                n = glm::cross(sq.dPdu, sq.dPdv);
                len = glm::length(n);
            }
            grid.N[k] = len > 0.0f && std::isfinite(len) ? n / len : Vec3f(0.0f);
            if (flip) grid.N[k] = -grid.N[k];
            grid.u[k] = u;
            grid.v[k] = v;
            grid.Cs[k] = constant_Cs;
            grid.Os[k] = constant_Os;
            grid.id[k] = hash_combine({id(), static_cast<uint64_t>(k)});
        }
    }
    // Still degenerate (a fully collapsed edge): borrow a neighbour's normal.
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const int k = grid.index(i, j);
            if (grid.N[k] != Vec3f(0.0f)) continue;
            const int kn = grid.index(i, j == 0 ? std::min(1, nv - 1) : j - 1);
            const int km = grid.index(i == 0 ? std::min(1, nu - 1) : i - 1, j);
            grid.N[k] = grid.N[kn] != Vec3f(0.0f) ? grid.N[kn] : grid.N[km];
        }
    if (!m_vars) return;
    std::vector<float> tmp;
    for (const SurfaceVariable& var : *m_vars) {
        if (is_user_normal(var)) {
            // RISpec: a supplied N is the shading normal as given (Orientation flips only the
            // geometric one). Where it interpolates to zero or non-finite, the geometric normal
            // stays.
            float t[3];
            for (int k = 0; k < nu * nv; ++k) {
                eval_variable(var, grid.u[k], grid.v[k], t);
                const Vec3f n(t[0], t[1], t[2]);
                const float len = glm::length(n);
                if (len > 0.0f && std::isfinite(len)) grid.N[k] = n / len;
            }
            continue;
        }
        Color3f* colour = nullptr;
        if (var.components == 3 && var.name == "Cs") colour = grid.Cs.data();
        if (var.components == 3 && var.name == "Os") colour = grid.Os.data();
        GridPrimvar* gp = nullptr;
        if (!colour) {
            grid.primvars.push_back({var.name, var.components, {}});
            gp = &grid.primvars.back();
            gp->values.resize(size_t(nu) * nv * var.components);
        }
        tmp.resize(var.components);
        for (int k = 0; k < nu * nv; ++k) {
            eval_variable(var, grid.u[k], grid.v[k], tmp.data());
            if (colour)
                colour[k] = Color3f(tmp[0], tmp[1], tmp[2]);
            else
                std::copy(tmp.begin(), tmp.end(), gp->values.begin() + size_t(k) * var.components);
        }
    }
}

}  // namespace tress
