// Parametric surfaces: the shared split/dice machinery for every primitive that can be evaluated
// at (u, v) in [0,1]^2 (quadrics, bilinear and bicubic patches, polygons as patches, subdivision
// faces). A ParametricSurface covers a sub-rectangle of its primitive's domain; splitting halves
// that rectangle, dicing evaluates a regular grid of it.
#pragma once

#include "reyes/primitive.h"

namespace tress {

/// Position and first derivatives at a parameter location, render space.
struct SurfacePoint {
    Vec3f P{0.0f};
    Vec3f dPdu{0.0f};
    Vec3f dPdv{0.0f};
};

class ParametricSurface : public Primitive {
public:
    ParametricSurface(std::shared_ptr<const Attributes> attributes, uint64_t id,
                      Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)))
        : Primitive(std::move(attributes), id), m_range(uv_range) {}

    /// The sub-rectangle of [0,1]^2 this piece covers.
    const Bounds2f& range() const { return m_range; }

    /// Evaluates the surface at (u, v) of the primitive's whole domain.
    virtual SurfacePoint eval(float u, float v) const = 0;
    /// Colour and opacity at (u, v); by default the primitive's constant Cs and Os.
    virtual void eval_color(float u, float v, Color3f& Cs, Color3f& Os) const;
    /// A copy of this primitive restricted to `uv` (a sub-rectangle of [0,1]^2), with `id`.
    virtual std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const = 0;

    /// Default: the box of a dense sample of the range, padded by its own diagonal / 8.
    /// Subclasses with a convex hull (patches) or an analytic form override it.
    Bounds3f bound() const override;
    std::optional<Vec2i> dice_rate(const DiceContext& ctx) const override;
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    void dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const override;

    /// Constant colour and opacity used by the default eval_color.
    Color3f constant_Cs{1.0f}, constant_Os{1.0f};

private:
    /// Raster lengths of the range along u and along v (max over sample rows and columns).
    bool raster_lengths(const Camera& camera, float& len_u, float& len_v) const;

    Bounds2f m_range;
};

}  // namespace tress
