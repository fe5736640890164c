// RiPixelFilter: box, triangle, gaussian, catmull-rom and sinc reconstruction filters with their
// RIB widths (full widths in pixels, as RISpec gives them). eval() takes an offset from the pixel
// centre in pixels; the film normalises by the summed weights, so the filters need not integrate
// to one themselves, but integral() says what they integrate to (for tests and docs).
#pragma once

#include <optional>
#include <string_view>

namespace tress {

enum class FilterKind { box, triangle, gaussian, catmull_rom, sinc };

struct PixelFilter {
    FilterKind kind = FilterKind::gaussian;
    float xwidth = 2.0f, ywidth = 2.0f;  ///< full support widths in pixels

    /// Weight at the offset (x, y) from the pixel centre, in pixels: eval_x(x) * eval_y(y).
    float eval(float x, float y) const;
    /// The separable 1-D profiles (offsets in pixels); their product is exactly eval(x, y).
    float eval_x(float x) const;
    float eval_y(float y) const;
    float radius_x() const { return 0.5f * xwidth; }
    float radius_y() const { return 0.5f * ywidth; }
    /// Integral of eval over its support (deterministic quadrature).
    double integral() const;

    static std::optional<FilterKind> parse(std::string_view name);
};

}  // namespace tress
