#include "reyes/film.h"

#include "reyes/hider.h"
#include "reyes/util/math.h"

#include <emmintrin.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <optional>
#include <vector>

namespace tress {

FilterTable::FilterTable(const PixelFilter& filter)
    : m_radius_x(filter.radius_x()), m_radius_y(filter.radius_y()) {
    m_scale_x = m_radius_x > 0.0f ? k_points / m_radius_x : 0.0f;
    m_scale_y = m_radius_y > 0.0f ? k_points / m_radius_y : 0.0f;
    // Point i and the difference to point i + 1 side by side (the last point's difference is 0,
    // so an offset rounding to k_points reads inside): one 8-byte load per lookup.
    std::vector<float> x(k_points + 2), y(k_points + 2);
    for (int i = 0; i <= k_points; ++i) {
        x[i] = filter.eval_x(m_radius_x * i / k_points);
        y[i] = filter.eval_y(m_radius_y * i / k_points);
    }
    x[k_points + 1] = x[k_points];
    y[k_points + 1] = y[k_points];
    m_x.resize(2 * (k_points + 1));
    m_y.resize(2 * (k_points + 1));
    for (int i = 0; i <= k_points; ++i) {
        m_x[2 * i] = x[i], m_x[2 * i + 1] = x[i + 1] - x[i];
        m_y[2 * i] = y[i], m_y[2 * i + 1] = y[i + 1] - y[i];
    }
}

float FilterTable::lookup(const std::vector<float>& t, float scale, float radius, float offset) {
    const float a = std::abs(offset);
    if (!(a <= radius)) return 0.0f;
    const float f = a * scale;
    const int i = std::min(static_cast<int>(f), k_points);
    const float w = f - static_cast<float>(i);
    return t[2 * i] + w * t[2 * i + 1];
}

// The operations of lookup() lane by lane: the same truncation, clamp, difference and linear
// interpolation in float, so every lane equals lookup() of its offset.
int FilterTable::lookup4(const std::vector<float>& t, float scale, float radius,
                         const float offset[4], float out[4]) {
    const __m128 a = _mm_and_ps(_mm_loadu_ps(offset), _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff)));
    const __m128 in = _mm_cmple_ps(a, _mm_set1_ps(radius));  // false for NaN, as !(a <= radius)
    // Four offsets beyond the radius (a sample row far from this pixel row): zeros, no reads.
    if (_mm_movemask_ps(in) == 0) {
        _mm_storeu_ps(out, _mm_setzero_ps());
        return 0;
    }
    const __m128 f = _mm_mul_ps(a, _mm_set1_ps(scale));
    __m128i i = _mm_cvttps_epi32(f);
    // min(i, k_points); lanes outside the radius (out of range: INT_MIN) read index 0 and are
    // zeroed below.
    const __m128i kp = _mm_set1_epi32(k_points);
    const __m128i over = _mm_cmpgt_epi32(i, kp);
    i = _mm_or_si128(_mm_and_si128(over, kp), _mm_andnot_si128(over, i));
    i = _mm_andnot_si128(_mm_cmplt_epi32(i, _mm_setzero_si128()), i);
    const __m128 w = _mm_sub_ps(f, _mm_cvtepi32_ps(i));
    alignas(16) int idx[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(idx), i);
    const float* d = t.data();
    auto pair = [d](int i) { return reinterpret_cast<const __m64*>(d + 2 * i); };
    const __m128 p01 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), pair(idx[0])), pair(idx[1]));
    const __m128 p23 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), pair(idx[2])), pair(idx[3]));
    const __m128 t0 = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
    const __m128 dt = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(3, 1, 3, 1));
    const __m128 r = _mm_add_ps(t0, _mm_mul_ps(w, dt));
    const __m128 v = _mm_and_ps(r, in);
    _mm_storeu_ps(out, v);
    return _mm_movemask_ps(_mm_cmpneq_ps(v, _mm_setzero_ps()));
}

int FilterTable::x4(const float offset[4], float out[4]) const {
    return lookup4(m_x, m_scale_x, m_radius_x, offset, out);
}

int FilterTable::y4(const float offset[4], float out[4]) const {
    return lookup4(m_y, m_scale_y, m_radius_y, offset, out);
}

