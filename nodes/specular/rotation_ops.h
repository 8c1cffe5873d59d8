// matgraph — nodes/specular/rotation_ops.h
// Filtering-safe forms of a hue-encoded rotation map (SPEC section 6). Hue 0.99 and 0.01 are neighbours, so
// resizing or blurring goes through (cos, sin) of the angle, never through hue or the angle itself.
#pragma once

#include <string>
#include <utility>
#include <vector>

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

/// Resizes a hue-encoded rotation map to w x h through (cos, sin) (OIIO's default resize filter), so that
/// hue 0.99 next to 0.01 averages to hue 0, not 0.5. Returns hue RGB. False with a message on bad input.
bool rotation_resize(const OIIO::ImageBuf& hue_rgb, int w, int h, OIIO::ImageBuf& out, std::string& error);

/// Which angle field rotation_angle_field draws. Angles are measured in texture space from +u towards +v
/// (counter-clockwise on screen, v up), the same sense as the half vector's azimuth phi_H of SPEC 4.
enum class RotationField {
    constant,   ///< `angle_deg` everywhere
    radial,     ///< pointing away from the centre: atan2(v - cv, u - cu)
    circular,   ///< tangent to circles around the centre, counter-clockwise: radial + 90 degrees
    direction,  ///< the angle of a 2- or 3-channel direction image's (x, y): atan2(y, x)
};
/// The spellings of RotationField in graph files (node declarations take them from here).
inline const std::vector<std::pair<std::string, RotationField>> kRotationFieldNames = {
    {"constant", RotationField::constant},
    {"radial", RotationField::radial},
    {"circular", RotationField::circular},
    {"direction_image", RotationField::direction}};

/// Parameters of rotation_angle_field.
struct RotationFieldOptions {
    RotationField field = RotationField::constant;
    float angle_deg = 0.f;                   ///< constant field's angle
    float centre_u = 0.5f, centre_v = 0.5f;  ///< radial/circular centre in texture coordinates (v up)
    int width = 256, height = 256;           ///< output size (direction field: the direction image's size)
    float offset_deg = 0.f;                  ///< added to every angle
    bool invert = false;             ///< negate the final angle (offset included): the paper's Fig. 12
    bool direction_encoded = false;  ///< direction image holds v*0.5+0.5 (a normal map file), not [-1,1]
    bool direction_directx = false;  ///< direction image's y points down the image (DirectX normals)
};

/// Draws an angle field: a 1-channel float image of angles in radians, wrapped to [0, 2pi). The pixel centre
/// convention is SPEC 1 (u = (i+0.5)/W, v = 1 - (j+0.5)/H). A zero-length direction (and the exact centre of
/// a radial/circular field) gives angle 0 before offset/invert. `direction` is required for the direction
/// field and ignored otherwise. False with a message on bad options or a NaN/Inf direction.
bool rotation_angle_field(const RotationFieldOptions& options, const OIIO::ImageBuf* direction,
                          OIIO::ImageBuf& angle, std::string& error);

}  // namespace matgraph::nodes
