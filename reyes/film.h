// The film: reconstructs pixels from a bucket's resolved samples with the pixel filter (a
// weighted average over the samples within the filter's support, Mitchell and Netravali style
// normalisation), applies Exposure, and writes them into the image at the crop-window position.
// The filter is separable, so its two 1-D factors are tabulated once per bucket for every sample
// and pixel offset; their product is bit-identical to PixelFilter::eval.
#pragma once

#include "reyes/filter.h"
#include "reyes/image.h"

namespace tress {

class BucketHider;

struct FilmSettings {
    PixelFilter filter;
    float gain = 1.0f, gamma = 1.0f;  ///< Exposure: c' = (gain c)^(1/gamma), colour channels only
    int crop_x0 = 0, crop_y0 = 0;     ///< image pixel (0, 0) is raster pixel (crop_x0, crop_y0)
};

/// Filters the pixels [x0, x1) x [y0, y1) (raster coordinates) from the hider's samples into
/// `image`, which holds R, G, B, A then the AOV channels in the hider's order.
void filter_pixels(const BucketHider& hider, const FilmSettings& settings, int x0, int y0, int x1,
                   int y1, Image& image);

}  // namespace tress
