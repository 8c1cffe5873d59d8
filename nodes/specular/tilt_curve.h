// matgraph — nodes/specular/tilt_curve.h
// The tilt curve T (SPEC section 6): x = theta_H/(pi/2) in [0,1] -> [0,1]. Above the identity the highlight
// shrinks, below it grows (the paper's Figure 5).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "graph/value.h"
#include "render/material.h"

namespace matgraph::nodes {

/// Ready-made tilt curves.
enum class TiltPreset {
    identity,  ///< T(x) = x
    shrink,    ///< T(x) = x + strength * x (1 - x): above the identity, the highlight shrinks
    grow,      ///< T(x) = x - strength * x (1 - x): below the identity, the highlight grows
};
/// The spellings of TiltPreset in graph files (node declarations take them from here).
inline const std::vector<std::pair<std::string, TiltPreset>> kTiltPresetNames = {
    {"identity", TiltPreset::identity}, {"shrink", TiltPreset::shrink}, {"grow", TiltPreset::grow}};

/// The preset as a monotone curve through 5 control points (x = 0, 0.25, 0.5, 0.75, 1). strength in [0,1]
/// (clamped) keeps the curve monotone and inside [0,1].
Curve tilt_preset_curve(TiltPreset preset, float strength);

/// Checks a curve: at least 2 points, x strictly increasing, every x and y finite and in [0,1], interpolation
/// "monotone" or "linear". Returns "" when valid, else the problem.
std::string check_curve(const Curve& curve);

/// Evaluates a valid curve at x (clamped to the first/last point's x, constant beyond): monotone cubic
/// (Fritsch–Carlson) or piecewise linear per curve.interpolation, through core/curve.h's MonotoneCurve, so the node
/// and the shading side's tilt LUT agree exactly.
float curve_eval(const Curve& curve, float x);

/// The curve sampled at n >= 2 evenly spaced x = i/(n-1), for plots and LUTs.
std::vector<float> curve_lut(const Curve& curve, int n = 256);

/// The same curve as the render library's TiltCurve.
render::TiltCurve to_tilt_curve(const Curve& curve);

}  // namespace matgraph::nodes
