#include "reyes/patches.h"

#include <fmt/format.h>

namespace tress {

namespace {

// The blossom of a cubic Bezier curve at (t1, t2, t3): de Casteljau with one value per level.
Vec3f blossom(const std::array<Vec3f, 4>& p, float t1, float t2, float t3) {
    Vec3f a[3] = {glm::mix(p[0], p[1], t1), glm::mix(p[1], p[2], t1), glm::mix(p[2], p[3], t1)};
    Vec3f b[2] = {glm::mix(a[0], a[1], t2), glm::mix(a[1], a[2], t2)};
    return glm::mix(b[0], b[1], t3);
}

}  // namespace

std::array<Vec3f, 4> restrict_bezier(const std::array<Vec3f, 4>& p, float a, float b) {
    return {blossom(p, a, a, a), blossom(p, a, a, b), blossom(p, a, b, b), blossom(p, b, b, b)};
}

BilinearPatch::BilinearPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                             const std::array<Vec3f, 4>& corners, Bounds2f uv_range)
    : ParametricSurface(std::move(attributes), id, uv_range), m_corners(corners) {}

SurfacePoint BilinearPatch::eval(float u, float v) const {
    const auto& c = m_corners;
    SurfacePoint sp;
    const Vec3f a = glm::mix(c[0], c[1], u), b = glm::mix(c[2], c[3], u);
    sp.P = glm::mix(a, b, v);
    sp.dPdu = glm::mix(c[1] - c[0], c[3] - c[2], v);
    sp.dPdv = b - a;
    return sp;
}

std::unique_ptr<ParametricSurface> BilinearPatch::with_range(const Bounds2f& uv,
                                                             uint64_t id) const {
    auto p = std::make_unique<BilinearPatch>(shared_attributes(), id, m_corners, uv);
    copy_base_to(*p);
    return p;
}

Bounds3f BilinearPatch::bound() const {
    Bounds3f b;
    for (int k = 0; k < 4; ++k)
        b.extend(eval((k & 1) ? range().max.x : range().min.x,
                      (k & 2) ? range().max.y : range().min.y)
                     .P);
    return pad_for_rounding(b);
}

BicubicPatch::BicubicPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                           std::shared_ptr<const std::array<Vec3f, 16>> bezier, Bounds2f uv_range)
    : ParametricSurface(std::move(attributes), id, uv_range), m_bezier(std::move(bezier)) {}

SurfacePoint BicubicPatch::eval(float u, float v) const {
    float wu[4], dwu[4], wv[4], dwv[4];
    bernstein(u, wu, dwu);
    bernstein(v, wv, dwv);
    SurfacePoint sp;
    const auto& q = *m_bezier;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
            const Vec3f& p = q[j * 4 + i];
            sp.P += wu[i] * wv[j] * p;
            sp.dPdu += dwu[i] * wv[j] * p;
            sp.dPdv += wu[i] * dwv[j] * p;
        }
    return sp;
}

std::unique_ptr<ParametricSurface> BicubicPatch::with_range(const Bounds2f& uv,
                                                            uint64_t id) const {
    auto p = std::make_unique<BicubicPatch>(shared_attributes(), id, m_bezier, uv);
    copy_base_to(*p);
    return p;
}

Bounds3f BicubicPatch::bound() const {
    const auto& q = *m_bezier;
    // Restrict every row to [u0, u1], then every column of the result to [v0, v1].
    std::array<Vec3f, 16> rows;
    for (int j = 0; j < 4; ++j) {
        const auto r = restrict_bezier({q[j * 4], q[j * 4 + 1], q[j * 4 + 2], q[j * 4 + 3]},
                                       range().min.x, range().max.x);
        for (int i = 0; i < 4; ++i) rows[j * 4 + i] = r[i];
    }
    Bounds3f b;
    for (int i = 0; i < 4; ++i) {
        const auto c = restrict_bezier({rows[i], rows[4 + i], rows[8 + i], rows[12 + i]},
                                       range().min.y, range().max.y);
        for (const Vec3f& p : c) b.extend(p);
    }
    return pad_for_rounding(b);
}

