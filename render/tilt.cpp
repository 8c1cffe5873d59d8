// matgraph — render/tilt.cpp: curve evaluation (Fritsch–Carlson / linear) and the tilt LUT.
#include "render/tilt.h"

#include <algorithm>
#include <cmath>

namespace matgraph::render {

namespace {
constexpr float kHalfPi = 1.57079632679489661923f;

// Control points sorted by x with duplicate x removed (the later point wins, like a curves tool that
// replaces a point dragged onto another).
std::vector<std::pair<double, double>> clean_points(const std::vector<std::pair<float, float>>& points) {
    std::vector<std::pair<double, double>> p;
    p.reserve(points.size());
    for (const auto& [x, y] : points)
        if (std::isfinite(x) && std::isfinite(y)) p.emplace_back(x, y);
    std::stable_sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::pair<double, double>> out;
    for (const auto& q : p) {
        if (!out.empty() && q.first - out.back().first <= 1e-9)
            out.back() = q;
        else
            out.push_back(q);
    }
    return out;
}
}  // namespace

float eval_curve(const std::vector<std::pair<float, float>>& points, bool linear, float xf) {
    const auto p = clean_points(points);
    if (p.empty()) return xf;  // no points: identity
    const double x = std::isfinite(xf) ? double(xf) : 0.0;
    if (p.size() == 1) return float(p[0].second);
    // Flat beyond the end points, like an image editor's curves tool.
    if (x <= p.front().first) return float(p.front().second);
    if (x >= p.back().first) return float(p.back().second);
    const size_t n = p.size();
    size_t k = 0;
    while (k + 2 < n && x >= p[k + 1].first) ++k;
    const double x0 = p[k].first, x1 = p[k + 1].first, y0 = p[k].second, y1 = p[k + 1].second;
    const double h = x1 - x0, t = (x - x0) / h;
    if (linear || n == 2) return float(y0 + (y1 - y0) * t);

    // Fritsch–Carlson monotone tangents: secants, averaged at interior points, zeroed at extrema, then
    // limited so that the Hermite segment stays monotone.
    std::vector<double> d(n - 1), m(n);
    for (size_t i = 0; i + 1 < n; ++i) d[i] = (p[i + 1].second - p[i].second) / (p[i + 1].first - p[i].first);
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for (size_t i = 1; i + 1 < n; ++i) m[i] = (d[i - 1] * d[i] <= 0.0) ? 0.0 : 0.5 * (d[i - 1] + d[i]);
    for (size_t i = 0; i + 1 < n; ++i) {
        if (d[i] == 0.0) {
            m[i] = m[i + 1] = 0.0;
            continue;
        }
        const double al = m[i] / d[i], be = m[i + 1] / d[i];
        if (al < 0.0) m[i] = 0.0;
        if (be < 0.0) m[i + 1] = 0.0;
        const double s = al * al + be * be;
        if (s > 9.0) {
            const double tau = 3.0 / std::sqrt(s);
            m[i] = tau * al * d[i];
            m[i + 1] = tau * be * d[i];
        }
    }
    const double t2 = t * t, t3 = t2 * t;
    const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
    return float(h00 * y0 + h10 * h * m[k] + h01 * y1 + h11 * h * m[k + 1]);
}

bool TiltCurve::is_identity() const {
    if (points.empty()) return true;
    if (points.size() < 2) return false;
    for (const auto& [x, y] : points)
        if (!(std::fabs(x - y) <= 1e-6f)) return false;
    // Collinear points on y = x: both interpolants reproduce the identity only if [0, 1] is covered.
    float lo = 1.f, hi = 0.f;
    for (const auto& pt : points) lo = std::min(lo, pt.first), hi = std::max(hi, pt.first);
    return lo <= 1e-6f && hi >= 1.f - 1e-6f;
}

TiltLut::TiltLut(const TiltCurve& curve, int size) {
    size = std::max(size, 256);
    lut_.resize(size_t(size));
    identity_ = curve.is_identity();
    bool all_identity = true;
    for (int i = 0; i < size; ++i) {
        const float x = float(i) / float(size - 1);
        const float y = identity_ ? x : std::clamp(eval_curve(curve.points, curve.linear, x), 0.0f, 1.0f);
        lut_[size_t(i)] = y * kHalfPi;
        if (std::fabs(y - x) > 1e-6f) all_identity = false;
    }
    identity_ = identity_ || all_identity;
    monotone_ = std::is_sorted(lut_.begin(), lut_.end());
}

float TiltLut::apply(float theta) const {
    if (!(theta > 0.0f)) theta = 0.0f;
    if (theta > kHalfPi) theta = kHalfPi;
    if (identity_) return theta;
    const float x = theta / kHalfPi * float(lut_.size() - 1);
    const size_t i = std::min(size_t(x), lut_.size() - 2);
    const float f = x - float(i);
    return lut_[i] + (lut_[i + 1] - lut_[i]) * f;
}

float TiltLut::derivative(float theta) const {
    if (identity_) return 1.0f;
    if (!(theta > 0.0f)) theta = 0.0f;
    if (theta > kHalfPi) theta = kHalfPi;
    const float step = kHalfPi / float(lut_.size() - 1);
    const size_t i = std::min(size_t(theta / step), lut_.size() - 2);
    return (lut_[i + 1] - lut_[i]) / step;
}

float TiltLut::invert(float theta_t) const {
    if (!(theta_t > 0.0f)) theta_t = 0.0f;
    if (theta_t > kHalfPi) theta_t = kHalfPi;
    if (identity_) return theta_t;
    const size_t n = lut_.size();
    const float step = kHalfPi / float(n - 1);
    size_t i = n;  // segment [i, i+1] containing theta_t
    if (monotone_) {
        if (theta_t < lut_.front()) return -1.0f;
        if (theta_t > lut_.back()) return -1.0f;
        // First entry strictly above theta_t; the segment before it contains theta_t.
        const size_t hi = size_t(std::upper_bound(lut_.begin(), lut_.end(), theta_t) - lut_.begin());
        i = (hi == 0) ? 0 : std::min(hi - 1, n - 2);
    } else {
        for (size_t k = 0; k + 1 < n; ++k) {
            const float lo = std::min(lut_[k], lut_[k + 1]), up = std::max(lut_[k], lut_[k + 1]);
            if (theta_t >= lo && theta_t <= up) {
                i = k;
                break;
            }
        }
        if (i == n) return -1.0f;
    }
    const float d = lut_[i + 1] - lut_[i];
    const float f = (d != 0.0f) ? std::clamp((theta_t - lut_[i]) / d, 0.0f, 1.0f) : 0.0f;
    return (float(i) + f) * step;
}

}  // namespace matgraph::render
