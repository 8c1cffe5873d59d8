// matgraph — nodes/height/height_ops.h
// Height maps and the normals derived from them: grayscale-to-height (SPEC section 7 step 2), the 3x3 Sobel
// normal (SPEC section 3), normal-map file encoding, and the normal-map Y-convention detector.
#pragma once

#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "nodes/image/image_edit.h"

namespace matgraph::nodes {

/// Normal-map Y convention: OpenGL (+Y = +v, green up the image; the in-memory frame) or DirectX (green
/// down).
enum class NormalConvention { opengl, directx };
inline const std::vector<std::pair<std::string, NormalConvention>> kNormalConventionNames = {
    {"opengl", NormalConvention::opengl}, {"directx", NormalConvention::directx}};
/// Parses "opengl" / "directx".
bool parse_normal_convention(const std::string& text, NormalConvention& out);

/// Float pixels of an image without a copy when its buffer already is contiguous local float memory (else
/// `storage` holds a copy and `data` points to it).
struct FloatView {
    const float* data = nullptr;
    std::vector<float> storage;
};
/// Fills `v` with the pixels of `img` (interleaved, width x height x nchannels); false with `error`
/// ("<what>: ...") when the image is empty or unreadable.
bool view_pixels(const OIIO::ImageBuf& img, FloatView& v, std::string& error, const char* what);

/// Rescales values in place so that their `low_q` and `high_q` quantiles (e.g. 0.001, 0.999) map to 0 and 1
/// (not clamped): min/max would let one highlight flatten everything. A constant input becomes 0.5.
void normalize_percentiles(std::vector<float>& px, double low_q, double high_q);

/// Options of grayscale_to_height.
struct GrayToHeightOptions {
    float brightness = 0.f;       ///< added after the contrast (see brightness_contrast)
    float contrast = 0.f;         ///< slope around 0.5 is 1 + contrast
    float blur_sigma = 0.f;       ///< optional Gaussian blur in pixels (0 = none)
    bool highpass = false;        ///< remove uneven lighting: subtract a wide blur, then renormalise
    float highpass_sigma = 32.f;  ///< sigma in pixels of the subtracted blur
    bool invert = false;          ///< dark = high
    Border border = Border::wrap;
};
/// Height (1 channel, 0..1) from an image's Rec.709 luminance. Order: luminance; high-pass (h - blur(h,
/// highpass_sigma), renormalised so that its 0.1st..99.9th percentiles map to 0..1 — min/max would let one
/// highlight flatten everything); blur; brightness/contrast; clamp to [0,1]; invert. The high-pass runs first
/// so that brightness/contrast still act on its 0..1 result. Needs 1..4 channels, finite values.
bool grayscale_to_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const GrayToHeightOptions& options,
                         std::string& error);

/// How sobel_normal turns the gradient into a normal.
enum class SobelMethod {
    standard,  ///< n = normalize(-depth dh/du, -depth dh/dv, 1): unit length, n.z > 0 always
    paper,     ///< the paper's (dx, dy, 1 - sqrt(dx^2 + dy^2)), dx = -depth dh/du, dy = -depth dh/dv:
               ///< not unit length, n.z <= 0 where the slope reaches 1 (for comparison only)
};
inline const std::vector<std::pair<std::string, SobelMethod>> kSobelMethodNames = {
    {"default", SobelMethod::standard}, {"paper", SobelMethod::paper}};
/// Parses "default" / "standard" / "paper".
bool parse_sobel_method(const std::string& text, SobelMethod& out);

/// Options of sobel_normal.
struct SobelOptions {
    float depth = 0.02f;  ///< height range (h from 0 to 1) in units of the texture's width
    Border border = Border::wrap;
    NormalConvention convention = NormalConvention::opengl;  ///< directx negates n.y
    SobelMethod method = SobelMethod::standard;
};
/// Normal map from a 1-channel height map by the 3x3 Sobel filter (SPEC section 3, exactly):
/// dh/du = W * sobel_x / 8, dh/dv = H * sobel_y / 8 with v up (row 0 on top), n = normalize(-depth dh/du,
/// -depth dh/dv, 1). Borders: wrap, or clamp with one-sided differences across the border (the smoothing
/// direction repeats the edge row/column), which is exact for planes. Output: 3 float channels in [-1, 1]
/// (unit vectors for the standard method). Fails (naming the input) on a missing/empty image, a channel
/// count other than 1, or NaN/Inf heights.
bool sobel_normal(const OIIO::ImageBuf& height, OIIO::ImageBuf& normal, const SobelOptions& options,
                  std::string& error);

/// Same as sobel_normal on raw row-major heights (w x h), writing 3 floats per pixel into `out` (resized).
/// The fast core, for benchmarks and for callers that already hold float vectors.
void sobel_normal_pixels(const float* height, int w, int h, const SobelOptions& options, std::vector<float>& out);

/// File encoding of a normal map: n * 0.5 + 0.5, clamped to [0, 1]. Needs 3 channels. The Y convention is
/// chosen when the normals are made (sobel_normal's `convention`); this only changes the range.
bool normal_encode(const OIIO::ImageBuf& normal, OIIO::ImageBuf& encoded, std::string& error);
/// Decodes a normal-map file's pixels (3+ channels, 0..1, loaded as data) to unit vectors in the in-memory
/// OpenGL frame: v * 2 - 1, n.y negated for a DirectX file, renormalised ((0, 0, 1) where the vector is 0).
bool normal_decode(const OIIO::ImageBuf& encoded, OIIO::ImageBuf& normal, NormalConvention convention,
                   std::string& error);

/// Height gradients implied by unit normals in the OpenGL frame: (dh/du, dh/dv) = -(n.x, n.y) / (depth n.z),
/// per texture width, n.z clamped to >= 1e-3. Output: 2 channels. The inverse of sobel_normal's formula, for
/// normal integration (Frankot–Chellappa) and checks.
bool normal_to_height_gradients(const OIIO::ImageBuf& normal, float depth, OIIO::ImageBuf& gradients,
                                std::string& error);

/// Pearson correlation of two equally long sequences (0 when either is constant or they are empty).
double pearson_correlation(const std::vector<float>& a, const std::vector<float>& b);

/// What normal_convention_detect found.
struct ConventionGuess {
    NormalConvention convention = NormalConvention::opengl;
    double correlation_y = 0.0;  ///< corr(file n.y, -dh/dv): > 0 for OpenGL, < 0 for DirectX
    double correlation_x = 0.0;  ///< corr(file n.x, -dh/du): > 0 when the map belongs to the height at all
    bool confident = false;      ///< |correlation_y| >= 0.2 and correlation_x >= 0.2
};
/// Tells whether a normal map (3+ channels, encoded 0..1 or decoded -1..1: correlation ignores the range)
/// uses the OpenGL or DirectX Y convention, from the sign of the correlation of its Y channel with the
/// height map's v-derivative (Sobel, wrap borders). The maps must have the same size.
bool normal_convention_detect(const OIIO::ImageBuf& normal, const OIIO::ImageBuf& height, ConventionGuess& out,
                              std::string& error);

}  // namespace matgraph::nodes
