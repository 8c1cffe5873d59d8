// core/curve.h: the monotone cubic (Fritsch–Carlson) and linear curve, its point cleaning and the tangents.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/curve.h"

using namespace matgraph;

namespace {
using Points = std::vector<std::pair<float, float>>;
}

TEST(MonotoneCurve, PassesThroughItsPointsInBothModes) {
    const Points pts = {{0.f, 0.1f}, {0.3f, 0.6f}, {0.5f, 0.62f}, {0.8f, 0.2f}, {1.f, 0.9f}};
    for (bool linear : {false, true}) {
        const MonotoneCurve c(pts, linear);
        for (const auto& [x, y] : pts) EXPECT_NEAR(c(x), y, 1e-6f) << x << (linear ? " linear" : " cubic");
    }
    EXPECT_NEAR(MonotoneCurve(pts, true)(0.15f), 0.35f, 1e-6f);
    EXPECT_NEAR(MonotoneCurve({{0, 0}, {1, 1}}, false)(0.37f), 0.37f, 1e-6f);  // two points: the line
}

TEST(MonotoneCurve, MonotoneDataGivesAMonotoneCurve) {
    // Steep then flat: a plain Catmull-Rom spline overshoots here.
    const MonotoneCurve c({{0.f, 0.f}, {0.1f, 0.8f}, {0.2f, 0.85f}, {0.6f, 0.86f}, {1.f, 1.f}}, false);
    float prev = c(0.f);
    for (int i = 1; i <= 2000; ++i) {
        const float y = c(float(i) / 2000.f);
        ASSERT_GE(y, prev - 1e-7f) << i;
        prev = y;
    }
}

TEST(MonotoneCurve, NoOvershootBetweenPointsAroundExtrema) {
    const Points pts = {{0.f, 0.f}, {0.2f, 1.f}, {0.4f, 0.f}, {0.5f, 0.9f}, {0.7f, 0.95f}, {1.f, 0.1f}};
    const MonotoneCurve c(pts, false);
    for (size_t k = 0; k + 1 < pts.size(); ++k) {
        const float lo = std::min(pts[k].second, pts[k + 1].second),
                    hi = std::max(pts[k].second, pts[k + 1].second);
        for (int i = 0; i <= 200; ++i) {
            const float x = pts[k].first + (pts[k + 1].first - pts[k].first) * float(i) / 200.f;
            const float y = c(x);
            ASSERT_GE(y, lo - 1e-6f) << "segment " << k << " x " << x;
            ASSERT_LE(y, hi + 1e-6f) << "segment " << k << " x " << x;
        }
    }
}

TEST(MonotoneCurve, TangentsAreZeroAtExtremaAndNeverAgainstTheSecant) {
    const std::vector<double> xs = {0, 0.2, 0.4, 0.5, 0.7, 1}, ys = {0, 1, 0, 0.9, 0.95, 0.1};
    const auto m = fritsch_carlson_tangents(xs, ys);
    ASSERT_EQ(m.size(), xs.size());
    EXPECT_EQ(m[1], 0.0);  // local maximum
    EXPECT_EQ(m[2], 0.0);  // local minimum
    EXPECT_EQ(m[4], 0.0);  // 0.9 -> 0.95 -> 0.1: a maximum
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
        const double d = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
        EXPECT_GE(m[i] * d, 0.0) << i;
        EXPECT_GE(m[i + 1] * d, 0.0) << i;
        // Inside the Fritsch–Carlson circle of radius 3: the segment is monotone.
        const double a = m[i] / d, b = m[i + 1] / d;
        EXPECT_LE(a * a + b * b, 9.0 + 1e-9) << i;
    }
    // A flat segment flattens both its tangents.
    const auto flat = fritsch_carlson_tangents({0, 1, 2, 3}, {0, 1, 1, 2});
    EXPECT_EQ(flat[1], 0.0);
    EXPECT_EQ(flat[2], 0.0);
}

TEST(MonotoneCurve, CleansItsPointsAndHandlesDegenerateCurves) {
    // Unsorted, with a duplicate x (the later wins) and a NaN point (dropped).
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const MonotoneCurve c({{1.f, 1.f}, {0.5f, 0.2f}, {0.f, 0.f}, {0.5f, 0.4f}, {nan, 0.3f}}, true);
    ASSERT_EQ(c.xs().size(), 3u);
    EXPECT_NEAR(c(0.5f), 0.4f, 1e-6f);
    EXPECT_NEAR(c(0.25f), 0.2f, 1e-6f);
    // Flat beyond the end points; NaN x reads as 0.
    const MonotoneCurve d({{0.2f, 0.3f}, {0.8f, 0.9f}}, false);
    EXPECT_NEAR(d(0.f), 0.3f, 1e-6f);
    EXPECT_NEAR(d(1.f), 0.9f, 1e-6f);
    EXPECT_NEAR(d(nan), 0.3f, 1e-6f);
    // No point: identity; one point: constant.
    EXPECT_EQ(MonotoneCurve({}, false)(0.3f), 0.3f);
    EXPECT_EQ(MonotoneCurve({{0.4f, 0.7f}}, false)(0.1f), 0.7f);
}
