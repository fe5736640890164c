// Parametric surfaces: the shared split/dice machinery for every primitive that can be evaluated
// at (u, v) in [0,1]^2 (quadrics, bilinear and bicubic patches, polygons as patches, subdivision
// faces). A ParametricSurface covers a sub-rectangle of its primitive's domain; splitting halves
// that rectangle across its longer raster direction, dicing evaluates a regular grid of it. Its
// primitive variables (Cs, Os, s, t, any float data) are held as SurfaceVariables: constant,
// bilinear over the four corners of the domain (RISpec varying / facevarying / uniform-per-piece
// data, and vertex data of bilinear surfaces) or bicubic Bezier (vertex data of bicubic patches),
// or a mode the subclass evaluates itself (subdivision vertex data). Geometric normals are
// N = normalize(dP/du x dP/dv) in render space, negated when Attributes::reverse_orientation is
// set (RISpec 3.2 §4.3: the lead sets it when Orientation disagrees with the CTM's handedness).
#pragma once

#include "reyes/primitive.h"
#include "reyes/primvars.h"

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace tress {

/// Position and first derivatives at a parameter location, render space.
struct SurfacePoint {
    Vec3f P{0.0f};
    Vec3f dPdu{0.0f};
    Vec3f dPdv{0.0f};
};

/// A primitive variable as one surface piece holds it, ready to interpolate at (u, v).
struct SurfaceVariable {
    enum class Mode {
        constant,  ///< one element
        bilinear,  ///< 4 elements at (u,v) = (0,0), (1,0), (0,1), (1,1)
        bezier,    ///< 16 bicubic Bezier control elements, u fastest
        custom,    ///< evaluated by the subclass (eval_custom_variable); `values` are its own
    };
    std::string name;
    int components = 1;
    Mode mode = Mode::constant;
    int selector = 0;           ///< custom: which of the subclass's evaluators applies
    std::vector<float> values;  ///< element-major (custom: the subclass's own control data)
};
using SurfaceVariables = std::vector<SurfaceVariable>;

/// Which element of each storage class a surface piece reads (RISpec 3.2 §5, "primitive
/// variables"): the piece's uniform element, the four corner elements of its varying and
/// facevarying data, and its vertex elements (4 for bilinear surfaces, 16 for bicubic patches).
struct VariableLayout {
    int uniform = 0;
    std::array<int, 4> varying{0, 1, 2, 3};
    std::array<int, 4> facevarying{0, 1, 2, 3};
    std::vector<int> vertex{0, 1, 2, 3};
};

/// Builds the variables of one piece from a primitive's list (P, Pw, Pz, N and Np are geometry,
/// not copied). Variables whose counts do not cover the layout are skipped and named in *error
/// (when given). Vertex data of a 16-element layout comes out as raw `bezier` controls in the
/// layout's order; the caller converts them to the Bezier basis.
SurfaceVariables make_surface_variables(const PrimvarList& primvars, const VariableLayout& layout,
                                        std::string* error);

/// Bilinear blend of 4 corner elements of `components` floats at (u, v) into out.
void bilinear_blend(const float* corners, int components, float u, float v, float* out);
/// Tensor-product cubic Bezier of 16 control elements (u fastest) at (u, v) into out.
void bezier_blend(const float* controls, int components, float u, float v, float* out);

/// Pads a render-space box by a relative float tolerance so evaluated points never fall outside
/// it by rounding.
Bounds3f pad_for_rounding(Bounds3f b);

class ParametricSurface : public Primitive {
public:
    ParametricSurface(std::shared_ptr<const Attributes> attributes, uint64_t id,
                      Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)))
        : Primitive(std::move(attributes), id), m_range(uv_range) {}

    /// The sub-rectangle of [0,1]^2 this piece covers.
    const Bounds2f& range() const { return m_range; }

    /// Evaluates the surface at (u, v) of the primitive's whole domain.
    virtual SurfacePoint eval(float u, float v) const = 0;
    /// A copy of this primitive restricted to `uv` (a sub-rectangle of [0,1]^2), with `id`.
    virtual std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const = 0;
    /// Evaluates a `custom` variable at (u, v) into out (components floats). Default: zeros.
    virtual void eval_custom_variable(const SurfaceVariable& var, float u, float v,
                                      float* out) const;

    /// Default: the box of a dense sample of the range, padded by its own diagonal / 8. It is NOT
    /// guaranteed conservative: every primitive of quadrics/polygons/patches/subdiv overrides it.
    Bounds3f bound() const override;
    std::optional<Vec2i> dice_rate(const DiceContext& ctx) const override;
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    /// Fills P, N, u, v (the primitive's own parameters), Cs, Os, id and one GridPrimvar per
    /// non-colour variable.
    void dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const override;
    void add_occluders(OccluderSet& set) const override;

    /// Evaluates a variable at (u, v) into out (components floats).
    void eval_variable(const SurfaceVariable& var, float u, float v, float* out) const;

    /// Constant colour and opacity, used when no Cs / Os variable is present.
    Color3f constant_Cs{1.0f}, constant_Os{1.0f};

    /// Variables shared by all pieces split from one primitive.
    void set_variables(std::shared_ptr<const SurfaceVariables> vars) { m_vars = std::move(vars); }
    const std::shared_ptr<const SurfaceVariables>& variables() const { return m_vars; }

protected:
    /// Copies the base state (colours, variables) into a piece made by with_range.
    void copy_base_to(ParametricSurface& piece) const;

private:
    /// Raster lengths of the range along u and along v (max over sample rows and columns).
    bool raster_lengths(const Camera& camera, float& len_u, float& len_v) const;

    Bounds2f m_range;
    std::shared_ptr<const SurfaceVariables> m_vars;
};

}  // namespace tress
