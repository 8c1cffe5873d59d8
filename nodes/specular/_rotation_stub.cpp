// Temporary: render/rotation.cpp (helper h-render) provides these; this file goes once that is merged.
#include <algorithm>
#include <cmath>

#include "render/rotation.h"

namespace matgraph::render {

float rgb_to_rotation(float r, float g, float b) {
    const float mx = std::max({r, g, b}), mn = std::min({r, g, b});
    const float delta = mx - mn;
    if (!(mx > 0.f) || delta / mx < kRotationMinSaturation) return 0.f;
    float h;
    if (mx == r) h = (g - b) / delta;
    else if (mx == g) h = 2.f + (b - r) / delta;
    else h = 4.f + (r - g) / delta;
    h /= 6.f;
    if (h < 0.f) h += 1.f;
    float a = 6.28318530718f * h;
    if (a >= 6.28318530718f) a = 0.f;
    return a;
}

std::array<float, 3> rotation_to_rgb(float angle) {
    float h = angle / 6.28318530718f;
    h -= std::floor(h);
    const float h6 = h * 6.f;
    const float f = h6 - std::floor(h6);
    switch (int(h6) % 6) {
        case 0: return {1.f, f, 0.f};
        case 1: return {1.f - f, 1.f, 0.f};
        case 2: return {0.f, 1.f, f};
        case 3: return {0.f, 1.f - f, 1.f};
        case 4: return {f, 0.f, 1.f};
        default: return {1.f, 0.f, 1.f - f};
    }
}

}  // namespace matgraph::render
