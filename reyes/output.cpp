// Image output and input through OpenImageIO, with OpenColorIO display transforms for 8/16-bit
// formats (see output.h and docs/output.md for the colour pipeline).
#include "reyes/output.h"

#include <OpenColorIO/OpenColorIO.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "reyes/util/hash.h"
#include "reyes/util/log.h"

namespace OCIO = OCIO_NAMESPACE;

namespace tress {

namespace {

/// EXR sorts channels by name and OIIO reads R, G, B, A, Z first: this attribute records the
/// image's own order (a JSON array of names) so that read_image can restore it.
constexpr const char* k_channel_order_attribute = "tress:channels";

enum class FileKind { exr, png, tiff, jpeg, unknown };

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

FileKind file_kind(const std::string& path) {
    const std::string ext = lower_extension(path);
    if (ext == ".exr") return FileKind::exr;
    if (ext == ".png") return FileKind::png;
    if (ext == ".tif" || ext == ".tiff") return FileKind::tiff;
    if (ext == ".jpg" || ext == ".jpeg") return FileKind::jpeg;
    return FileKind::unknown;
}

/// Counts NaN and infinite values and remembers the first one, for one warning per write.
struct NonFinite {
    size_t count = 0;
    int x = 0, y = 0, c = 0;
};

NonFinite find_non_finite(const Image& image) {
    NonFinite nf;
    const int nc = image.channel_count();
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        if (std::isfinite(image.pixels[i])) continue;
        if (nf.count++ == 0) {
            const size_t pixel = i / static_cast<size_t>(nc);
            nf.x = static_cast<int>(pixel % static_cast<size_t>(image.width));
            nf.y = static_cast<int>(pixel / static_cast<size_t>(image.width));
            nf.c = static_cast<int>(i % static_cast<size_t>(nc));
        }
    }
    return nf;
}

void warn_non_finite(const Image& image, const std::string& path) {
    const NonFinite nf = find_non_finite(image);
    if (nf.count == 0) return;
    log::warning("{}: {} NaN/Inf values in the image (first at pixel ({}, {}) channel '{}')", path,
                 nf.count, nf.x, nf.y, image.channels[static_cast<size_t>(nf.c)]);
}

std::optional<std::string> write_with_oiio(const std::string& path, const OIIO::ImageSpec& spec,
                                           OIIO::TypeDesc data_type, const void* data) {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return fmt::format("cannot write '{}': {}", path, OIIO::geterror());
    if (!out->open(path, spec)) return fmt::format("cannot write '{}': {}", path, out->geterror());
    if (!out->write_image(data_type, data)) {
        const std::string err = out->geterror();
        out->close();
        return fmt::format("cannot write '{}': {}", path, err);
    }
    if (!out->close()) return fmt::format("cannot write '{}': {}", path, out->geterror());
    return std::nullopt;
}

std::optional<std::string> write_exr(const Image& image, const std::string& path,
                                     const OutputOptions& options) {
    OIIO::ImageSpec spec(image.width, image.height, image.channel_count(),
                         options.exr_half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
    spec.channelnames = image.channels;
    spec.alpha_channel = image.find_channel("A");
    spec.z_channel = image.find_channel("Z");
    // zlib level 1: the 1080p frame of the pipeline benchmark writes in ~60% of the default
    // level's time for a 9% larger file (1.58 against 1.45 MB); any EXR reader reads it.
    spec.attribute("compression", "zip:1");
    for (const auto& [key, value] : image.metadata) spec.attribute(key, value);
    spec.attribute(k_channel_order_attribute, nlohmann::json(image.channels).dump());
    return write_with_oiio(path, spec, OIIO::TypeDesc::FLOAT, image.pixels.data());
}

/// Uniform dither in [-0.5, 0.5) code values, hashed from the pixel so output is deterministic.
float dither_offset(int x, int y, int c) {
    const uint64_t h = hash_combine({static_cast<uint64_t>(x), static_cast<uint64_t>(y),
                                     static_cast<uint64_t>(c), 0x6469746865726564ull});
    return static_cast<float>(h >> 40) * 0x1p-24f - 0.5f;
}

/// Display-encoded value to an integer code in [0, max_code]; NaN (reported earlier) becomes 0.
uint32_t quantise(float v, float max_code, float dither) {
    if (!(v > 0.0f)) return 0;  // also NaN
    const float code = std::floor(v * max_code + 0.5f + dither);
    return static_cast<uint32_t>(std::clamp(code, 0.0f, max_code));
}

std::optional<std::string> write_display(const Image& image, const std::string& path, FileKind kind,
                                         const OutputOptions& options) {
    int r = image.find_channel("R"), g = image.find_channel("G"), b = image.find_channel("B");
    if (r < 0 || g < 0 || b < 0) {
        if (image.channel_count() != 1)
            return fmt::format("cannot write '{}': the image has no R, G, B channels (has {})",
                               path, fmt::join(image.channels, ", "));
        r = g = b = 0;  // one channel: grey
    }
    const int a = kind == FileKind::jpeg ? -1 : image.find_channel("A");
    const size_t npixels = static_cast<size_t>(image.width) * static_cast<size_t>(image.height);

    // Colour is premultiplied in the film; the display transform applies to unpremultiplied
    // colour, and PNG/TIFF store straight alpha.
    std::vector<float> rgb(npixels * 3);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const size_t i = (static_cast<size_t>(y) * image.width + x) * 3;
            const float alpha = a >= 0 ? image.at(x, y, a) : 1.0f;
            const float inv = alpha > 0.0f && alpha != 1.0f ? 1.0f / alpha : 1.0f;
            rgb[i + 0] = image.at(x, y, r) * inv;
            rgb[i + 1] = image.at(x, y, g) * inv;
            rgb[i + 2] = image.at(x, y, b) * inv;
        }
    if (auto err = apply_display_view(rgb, options))
        return fmt::format("cannot write '{}': {}", path, *err);

    const int nc = a >= 0 ? 4 : 3;
    const bool sixteen = kind == FileKind::tiff;
    const float max_code = sixteen ? 65535.0f : 255.0f;
    std::vector<uint16_t> codes16;
    std::vector<uint8_t> codes8;
    if (sixteen)
        codes16.resize(npixels * nc);
    else
        codes8.resize(npixels * nc);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const size_t p = static_cast<size_t>(y) * image.width + x;
            for (int c = 0; c < nc; ++c) {
                const float v = c < 3 ? rgb[p * 3 + c] : std::min(image.at(x, y, a), 1.0f);
                const float d = options.dither ? dither_offset(x, y, c) : 0.0f;
                const uint32_t code = quantise(v, max_code, d);
                if (sixteen)
                    codes16[p * nc + c] = static_cast<uint16_t>(code);
                else
                    codes8[p * nc + c] = static_cast<uint8_t>(code);
            }
        }

