// matgraph — nodes/image/image_io.h
// Loading and saving images: OIIO for the files, OpenColorIO for the colour conversions (SPEC section 1).
// In memory every image is float, scene-linear for colour, untouched for data, with unassociated alpha.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// What an image file holds: painted colour (converted to/from scene-linear) or raw data (never converted:
/// height, masks, Fresnel, index, rotation, encoded normals).
enum class ImageKind { color, data };
/// The spellings of ImageKind in graph files (node declarations take them from here).
inline const std::vector<std::pair<std::string, ImageKind>> kImageKindNames = {{"color", ImageKind::color},
                                                                               {"data", ImageKind::data}};

/// Options of load_image.
struct LoadOptions {
    ImageKind kind = ImageKind::color;
    /// The file's encoding, for colour images:
    ///  - "auto": integer files (8/16-bit PNG, TIFF, ...) are sRGB-encoded, half/float files (EXR) are linear;
    ///  - "srgb": sRGB transfer curve, Rec.709 primaries;
    ///  - "linear" (or "raw"): already scene-linear, nothing is done;
    ///  - any other name: a colour space of the OCIO config named by $OCIO, converted to its scene_linear role.
    /// Ignored for data images.
    std::string colorspace = "auto";
};

/// Loads `file` into `out` as a float image (all channels of the first subimage, unassociated alpha).
/// Colour images are converted to scene-linear with OpenColorIO; a grey (1-channel) or grey + alpha colour
/// file comes back as RGB / RGBA (grey_to_rgb), so grey photos work wherever colour is expected. Data images
/// are returned as stored. The header is checked first against the pixel budget (MATGRAPH_MAX_PIXELS, see
/// core/limits.h): nothing is allocated for a header that declares more.
/// Returns false with `error` naming the file when it is missing, empty (0 bytes or 0 pixels), not an image
/// OIIO can read, truncated, or holds NaN/Inf values (the message gives their count).
bool load_image(const std::filesystem::path& file, OIIO::ImageBuf& out, const LoadOptions& options,
                std::string& error);

/// A 1-channel image as RGB (the value in every channel), a 2-channel grey + alpha as RGBA; any other image
/// is returned unchanged.
OIIO::ImageBuf grey_to_rgb(const OIIO::ImageBuf& grey);

/// Bit depth of a saved file. `automatic`: 8-bit for PNG, 16-bit for TIFF, half for EXR.
enum class SaveBits { automatic, u8, u16, half, f32 };
/// The spellings of SaveBits in graph files (node declarations take them from here).
inline const std::vector<std::pair<std::string, SaveBits>> kSaveBitsNames = {{"auto", SaveBits::automatic},
                                                                             {"8", SaveBits::u8},
                                                                             {"16", SaveBits::u16},
                                                                             {"half", SaveBits::half},
                                                                             {"float", SaveBits::f32}};

/// Options of save_image.
struct SaveOptions {
    ImageKind kind = ImageKind::color;
    SaveBits bits = SaveBits::automatic;
};

/// Writes `image` to `file`; the format comes from the extension (.png, .tif/.tiff, .exr; others OIIO knows
/// are accepted with the same rules). Colour images written as integers (8/16-bit) are sRGB-encoded with
/// OpenColorIO; half/float files stay linear. Data images are written as they are (integers clamp to 0..1).
/// The file is written to a temporary sibling and renamed into place, so a failed or interrupted write never
/// leaves a half-written `file` (an older file of that name survives a failure). Missing parent folders are
/// created. Refuses (false, `error` naming the file) an empty image, NaN/Inf pixels, a bit depth the format
/// cannot store (half/float PNG), an unknown extension, a data image with negative values written as 8/16-bit
/// integers (they would be clipped at 0: write EXR, or encode n*0.5+0.5 first), or a failed write (the OS's
/// reason, e.g. "No space left on device"; the old file is left byte-identical).
bool save_image(const std::filesystem::path& file, const OIIO::ImageBuf& image, const SaveOptions& options,
                std::string& error);

/// Parses "color" / "data". False on anything else.
bool parse_image_kind(const std::string& text, ImageKind& out);
/// Parses "auto" / "8" / "16" / "half" / "float". False on anything else.
bool parse_save_bits(const std::string& text, SaveBits& out);


/// Converts the colour channels (not alpha) of a float image in place between sRGB encoding and linear,
/// through an OCIO ExponentWithLinearTransform (gamma 2.4, offset 0.055: the sRGB curve). `to_linear`
/// false encodes. Images of 1..4 channels; a 2- or 4-channel image's last channel is alpha.
bool convert_srgb(OIIO::ImageBuf& image, bool to_linear, std::string& error);

}  // namespace matgraph::nodes
