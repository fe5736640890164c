// The disk light (PxrDiskLight: a disk of diameter 1 centred at the light-space origin in the XY
// plane, emitting towards light-space +Z; an affine render_from_light makes it an ellipse).
// Sampled uniformly by area through the concentric map (Shirley and Chiu 1997), converted to
// solid angle, pdf = d^2 / (A |cos theta_l|). Why not solid angle: the exact area-preserving map
// of a spherical ellipse (Guillen, Urena, King, Fajardo, Georgiev, Lopez-Moreno, Jarabo 2017)
// needs elliptic integrals and a Newton solve per sample; the concentric map is bijective, low
// distortion (it keeps stratification), exact, handles ellipses for free, and differs from
// solid-angle sampling only when the point is within a few radii of the disk, where MIS with the
// BSDF takes over. See docs/lights.md. Thread-safety: immutable after construction.
#pragma once

#include "lights/area_light.h"

namespace tress {

class DiskLight final : public PlanarLight {
public:
    /// An ellipse in render space with centre and semi-axes `axis_x`, `axis_y` (a disk when they
    /// are orthogonal and of equal length), unit `normal` on the emitting side; radiance L.
    DiskLight(const Vec3f& centre, const Vec3f& axis_x, const Vec3f& axis_y, const Vec3f& normal,
              const Color3f& L, bool two_sided);

    LightKind kind() const override { return LightKind::disk; }
    bool prepare(const Vec3f& p, LightPoint& lp) const override;
    bool sample(const LightPoint& lp, Vec2f u, LightTable table, LightSample& out) const override;
    float pdf(const LightPoint& lp, const Vec3f& wi, LightTable table) const override;
    bool eval(const LightPoint& lp, const Vec3f& wi, LightTable table,
              LightHit& out) const override;


private:
};

}  // namespace tress
