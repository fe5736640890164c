// Affine and projective transforms as 4x4 matrices acting on column vectors. RIB writes matrices
// for row vectors; the 16 numbers of a RIB matrix, read in order into GLM's column-major storage,
// give exactly the column-vector matrix used here. Names follow `dst_from_src`.
#pragma once

#include "reyes/util/math.h"

#include <glm/gtc/matrix_transform.hpp>

#include <array>

namespace tress {

/// Transforms a point (w = 1), dividing by the homogeneous coordinate.
inline Vec3f transform_point(const Mat4f& m, const Vec3f& p) {
    const Vec4f q = m * Vec4f(p, 1.0f);
    return q.w == 1.0f ? Vec3f(q) : Vec3f(q) / q.w;
}

/// Transforms a direction (w = 0).
inline Vec3f transform_vector(const Mat4f& m, const Vec3f& v) { return Mat3f(m) * v; }

/// Transforms a normal by the inverse transpose; `inverse` is the inverse of the point transform.
inline Vec3f transform_normal(const Mat4f& inverse, const Vec3f& n) {
    return glm::transpose(Mat3f(inverse)) * n;
}

/// A RIB matrix (16 numbers, row-vector convention) as a column-vector matrix.
inline Mat4f matrix_from_rib(const std::array<float, 16>& m) {
    Mat4f r;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r[c][k] = m[c * 4 + k];
    return r;
}

/// True if the transform flips handedness (negative determinant of the linear part).
inline bool flips_handedness(const Mat4f& m) { return glm::determinant(Mat3f(m)) < 0.0f; }

}  // namespace tress
