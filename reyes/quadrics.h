// The seven RISpec quadrics (RISpec 3.2 §5.2): Sphere, Disk, Cylinder, Cone, Paraboloid,
// Hyperboloid and Torus, each a surface of revolution about object-space z swept through
// theta = u * thetamax (degrees in the request; negative sweeps clockwise), with the profile along
// v as the specification defines it. Evaluation is analytic in object space, then mapped to render
// space by render_from_object (an affine transform). Bounds are analytic: the profile's exact
// radius and height ranges over the piece's v interval, swept through its theta interval (an
// annular-sector box), with the eight box corners transformed, so they are conservative for any
// split piece. The geometric normal dP/du x dP/dv points outward (away from the z axis; +z for the
// disk) for positive thetamax and increasing profile (zmin < zmax), and inward when either is
// reversed, as the formulas say; Attributes::reverse_orientation negates it.
#pragma once

#include "reyes/surface.h"

#include <memory>

namespace tress {

enum class QuadricKind { sphere, disk, cylinder, cone, paraboloid, hyperboloid, torus };

/// The parameters of one quadric request, object space; angles in radians.
struct QuadricDesc {
    QuadricKind kind = QuadricKind::sphere;
    float radius = 1.0f;   ///< sphere, disk, cylinder, cone radius; paraboloid rmax; torus rmajor
    float rminor = 0.0f;   ///< torus minor radius
    float height = 0.0f;   ///< disk height (z) and cone height
    float zmin = 0.0f, zmax = 0.0f;  ///< sphere, cylinder, paraboloid
    float phimin = 0.0f, phimax = 0.0f;  ///< sphere (derived from z) and torus profile angles
    Vec3f p1{0.0f}, p2{0.0f};  ///< hyperboloid line end points
    float thetamax = k_two_pi;  ///< sweep, radians, may be negative
};

class Quadric final : public ParametricSurface {
public:
    Quadric(std::shared_ptr<const Attributes> attributes, uint64_t id, const Mat4f& render_from_object,
            const QuadricDesc& desc, Bounds2f uv_range = Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));

    const QuadricDesc& desc() const { return m_desc; }
    const Mat4f& render_from_object() const { return m_render_from_object; }
    SurfacePoint eval(float u, float v) const override;
    /// Object-space position and derivatives at (u, v).
    SurfacePoint eval_object(float u, float v) const;
    std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const override;
    Bounds3f bound() const override;
    void add_occluders(OccluderSet& set) const override;

private:
    /// Radius from the z axis, height, and polar angle offset of the profile at v.
    void profile(float v, float& r, float& z, float& alpha) const;

    Mat4f m_render_from_object;
    QuadricDesc m_desc;
};

// Factories: RISpec parameters (object space, thetamax and torus phi in degrees) and the
// request's primitive variables (constant / uniform 1 value, varying / vertex / facevarying
// 4 values at the (u,v) corners (0,0) (1,0) (0,1) (1,1)). Each returns nullptr when the surface
// is empty or a parameter is not finite (zero radius, zero sweep, zmin == zmax...).

std::unique_ptr<Primitive> make_sphere(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                       const Mat4f& render_from_object, float radius, float zmin,
                                       float zmax, float thetamax_deg, const PrimvarList& primvars);
std::unique_ptr<Primitive> make_disk(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                     const Mat4f& render_from_object, float height, float radius,
                                     float thetamax_deg, const PrimvarList& primvars);
std::unique_ptr<Primitive> make_cylinder(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                         const Mat4f& render_from_object, float radius, float zmin,
                                         float zmax, float thetamax_deg,
                                         const PrimvarList& primvars);
std::unique_ptr<Primitive> make_cone(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                     const Mat4f& render_from_object, float height, float radius,
                                     float thetamax_deg, const PrimvarList& primvars);
std::unique_ptr<Primitive> make_paraboloid(std::shared_ptr<const Attributes> attributes,
                                           uint64_t id, const Mat4f& render_from_object,
                                           float rmax, float zmin, float zmax, float thetamax_deg,
                                           const PrimvarList& primvars);
std::unique_ptr<Primitive> make_hyperboloid(std::shared_ptr<const Attributes> attributes,
                                            uint64_t id, const Mat4f& render_from_object,
                                            const Vec3f& point1, const Vec3f& point2,
                                            float thetamax_deg, const PrimvarList& primvars);
std::unique_ptr<Primitive> make_torus(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                      const Mat4f& render_from_object, float rmajor, float rminor,
                                      float phimin_deg, float phimax_deg, float thetamax_deg,
                                      const PrimvarList& primvars);

/// Builds any quadric from a description (angles in radians); nullptr when empty or not finite.
std::unique_ptr<Primitive> make_quadric(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                        const Mat4f& render_from_object, const QuadricDesc& desc,
                                        const PrimvarList& primvars);

}  // namespace tress
