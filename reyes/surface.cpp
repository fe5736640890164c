#include "reyes/surface.h"

#include "reyes/util/hash.h"

namespace tress {

namespace {
constexpr int k_estimate_points = 5;  // per side, for bounds and dice-rate estimates
}

void ParametricSurface::eval_color(float, float, Color3f& Cs, Color3f& Os) const {
    Cs = constant_Cs;
    Os = constant_Os;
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
    const int nu = std::max(1, static_cast<int>(std::ceil(len_u / edge)));
    const int nv = std::max(1, static_cast<int>(std::ceil(len_v / edge)));
    if (static_cast<int64_t>(nu) * nv > ctx.max_grid_size) return std::nullopt;
    return Vec2i(nu, nv);
}

void ParametricSurface::split(const DiceContext& ctx,
                              std::vector<std::unique_ptr<Primitive>>& out) const {
    float len_u = 1.0f, len_v = 1.0f;
    if (!raster_lengths(*ctx.camera, len_u, len_v)) {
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
    const int nu = rate.x + 1, nv = rate.y + 1;
    grid.allocate(nu, nv, GridKind::surface);
    grid.attributes = &attributes();
    grid.primitive_id = id();
    grid.grid_id = id();
    const bool flip = attributes().reverse_orientation;
    for (int j = 0; j < nv; ++j) {
        const float v = glm::mix(m_range.min.y, m_range.max.y, j / float(nv - 1));
        for (int i = 0; i < nu; ++i) {
            const float u = glm::mix(m_range.min.x, m_range.max.x, i / float(nu - 1));
            const int k = grid.index(i, j);
            const SurfacePoint sp = eval(u, v);
            grid.P[k] = sp.P;
            Vec3f n = glm::cross(sp.dPdu, sp.dPdv);
            const float len = glm::length(n);
            grid.N[k] = len > 0.0f && std::isfinite(len) ? n / len : Vec3f(0.0f);
            if (flip) grid.N[k] = -grid.N[k];
            grid.u[k] = u;
            grid.v[k] = v;
            eval_color(u, v, grid.Cs[k], grid.Os[k]);
            grid.id[k] = hash_combine({id(), static_cast<uint64_t>(k)});
        }
    }
    // Degenerate derivatives (sphere poles, collapsed patch edges): borrow a neighbour's normal.
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const int k = grid.index(i, j);
            if (grid.N[k] != Vec3f(0.0f)) continue;
            const int kn = grid.index(i, j == 0 ? std::min(1, nv - 1) : j - 1);
            const int km = grid.index(i == 0 ? std::min(1, nu - 1) : i - 1, j);
            grid.N[k] = grid.N[kn] != Vec3f(0.0f) ? grid.N[kn] : grid.N[km];
        }
}

}  // namespace tress