std::unique_ptr<Primitive> make_patch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      bool bicubic, const CubicBasis& ubasis,
                                      const CubicBasis& vbasis, const PrimvarList& primvars,
                                      std::string* error) {
    const size_t n = bicubic ? 16 : 4;
    const PrimvarData* P = find_primvar(primvars, "P");
    if (!P || P->components != 3 || P->element_count() != n) {
        if (error)
            *error = fmt::format("Patch \"{}\" needs {} vertex points P, got {}",
                                 bicubic ? "bicubic" : "bilinear", n,
                                 P && P->components == 3 ? P->element_count() : 0);
        return nullptr;
    }
    VariableLayout layout;
    layout.vertex.resize(n);
    for (size_t i = 0; i < n; ++i) layout.vertex[i] = static_cast<int>(i);
    return make_patch(std::move(attributes), id, bicubic, ubasis, vbasis, primvars, layout, error);
}

std::unique_ptr<Primitive> make_patch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      bool bicubic, const CubicBasis& ubasis,
                                      const CubicBasis& vbasis, const PrimvarList& primvars,
                                      const VariableLayout& layout, std::string* error) {
    const size_t n = bicubic ? 16 : 4;
    const PrimvarData* P = find_primvar(primvars, "P");
    if (!P || P->components != 3 || layout.vertex.size() != n) {
        if (error)
            *error = fmt::format("Patch \"{}\" needs {} vertex points P, got {}",
                                 bicubic ? "bicubic" : "bilinear", n,
                                 P && P->components == 3 ? layout.vertex.size() : 0);
        return nullptr;
    }
    // The patch's own control points, in layout order (u fastest).
    std::vector<float> pv(3 * n);
    for (size_t i = 0; i < n; ++i) {
        const int e = layout.vertex[i];
        if (e < 0 || size_t(e) >= P->element_count()) {
            if (error)
                *error = fmt::format("Patch: control point {} is outside the {} points P", e,
                                     P->element_count());
            return nullptr;
        }
        const Vec3f p = P->vec3(size_t(e));
        if (!is_finite(p)) {
            if (error) *error = fmt::format("Patch: point {} is not finite", e);
            return nullptr;
        }
        pv[3 * i] = p.x, pv[3 * i + 1] = p.y, pv[3 * i + 2] = p.z;
    }
    std::string var_error;
    SurfaceVariables vars = make_surface_variables(primvars, layout, &var_error);
    if (error) *error = var_error;

    std::unique_ptr<ParametricSurface> patch;
    auto point = [&](int i) { return Vec3f(pv[3 * i], pv[3 * i + 1], pv[3 * i + 2]); };
    if (!bicubic) {
        patch = std::make_unique<BilinearPatch>(
            std::move(attributes), id,
            std::array<Vec3f, 4>{point(0), point(1), point(2), point(3)});
    } else {
        const auto cu = to_bezier_matrix(ubasis.m), cv = to_bezier_matrix(vbasis.m);
        // Converts 16 elements (u fastest) of `stride` floats to Bezier in place.
        auto to_bezier = [&](float* values, int components) {
            for (int j = 0; j < 4; ++j)
                convert_controls(cu, values + j * 4 * components, components, components);
            for (int i = 0; i < 4; ++i)
                convert_controls(cv, values + i * components, 4 * components, components);
        };
        auto net = std::make_shared<std::array<Vec3f, 16>>();
        to_bezier(pv.data(), 3);
        for (int i = 0; i < 16; ++i) (*net)[i] = point(i);
        for (SurfaceVariable& var : vars)
            if (var.mode == SurfaceVariable::Mode::bezier) to_bezier(var.values.data(), var.components);
        patch = std::make_unique<BicubicPatch>(std::move(attributes), id, std::move(net));
    }
    patch->set_variables(std::make_shared<const SurfaceVariables>(std::move(vars)));
    return patch;
}

}  // namespace tress
