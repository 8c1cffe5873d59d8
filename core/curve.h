// matgraph — core/curve.h
// The one curve evaluator of the project: a curve through control points, monotone cubic (Fritsch–Carlson)
// or piecewise linear. The curves tool, the tilt curve and their LUTs all go through it.
#pragma once

#include <utility>
#include <vector>

namespace matgraph {

/// A curve y(x) through control points, built once and evaluated many times.
/// - Points with a NaN/Inf coordinate are dropped; the rest are sorted by x, and a point whose x equals
///   (within 1e-9) an earlier one's replaces it, like a curves tool where a point dragged onto another wins.
/// - No point: the identity. One point: that point's y everywhere.
/// - Flat beyond the first and last points (an image editor's curves tool does the same).
/// - Monotone mode: cubic Hermite segments with Fritsch–Carlson tangents, so that between two points the
///   curve never leaves their y range (no overshoot) and monotone data gives a monotone curve. With two
///   points both modes are the straight line.
class MonotoneCurve {
public:
    MonotoneCurve() = default;
    MonotoneCurve(const std::vector<std::pair<float, float>>& points, bool linear);

    /// y at x (a NaN x is taken as 0).
    float operator()(float x) const;

    /// The cleaned control points (sorted, duplicates removed) and the tangent at each (dy/dx; in linear
    /// mode the tangents are unused and empty).
    const std::vector<double>& xs() const { return xs_; }
    const std::vector<double>& ys() const { return ys_; }
    const std::vector<double>& tangents() const { return m_; }

private:
    std::vector<double> xs_, ys_, m_;
    bool linear_ = false;
};

/// Fritsch–Carlson tangents of the points (xs strictly increasing, at least two): secants averaged at
/// interior points, zeroed at local extrema and on flat segments, then any tangent whose sign disagrees with
/// its segment's secant is zeroed and the pair is scaled into the radius-3 circle, so every Hermite segment
/// is monotone.
std::vector<double> fritsch_carlson_tangents(const std::vector<double>& xs, const std::vector<double>& ys);

}  // namespace matgraph
