// The tilt LUT (SPEC section 6).
#include <gtest/gtest.h>

#include <cmath>

#include "render/tilt.h"

using namespace matgraph::render;

// The curve itself (core/curve.h) is tested in tests/core/test_curve.cpp.

TEST(Tilt, LutIdentityApplyInvertDerivative) {
    TiltCurve id;
    EXPECT_TRUE(id.is_identity());
    TiltLut lid(id);
    EXPECT_TRUE(lid.identity());
    EXPECT_EQ(lid.apply(0.7f), 0.7f);
    EXPECT_EQ(lid.invert(0.7f), 0.7f);

    TiltCurve c;
    c.points = {{0, 0}, {0.4f, 0.7f}, {1, 1}};
    EXPECT_FALSE(c.is_identity());
    TiltLut lut(c, 300);
    EXPECT_FALSE(lut.identity());
    const float half_pi = 1.5707963f;
    EXPECT_NEAR(lut.apply(0.4f * half_pi), 0.7f * half_pi, 1e-3f);
    for (int i = 0; i <= 100; ++i) {
        const float th = i / 100.f * half_pi;
        EXPECT_NEAR(lut.invert(lut.apply(th)), th, 1e-4f);
        if (i > 0 && i < 100) {
            const float e = 1e-3f;
            const float fd = (lut.apply(th + e) - lut.apply(th - e)) / (2 * e);
            EXPECT_NEAR(lut.derivative(th), fd, 0.05f * fd + 0.01f);
        }
    }
    // A curve that never reaches 90 degrees has no preimage there.
    TiltCurve low;
    low.points = {{0, 0}, {1, 0.8f}};
    EXPECT_LT(TiltLut(low).invert(0.95f * half_pi), 0.f);
}
