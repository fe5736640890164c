#include "reyes/basis.h"

#include <glm/gtc/type_ptr.hpp>

namespace tress {

namespace {

// clang-format off
constexpr std::array<float, 16> k_bezier = {-1, 3, -3, 1,  3, -6, 3, 0,  -3, 3, 0, 0,  1, 0, 0, 0};
constexpr std::array<float, 16> k_bspline = {-1 / 6.f, 3 / 6.f, -3 / 6.f, 1 / 6.f,  3 / 6.f, -6 / 6.f, 3 / 6.f, 0,
                                             -3 / 6.f, 0, 3 / 6.f, 0,  1 / 6.f, 4 / 6.f, 1 / 6.f, 0};
constexpr std::array<float, 16> k_catmull_rom = {-0.5f, 1.5f, -1.5f, 0.5f,  1, -2.5f, 2, -0.5f,
                                                 -0.5f, 0, 0.5f, 0,  0, 1, 0, 0};
constexpr std::array<float, 16> k_hermite = {2, 1, -2, 1,  -3, -2, 3, -1,  0, 1, 0, 0,  1, 0, 0, 0};
constexpr std::array<float, 16> k_power = {1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1};
// clang-format on

// Row-major 4x4 as a GLM matrix whose [row][col] is m[row*4+col] (GLM indexes [col][row]).
glm::dmat4 to_glm(const std::array<float, 16>& m) {
    glm::dmat4 r;
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) r[col][row] = m[row * 4 + col];
    return r;
}

}  // namespace

std::optional<CubicBasis> named_basis(std::string_view name) {
    if (name == "bezier") return CubicBasis{k_bezier, 3};
    if (name == "b-spline" || name == "bspline") return CubicBasis{k_bspline, 1};
    if (name == "catmull-rom" || name == "catmullrom") return CubicBasis{k_catmull_rom, 1};
    if (name == "hermite") return CubicBasis{k_hermite, 2};
    if (name == "power") return CubicBasis{k_power, 4};
    return std::nullopt;
}

std::array<float, 16> to_bezier_matrix(const std::array<float, 16>& basis) {
    const glm::dmat4 c = glm::inverse(to_glm(k_bezier)) * to_glm(basis);
    std::array<float, 16> out;
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) out[row * 4 + col] = static_cast<float>(c[col][row]);
    return out;
}

void convert_controls(const std::array<float, 16>& c, float* values, int stride, int components) {
    for (int k = 0; k < components; ++k) {
        float in[4], out[4];
        for (int j = 0; j < 4; ++j) in[j] = values[j * stride + k];
        for (int i = 0; i < 4; ++i)
            out[i] = c[i * 4 + 0] * in[0] + c[i * 4 + 1] * in[1] + c[i * 4 + 2] * in[2] +
                     c[i * 4 + 3] * in[3];
        for (int i = 0; i < 4; ++i) values[i * stride + k] = out[i];
    }
}

}  // namespace tress