namespace {

/// One sample's part in an output pixel: its filter weight (never zero) and where its value is.
struct Tap {
    float w;
    uint32_t value;  // float offset of the sample's first channel in the hider's values
};

/// Appends the taps of hider pixel k (its samples' weights fx[s] * fy[s] for one output pixel)
/// in sample order, leaving out zero weights: without a branch, so a pattern of zeros that
/// changes from pixel to pixel costs no misprediction.
inline int add_taps(const float* fx, const float* fy, uint32_t value, int spp, int channels,
                    Tap* taps, int n) {
    for (int s = 0; s < spp; ++s) {
        const float w = fx[s] * fy[s];
        taps[n] = {w, value + uint32_t(s * channels)};
        n += w != 0.0f ? 1 : 0;
    }
    return n;
}

/// The weighted sums of one output pixel's taps, in tap order (the order, and so the rounding,
/// of adding the samples one by one to each channel's sum): four channels at once, two pixels
/// at a time, so that the two pixels' chains of dependent additions overlap.
inline void accumulate4(const Tap* ta, int na, const Tap* tb, int nb, const float* v, float* acc_a,
                        float& weight_a, float* acc_b, float& weight_b) {
    __m128 a = _mm_setzero_ps(), b = _mm_setzero_ps();
    float wa = 0.0f, wb = 0.0f;
    const int both = std::min(na, nb);
    int i = 0;
    for (; i < both; ++i) {
        a = _mm_add_ps(a, _mm_mul_ps(_mm_set1_ps(ta[i].w), _mm_loadu_ps(v + ta[i].value)));
        b = _mm_add_ps(b, _mm_mul_ps(_mm_set1_ps(tb[i].w), _mm_loadu_ps(v + tb[i].value)));
        wa += ta[i].w;
        wb += tb[i].w;
    }
    for (int j = i; j < na; ++j) {
        a = _mm_add_ps(a, _mm_mul_ps(_mm_set1_ps(ta[j].w), _mm_loadu_ps(v + ta[j].value)));
        wa += ta[j].w;
    }
    for (int j = i; j < nb; ++j) {
        b = _mm_add_ps(b, _mm_mul_ps(_mm_set1_ps(tb[j].w), _mm_loadu_ps(v + tb[j].value)));
        wb += tb[j].w;
    }
    _mm_storeu_ps(acc_a, a);
    _mm_storeu_ps(acc_b, b);
    weight_a = wa;
    weight_b = wb;
}

/// accumulate4 for any number of channels, one pixel at a time.
inline void accumulate(const Tap* t, int n, const float* v, int channels, float* acc,
                       float& weight) {
    std::fill(acc, acc + channels, 0.0f);
    float sum = 0.0f;
    for (int i = 0; i < n; ++i) {
        const float* value = v + t[i].value;
        for (int c = 0; c < channels; ++c) acc[c] += t[i].w * value[c];
        sum += t[i].w;
    }
    weight = sum;
}

/// Scratch arrays of one thread's filter_pixels calls, kept between buckets.
struct FilterScratch {
    std::vector<float> wx, wy, acc;
    std::vector<uint32_t> mx, my;
    std::vector<Tap> taps;
};

}  // namespace

