// matgraph — render/rotation.cpp: hue <-> rotation angle (SPEC section 6).
#include "render/rotation.h"

#include <algorithm>
#include <cmath>

namespace matgraph::render {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
}

float rgb_to_rotation(float r, float g, float b) {
    // Non-finite input carries no hue; treat it as achromatic rather than letting NaN into an angle.
    if (!std::isfinite(r) || !std::isfinite(g) || !std::isfinite(b)) return 0.0f;
    const double mx = std::max({double(r), double(g), double(b)});
    const double mn = std::min({double(r), double(g), double(b)});
    const double delta = mx - mn;
    if (mx <= 0.0 || delta <= 0.0 || delta / mx < double(kRotationMinSaturation)) return 0.0f;
    double hue6;  // hue in sextants, [0, 6)
    if (mx == r)
        hue6 = (g - b) / delta;  // may be negative: wrapped below
    else if (mx == g)
        hue6 = 2.0 + (b - r) / delta;
    else
        hue6 = 4.0 + (r - g) / delta;
    if (hue6 < 0.0) hue6 += 6.0;
    double angle = hue6 / 6.0 * kTwoPi;
    const float out = float(angle);
    // Rounding can land exactly on 2*pi, which is the same rotation as 0 and outside the documented range.
    return (out >= float(kTwoPi) || out < 0.0f) ? 0.0f : out;
}

std::array<float, 3> rotation_to_rgb(float angle) {
    if (!std::isfinite(angle)) return {1.0f, 0.0f, 0.0f};
    double a = std::fmod(double(angle), kTwoPi);
    if (a < 0.0) a += kTwoPi;
    double hue6 = a / kTwoPi * 6.0;
    if (hue6 >= 6.0) hue6 = 0.0;
    const int sector = std::min(int(hue6), 5);
    const double f = hue6 - sector;  // position within the sextant
    const float up = float(f), down = float(1.0 - f);
    switch (sector) {
        case 0: return {1.0f, up, 0.0f};
        case 1: return {down, 1.0f, 0.0f};
        case 2: return {0.0f, 1.0f, up};
        case 3: return {0.0f, down, 1.0f};
        case 4: return {up, 0.0f, 1.0f};
        default: return {1.0f, 0.0f, down};
    }
}

}  // namespace matgraph::render
