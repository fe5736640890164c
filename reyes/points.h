// The RIB Points primitive (RISpec 3.2 §5.7): each point is a flat disc of diameter `width`
// (vertex / varying, one per point) or `constantwidth` (default 1, object units), centred on its
// P and facing the camera: perpendicular to the direction from the eye to the point (perspective)
// or to +z (orthographic). A Points primitive is split into halves by point index until one point
// is left; that point's disc is diced as a polar grid (u around, angle 2 pi u; v from the rim,
// v = 0, to the centre, v = 1, as the Disk quadric) and split, when it needs more micropolygons
// than the grid-size limit, into sectors and rings of its (u, v) domain. The polar grid, not a
// square one with its corners pulled onto the rim, because its micropolygons stay convex and
// evenly sized and because its exact area is known: a rim polygon of wedges of angle D at radius
// r' = r sqrt(D / sin D) has area (1/2) r'^2 sin D = (1/2) r^2 D per wedge, the disc's own, so
// coverage is exact for any dice rate (the number of wedges only depends on the piece's u range,
// so a sector's rings match at every radial split, without cracks). Shadows are a fan of the same
// camera-facing disc as triangles (OccluderSet::Mesh, the representation parametric surfaces
// use), area-preserving the same way.
// Thread-safety: immutable once built; split(), dice() and add_occluders() may run concurrently.
#pragma once

#include "reyes/primitive.h"
#include "reyes/primvars.h"

#include <memory>
#include <string>
#include <vector>

namespace tress {

/// A Points request in render space, ready to build.
struct PointsDesc {
    std::vector<Vec3f> P;        ///< disc centres, render space
    std::vector<float> width;    ///< render-space diameters: one per point, or one for all
    bool perspective = true;     ///< discs face the eye (perspective) or -z (orthographic)
    /// Cs, Os and any other variable: one element (constant / uniform) or one per point
    /// (vertex / varying). P, width and constantwidth are not looked for here.
    PrimvarList primvars;
};

/// The shared, immutable data of one Points request.
struct PointsData {
    std::vector<Vec3f> P;
    std::vector<float> radius;  ///< render units, one per point or one for all
    bool perspective = true;
    PrimvarList primvars;       ///< as PointsDesc::primvars (Cs and Os are among them)
    /// Unit normal of point i's disc, towards the viewer (render space).
    Vec3f facing(size_t i) const;
    float radius_of(size_t i) const { return radius.size() == 1 ? radius[0] : radius[i]; }
};

/// Wedges in a full circle at least (so a wedge is at most pi/4 and r' <= 1.054 r).
inline constexpr int k_points_min_wedges = 8;

/// The rim radius factor sqrt(D / sin D) that gives a fan of wedges of angle D (radians, in
/// (0, pi/4]) the area of the disc it stands for.
float points_rim_scale(float wedge_angle);

class PointsPrimitive final : public Primitive {
public:
    /// Points [begin, end) of `data`; `polar` is the (u, v) sub-rectangle of the disc a single
    /// point's piece covers (u around, v from the rim to the centre).
    PointsPrimitive(std::shared_ptr<const Attributes> attributes, uint64_t id,
                    std::shared_ptr<const PointsData> data, int begin, int end,
                    Bounds2f polar = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));

    int begin() const { return m_begin; }
    int end() const { return m_end; }
    const Bounds2f& polar() const { return m_polar; }
    const PointsData& data() const { return *m_data; }

    /// The union of the boxes of the pieces' discs (the sphere of radius 1.054 r about each).
    Bounds3f bound() const override { return m_bound; }
    /// Nothing for more than one point; else (wedges, rings) at the shading rate, with at least
    /// 8 wedges per full circle, or nothing past the grid-size limit.
    std::optional<Vec2i> dice_rate(const DiceContext& ctx) const override;
    /// Halves by index; a single point's disc along its longer raster direction (u or v).
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    /// The first point's disc piece as a (rate.x + 1) x (rate.y + 1) polar grid (rate.x raised to
    /// the 8-wedges-per-circle minimum): P, N (towards the viewer), u, v, Cs, Os, id and one
    /// GridPrimvar per other variable.
    void dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const override;
    /// One triangle fan of 16 wedges per point (camera-facing, area-preserving), one Mesh per
    /// distinct opacity; nothing for shadowless, emitter or fully transparent points.
    void add_occluders(OccluderSet& set) const override;

private:
    /// Raster radius of point i's disc (pixels); false when it cannot be measured.
    bool raster_radius(const DiceContext& ctx, size_t i, float& radius) const;

    std::shared_ptr<const PointsData> m_data;
    int m_begin, m_end;
    Bounds2f m_polar;
    Bounds3f m_bound;
};

/// Builds a Points primitive; nullptr with *error set when P is missing, a width count is neither
/// 1 nor one per point, or a value is not finite; nullptr without an error for zero points.
std::unique_ptr<Primitive> make_points(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                       PointsDesc desc, std::string* error);

}  // namespace tress
