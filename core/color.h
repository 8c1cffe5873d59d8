// matgraph — core/color.h
// The colour primitives every library shares: the sRGB transfer curve (IEC 61966-2-1) and Rec.709
// luminance. One copy for the whole project; render/, nodes/ and the tools call these.
#pragma once

#include <cstddef>

namespace matgraph {

/// sRGB-encoded value -> linear, by the exact piecewise curve (linear toe below 0.04045, power 2.4 above).
/// Inputs outside [0, 1] are clamped first, so the result is in [0, 1] and never NaN for a finite input
/// (a NaN input gives 0). Computed in double and rounded once, so encode(decode(e)) returns e to well under
/// one 16-bit code.
float srgb_decode(float encoded);

/// Linear value -> sRGB-encoded, the inverse of srgb_decode (clamped to [0, 1] the same way).
float srgb_encode(float linear);

/// srgb_decode on `count` values in place (a colour map's pixels, every channel alike).
void srgb_decode(float* values, std::size_t count);

/// srgb_encode on `count` values in place.
void srgb_encode(float* values, std::size_t count);

/// Rec.709 / sRGB luminance of a linear colour: 0.2126 R + 0.7152 G + 0.0722 B.
inline float luminance(float r, float g, float b) { return 0.2126f * r + 0.7152f * g + 0.0722f * b; }

/// Luminance of a pixel of `channels` values: the Rec.709 weights on the first three when it has at
/// least three, else its first channel (grey, grey + alpha) taken as the luminance itself.
inline float luminance(const float* pixel, int channels) {
    return channels >= 3 ? luminance(pixel[0], pixel[1], pixel[2]) : pixel[0];
}

/// Luminance of the colour's non-negative part (each channel clamped at 0 first). For weights that must not
/// go negative, e.g. the importance of a specular lobe or a BRDF component when a map holds small negative
/// values from filtering: a negative channel then adds nothing instead of cancelling a positive one.
inline float luminance_nonnegative(float r, float g, float b) {
    return luminance(r > 0.f ? r : 0.f, g > 0.f ? g : 0.f, b > 0.f ? b : 0.f);
}

}  // namespace matgraph
