// NuPatch (RISpec 3.2 §5.4, RiNuPatch): a tensor-product non-uniform rational B-spline surface
// of nu x nv homogeneous control points (u fastest), order k (degree k - 1) and a
// non-decreasing knot vector of n + k values per direction, drawn over [umin, umax] x
// [vmin, vmax]. The surface is cut into its rational Bezier pieces once, by knot insertion
// (Boehm 1980, "Inserting new knots into B-spline curves", CAD 12(4); Piegl & Tiller, The NURBS
// Book, §5.2 knot insertion and §5.3 Bezier decomposition): every breakpoint in the range,
// umin and umax included, is inserted until its multiplicity is the degree, after which the
// k x k control points of each non-empty knot span are that span's Bezier net. A NurbsPatch is
// one span: evaluation is Bernstein form in homogeneous space, S = A / A_w with
// dS/du = (A_u - A_w,u S) / A_w (quotient rule), and a split piece's bound is the box of the
// projected control points of its own sub-net (found by blossoming), which contains it because
// positive weights keep the rational surface in the convex hull of those points. Vertex
// variables are inserted with P (as w * value) and interpolate exactly like it; uniform values
// are per knot span and varying/facevarying values at the span corners, as RISpec counts them
// (nu - uorder + 1 spans per direction, empty ones included). Trim curves are not supported.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "reyes/surface.h"

namespace tress {

/// Largest supported order (degree + 1) per direction.
constexpr int k_max_nurbs_order = 16;

/// The request's knot structure, parameters as written in RIB.
struct NurbsDesc {
    int nu = 0, uorder = 0;
    std::vector<float> uknot;  ///< nu + uorder values, non-decreasing
    float umin = 0.0f, umax = 1.0f;
    int nv = 0, vorder = 0;
    std::vector<float> vknot;
    float vmin = 0.0f, vmax = 1.0f;
};

/// What is wrong with a NurbsDesc and which NuPatch argument (0-based: 2 uknot, 3 umin, 4 umax,
/// 7 vknot, 8 vmin, 9 vmax, 1 / 6 the orders) it is about.
struct NurbsError {
    int arg = 0;
    std::string message;
};

/// Checks counts, orders, knot monotonicity and that the ranges are non-empty and inside the
/// knots' domain [knot[order-1], knot[n]]. nullopt when valid.
std::optional<NurbsError> check_nurbs(const NurbsDesc& d);

/// One rational Bezier span's controls: order_u x order_v records (u fastest) of `stride`
/// floats, [w x, w y, w z, w, w * value of each vertex variable...], render space.
struct NurbsSpan {
    int order_u = 0, order_v = 0, stride = 4;
    bool rational = false;  ///< false when every weight is 1 (no division)
    std::vector<float> controls;
};

class NurbsPatch final : public ParametricSurface {
  public:
    /// One span over its own [0,1]^2 (the piece's range a sub-rectangle of it).
    NurbsPatch(std::shared_ptr<const Attributes> attributes, uint64_t id,
               std::shared_ptr<const NurbsSpan> span,
               Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));
    SurfacePoint eval(float u, float v) const override;
    std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const override;
    /// The box of the projected control points of the piece's Bezier sub-net.
    Bounds3f bound() const override;
    /// Vertex variables: `selector` is the variable's offset in the span's records.
    void eval_custom_variable(const SurfaceVariable& var, float u, float v,
                              float* out) const override;

  private:
    std::shared_ptr<const NurbsSpan> m_span;
};

/// Appends one NurbsPatch per non-empty knot span inside the range, v rows outer, each with the
/// id next_id() returns. `Pw` holds the nu * nv homogeneous control points in render space
/// (x w, y w, z w, w) with w > 0; `primvars` the other variables (P, Pw are skipped). Returns
/// false and sets *error (adding nothing) when the desc is invalid (check_nurbs) or Pw has the
/// wrong count or a weight that is not positive; a variable too short for the patch is skipped and
/// named in *error.
bool make_nurbs_patches(std::shared_ptr<const Attributes> attributes, const NurbsDesc& d,
                        const std::vector<Vec4f>& Pw, const PrimvarList& primvars,
                        const std::function<uint64_t()>& next_id,
                        std::vector<std::unique_ptr<Primitive>>& out, std::string* error);

}  // namespace tress
