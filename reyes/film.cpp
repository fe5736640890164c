#include "reyes/film.h"

#include "reyes/hider.h"
#include "reyes/util/math.h"

#include <vector>

namespace tress {

// The filter is separable, so a sample's weight for the output pixel (x, y) is
// eval_x(sx - x - 1/2) * eval_y(sy - y - 1/2). Both 1-D factors are tabulated once per bucket for
// every sample and every pixel offset within the radius; the product is bit-identical to eval().
void filter_pixels(const BucketHider& hider, const FilmSettings& settings, int x0, int y0, int x1,
                   int y1, Image& image) {
    const PixelFilter& filter = settings.filter;
    const int rx = static_cast<int>(std::ceil(filter.radius_x()));
    const int ry = static_cast<int>(std::ceil(filter.radius_y()));
    const int channels = hider.channels();
    const int spp = hider.samples_per_pixel();
    const int hx0 = hider.x0(), hy0 = hider.y0(), hx1 = hider.x1(), hy1 = hider.y1();
    const int hw = hx1 - hx0, hh = hy1 - hy0;
    if (hw <= 0 || hh <= 0) return;
    const int nx = 2 * rx + 1, ny = 2 * ry + 1;
    // wx[((py * hw + px) * spp + s) * nx + (x - px + rx)], likewise wy with (y - py + ry).
    std::vector<float> wx(size_t(hw) * hh * spp * nx), wy(size_t(hw) * hh * spp * ny);
    for (int py = hy0; py < hy1; ++py)
        for (int px = hx0; px < hx1; ++px)
            for (int s = 0; s < spp; ++s) {
                const size_t k = (size_t(py - hy0) * hw + (px - hx0)) * spp + s;
                const Vec2f p = hider.sample_position(px, py, s);
                for (int o = -rx; o <= rx; ++o)
                    wx[k * nx + (o + rx)] = filter.eval_x(p.x - (px + o + 0.5f));
                for (int o = -ry; o <= ry; ++o)
                    wy[k * ny + (o + ry)] = filter.eval_y(p.y - (py + o + 0.5f));
            }
    std::vector<double> acc(channels);
    const bool exposure = settings.gain != 1.0f || settings.gamma != 1.0f;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            std::fill(acc.begin(), acc.end(), 0.0);
            double weight = 0.0;
            for (int py = std::max(hy0, y - ry); py <= std::min(hy1 - 1, y + ry); ++py)
                for (int px = std::max(hx0, x - rx); px <= std::min(hx1 - 1, x + rx); ++px) {
                    const size_t k0 = (size_t(py - hy0) * hw + (px - hx0)) * spp;
                    const float* fx = &wx[k0 * nx + (x - px + rx)];
                    const float* fy = &wy[k0 * ny + (y - py + ry)];
                    const float* v = hider.sample_value(px, py, 0);
                    for (int s = 0; s < spp; ++s, v += channels) {
                        const float w = fx[size_t(s) * nx] * fy[size_t(s) * ny];
                        if (w == 0.0f) continue;
                        for (int c = 0; c < channels; ++c) acc[c] += w * v[c];
                        weight += w;
                    }
                }
            const int ix = x - settings.crop_x0, iy = y - settings.crop_y0;
            for (int c = 0; c < channels; ++c) {
                float value = weight != 0.0 ? static_cast<float>(acc[c] / weight) : 0.0f;
                if (exposure && c < 3)
                    value = std::pow(std::max(settings.gain * value, 0.0f), 1.0f / settings.gamma);
                image.at(ix, iy, c) = value;
            }
        }
}

}  // namespace tress
