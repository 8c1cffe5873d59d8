// core/color.h: the exact sRGB curve (reference values of IEC 61966-2-1, invertibility, clamping, the bulk
// forms) and the Rec.709 luminance in its three forms.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/color.h"

using namespace matgraph;

TEST(Srgb, ReferenceValues) {
    EXPECT_FLOAT_EQ(srgb_decode(0.5f), float(std::pow((0.5 + 0.055) / 1.055, 2.4)));
    EXPECT_NEAR(srgb_decode(0.5f), 0.214041f, 2e-6f);
    EXPECT_FLOAT_EQ(srgb_decode(0.02f), 0.02f / 12.92f);    // the linear toe
    EXPECT_NEAR(srgb_decode(0.04045f), 0.0031308f, 1e-6f);  // where the two pieces meet
    EXPECT_FLOAT_EQ(srgb_decode(0.f), 0.f);
    EXPECT_FLOAT_EQ(srgb_decode(1.f), 1.f);
    EXPECT_FLOAT_EQ(srgb_encode(0.f), 0.f);
    EXPECT_FLOAT_EQ(srgb_encode(1.f), 1.f);
    EXPECT_NEAR(srgb_encode(0.18f), 0.4613f, 1e-4f);  // mid grey
    EXPECT_NEAR(srgb_encode(0.214041f), 0.5f, 2e-6f);
}

TEST(Srgb, EncodeInvertsDecodeWithinAFractionOfA16BitCode) {
    for (int i = 0; i <= 65535; i += 7) {
        const float e = float(i) / 65535.f;
        ASSERT_LT(std::fabs(srgb_encode(srgb_decode(e)) - e), 0.05f * 0.5f / 65535.f) << i;
    }
}

TEST(Srgb, ClampsOutOfRangeAndNonFiniteValues) {
    EXPECT_EQ(srgb_decode(-0.5f), 0.f);
    EXPECT_EQ(srgb_decode(3.f), 1.f);
    EXPECT_EQ(srgb_encode(-1.f), 0.f);
    EXPECT_EQ(srgb_encode(2.f), 1.f);
    EXPECT_EQ(srgb_decode(std::numeric_limits<float>::quiet_NaN()), 0.f);
    EXPECT_EQ(srgb_encode(std::numeric_limits<float>::infinity()), 1.f);
}

TEST(Srgb, BulkFormsMatchTheScalarOnes) {
    std::vector<float> v(1001), w;
    for (size_t i = 0; i < v.size(); ++i) v[i] = float(i) / 1000.f * 1.2f - 0.1f;
    w = v;
    srgb_decode(w.data(), w.size());
    for (size_t i = 0; i < v.size(); ++i) ASSERT_EQ(w[i], srgb_decode(v[i])) << i;
    w = v;
    srgb_encode(w.data(), w.size());
    for (size_t i = 0; i < v.size(); ++i) ASSERT_EQ(w[i], srgb_encode(v[i])) << i;
}

TEST(Luminance, Rec709Weights) {
    EXPECT_FLOAT_EQ(luminance(1.f, 0.f, 0.f), 0.2126f);
    EXPECT_FLOAT_EQ(luminance(0.f, 1.f, 0.f), 0.7152f);
    EXPECT_FLOAT_EQ(luminance(0.f, 0.f, 1.f), 0.0722f);
    EXPECT_NEAR(luminance(1.f, 1.f, 1.f), 1.f, 1e-6f);  // white stays white
}

TEST(Luminance, PixelFormUsesTheFirstChannelOfGreyPixels) {
    const float rgba[4] = {0.2f, 0.4f, 0.6f, 0.5f}, grey_alpha[2] = {0.3f, 0.9f};
    EXPECT_FLOAT_EQ(luminance(rgba, 4), luminance(0.2f, 0.4f, 0.6f));
    EXPECT_FLOAT_EQ(luminance(rgba, 3), luminance(0.2f, 0.4f, 0.6f));
    EXPECT_FLOAT_EQ(luminance(grey_alpha, 2), 0.3f);
    EXPECT_FLOAT_EQ(luminance(grey_alpha, 1), 0.3f);
}

TEST(Luminance, NonNegativeFormIgnoresNegativeChannels) {
    EXPECT_FLOAT_EQ(luminance_nonnegative(-2.f, 0.5f, 0.f), 0.7152f * 0.5f);
    EXPECT_LT(luminance(-2.f, 0.5f, 0.f), 0.f);  // the plain form would cancel the green
    EXPECT_FLOAT_EQ(luminance_nonnegative(0.3f, 0.2f, 0.1f), luminance(0.3f, 0.2f, 0.1f));
    EXPECT_EQ(luminance_nonnegative(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f), 0.f);
}
