// matgraph — render/preview/display.h
// Writing preview images: EXR stays linear (float); PNG/JPEG/TIFF go through an OCIO display view, or the
// exact sRGB curve when no OCIO config is set ($OCIO unset or unreadable).
#pragma once

#include <filesystem>
#include <string>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::render {

/// Which display transform encodes 8-bit previews.
struct DisplayOptions {
    std::string display;  ///< OCIO display; "" = the config's default
    std::string view;     ///< OCIO view; "" = the display's default
    bool use_ocio = true; ///< false = always the built-in sRGB curve
};

/// Encodes a linear RGB(A) float image for display into `out` (float, same shape, values 0..1).
/// `how` receives what was used, e.g. "OCIO sRGB/ACES 1.0 SDR-video" or "sRGB curve (no OCIO config)".
bool encode_for_display(const OIIO::ImageBuf& linear, OIIO::ImageBuf& out, const DisplayOptions& o,
                        std::string& how, std::string& error);

/// Writes a preview: ".exr" linear float (half), anything else display-encoded 8-bit. Non-finite pixels are
/// written as 0 and reported in the error only if the write itself fails. Errors name the file.
bool write_preview_image(const OIIO::ImageBuf& linear, const std::filesystem::path& file, std::string& error,
                         const DisplayOptions& o = {});

}  // namespace matgraph::render