    const OIIO::TypeDesc type = sixteen ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(image.width, image.height, nc, type);
    spec.channelnames = nc == 4 ? std::vector<std::string>{"R", "G", "B", "A"}
                                : std::vector<std::string>{"R", "G", "B"};
    spec.alpha_channel = nc == 4 ? 3 : -1;
    spec.attribute("oiio:UnassociatedAlpha", 1);
    if (kind == FileKind::jpeg) spec.attribute("Compression", "jpeg:95");
    if (kind == FileKind::tiff) spec.attribute("compression", "zip");
    for (const auto& [key, value] : image.metadata) spec.attribute(key, value);
    return write_with_oiio(path, spec, type,
                           sixteen ? static_cast<const void*>(codes16.data()) : codes8.data());
}

/// Reorders the channels of an image read from an EXR we wrote into the order it was written in;
/// a missing or inconsistent record leaves the order as read.
void restore_channel_order(Image& image) {
    const auto it = image.metadata.find(k_channel_order_attribute);
    if (it == image.metadata.end()) return;
    const nlohmann::json order = nlohmann::json::parse(it->second, nullptr, false);
    image.metadata.erase(it);
    if (!order.is_array() || order.size() != image.channels.size()) return;
    std::vector<int> source;
    for (const nlohmann::json& name : order) {
        if (!name.is_string()) return;
        const int c = image.find_channel(name.get<std::string>());
        if (c < 0 || std::find(source.begin(), source.end(), c) != source.end()) return;
        source.push_back(c);
    }
    const size_t nc = image.channels.size();
    std::vector<float> pixels(image.pixels.size());
    for (size_t p = 0; p < image.pixels.size() / nc; ++p)
        for (size_t c = 0; c < nc; ++c) pixels[p * nc + c] = image.pixels[p * nc + source[c]];
    std::vector<std::string> names;
    for (int c : source) names.push_back(image.channels[static_cast<size_t>(c)]);
    image.pixels = std::move(pixels);
    image.channels = std::move(names);
}

}  // namespace

