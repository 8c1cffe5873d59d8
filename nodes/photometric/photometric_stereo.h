// matgraph — nodes/photometric/photometric_stereo.h
// Lambertian photometric stereo: N linear photos of a sample under known distant lights -> unit normals,
// albedo and a per-pixel residual / validity map; and the lights file that describes such a set.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "graph/value.h"

namespace matgraph::nodes {

/// One photo's light: direction from the surface toward the light in the image frame (x right, y up the
/// image, z toward the camera; normalised on use) and its intensity (the image is divided by it).
struct PhotometricLight {
    Vector3 direction{0.f, 0.f, 1.f};
    float intensity = 1.f;
    std::filesystem::path file;  ///< absolute or relative to the working folder after read_lights_file()
    std::string colorspace;      ///< optional override of the file's colour space ("linear", "sRGB", ...)
};

/// Reads a lights file:
///   {"images": [{"file": "00.exr", "direction": [x, y, z], "intensity": 1.0}, ...]}
/// `file` is resolved against the lights file's folder; `intensity` defaults to 1; an optional "colorspace"
/// names the image's encoding when its metadata is wrong. Unknown keys are ignored. False with a message
/// naming the file and the entry on malformed input.
bool read_lights_file(const std::filesystem::path& file, std::vector<PhotometricLight>& lights,
                      std::string& error);

/// Reads one photo as float and converts it to scene-linear with OpenColorIO when it is colour-encoded
/// (8/16-bit PNG/JPEG/TIFF are sRGB unless their metadata or `colorspace` says otherwise; EXR/HDR are
/// linear). The result is tagged "oiio:ColorSpace" = "linear". False with a message naming the file.
bool load_linear_photo(const std::filesystem::path& file, const std::string& colorspace, OIIO::ImageBuf& out,
                       std::string& error);

/// Options of photometric_stereo().
struct PhotometricOptions {
    /// A sample darker than this fraction of the pixel's brightest (intensity-normalised) sample is a shadow;
    /// 0 turns shadow rejection off (plain least squares over every sample).
    float shadow_threshold = 0.05f;
    /// A pixel whose brightest normalised sample is below this (absolute, linear) is all dark and flagged.
    float dark_threshold = 1e-3f;
    /// Drop up to this many of the brightest samples (highlights) where the remaining lights still allow a
    /// well-conditioned solve.
    int highlight_reject = 1;
    /// Largest condition number (ratio of singular values of the light matrix) accepted, for the whole set
    /// and for every pixel's subset after rejection.
    float max_condition = 50.f;
    /// Refuse images whose metadata says they are not linear (sRGB, Rec709, gamma).
    bool require_linear = true;
};

/// The outputs of photometric_stereo(), each width x height float.
struct PhotometricResult {
    OIIO::ImageBuf normal;  ///< 3 channels, unit vectors in the image frame; (0,0,1) where flagged
    OIIO::ImageBuf albedo;  ///< 3 channels for colour input, else 1; 0 where flagged
    OIIO::ImageBuf
        residual;          ///< 1 channel: RMS of the Lambertian fit over the samples used (normalised units)
    OIIO::ImageBuf valid;  ///< 1 channel: 1 where solved, 0 where flagged (dark or < 3 usable lights)
    double condition = 0.0;  ///< condition number of the full light set
    size_t flagged = 0;      ///< pixels without a solution
    size_t dark = 0;         ///< of those, pixels with every sample dark
};

/// Condition number (largest / smallest singular value) of the matrix whose rows are the unit light
/// directions; infinity for fewer than 3 or coplanar directions.
double light_condition_number(const std::vector<Vector3>& directions);

/// True when a colour-space name denotes a non-linear encoding (sRGB, Rec709, gamma curves).
bool is_nonlinear_colorspace(const std::string& name);

/// Photometric stereo. `images` are linear, all of one size, 1 channel (grey) or >= 3 (RGB; further channels
/// ignored); the normal comes from their Rec.709 luminance, the albedo per channel. Errors (false, message
/// naming the image): fewer than 3 images, count mismatch with `lights`, different sizes or channel counts,
/// non-linear metadata, lights with zero length / below the surface / non-positive intensity, coplanar or
/// ill-conditioned lights (with the condition number), NaN/Inf pixels, no pixel solvable.
bool photometric_stereo(const std::vector<const OIIO::ImageBuf*>& images,
                        const std::vector<PhotometricLight>& lights, const PhotometricOptions& options,
                        PhotometricResult& out, std::string& error);

}  // namespace matgraph::nodes
