#include "nodes/specular/tilt_curve.h"

#include <algorithm>
#include <cmath>

namespace matgraph::nodes {

namespace {
// Fritsch–Carlson tangents. render::eval_curve (render/tilt.cpp) implements the same maths for the shading
// side; this private copy keeps the node library usable before the two are unified.
std::vector<float> monotone_tangents(const std::vector<CurvePoint>& p) {
    const size_t n = p.size();
    std::vector<float> d(n - 1), m(n);
    for (size_t k = 0; k + 1 < n; ++k) d[k] = (p[k + 1].y - p[k].y) / (p[k + 1].x - p[k].x);
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for (size_t k = 1; k + 1 < n; ++k) m[k] = (d[k - 1] * d[k] > 0.f) ? 0.5f * (d[k - 1] + d[k]) : 0.f;
    for (size_t k = 0; k + 1 < n; ++k) {
        if (d[k] == 0.f) {
            m[k] = m[k + 1] = 0.f;
            continue;
        }
        const float a = m[k] / d[k], b = m[k + 1] / d[k];
        const float s = a * a + b * b;
        if (s > 9.f) {
            const float tau = 3.f / std::sqrt(s);
            m[k] = tau * a * d[k];
            m[k + 1] = tau * b * d[k];
        }
    }
    return m;
}

float eval_with(const Curve& c, const std::vector<float>& m, float x) {
    const auto& p = c.points;
    if (x <= p.front().x) return p.front().y;
    if (x >= p.back().x) return p.back().y;
    size_t k = 0;
    while (k + 2 < p.size() && x > p[k + 1].x) ++k;
    const float h = p[k + 1].x - p[k].x;
    const float t = (x - p[k].x) / h;
    if (c.interpolation == "linear") return p[k].y + t * (p[k + 1].y - p[k].y);
    const float t2 = t * t, t3 = t2 * t;
    const float y = (2 * t3 - 3 * t2 + 1) * p[k].y + (t3 - 2 * t2 + t) * h * m[k] + (-2 * t3 + 3 * t2) * p[k + 1].y +
                    (t3 - t2) * h * m[k + 1];
    return std::clamp(y, 0.f, 1.f);
}
}  // namespace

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

float curve_eval(const Curve& c, float x) { return eval_with(c, monotone_tangents(c.points), x); }

std::vector<float> curve_lut(const Curve& c, int n) {
    n = std::max(n, 2);
    const std::vector<float> m = monotone_tangents(c.points);
    std::vector<float> lut(n);
    for (int i = 0; i < n; ++i) lut[i] = eval_with(c, m, float(i) / float(n - 1));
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
