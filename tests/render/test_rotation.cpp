// Hue encoding of the rotation map (SPEC section 6).
#include <gtest/gtest.h>

#include <cmath>

#include "render/rotation.h"

using namespace matgraph::render;

TEST(Rotation, HueRoundTrip) {
    for (int i = 0; i < 3600; ++i) {
        const float a = 2 * float(M_PI) * i / 3600.f;
        const auto rgb = rotation_to_rgb(a);
        const float back = rgb_to_rotation(rgb[0], rgb[1], rgb[2]);
        float d = std::fabs(back - a);
        d = std::min(d, 2 * float(M_PI) - d);
        EXPECT_LT(d, 1e-5f) << a;
        EXPECT_GE(back, 0.f);
        EXPECT_LT(back, 2 * float(M_PI));
    }
    // Primary hues.
    EXPECT_NEAR(rgb_to_rotation(1, 0, 0), 0.f, 1e-6f);
    EXPECT_NEAR(rgb_to_rotation(0, 1, 0), 2 * M_PI / 3, 1e-5f);
    EXPECT_NEAR(rgb_to_rotation(0, 0, 0.5f), 4 * M_PI / 3, 1e-5f);  // value does not matter
    // Negative and large angles wrap.
    const auto w = rotation_to_rgb(-float(M_PI) / 2);
    EXPECT_NEAR(rgb_to_rotation(w[0], w[1], w[2]), 1.5f * M_PI, 1e-5f);
}

TEST(Rotation, AchromaticMeansZero) {
    EXPECT_EQ(rgb_to_rotation(0.5f, 0.5f, 0.5f), 0.f);
    EXPECT_EQ(rgb_to_rotation(0, 0, 0), 0.f);
    EXPECT_EQ(rgb_to_rotation(1.0f, 0.98f, 0.99f), 0.f);  // saturation 0.02 < threshold
    EXPECT_GT(rgb_to_rotation(0.2f, 1.0f, 0.2f), 0.f);
    EXPECT_EQ(rgb_to_rotation(NAN, 1, 0), 0.f);
}
