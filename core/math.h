// matgraph — core/math.h
// Mathematical constants, one copy for the whole project.
#pragma once

#include <numbers>

namespace matgraph {

inline constexpr float kPi = std::numbers::pi_v<float>;
inline constexpr float kInvPi = std::numbers::inv_pi_v<float>;
inline constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;
inline constexpr double kPiD = std::numbers::pi;

}  // namespace matgraph
