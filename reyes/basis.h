// Cubic basis matrices of RiBasis (RISpec 3.2 §5.5) and their conversion to Bezier control points.
// A basis matrix B (RIB row-vector convention) evaluates a segment with control points P0..P3 as
//   P(t) = [t^3 t^2 t 1] * B * [P0 P1 P2 P3]^T,
// so the equivalent Bezier control points are Q = inverse(B_bezier) * B * P.
#pragma once

#include "reyes/util/math.h"

#include <array>
#include <optional>
#include <string_view>

namespace tress {

/// A 4x4 basis matrix, row-major as written in RIB, and its step.
struct CubicBasis {
    std::array<float, 16> m;
    int step = 3;
};

/// The named bases: "bezier" (step 3), "b-spline" (1), "catmull-rom" (1), "hermite" (2), "power" (4).
std::optional<CubicBasis> named_basis(std::string_view name);

/// The 4x4 matrix C with Q_i = sum_j C[i][j] P_j mapping segment control values to Bezier ones.
std::array<float, 16> to_bezier_matrix(const std::array<float, 16>& basis);

/// Cubic Bernstein weights w[k] at t and their derivatives dw[k] (Bezier evaluation).
inline void bernstein(float t, float w[4], float dw[4]) {
    const float s = 1.0f - t;
    w[0] = s * s * s;
    w[1] = 3.0f * t * s * s;
    w[2] = 3.0f * t * t * s;
    w[3] = t * t * t;
    dw[0] = -3.0f * s * s;
    dw[1] = 3.0f * s * s - 6.0f * t * s;
    dw[2] = 6.0f * t * s - 3.0f * t * t;
    dw[3] = 3.0f * t * t;
}

/// Applies a conversion matrix in place to `components` floats of 4 control values laid out
/// `stride` floats apart (values[k * stride + m] is component m of control k).
void convert_controls(const std::array<float, 16>& c, float* values, int stride, int components);

}  // namespace tress
