#include "reyes/film.h"

#include "reyes/hider.h"
#include "reyes/util/math.h"

#include <optional>
#include <vector>

namespace tress {

FilterTable::FilterTable(const PixelFilter& filter)
    : m_radius_x(filter.radius_x()), m_radius_y(filter.radius_y()) {
    m_scale_x = m_radius_x > 0.0f ? k_points / m_radius_x : 0.0f;
    m_scale_y = m_radius_y > 0.0f ? k_points / m_radius_y : 0.0f;
    m_x.resize(k_points + 2);
    m_y.resize(k_points + 2);
    for (int i = 0; i <= k_points; ++i) {
        m_x[i] = filter.eval_x(m_radius_x * i / k_points);
        m_y[i] = filter.eval_y(m_radius_y * i / k_points);
    }
    // One more point repeating the last, so an offset rounding to k_points reads inside.
    m_x[k_points + 1] = m_x[k_points];
    m_y[k_points + 1] = m_y[k_points];
}

float FilterTable::lookup(const std::vector<float>& t, float scale, float radius, float offset) {
    const float a = std::abs(offset);
    if (!(a <= radius)) return 0.0f;
    const float f = a * scale;
    const int i = std::min(static_cast<int>(f), k_points);
    const float w = f - static_cast<float>(i);
    return t[i] + w * (t[i + 1] - t[i]);
}

namespace {

// Adds the weighted samples of one hider pixel to the accumulators of one output pixel; C is the
// channel count when known at compile time (R, G, B, A only), else 0 and `channels` applies.
template <int C>
inline void accumulate(const float* fx, const float* fy, const float* v, int spp, int channels,
                       float* acc, float& weight) {
    const int nc = C > 0 ? C : channels;
    for (int s = 0; s < spp; ++s, v += nc) {
        const float w = fx[s] * fy[s];
        if (w == 0.0f) continue;
        for (int c = 0; c < nc; ++c) acc[c] += w * v[c];
        weight += w;
    }
}

}  // namespace

// The filter is separable, so a sample's weight for the output pixel (x, y) is
// eval_x(sx - x - 1/2) * eval_y(sy - y - 1/2). Both 1-D factors are tabulated once per bucket,
// for every sample and only for the pixel offsets that land on one of the bucket's own pixels
// (a sample of the padding reaches one or two of them), laid out so that the factors of one
// hider pixel and offset are contiguous over its samples.
void filter_pixels(const BucketHider& hider, const FilmSettings& settings, int x0, int y0, int x1,
                   int y1, Image& image) {
    const PixelFilter& filter = settings.filter;
    const int rx = static_cast<int>(std::ceil(filter.radius_x()));
    const int ry = static_cast<int>(std::ceil(filter.radius_y()));
    const int channels = hider.channels();
    const int spp = hider.samples_per_pixel();
    const int hx0 = hider.x0(), hy0 = hider.y0(), hx1 = hider.x1(), hy1 = hider.y1();
    const int hw = hx1 - hx0, hh = hy1 - hy0;
    if (hw <= 0 || hh <= 0 || x1 <= x0 || y1 <= y0) return;
    std::optional<FilterTable> own;
    const FilterTable* table = settings.table.get();
    if (!table) table = &own.emplace(filter);
    const int nx = 2 * rx + 1, ny = 2 * ry + 1;
    // wx[((py * hw + px) * nx + (x - px + rx)) * spp + s], likewise wy with (y - py + ry).
    std::vector<float> wx(size_t(hw) * hh * nx * spp, 0.0f), wy(size_t(hw) * hh * ny * spp, 0.0f);
    for (int py = hy0; py < hy1; ++py)
        for (int px = hx0; px < hx1; ++px) {
            const size_t k = size_t(py - hy0) * hw + (px - hx0);
            const int ox0 = std::max(-rx, x0 - px), ox1 = std::min(rx, x1 - 1 - px);
            const int oy0 = std::max(-ry, y0 - py), oy1 = std::min(ry, y1 - 1 - py);
            for (int s = 0; s < spp; ++s) {
                const Vec2f p = hider.sample_position(px, py, s);
                for (int o = ox0; o <= ox1; ++o)
                    wx[(k * nx + (o + rx)) * spp + s] = table->x(p.x - (px + o + 0.5f));
                for (int o = oy0; o <= oy1; ++o)
                    wy[(k * ny + (o + ry)) * spp + s] = table->y(p.y - (py + o + 0.5f));
            }
        }
    std::vector<float> acc(channels);
    const bool exposure = settings.gain != 1.0f || settings.gamma != 1.0f;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            std::fill(acc.begin(), acc.end(), 0.0f);
            float weight = 0.0f;
            for (int py = std::max(hy0, y - ry); py <= std::min(hy1 - 1, y + ry); ++py)
                for (int px = std::max(hx0, x - rx); px <= std::min(hx1 - 1, x + rx); ++px) {
                    const size_t k = size_t(py - hy0) * hw + (px - hx0);
                    const float* fx = &wx[(k * nx + (x - px + rx)) * spp];
                    const float* fy = &wy[(k * ny + (y - py + ry)) * spp];
                    const float* v = hider.sample_value(px, py, 0);
                    if (channels == 4) accumulate<4>(fx, fy, v, spp, 4, acc.data(), weight);
                    else accumulate<0>(fx, fy, v, spp, channels, acc.data(), weight);
                }
            const int ix = x - settings.crop_x0, iy = y - settings.crop_y0;
            for (int c = 0; c < channels; ++c) {
                float value = weight != 0.0f ? acc[c] / weight : 0.0f;
                if (exposure && c < 3)
                    value = std::pow(std::max(settings.gain * value, 0.0f), 1.0f / settings.gamma);
                image.at(ix, iy, c) = value;
            }
        }
}

}  // namespace tress