// The filter is separable, so a sample's weight for the output pixel (x, y) is
// eval_x(sx - x - 1/2) * eval_y(sy - y - 1/2). Both 1-D factors are tabulated once per bucket,
// for every sample and only for the pixel offsets that land on one of the bucket's own pixels
// (a sample of the padding reaches one or two of them), laid out so that the factors of one
// hider pixel and offset are contiguous over its samples. An output pixel then lists its
// samples of non-zero weight (taps) and sums them in the order hider pixel row, column, sample.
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
    thread_local FilterScratch scratch;
    // wx[((py * hw + px) * nx + (x - px + rx)) * spp + s], likewise wy with (y - py + ry).
    std::vector<float>& wx = scratch.wx;
    std::vector<float>& wy = scratch.wy;
    // Only the entries written below are read (those of offsets onto the bucket's pixels), so
    // the arrays need no clearing.
    wx.resize(size_t(hw) * hh * nx * spp);
    wy.resize(size_t(hw) * hh * ny * spp);
    // With at most 32 samples per pixel, mx[k * nx + (x - px + rx)] has bit s set when the x
    // factor of sample s is not zero (likewise my), so the taps are found from the bits.
    const bool masks = spp <= 32;
    std::vector<uint32_t>& mx = scratch.mx;
    std::vector<uint32_t>& my = scratch.my;
    if (masks) {
        mx.resize(size_t(hw) * hh * nx);
        my.resize(size_t(hw) * hh * ny);
    }
    for (int py = hy0; py < hy1; ++py)
        for (int px = hx0; px < hx1; ++px) {
            const size_t k = size_t(py - hy0) * hw + (px - hx0);
            const int ox0 = std::max(-rx, x0 - px), ox1 = std::min(rx, x1 - 1 - px);
            const int oy0 = std::max(-ry, y0 - py), oy1 = std::min(ry, y1 - 1 - py);
            // Four samples at a time, then one by one, with the masks of non-zero factors.
            const Vec2f* pos = hider.sample_positions(px, py);
            uint32_t* kmx = masks ? &mx[k * nx] : nullptr;
            uint32_t* kmy = masks ? &my[k * ny] : nullptr;
            if (masks) {
                std::fill(kmx, kmx + nx, 0u);
                std::fill(kmy, kmy + ny, 0u);
            }
            int s = 0;
            for (; s + 4 <= spp; s += 4) {
                float off[4];
                for (int o = ox0; o <= ox1; ++o) {
                    const float c = px + o + 0.5f;
                    for (int q = 0; q < 4; ++q) off[q] = pos[s + q].x - c;
                    const int m = table->x4(off, &wx[(k * nx + (o + rx)) * spp + s]);
                    if (masks) kmx[o + rx] |= uint32_t(m) << s;
                }
                for (int o = oy0; o <= oy1; ++o) {
                    const float c = py + o + 0.5f;
                    for (int q = 0; q < 4; ++q) off[q] = pos[s + q].y - c;
                    const int m = table->y4(off, &wy[(k * ny + (o + ry)) * spp + s]);
                    if (masks) kmy[o + ry] |= uint32_t(m) << s;
                }
            }
            for (; s < spp; ++s) {
                const Vec2f p = pos[s];
                for (int o = ox0; o <= ox1; ++o) {
                    const float f = table->x(p.x - (px + o + 0.5f));
                    wx[(k * nx + (o + rx)) * spp + s] = f;
                    if (masks) kmx[o + rx] |= uint32_t(f != 0.0f) << s;
                }
                for (int o = oy0; o <= oy1; ++o) {
                    const float f = table->y(p.y - (py + o + 0.5f));
                    wy[(k * ny + (o + ry)) * spp + s] = f;
                    if (masks) kmy[o + ry] |= uint32_t(f != 0.0f) << s;
                }
            }
        }
    const size_t max_taps = size_t(nx) * ny * spp + 1;  // +1: add_taps writes one past the end
    scratch.taps.resize(2 * max_taps);
    scratch.acc.resize(2 * size_t(channels));
    Tap* taps[2] = {scratch.taps.data(), scratch.taps.data() + max_taps};
    float* acc[2] = {scratch.acc.data(), scratch.acc.data() + channels};
    const float* values = hider.sample_value(hx0, hy0, 0);
    // The taps of output pixel (x, y), in the order hider pixel row, column, sample.
    auto list_taps = [&](int x, int y, Tap* t) {
        int n = 0;
        for (int py = std::max(hy0, y - ry); py <= std::min(hy1 - 1, y + ry); ++py)
            for (int px = std::max(hx0, x - rx); px <= std::min(hx1 - 1, x + rx); ++px) {
                const size_t k = size_t(py - hy0) * hw + (px - hx0);
                const float* fx = &wx[(k * nx + (x - px + rx)) * spp];
                const float* fy = &wy[(k * ny + (y - py + ry)) * spp];
                const uint32_t value = static_cast<uint32_t>(k * spp * channels);
                if (!masks) {
                    n = add_taps(fx, fy, value, spp, channels, t, n);
                    continue;
                }
                // Only samples whose two factors are both non-zero can weigh; their product
                // can still round to zero, which is left out as the sum would skip it.
                for (uint32_t m = mx[k * nx + (x - px + rx)] & my[k * ny + (y - py + ry)]; m != 0;
                     m &= m - 1) {
                    const int smp = std::countr_zero(m);
                    const float w = fx[smp] * fy[smp];
                    if (w == 0.0f) continue;
                    t[n++] = {w, value + uint32_t(smp * channels)};
                }
            }
        return n;
    };
    const bool exposure = settings.gain != 1.0f || settings.gamma != 1.0f;
    auto store = [&](int x, int y, const float* a, float weight) {
        const int ix = x - settings.crop_x0, iy = y - settings.crop_y0;
        for (int c = 0; c < channels; ++c) {
            float value = weight != 0.0f ? a[c] / weight : 0.0f;
            if (exposure && c < 3)
                value = std::pow(std::max(settings.gain * value, 0.0f), 1.0f / settings.gamma);
            image.at(ix, iy, c) = value;
        }
    };
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; x += 2) {
            const bool pair = x + 1 < x1;
            const int na = list_taps(x, y, taps[0]);
            const int nb = pair ? list_taps(x + 1, y, taps[1]) : 0;
            float weight[2] = {0.0f, 0.0f};
            if (channels == 4) {
                accumulate4(taps[0], na, taps[1], nb, values, acc[0], weight[0], acc[1],
                            weight[1]);
            } else {
                accumulate(taps[0], na, values, channels, acc[0], weight[0]);
                if (pair) accumulate(taps[1], nb, values, channels, acc[1], weight[1]);
            }
            store(x, y, acc[0], weight[0]);
            if (pair) store(x + 1, y, acc[1], weight[1]);
        }
}

}  // namespace tress
