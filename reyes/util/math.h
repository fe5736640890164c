// Vector maths for all of Tress: GLM under our own names, the constants and the small numerical
// helpers (safe inverse trigonometry, squares, luminance) every stage needs. Frames and units are
// stated where a function takes them; angles are radians unless a name says otherwise.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tress {

using Vec2f = glm::vec2;
using Vec3f = glm::vec3;
using Vec4f = glm::vec4;
using Vec2i = glm::ivec2;
using Vec3i = glm::ivec3;
using Vec3d = glm::dvec3;
using Mat3f = glm::mat3;
using Mat4f = glm::mat4;
using Mat4d = glm::dmat4;
/// Linear RGB in the scene-linear working space (Rec.709 primaries).
using Color3f = glm::vec3;

inline constexpr float k_pi = 3.14159265358979323846f;
inline constexpr float k_two_pi = 2.0f * k_pi;
inline constexpr float k_four_pi = 4.0f * k_pi;
inline constexpr float k_inv_pi = 1.0f / k_pi;
inline constexpr float k_inv_two_pi = 1.0f / k_two_pi;
inline constexpr float k_inv_four_pi = 1.0f / k_four_pi;
inline constexpr float k_pi_over_2 = 0.5f * k_pi;
inline constexpr float k_pi_over_4 = 0.25f * k_pi;
inline constexpr float k_infinity = INFINITY;
/// The largest float below one: what a [0,1) random number may reach.
inline constexpr float k_one_minus_epsilon = 0x1.fffffep-1f;

inline constexpr float radians(float degrees) { return degrees * (k_pi / 180.0f); }
inline constexpr float degrees(float radians) { return radians * (180.0f / k_pi); }

template <typename T>
inline constexpr T sqr(T x) {
    return x * x;
}

inline float safe_sqrt(float x) { return std::sqrt(std::max(x, 0.0f)); }
inline float safe_asin(float x) { return std::asin(std::clamp(x, -1.0f, 1.0f)); }
inline float safe_acos(float x) { return std::acos(std::clamp(x, -1.0f, 1.0f)); }

/// Rec.709 luminance of a linear RGB colour.
inline float luminance(const Color3f& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

inline float max_component(const Vec3f& v) { return std::max(v.x, std::max(v.y, v.z)); }
inline float min_component(const Vec3f& v) { return std::min(v.x, std::min(v.y, v.z)); }
inline bool is_black(const Color3f& c) { return c.x == 0.0f && c.y == 0.0f && c.z == 0.0f; }
inline bool is_finite(const Vec3f& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

/// Wraps an angle to (-pi, pi].
inline float wrap_angle(float a) {
    a = std::remainder(a, k_two_pi);  // in [-pi, pi]
    return a <= -k_pi ? a + k_two_pi : a;
}

/// Builds an orthonormal basis (b1, b2) perpendicular to the unit vector n (Duff et al. 2017).
inline void coordinate_system(const Vec3f& n, Vec3f& b1, Vec3f& b2) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float b = n.x * n.y * a;
    b1 = Vec3f(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    b2 = Vec3f(b, sign + n.y * n.y * a, -n.y);
}

}  // namespace tress
