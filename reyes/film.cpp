#include "reyes/film.h"

#include "reyes/hider.h"
#include "reyes/util/math.h"

#include <vector>

namespace tress {

void filter_pixels(const BucketHider& hider, const FilmSettings& settings, int x0, int y0, int x1,
                   int y1, Image& image) {
    const PixelFilter& filter = settings.filter;
    const int rx = static_cast<int>(std::ceil(filter.radius_x()));
    const int ry = static_cast<int>(std::ceil(filter.radius_y()));
    const int channels = hider.channels();
    std::vector<double> acc(channels);
    const bool exposure = settings.gain != 1.0f || settings.gamma != 1.0f;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            std::fill(acc.begin(), acc.end(), 0.0);
            double weight = 0.0;
            const Vec2f centre(x + 0.5f, y + 0.5f);
            for (int py = std::max(hider.y0(), y - ry); py <= std::min(hider.y1() - 1, y + ry); ++py)
                for (int px = std::max(hider.x0(), x - rx); px <= std::min(hider.x1() - 1, x + rx); ++px)
                    for (int s = 0; s < hider.samples_per_pixel(); ++s) {
                        const Vec2f d = hider.sample_position(px, py, s) - centre;
                        const float w = filter.eval(d.x, d.y);
                        if (w == 0.0f) continue;
                        const float* v = hider.sample_value(px, py, s);
                        for (int c = 0; c < channels; ++c) acc[c] += w * v[c];
                        weight += w;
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
