// The film: reconstructs pixels from a bucket's resolved samples with the pixel filter (a
// weighted average over the samples within the filter's support, Mitchell and Netravali style
// normalisation), applies Exposure, and writes them into the image at the crop-window position.
// The filter is separable: its two 1-D profiles are tabulated once per render (FilterTable, linear
// interpolation between 1025 points over each radius, within 1e-6 of the gaussian), and from
// them the two factors of every sample's weight for the pixel offsets that reach the bucket's own
// pixels, once per bucket, four samples at a time. An output pixel then sums the samples of
// non-zero weight (found from bit masks of the non-zero factors) in the order hider pixel row,
// column, sample, two output pixels at a time: exactly the sums of the plain loop.
#pragma once

#include "reyes/filter.h"
#include "reyes/image.h"

#include <memory>
#include <vector>

namespace tress {

class BucketHider;

/// A pixel filter's two 1-D profiles sampled at k_points + 1 offsets over [0, radius] each, with
/// linear interpolation between them and zero beyond the radius (offsets in pixels).
/// Thread-safety: immutable after construction.
class FilterTable {
public:
    static constexpr int k_points = 1024;
    explicit FilterTable(const PixelFilter& filter);
    float x(float offset) const { return lookup(m_x, m_scale_x, m_radius_x, offset); }
    float y(float offset) const { return lookup(m_y, m_scale_y, m_radius_y, offset); }
    /// x() and y() of four offsets at once, bit for bit the same values; returns the mask of
    /// the non-zero ones (bit q for out[q]).
    int x4(const float offset[4], float out[4]) const;
    int y4(const float offset[4], float out[4]) const;

private:
    static float lookup(const std::vector<float>& t, float scale, float radius, float offset);
    static int lookup4(const std::vector<float>& t, float scale, float radius,
                       const float offset[4], float out[4]);
    std::vector<float> m_x, m_y;  // per point: its value, then the difference to the next
    float m_radius_x, m_radius_y, m_scale_x, m_scale_y;  // scale: table points per pixel
};

struct FilmSettings {
    PixelFilter filter;
    /// The filter's table (built once per render); filter_pixels builds one when it is empty.
    std::shared_ptr<const FilterTable> table;
    float gain = 1.0f, gamma = 1.0f;  ///< Exposure: c' = (gain c)^(1/gamma), colour channels only
    int crop_x0 = 0, crop_y0 = 0;     ///< image pixel (0, 0) is raster pixel (crop_x0, crop_y0)
};

/// Filters the pixels [x0, x1) x [y0, y1) (raster coordinates) from the hider's samples into
/// `image`, which holds R, G, B, A then the AOV channels in the hider's order.
void filter_pixels(const BucketHider& hider, const FilmSettings& settings, int x0, int y0, int x1,
                   int y1, Image& image);

}  // namespace tress
