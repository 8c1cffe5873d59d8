// core/random.h (SplitMix64 against its published reference outputs) and core/finite.h.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/finite.h"
#include "core/math.h"
#include "core/random.h"

using namespace matgraph;

TEST(SplitMix64, MatchesTheReferenceSequence) {
    // The first outputs for state 1234567, computed with an independent (Python) implementation of the
    // algorithm.
    SplitMix64 r{1234567};
    EXPECT_EQ(r.next(), 6457827717110365317ull);
    EXPECT_EQ(r.next(), 3203168211198807973ull);
    EXPECT_EQ(r.next(), 9817491932198370423ull);
}

TEST(SplitMix64, UniformsStayInTheUnitInterval) {
    SplitMix64 r{42};
    double sum = 0;
    for (int i = 0; i < 20000; ++i) {
        const double u = r.uniform();
        const float f = r.uniform_float();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        ASSERT_GE(f, 0.f);
        ASSERT_LT(f, 1.f);
        sum += u;
    }
    EXPECT_NEAR(sum / 20000, 0.5, 0.01);
    SplitMix64 a{7}, b{7};
    for (int i = 0; i < 10; ++i) EXPECT_EQ(a.next(), b.next());  // the same seed, the same stream
}

TEST(CountNonFinite, CountsNanAndBothInfinities) {
    std::vector<float> v(100, 0.5f);
    EXPECT_EQ(count_non_finite(v.data(), v.size()), 0u);
    v[3] = std::numeric_limits<float>::quiet_NaN();
    v[50] = std::numeric_limits<float>::infinity();
    v[99] = -std::numeric_limits<float>::infinity();
    v[10] = std::numeric_limits<float>::max();  // large but finite
    EXPECT_EQ(count_non_finite(v.data(), v.size()), 3u);
    EXPECT_EQ(count_non_finite(v.data(), 4), 1u);
    EXPECT_EQ(count_non_finite(nullptr, 0), 0u);
}

TEST(MathConstants, AreConsistent) {
    EXPECT_FLOAT_EQ(kTwoPi, 2.f * kPi);
    EXPECT_FLOAT_EQ(kHalfPi * 2.f, kPi);
    EXPECT_FLOAT_EQ(kInvPi * kPi, 1.f);
    EXPECT_FLOAT_EQ(kDegToRad * 180.f, kPi);
    EXPECT_NEAR(kPiD, std::acos(-1.0), 1e-15);
}
