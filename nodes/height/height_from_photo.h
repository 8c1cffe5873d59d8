// matgraph — nodes/height/height_from_photo.h
// Height from one photo: the paper's grayscale (grayscale_to_height) and estimators that try harder, chosen
// by a `method`. The node height_from_photo (height_from_photo_node.cpp) adapts them. How they compare on
// artist-made texture sets: docs/beyond.md (bench/bench_height.cpp).
#pragma once

#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "nodes/height/height_ops.h"

namespace matgraph::nodes {

/// Which estimator height_from_photo runs.
enum class PhotoHeightMethod {
    grayscale,  ///< the paper's: grayscale_to_height with `grayscale` options
    bandpass,   ///< multi-scale band-pass of luminance with per-band weights (bandpass_height)
    intrinsic,  ///< shading/albedo separation, then the band-pass (intrinsic_height)
};
/// Parses "grayscale" / "bandpass" / "intrinsic".
bool parse_photo_height_method(const std::string& text, PhotoHeightMethod& out);
/// The method's name as parse_photo_height_method reads it.
const char* photo_height_method_name(PhotoHeightMethod m);

/// Options of the band-pass (used by both bandpass and intrinsic). The defaults are bench_height's choice on
/// artist-made texture sets (docs/beyond.md): 7 bands, slope -0.25, log offset 0.05.
struct BandpassOptions {
    /// Number of octave bands: band 0 is the image minus its blur at sigma 1 px, band k (k >= 1) the blur at
    /// 2^(k-1) minus the blur at 2^k. What lies above the coarsest band (uneven lighting) is dropped.
    int bands = 7;
    /// Weight of band k is 2^(k * slope): > 0 favours the coarse bands (heights have more energy there than
    /// the albedo noise of a photo), 0 weighs all alike (a plain high-pass).
    float slope = -0.25f;
    /// Explicit weights per band (overrides `slope` when it has `bands` entries).
    std::vector<float> weights;
    /// Luminance is compressed as log(L + log_offset) before the bands: a dark crevice and a bright ridge of
    /// the same relief then weigh alike. 0 = linear luminance.
    float log_offset = 0.05f;
    Border border = Border::wrap;
    /// The reference: every band from exact Gaussian blurs at full size (about 6x the CPU at 1024^2). The
    /// default runs the octaves on a Gaussian pyramid (bandpass_pixels); tests and bench_height compare them.
    bool exact = false;
};

/// Options of the shading/albedo separation (defaults: bench_height's choice, docs/beyond.md).
struct IntrinsicOptions {
    /// Regularisation of the guided filter, in rg chromaticity: chromaticity that varies less than this in a
    /// window explains little of the luminance (its changes stay shading).
    float chroma_tolerance = 0.1f;
    /// Gaussian window (pixels) over which luminance is fitted to chromaticity. From sqrt(3) px up (on even
    /// sizes) the fit runs at half size, as a fast guided filter (the coefficients expanded back smoothly);
    /// below, or with BandpassOptions::exact, at full size with exact Gaussians.
    float chroma_sigma = 3.f;
    /// Offset of the log luminance (shading is multiplicative: log separates it from the albedo).
    float log_offset = 0.02f;
};

/// Options of height_from_photo.
struct PhotoHeightOptions {
    PhotoHeightMethod method = PhotoHeightMethod::bandpass;
    GrayToHeightOptions grayscale;  ///< method grayscale
    BandpassOptions bandpass;       ///< methods bandpass and intrinsic
    IntrinsicOptions intrinsic;     ///< method intrinsic
    bool invert = false;            ///< dark = high (bandpass and intrinsic; grayscale has its own)
    /// Edits of the bandpass/intrinsic height as grayscale_to_height's (grayscale has its own in `grayscale`):
    /// a Gaussian blur of `blur` px, then (h - 0.5) (1 + contrast) + 0.5 + brightness, clamped to 0..1.
    float blur = 0.f;
    float brightness = 0.f;
    float contrast = 0.f;
};

/// Height (1 channel, 0..1) as a weighted sum of octave bands of the luminance (BandpassOptions), rescaled
/// so that its 0.1st..99.9th percentiles span 0..1, clamped. Deterministic; O(pixels) in all (the octaves on
/// a Gaussian pyramid, bandpass_pixels). Needs 1..4 channels, finite values.
bool bandpass_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const BandpassOptions& options,
                     bool invert, std::string& error);

/// Height from the shading left once the albedo is removed (intrinsic-image style). Shading changes
/// brightness but keeps chromaticity; albedo changes usually change both. So, in log luminance, a guided
/// filter (guide: rg chromaticity, Gaussian window chroma_sigma, regularisation chroma_tolerance^2) fits the
/// part of each window's luminance that chromaticity explains, and that part is removed; the low-frequency
/// albedo and lighting go with the band-pass's dropped residual. Then the band-pass of what is left. Grey
/// inputs have no chromaticity: only the log and the band-pass act. Needs 1..4 channels, finite values.
bool intrinsic_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const IntrinsicOptions& intrinsic,
                      const BandpassOptions& bands, bool invert, std::string& error);

/// Runs the chosen method (then, for bandpass and intrinsic, the options' blur, brightness and contrast).
bool height_from_photo(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const PhotoHeightOptions& options,
                       std::string& error);

/// The band-pass on raw luminance (or any 1-channel signal) w x h, in place: the weighted band sum, not yet
/// rescaled. The core of bandpass_height, for callers that already hold float vectors. Band 0 is exact at
/// full size; octave j >= 1 is computed on a Gaussian pyramid (nodes/image/pyramid.h) at level j - 1 (while
/// the sizes halve evenly, down to 16 px; below that, exact blurs at the last level), with blurs chosen so
/// that each level's reduce and the expands back add up to the octave's variance 4^j px^2. O(pixels) in all:
/// about 4/3 of the finest octave's work. With options.exact, bandpass_pixels_exact.
void bandpass_pixels(std::vector<float>& px, int w, int h, const BandpassOptions& options);

/// The reference band-pass: the same bands from exact sampled Gaussians (blur_pixels) at full size.
void bandpass_pixels_exact(std::vector<float>& px, int w, int h, const BandpassOptions& options);

}  // namespace matgraph::nodes
