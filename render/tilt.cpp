// matgraph — render/tilt.cpp: the tilt LUT (its curve is core/curve.h's MonotoneCurve).
#include "render/tilt.h"

#include <algorithm>
#include <cmath>

#include "core/curve.h"
#include "core/math.h"

namespace matgraph::render {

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
    const MonotoneCurve t(curve.points, curve.linear);
    bool all_identity = true;
    for (int i = 0; i < size; ++i) {
        const float x = float(i) / float(size - 1);
        const float y = identity_ ? x : std::clamp(t(x), 0.0f, 1.0f);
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