std::pair<std::string, std::string> resolve_ocio_config(const OutputOptions& options) {
    if (!options.ocio_config.empty()) return {options.ocio_config, "option"};
    const char* env = std::getenv("OCIO");
    if (env != nullptr && env[0] != '\0') return {env, "$OCIO"};
    return {TRESS_DEFAULT_OCIO_CONFIG, "shipped"};
}

std::optional<std::string> apply_display_view(std::vector<float>& rgb,
                                              const OutputOptions& options) {
    const auto [path, source] = resolve_ocio_config(options);
    const std::string where = fmt::format("OCIO config '{}' (from {})", path, source);
    if (rgb.size() % 3 != 0)
        return fmt::format("{}: RGB buffer size {} is not a multiple of 3", where, rgb.size());
    try {
        OCIO::ConstConfigRcPtr config = OCIO::Config::CreateFromFile(path.c_str());
        config->validate();
        std::string display =
            options.display.empty() ? config->getDefaultDisplay() : options.display;
        std::vector<std::string> displays;
        for (int i = 0; i < config->getNumDisplays(); ++i)
            displays.emplace_back(config->getDisplay(i));
        if (std::find(displays.begin(), displays.end(), display) == displays.end())
            return fmt::format("{}: no display '{}' (displays: {})", where, display,
                               fmt::join(displays, ", "));
        std::string view =
            options.view.empty() ? config->getDefaultView(display.c_str()) : options.view;
        std::vector<std::string> views;
        for (int i = 0; i < config->getNumViews(display.c_str()); ++i)
            views.emplace_back(config->getView(display.c_str(), i));
        if (std::find(views.begin(), views.end(), view) == views.end())
            return fmt::format("{}: display '{}' has no view '{}' (views: {})", where, display,
                               view, fmt::join(views, ", "));

        OCIO::DisplayViewTransformRcPtr transform = OCIO::DisplayViewTransform::Create();
        transform->setSrc(OCIO::ROLE_SCENE_LINEAR);
        transform->setDisplay(display.c_str());
        transform->setView(view.c_str());
        OCIO::ConstProcessorRcPtr processor = config->getProcessor(transform);
        OCIO::ConstCPUProcessorRcPtr cpu = processor->getDefaultCPUProcessor();
        if (rgb.empty()) return std::nullopt;
        OCIO::PackedImageDesc desc(rgb.data(), static_cast<long>(rgb.size() / 3), 1, 3);
        cpu->apply(desc);
    } catch (const OCIO::Exception& e) {
        return fmt::format("{}: {}", where, e.what());
    }
    return std::nullopt;
}

std::optional<std::string> write_image(const Image& image, const std::string& path,
                                       const OutputOptions& options) {
    if (image.width <= 0 || image.height <= 0 || image.channels.empty())
        return fmt::format("cannot write '{}': empty image ({}x{}, {} channels)", path, image.width,
                           image.height, image.channel_count());
    if (image.pixels.size() !=
        static_cast<size_t>(image.width) * image.height * image.channels.size())
        return fmt::format("cannot write '{}': {} pixel values for {}x{}x{}", path,
                           image.pixels.size(), image.width, image.height, image.channel_count());
    const FileKind kind = file_kind(path);
    if (kind == FileKind::unknown)
        return fmt::format(
            "cannot write '{}': unknown image extension '{}' (use .exr, .png, "
            ".tif, .tiff, .jpg)",
            path, lower_extension(path));
    warn_non_finite(image, path);
    if (kind == FileKind::exr) return write_exr(image, path, options);
    return write_display(image, path, kind, options);
}

std::optional<std::string> read_image(const std::string& path, Image& image) {
    image = Image{};
    auto in = OIIO::ImageInput::open(path);
    if (!in) return fmt::format("cannot read '{}': {}", path, OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.depth > 1)
        return fmt::format("cannot read '{}': volume images are not supported", path);
    Image result;
    result.allocate(spec.width, spec.height, spec.channelnames);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, result.pixels.data())) {
        const std::string err = in->geterror();
        return fmt::format("cannot read '{}': {}", path, err);
    }
    for (const OIIO::ParamValue& p : spec.extra_attribs) {
        if (p.type() == OIIO::TypeDesc::STRING)
            result.metadata[p.name().string()] = p.get_string();
        else
            result.metadata[p.name().string()] = p.get_string(64);
    }
    in->close();
    restore_channel_order(result);
    image = std::move(result);
    return std::nullopt;
}

}  // namespace tress
