#include "lights/latlong.h"

#include "reyes/util/check.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <cmath>

namespace tress {

LatLongGrid::LatLongGrid(int width, int height)
    : m_width(width),
      m_height(height),
      m_rows_per_radian(static_cast<float>(height / 3.14159265358979323846)) {
    TRESS_CHECK(width > 0 && height > 0);
    m_cos_theta.resize(height + 1);
    for (int y = 0; y <= height; ++y)
        m_cos_theta[y] = std::cos(3.14159265358979323846 * y / height);
    m_cos_theta[0] = 1.0;
    m_cos_theta[height] = -1.0;
    m_solid_angle.resize(height);
    for (int y = 0; y < height; ++y)
        m_solid_angle[y] = static_cast<float>(texel_solid_angle_exact(y));
}

bool read_rgb_image(const std::string& path, RgbImage& out, std::string& error) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        error = fmt::format("cannot open environment map \"{}\": {}", path, OIIO::geterror());
        return false;
    }
    const OIIO::ImageSpec& spec = in->spec();
    const int channels = spec.nchannels;
    if (spec.width <= 0 || spec.height <= 0 || channels <= 0) {
        error = fmt::format("environment map \"{}\" has no pixels", path);
        return false;
    }
    const size_t n = static_cast<size_t>(spec.width) * spec.height;
    // Three channels read straight into the texels; others through a copy.
    std::vector<float> pixels(channels == 3 ? 0 : n * channels);
    out.rgb.resize(n * 3);
    float* dst = channels == 3 ? out.rgb.data() : pixels.data();
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, dst)) {
        error = fmt::format("cannot read environment map \"{}\": {}", path, in->geterror());
        return false;
    }
    in->close();
    out.width = spec.width;
    out.height = spec.height;
    if (channels != 3)
        for (size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c)
                out.rgb[3 * i + c] = pixels[i * channels + std::min(c, channels - 1)];
    return true;
}

int64_t sanitize_texels(std::span<float> rgb) {
    int64_t bad = 0;
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
        bool rejected = false;
        for (int c = 0; c < 3; ++c) {
            float& v = rgb[i + c];
            if (!(std::isfinite(v) && v >= 0.0f)) {
                v = 0.0f;
                rejected = true;
            }
        }
        bad += rejected ? 1 : 0;
    }
    return bad;
}

}  // namespace tress
