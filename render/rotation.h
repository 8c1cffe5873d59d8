// matgraph — render/rotation.h
// The rotation map's file encoding (SPEC section 6): delta_phi = 2*pi*hue; achromatic pixels mean 0.
#pragma once

#include <array>

namespace matgraph::render {

/// Saturation below which a pixel counts as achromatic (rotation 0).
inline constexpr float kRotationMinSaturation = 0.05f;

/// RGB (any range; only hue and saturation matter) -> angle in radians, in [0, 2*pi).
float rgb_to_rotation(float r, float g, float b);
/// Angle in radians (any value, wrapped) -> fully saturated, full-value RGB whose hue encodes it.
std::array<float, 3> rotation_to_rgb(float angle);

}  // namespace matgraph::render
