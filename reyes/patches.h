// Patch "bilinear" and Patch "bicubic" (RISpec 3.2 §5.3.1): a bilinear patch interpolates its four
// corners P00 P10 P01 P11 (u fastest); a bicubic patch of 16 points in any u and v basis is turned
// into its tensor-product Bezier control net once (Q = inverse(B_bezier) B P along u, then v), so
// evaluation is Bernstein form and a split piece's bound is the box of its own Bezier sub-net
// (found by blossoming the restriction to the piece's [u0,u1] x [v0,v1]): both are convex-hull
// bounds, hence conservative. Polygons reuse the bilinear patch for each triangle and quad, and
// a PatchMesh (patch_mesh.h) becomes one of these patches per mesh face.
#pragma once

#include "reyes/basis.h"
#include "reyes/surface.h"

#include <array>
#include <memory>
#include <string>

namespace tress {

class BilinearPatch final : public ParametricSurface {
public:
    /// Corners in render space: P00 (u=0,v=0), P10, P01, P11.
    BilinearPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                  const std::array<Vec3f, 4>& corners,
                  Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));
    SurfacePoint eval(float u, float v) const override;
    std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const override;
    /// The box of the piece's four corners (a bilinear patch lies in their convex hull).
    Bounds3f bound() const override;

private:
    std::array<Vec3f, 4> m_corners;
};

class BicubicPatch final : public ParametricSurface {
public:
    /// Bezier control net in render space, u fastest.
    BicubicPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                 std::shared_ptr<const std::array<Vec3f, 16>> bezier,
                 Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));
    SurfacePoint eval(float u, float v) const override;
    std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const override;
    /// The box of the Bezier control net of the piece's sub-rectangle.
    Bounds3f bound() const override;

private:
    std::shared_ptr<const std::array<Vec3f, 16>> m_bezier;
};

/// The 4 cubic Bezier control points of the restriction of one to [a, b] (blossoming).
std::array<Vec3f, 4> restrict_bezier(const std::array<Vec3f, 4>& p, float a, float b);

/// Patch "bilinear" (4 vertex P) or "bicubic" (16 vertex P, u fastest, in ubasis x vbasis).
/// `primvars` holds P in render space and any other variables: uniform and constant take 1 value,
/// varying and facevarying 4 (the corners), vertex 4 or 16 (interpolated like P). Returns nullptr
/// and sets *error when P is missing, has the wrong count or is not finite.
std::unique_ptr<Primitive> make_patch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      bool bicubic, const CubicBasis& ubasis,
                                      const CubicBasis& vbasis, const PrimvarList& primvars,
                                      std::string* error);

/// One patch whose control points are elements of a larger vertex array (a patch of a PatchMesh,
/// patch_mesh.h): `layout.vertex` picks the 4 or 16 elements (u fastest) of P and of every vertex
/// variable, `layout.uniform`, `.varying` and `.facevarying` the patch's elements of those
/// classes. The same construction as the 4- or 16-point make_patch (bit-identical for the
/// identity layout). Returns nullptr and sets *error when P is missing or an index is outside it.
std::unique_ptr<Primitive> make_patch(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      bool bicubic, const CubicBasis& ubasis,
                                      const CubicBasis& vbasis, const PrimvarList& primvars,
                                      const VariableLayout& layout, std::string* error);

}  // namespace tress
