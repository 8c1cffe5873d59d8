// matgraph — render/tilt.h
// The tilt curve (SPEC section 6) as a LUT of the half vector's inclination, with its inverse for sampling.
#pragma once

#include <vector>

#include "render/material.h"

namespace matgraph::render {

/// T(theta) for theta in [0, pi/2], through a LUT of `size` entries (at least 256), and its inverse.
class TiltLut {
public:
    explicit TiltLut(const TiltCurve& curve, int size = 1024);
    /// Tilted inclination T(theta), radians.
    float apply(float theta) const;
    /// theta with T(theta) = theta_t (for a monotone curve; else the first match). Radians. Returns -1 when
    /// theta_t is outside the curve's range (no theta reaches it).
    float invert(float theta_t) const;
    /// dT/dtheta at theta (for the sampling Jacobian).
    float derivative(float theta) const;
    bool identity() const { return identity_; }

private:
    std::vector<float> lut_;  // T over [0, pi/2], uniform in theta
    bool identity_ = false;
    bool monotone_ = true;  // non-decreasing LUT: invert by binary search
};

}  // namespace matgraph::render
