// The rectangle light (PxrRectLight: the unit square [-0.5,0.5]^2 in the light-space XY plane,
// emitting towards light-space +Z; AreaLightSource quads). Rectangles are sampled uniformly in
// solid angle with the spherical-rectangle map of Urena, Fajardo and King 2013 ("An
// Area-Preserving Parametrization for Spherical Rectangles", EGSR; section 3 for the set-up,
// section 4 / Algorithm 1 for the sample), computed in double precision (the sine and cosine by
// reyes/util/fast_math.h's sincos_double, within 2.5e-16): pdf = 1 / S. The set-up
// (four normals, four angles, S) is done once per point in prepare(). When S < 1e-7 sr (so far
// away that area sampling is already uniform in solid angle to 1e-7) or the quad is a
// parallelogram that is not a rectangle (a sheared transform), points are sampled uniformly by
// area with pdf = d^2 / (A |cos theta_l|). Thread-safety: immutable after construction.
#pragma once

#include "lights/area_light.h"

namespace tress {

class RectLight final : public PlanarLight {
public:
    /// A parallelogram in render space: `corner`, edges `edge_x`, `edge_y`, unit `normal` on the
    /// emitting side; radiance L (already scaled).
    RectLight(const Vec3f& corner, const Vec3f& edge_x, const Vec3f& edge_y, const Vec3f& normal,
              const Color3f& L, bool two_sided);

    LightKind kind() const override { return LightKind::rect; }
    bool prepare(const Vec3f& p, LightPoint& lp) const override;
    bool sample(const LightPoint& lp, Vec2f u, LightTable table, LightSample& out) const override;
    /// sample() of every number, bit for bit, four at a time in SSE2 double lanes (a shading
    /// point's samples: 26 ns a sample against 50 for sample(), `lights_bench` BM_RectSampleN).
    int sample_n(const LightPoint& lp, std::span<const Vec2f> u, LightTable table,
                 std::span<LightSample> out) const override;
    float pdf(const LightPoint& lp, const Vec3f& wi, LightTable table) const override;
    bool eval(const LightPoint& lp, const Vec3f& wi, LightTable table,
              LightHit& out) const override;

    /// Whether spherical-rectangle sampling is used at all (false for sheared quads).
    bool is_rectangle() const { return m_rectangle; }
    /// The solid angle of the rectangle from p (double precision, 0 if unlit).
    double solid_angle(const Vec3f& p) const;

private:
    /// The render-space offset to the point (x, y) of the rectangle in the sampling frame whose
    /// z axis is m_ez, at height z0_signed.
    Vec3f from_frame(double x, double y, double z0_signed) const;
    /// A sample's direction, distance and radiance from its offset v to the light; false (out
    /// unspecified) when v or the pdf is unusable.
    bool finish_sample(const Vec3f& v, float pdf, LightSample& out) const;

    Vec3f m_ex, m_ey, m_ez;   // unit edge directions and their cross product
    float m_len_x = 0.0f, m_len_y = 0.0f;
    bool m_rectangle = true;
};

}  // namespace tress
