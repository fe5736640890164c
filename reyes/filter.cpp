#include "reyes/filter.h"

#include "reyes/util/math.h"

namespace tress {

namespace {

// Each separable 1-D profile takes the offset x and the half width r (|x| <= r on its support).
float box1(float x, float r) { return std::abs(x) <= r ? 1.0f : 0.0f; }
float triangle1(float x, float r) { return std::max(0.0f, 1.0f - std::abs(x) / r); }
// RISpec's Gaussian: exp(-2 (2x/w)^2) on the support, i.e. exp(-2 (x/r)^2).
float gaussian1(float x, float r) {
    return std::abs(x) <= r ? std::exp(-2.0f * sqr(x / r)) : 0.0f;
}
// Catmull-Rom cubic with its support scaled from [-2, 2] to [-r, r].
float catmull_rom1(float x, float r) {
    x = std::abs(x) * 2.0f / r;
    if (x >= 2.0f) return 0.0f;
    if (x < 1.0f) return 1.5f * x * x * x - 2.5f * x * x + 1.0f;
    return -0.5f * x * x * x + 2.5f * x * x - 4.0f * x + 2.0f;
}
// Windowed sinc (Lanczos window over the support); RISpec's sinc has zero crossings at integers.
float sinc1(float x, float r) {
    x = std::abs(x);
    if (x > r) return 0.0f;
    auto sinc = [](float t) { return t < 1e-5f ? 1.0f : std::sin(k_pi * t) / (k_pi * t); };
    return sinc(x) * sinc(x / r);
}

float profile(FilterKind kind, float x, float r) {
    switch (kind) {
        case FilterKind::box: return box1(x, r);
        case FilterKind::triangle: return triangle1(x, r);
        case FilterKind::gaussian: return gaussian1(x, r);
        case FilterKind::catmull_rom: return catmull_rom1(x, r);
        case FilterKind::sinc: return sinc1(x, r);
    }
    return 0.0f;
}

}  // namespace

float PixelFilter::eval(float x, float y) const { return eval_x(x) * eval_y(y); }
float PixelFilter::eval_x(float x) const { return profile(kind, x, radius_x()); }
float PixelFilter::eval_y(float y) const { return profile(kind, y, radius_y()); }

double PixelFilter::integral() const {
    constexpr int n = 2000;
    const double rx = radius_x(), ry = radius_y();
    double sum = 0.0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = -rx + (i + 0.5) * 2 * rx / n, y = -ry + (j + 0.5) * 2 * ry / n;
            sum += eval(static_cast<float>(x), static_cast<float>(y));
        }
    return sum * (2 * rx / n) * (2 * ry / n);
}

std::optional<FilterKind> PixelFilter::parse(std::string_view name) {
    if (name == "box") return FilterKind::box;
    if (name == "triangle") return FilterKind::triangle;
    if (name == "gaussian") return FilterKind::gaussian;
    if (name == "catmull-rom" || name == "separable-catmull-rom") return FilterKind::catmull_rom;
    if (name == "sinc") return FilterKind::sinc;
    return std::nullopt;
}

}  // namespace tress
