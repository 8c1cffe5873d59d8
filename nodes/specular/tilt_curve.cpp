#include "nodes/specular/tilt_curve.h"

#include <algorithm>
#include <cmath>

#include "core/curve.h"
#include "render/tilt.h"

namespace matgraph::nodes {

Curve tilt_preset_curve(TiltPreset preset, float strength) {
    const float s = std::isfinite(strength) ? std::clamp(strength, 0.f, 1.f) : 0.f;
    const float sign = preset == TiltPreset::shrink ? 1.f : preset == TiltPreset::grow ? -1.f : 0.f;
    Curve c;
    c.points.clear();
    for (int i = 0; i <= 4; ++i) {
        const float x = i / 4.f;
        c.points.push_back({x, x + sign * s * x * (1.f - x)});
    }
    c.interpolation = "monotone";
    return c;
}

std::string check_curve(const Curve& c) {
    if (c.points.size() < 2) return "a curve needs at least 2 points";
    if (c.interpolation != "monotone" && c.interpolation != "linear")
        return "interpolation must be 'monotone' or 'linear', got '" + c.interpolation + "'";
    for (size_t i = 0; i < c.points.size(); ++i) {
        const auto& q = c.points[i];
        if (!std::isfinite(q.x) || !std::isfinite(q.y) || q.x < 0.f || q.x > 1.f || q.y < 0.f || q.y > 1.f)
            return "point " + std::to_string(i) + " is outside [0,1]^2";
        if (i > 0 && !(q.x > c.points[i - 1].x)) return "point x values must be strictly increasing";
    }
    return "";
}

float curve_eval(const Curve& c, float x) {
    const render::TiltCurve t = to_tilt_curve(c);
    return std::clamp(MonotoneCurve(t.points, t.linear)(x), 0.f, 1.f);
}

std::vector<float> curve_lut(const Curve& c, int n) {
    n = std::max(n, 2);
    // One evaluator for the whole project (core/curve.h), the one the shading side's tilt LUT uses.
    const render::TiltCurve t = to_tilt_curve(c);
    const MonotoneCurve f(t.points, t.linear);
    std::vector<float> lut(n);
    for (int i = 0; i < n; ++i) lut[i] = std::clamp(f(float(i) / float(n - 1)), 0.f, 1.f);
    return lut;
}

render::TiltCurve to_tilt_curve(const Curve& c) {
    render::TiltCurve t;
    t.points.clear();
    for (const auto& q : c.points) t.points.emplace_back(q.x, q.y);
    t.linear = c.interpolation == "linear";
    return t;
}

}  // namespace matgraph::nodes
