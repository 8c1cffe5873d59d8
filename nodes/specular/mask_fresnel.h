// matgraph — nodes/specular/mask_fresnel.h
// Mask and Fresnel initialisation (SPEC section 7, step 5): the specular mask C_mask and the Fresnel
// reflectance r0 start as the luminance of the diffuse map, each with its own brightness/contrast.
#pragma once

#include <string>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// Brightness/contrast applied to a luminance Y in [0,1]:
///   y = clamp((Y - 0.5) * contrast + 0.5 + brightness, 0, 1), then y = 1 - y when `invert`.
/// contrast 1, brightness 0 is the identity; contrast 0 gives the constant 0.5 + brightness.
struct Levels {
    float brightness = 0.f;  ///< added after contrast, -1..1
    float contrast = 1.f;    ///< slope around 0.5, >= 0
    bool invert = false;     ///< 1 - y, after clamping
};

/// Applies `l` to one value (the formula above).
float apply_levels(float luminance, const Levels& l);

/// The 1st and 99th percentiles of the luminance of `img` (from at most ~256k evenly strided pixels, so it is
/// cheap and deterministic). Used to stretch a photo's luminance to 0..1 before the levels: real photos are
/// often far darker than 0.5 in linear light, where fixed brightness/contrast settings clamp to 0.
void luminance_percentiles(const OIIO::ImageBuf& img, float& low, float& high);

/// Computes both maps in one pass over `diffuse` (linear RGB, or 1 channel = luminance): mask and fresnel are
/// 1-channel float images of the same size, values in [0,1]. With `normalize`, the luminance is first mapped
/// from its [1st, 99th] percentile range to [0,1]. Returns false with a message on an empty image, bad levels
/// (non-finite, contrast < 0) or a NaN/Inf pixel (an error, not repaired).
bool mask_fresnel_init(const OIIO::ImageBuf& diffuse, const Levels& mask_levels, const Levels& fresnel_levels,
                       OIIO::ImageBuf& mask, OIIO::ImageBuf& fresnel, std::string& error, bool normalize = false);

}  // namespace matgraph::nodes
