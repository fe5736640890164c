// What the area lights (rect.h, disk.h, sphere.h) share: storage of their per-point state in a
// LightPoint, and the planar-emitter geometry (a parallelogram or ellipse in a plane, one- or
// two-sided) used by the rectangle and the disk for culling, intersection and the importance
// estimate. Emission is uniform (Lambertian): radiance L on the emitting side(s).
// Thread-safety: PlanarEmitter is immutable after construction.
#pragma once

#include "lights/light.h"

#include <cstring>
#include <type_traits>

namespace tress {

/// Copies a light's per-point state into / out of LightPoint::data (no aliasing tricks).
template <typename T>
void store_point_state(LightPoint& lp, const T& state) {
    static_assert(std::is_trivially_copyable_v<T> && sizeof(T) <= sizeof(lp.data));
    std::memcpy(lp.data.data(), &state, sizeof(T));
}
template <typename T>
T load_point_state(const LightPoint& lp) {
    static_assert(std::is_trivially_copyable_v<T> && sizeof(T) <= sizeof(lp.data));
    T state;
    std::memcpy(&state, lp.data.data(), sizeof(T));
    return state;
}

/// A plane region spanned by two (not necessarily orthogonal) edge vectors from an origin, in
/// render space: a parallelogram (rectangle) or the ellipse inscribed in it (disk).
class PlanarEmitter {
public:
    enum class Shape { parallelogram, ellipse };

    PlanarEmitter() = default;
    /// Parallelogram: origin = a corner, axes = the two edges. Ellipse: origin = the centre,
    /// axes = the two semi-axes. `normal` (unit) points to the emitting side (light-space +Z).
    PlanarEmitter(Shape shape, const Vec3f& origin, const Vec3f& axis_x, const Vec3f& axis_y,
                  const Vec3f& normal, bool two_sided);

    Shape shape() const { return m_shape; }
    const Vec3f& origin() const { return m_origin; }
    const Vec3f& axis_x() const { return m_axis_x; }
    const Vec3f& axis_y() const { return m_axis_y; }
    const Vec3f& normal() const { return m_normal; }
    const Vec3f& centre() const { return m_centre; }
    bool two_sided() const { return m_two_sided; }
    /// Area in render space.
    float area() const { return m_area; }

    /// Signed distance of p from the plane, positive on the emitting (normal) side.
    float plane_distance(const Vec3f& p) const { return glm::dot(m_normal, p) - m_plane_offset; }
    /// Whether the emitter sends light towards p (strictly off the plane, on an emitting side).
    bool lit_side(const Vec3f& p) const {
        const float h = plane_distance(p);
        return h > 0.0f || (m_two_sided && h < 0.0f);
    }
    /// Distance along the unit direction wi from p to the emitter, or 0 if the ray misses it
    /// (or meets its back when one-sided). `cos_light` gets |cos| at the emitter.
    float intersect(const Vec3f& p, const Vec3f& wi, float& cos_light) const;
    /// Solid-angle estimate for light selection: A |h| / d^3, at most 2 pi; 0 when unlit.
    float solid_angle_estimate(const Vec3f& p) const;
    /// False when every point of b is on the non-emitting side (or in the plane).
    bool can_reach(const Bounds3f& b) const;

private:
    Shape m_shape = Shape::parallelogram;
    Vec3f m_origin{0.0f}, m_axis_x{1.0f, 0.0f, 0.0f}, m_axis_y{0.0f, 1.0f, 0.0f};
    Vec3f m_normal{0.0f, 0.0f, 1.0f};
    Vec3f m_dual_x{1.0f, 0.0f, 0.0f}, m_dual_y{0.0f, 1.0f, 0.0f};  // dual basis in the plane
    float m_dual_length_x = 1.0f, m_dual_length_y = 1.0f;
    Vec3f m_centre{0.0f};
    float m_plane_offset = 0.0f;
    float m_area = 0.0f;
    bool m_two_sided = false;
};

/// What a planar area light (rectangle or disk) is besides its sampler: a PlanarEmitter with a
/// radiance, its power, importance at a point and grid culling. Subclasses add sampling.
class PlanarLight : public Light {
public:
    float power() const override;
    float importance(const Vec3f& p) const override;
    bool can_reach(const Bounds3f& b) const override;

    const PlanarEmitter& emitter() const { return m_emitter; }
    const Color3f& radiance() const { return m_L; }

protected:
    PlanarLight(const Color3f& L, const PlanarEmitter& emitter) : m_L(L), m_emitter(emitter) {}

    Color3f m_L;
    PlanarEmitter m_emitter;
};

}  // namespace tress
