// Image output and input: the film's float image to files through OpenImageIO, with the display
// encoding of 8- and 16-bit formats done by OpenColorIO. EXR files keep scene-linear values,
// every channel and the image's metadata (the files regression comparisons are made on); PNG,
// TIFF and JPEG get the OCIO display/view transform from the scene_linear role, then a dithered
// quantisation. The shipped config is docs/ocio/config.ocio (see docs/output.md). Errors from
// OIIO (geterror) and OCIO (exceptions) are returned as messages naming the file. Every function
// is safe to call from several threads on different images.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "reyes/image.h"

namespace tress {

struct OutputOptions {
    /// OCIO config file; empty: $OCIO if set and not empty, else the shipped config.
    std::string ocio_config;
    /// Display and view of the config; empty: the config's default display / its default view.
    std::string display, view;
    /// Uniform +-0.5 code value dither before quantising to 8 or 16 bits (hashed from the pixel,
    /// so output is deterministic). Ignored for EXR.
    bool dither = true;
    /// EXR pixel type: 32-bit float (default, lossless for comparisons) or 16-bit half.
    bool exr_half = false;
};

/// Writes `image` by the extension of `path` (case-insensitive):
///  - .exr: scene-linear values, all channels in order, float (or half with exr_half), zip
///    compression; each image.metadata entry becomes a string attribute of the same name.
///  - .png, .tif, .tiff, .jpg, .jpeg: R, G, B (or a single channel as grey) through the OCIO
///    display/view transform from the scene_linear role, alpha kept straight (colour is
///    unpremultiplied first; JPEG drops alpha), quantised to 8 bits (16 for TIFF).
/// Returns nothing on success, else an error message that names the file.
std::optional<std::string> write_image(const Image& image, const std::string& path,
                                       const OutputOptions& options);

/// Reads the first subimage of any format OIIO reads into float pixels, with its channel names
/// and its metadata (non-string attributes as text). Pixels are the file's values with no colour
/// conversion (8-bit PNGs come back as code/255), alpha premultiplied as OIIO does by default
/// (the Image convention). EXRs written by write_image get their channel order back (EXR itself
/// sorts channels). On failure returns an error message naming the file and leaves `image` empty.
std::optional<std::string> read_image(const std::string& path, Image& image);

/// Which OCIO config file the options select and why: {path, "option" | "$OCIO" | "shipped"}.
std::pair<std::string, std::string> resolve_ocio_config(const OutputOptions& options);

/// Applies the display/view transform of the selected config to interleaved RGB float triples
/// in place (display-encoded values in [0, 1] for the shipped views). Used by write_image;
/// exposed for tests and previews. Returns an error message on a bad config/display/view.
std::optional<std::string> apply_display_view(std::vector<float>& rgb,
                                              const OutputOptions& options);

}  // namespace tress
