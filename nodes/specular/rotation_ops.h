// matgraph — nodes/specular/rotation_ops.h
// Filtering-safe forms of a hue-encoded rotation map (SPEC section 6). Hue 0.99 and 0.01 are neighbours, so
// resizing or blurring goes through (cos, sin) of the angle, never through hue or the angle itself.
#pragma once

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// Hue-encoded RGB rotation image -> 2-channel float image (cos dphi, sin dphi). Achromatic pixels
/// (saturation below render::kRotationMinSaturation) give (1, 0), i.e. no rotation.
OIIO::ImageBuf rotation_hue_to_cossin(const OIIO::ImageBuf& hue_rgb);
/// 2-channel (cos, sin) image (any length) -> fully saturated hue RGB. A (near) zero vector gives angle 0.
OIIO::ImageBuf rotation_cossin_to_hue(const OIIO::ImageBuf& cossin);
/// Hue-encoded RGB -> 1-channel angle image in radians [0, 2pi).
OIIO::ImageBuf rotation_hue_to_angle(const OIIO::ImageBuf& hue_rgb);
/// 1-channel angle image (radians) -> hue RGB.
OIIO::ImageBuf rotation_angle_to_hue(const OIIO::ImageBuf& angle);

}  // namespace matgraph::nodes
