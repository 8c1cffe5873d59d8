// matgraph — core/curve.cpp: the monotone cubic curve (Fritsch & Carlson 1980).
#include "core/curve.h"

#include <algorithm>
#include <cmath>

namespace matgraph {

std::vector<double> fritsch_carlson_tangents(const std::vector<double>& xs, const std::vector<double>& ys) {
    const size_t n = xs.size();
    std::vector<double> d(n - 1), m(n);
    for (size_t i = 0; i + 1 < n; ++i) d[i] = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for (size_t i = 1; i + 1 < n; ++i) m[i] = (d[i - 1] * d[i] <= 0.0) ? 0.0 : 0.5 * (d[i - 1] + d[i]);
    for (size_t i = 0; i + 1 < n; ++i) {
        if (d[i] == 0.0) {
            m[i] = m[i + 1] = 0.0;
            continue;
        }
        double a = m[i] / d[i], b = m[i + 1] / d[i];
        // A tangent against the secant would make the segment turn back: flatten it.
        if (a < 0.0) m[i] = a = 0.0;
        if (b < 0.0) m[i + 1] = b = 0.0;
        const double s = a * a + b * b;
        if (s > 9.0) {
            const double tau = 3.0 / std::sqrt(s);
            m[i] = tau * a * d[i];
            m[i + 1] = tau * b * d[i];
        }
    }
    return m;
}

MonotoneCurve::MonotoneCurve(const std::vector<std::pair<float, float>>& points, bool linear) : linear_(linear) {
    std::vector<std::pair<double, double>> p;
    p.reserve(points.size());
    for (const auto& [x, y] : points)
        if (std::isfinite(x) && std::isfinite(y)) p.emplace_back(x, y);
    std::stable_sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [x, y] : p) {
        if (!xs_.empty() && x - xs_.back() <= 1e-9) {
            xs_.back() = x, ys_.back() = y;
        } else {
            xs_.push_back(x), ys_.push_back(y);
        }
    }
    if (!linear_ && xs_.size() > 2) m_ = fritsch_carlson_tangents(xs_, ys_);
}

float MonotoneCurve::operator()(float xf) const {
    if (xs_.empty()) return xf;
    if (xs_.size() == 1) return float(ys_[0]);
    const double x = std::isnan(xf) ? 0.0 : double(xf);
    if (x <= xs_.front()) return float(ys_.front());
    if (x >= xs_.back()) return float(ys_.back());
    const size_t k = size_t(std::upper_bound(xs_.begin(), xs_.end(), x) - xs_.begin()) - 1;
    const double x0 = xs_[k], y0 = ys_[k], y1 = ys_[k + 1], h = xs_[k + 1] - x0, t = (x - x0) / h;
    if (m_.empty()) return float(y0 + (y1 - y0) * t);
    const double t2 = t * t, t3 = t2 * t;
    const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
    return float(h00 * y0 + h10 * h * m_[k] + h01 * y1 + h11 * h * m_[k + 1]);
}

}  // namespace matgraph
