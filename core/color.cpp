// matgraph — core/color.cpp: the sRGB transfer curve.
#include "core/color.h"

#include <algorithm>
#include <cmath>

namespace matgraph {

namespace {
// NaN fails every comparison, so it lands on 0 rather than travelling on.
inline double clamp01(float v) { return v > 0.f ? std::min(double(v), 1.0) : 0.0; }
}  // namespace

float srgb_decode(float encoded) {
    const double x = clamp01(encoded);
    return float(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
}

float srgb_encode(float linear) {
    const double x = clamp01(linear);
    return float(x <= 0.0031308 ? x * 12.92 : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055);
}

void srgb_decode(float* values, std::size_t count) {
    for (std::size_t i = 0; i < count; ++i) values[i] = srgb_decode(values[i]);
}

void srgb_encode(float* values, std::size_t count) {
    for (std::size_t i = 0; i < count; ++i) values[i] = srgb_encode(values[i]);
}

}  // namespace matgraph
