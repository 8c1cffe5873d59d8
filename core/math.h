// matgraph — core/math.h
// Mathematical constants, one copy for the whole project.
#pragma once

#include <numbers>

namespace matgraph {

inline constexpr float kPi = std::numbers::pi_v<float>;
inline constexpr float kInvPi = std::numbers::inv_pi_v<float>;
inline constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;
inline constexpr float kHalfPi = 0.5f * std::numbers::pi_v<float>;
inline constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;
inline constexpr double kPiD = std::numbers::pi;

}  // namespace matgraph
