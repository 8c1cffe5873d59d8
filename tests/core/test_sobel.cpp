// core/sobel.h: the Sobel gradient on fields whose derivatives are known, with both borders and strides.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/sobel.h"

using namespace matgraph;

namespace {

struct Gradient {
    std::vector<float> dx, dy;
};

Gradient gradient(const std::vector<float>& f, int w, int h, size_t stride, SobelBorder border) {
    Gradient g{std::vector<float>(size_t(w) * h, NAN), std::vector<float>(size_t(w) * h, NAN)};
    sobel_gradient_rows(f.data(), w, h, stride, border, 0, h, [&](int x, int y, float dx, float dy) {
        g.dx[size_t(y) * w + x] = dx;
        g.dy[size_t(y) * w + x] = dy;
    });
    return g;
}

}  // namespace

TEST(Sobel, RampGivesItsSlopeEverywhereWithClampedBorders) {
    const int w = 7, h = 5;
    std::vector<float> f(size_t(w) * h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) f[size_t(y) * w + x] = 0.5f * x - 0.25f * y;
    const Gradient g = gradient(f, w, h, 1, SobelBorder::clamp);
    for (size_t i = 0; i < f.size(); ++i) {
        EXPECT_NEAR(g.dx[i], 0.5f, 1e-6f) << i;  // one-sided at the edges, still exact on a plane
        EXPECT_NEAR(g.dy[i], -0.25f, 1e-6f) << i;
    }
}

TEST(Sobel, WrapReadsTheOppositeEdge) {
    const int w = 16, h = 4;
    std::vector<float> f(size_t(w) * h);
    const double k = 2 * 3.14159265358979 / w;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) f[size_t(y) * w + x] = float(std::sin(k * x));
    const Gradient g = gradient(f, w, h, 1, SobelBorder::wrap);
    for (int x = 0; x < w; ++x) {
        // The central difference of a sine: sin(k) / k times its derivative, at the border columns too.
        const float want = float(std::sin(k) * std::cos(k * x));
        EXPECT_NEAR(g.dx[size_t(x)], want, 1e-5f) << x;
        EXPECT_NEAR(g.dy[size_t(x)], 0.f, 1e-6f) << x;
    }
}

TEST(Sobel, StrideReadsOneChannelAndSmoothsAcrossRows) {
    // Channel 0 holds the field, channel 1 junk that must not leak in.
    const int w = 5, h = 5;
    std::vector<float> f(size_t(w) * h * 2);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            f[(size_t(y) * w + x) * 2] = x == 2 && y == 2 ? 1.f : 0.f;
            f[(size_t(y) * w + x) * 2 + 1] = 1000.f * float(x * y);
        }
    const Gradient g = gradient(f, w, h, 2, SobelBorder::clamp);
    // A unit spike: weights 1, 2, 1 over 8 on the neighbouring columns, sign by side.
    EXPECT_FLOAT_EQ(g.dx[size_t(2) * w + 1], 2.f / 8.f);
    EXPECT_FLOAT_EQ(g.dx[size_t(2) * w + 3], -2.f / 8.f);
    EXPECT_FLOAT_EQ(g.dx[size_t(1) * w + 1], 1.f / 8.f);
    EXPECT_FLOAT_EQ(g.dy[size_t(1) * w + 2], 2.f / 8.f);
    EXPECT_FLOAT_EQ(g.dx[size_t(2) * w + 2], 0.f);
}

TEST(Sobel, OneTexelAxesHaveNoSlopeAndEveryTexelIsVisitedOnce) {
    std::vector<float> f = {0.f, 1.f, 3.f};
    const Gradient row = gradient(f, 3, 1, 1, SobelBorder::wrap);
    for (float d : row.dy) EXPECT_EQ(d, 0.f);
    for (float d : row.dx) EXPECT_TRUE(std::isfinite(d));
    const Gradient one = gradient({0.7f}, 1, 1, 1, SobelBorder::clamp);
    EXPECT_EQ(one.dx[0], 0.f);
    EXPECT_EQ(one.dy[0], 0.f);
    int visits = 0;
    std::vector<float> big(size_t(9) * 4, 1.f);
    sobel_gradient_rows(big.data(), 9, 4, 1, SobelBorder::wrap, 1, 3, [&](int, int y, float, float) {
        EXPECT_TRUE(y == 1 || y == 2);
        ++visits;
    });
    EXPECT_EQ(visits, 18);
}
