// matgraph — nodes/image/image_edit.h
// The artist's image edits (ImageBufAlgo style): each takes float images, writes `out`, and returns false
// with `error` on bad input. Colour maths is on the values as they are (linear in memory). Where an image has
// alpha (2 or 4 channels, or spec.alpha_channel), colour edits leave the alpha channel untouched.
#pragma once

#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "graph/value.h"

namespace matgraph::nodes {

/// How filters read outside the image: `wrap` for tileable textures (the default of every filter here),
/// `clamp` repeats the edge pixel.
enum class Border { wrap, clamp };
/// The spellings of Border in graph files and on the command line (node declarations take them from here).
inline const std::vector<std::pair<std::string, Border>> kBorderNames = {{"wrap", Border::wrap},
                                                                         {"clamp", Border::clamp}};
/// Parses "wrap" / "clamp".
bool parse_border(const std::string& text, Border& out);

/// What the values of an image are, for filters: `color` filters the channels directly; `rotation` is a
/// hue-encoded rotation map (SPEC section 6) filtered through (cos, sin) of its angle.
enum class FilterMode { color, rotation };
inline const std::vector<std::pair<std::string, FilterMode>> kFilterModeNames = {{"color", FilterMode::color},
                                                                                 {"rotation", FilterMode::rotation}};
/// Parses "color" / "rotation".
bool parse_filter_mode(const std::string& text, FilterMode& out);

/// Index of the alpha channel of an image spec, or -1: spec.alpha_channel when set, else the last channel of a
/// 2- or 4-channel image.
int alpha_channel_of(const OIIO::ImageSpec& spec);

/// out = (in - 0.5) * (1 + contrast) + 0.5 + brightness on every colour channel; no clamping.
/// contrast in [-1, inf): -1 flattens to 0.5, 0 keeps, 1 doubles the slope.
bool brightness_contrast(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, float brightness, float contrast,
                         std::string& error);

/// Photoshop-style levels.
struct LevelsOptions {
    float in_black = 0.f;
    float in_white = 1.f;
    float gamma = 1.f;  ///< > 0; above 1 brightens the mid-tones
    float out_black = 0.f;
    float out_white = 1.f;
};
/// t = clamp((in - in_black) / (in_white - in_black), 0, 1); out = out_black + t^(1/gamma) * (out_white -
/// out_black). Fails when in_white == in_black or gamma <= 0.
bool levels(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const LevelsOptions& options, std::string& error);

/// Evaluates a curves-tool curve at x (clamped to the first/last control point outside their range):
/// monotone cubic (Fritsch–Carlson, no overshoot) or piecewise linear per `curve.interpolation`. Points need
/// not be sorted; duplicates in x keep the last.
float eval_curve(const Curve& curve, float x);
/// Applies `curve` to every colour channel (through a 4096-entry LUT over [0,1], linear between entries).
/// Fails on a curve without points or an unknown interpolation.
bool curves(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const Curve& curve, std::string& error);

/// In-place separable Gaussian blur of interleaved float pixels (w x h x nc), sigma in pixels. Small sigmas
/// (<= 8) use the exact sampled Gaussian (radius 3 sigma); larger ones three box passes of matching variance,
/// O(1) per pixel. With `wrap` the sum of every channel is preserved. sigma <= 0 does nothing.
void blur_pixels(std::vector<float>& px, int w, int h, int nc, float sigma, Border border);

/// Options of blur.
struct BlurOptions {
    float sigma = 1.f;  ///< Gaussian standard deviation in pixels
    Border border = Border::wrap;
    FilterMode mode = FilterMode::color;
};
/// Gaussian blur of all channels (alpha too). Rotation mode: the input is a hue-encoded rotation map; the
/// result is the hue of the blurred (cos, sin) field.
bool blur(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const BlurOptions& options, std::string& error);

/// Unsharp mask: out = in + amount * (in - blur(in, sigma)) on the colour channels.
bool sharpen(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, float sigma, float amount, Border border,
             std::string& error);

/// out = 1 - in on every colour channel.
bool invert(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& error);

/// Options of hsv_noise: amplitudes of uniform noise in [-a, a] added to hue (in turns), saturation, value.
struct HsvNoiseOptions {
    float hue = 0.f;
    float saturation = 0.f;
    float value = 0.f;
    float size = 1.f;      ///< noise cell size in pixels (>= 1); noise is smooth (bilinear) between cells
    uint32_t seed = 0;
};
/// Adds deterministic seeded value noise to the HSV of an RGB(A) image (hue wraps; S and V clamp at 0, S at
/// 1). Same seed, same image: same result. Needs 3 or 4 channels.
bool hsv_noise(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const HsvNoiseOptions& options, std::string& error);

/// Options of resize.
struct ResizeOptions {
    int width = 0;       ///< target width; 0 = from height keeping the aspect, or from `scale`
    int height = 0;      ///< target height; 0 = from width keeping the aspect, or from `scale`
    float scale = 1.f;   ///< used when width and height are both 0
    std::string filter;  ///< an OIIO filter name ("" = OIIO's default: lanczos3 down, blackman-harris up)
    FilterMode mode = FilterMode::color;
};
/// Resizes with OIIO's filtered resize. Rotation mode resizes (cos, sin) of the angle, then re-encodes hue.
bool resize(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const ResizeOptions& options, std::string& error);

/// out = a * (1 - t) + b * t, t = factor * mask (mask: 1 channel, or as many channels as a; absent = 1).
/// a, b (and mask) must have the same size; a and b the same channel count.
bool mix(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b, const OIIO::ImageBuf* mask, float factor,
         OIIO::ImageBuf& out, std::string& error);

/// Porter–Duff "fg over bg" with unassociated alpha. fg needs an alpha channel (2 or 4 channels); bg has the
/// same number of colour channels, with or without alpha. The result has bg's layout plus alpha when bg
/// had one; without bg alpha the background is opaque.
bool over(const OIIO::ImageBuf& fg, const OIIO::ImageBuf& bg, OIIO::ImageBuf& out, std::string& error);

/// A new image of the listed channels: names of the input's channels (case-insensitive: "R", "g", "A"),
/// indices ("0", "2"), or the constants "=0.5"-style ("=" then a number), separated by commas.
/// E.g. "b,g,r" swaps, "a" extracts alpha, "r,g,b,=1" adds opaque alpha.
bool channel_pick(const OIIO::ImageBuf& in, const std::string& channels, OIIO::ImageBuf& out,
                  std::string& error);

/// Rec.709 luminance 0.2126 R + 0.7152 G + 0.0722 B (linear). 1- or 2-channel (grey, grey+alpha) input gives
/// its first channel. Output: 1 channel.
bool luminance(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& error);

}  // namespace matgraph::nodes
