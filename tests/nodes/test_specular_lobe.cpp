// specular_lobe: generated parabolic specular colour maps, measured back from the image (SPEC 5).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "core/math.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/specular/specular_lobe.h"
#include "render/rotation.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {
constexpr float kDeg = kPi / 180.f;

OIIO::ImageBuf lobe(const LobeOptions& o, const OIIO::ImageBuf* paint = nullptr,
                    PaintMode m = PaintMode::add) {
    OIIO::ImageBuf out;
    std::string error;
    EXPECT_TRUE(specular_lobe(o, paint, m, out, error)) << error;
    return out;
}

struct Map {
    std::vector<float> px;
    int n;
    float at(int i, int j, int c = 0) const { return px[(size_t(j) * n + i) * 3 + c]; }
    // Disc coordinate of a texel index along s (columns) or t (rows, t up).
    float s(float i) const { return 2.f * (i + 0.5f) / n - 1.f; }
};
Map as_map(const OIIO::ImageBuf& img) {
    return {read_pixels(img), img.spec().width};
}

// Walks from the centre texel outwards along +s (dir 0) or +t (dir 1) and returns the inclination, in
// degrees, where the lobe first falls to half its centre value (linear interpolation between texels).
float half_max_theta(const Map& m, int dir) {
    const int c = m.n / 2;
    const float peak = m.at(c, c);
    for (int k = 1; k < m.n / 2; ++k) {
        const float v0 = dir == 0 ? m.at(c + k - 1, c) : m.at(c, c - k + 1);
        const float v1 = dir == 0 ? m.at(c + k, c) : m.at(c, c - k);
        if (v1 < 0.5f * peak) {
            const float f = (v0 - 0.5f * peak) / (v0 - v1);
            const float r = m.s(c + k - 1 + f);  // radius in disc units
            return 2.f * std::atan(r) / kDeg;
        }
    }
    return -1.f;
}

// The texel at inclination theta, azimuth phi (degrees).
std::pair<int, int> texel(int n, float theta_deg, float phi_deg) {
    const float r = std::tan(0.5f * theta_deg * kDeg);
    const float s = r * std::cos(phi_deg * kDeg), t = r * std::sin(phi_deg * kDeg);
    return {int(std::floor((s + 1.f) * 0.5f * n)), int(std::floor((1.f - t) * 0.5f * n))};
}
}  // namespace

TEST(SpecularLobe, DotPeaksAtCentreWithRequestedWidth) {
    LobeOptions o;
    o.size = 513;  // odd: texel 256 is the disc centre
    o.width_deg = 12.f;
    o.color = {1.f, 0.5f, 0.25f};
    o.intensity = 2.f;
    const Map m = as_map(lobe(o));
    size_t argmax = 0;
    for (size_t i = 0; i < m.px.size(); i += 3)
        if (m.px[i] > m.px[argmax]) argmax = i;
    EXPECT_EQ(argmax / 3, size_t(256) * 513 + 256);
    EXPECT_NEAR(m.at(256, 256, 0), 2.f, 1e-4f);
    EXPECT_NEAR(m.at(256, 256, 1), 1.f, 1e-4f);
    EXPECT_NEAR(m.at(256, 256, 2), 0.5f, 1e-4f);
    EXPECT_NEAR(half_max_theta(m, 0), 12.f, 0.3f);
    EXPECT_NEAR(half_max_theta(m, 1), 12.f, 0.3f);
    // A wider dot is measured wider.
    o.width_deg = 30.f;
    EXPECT_NEAR(half_max_theta(as_map(lobe(o)), 0), 30.f, 0.3f);
}

TEST(SpecularLobe, EllipseExtentRatio) {
    LobeOptions o;
    o.size = 513;
    o.shape = LobeShape::ellipse;
    o.width_x_deg = 24.f;
    o.width_y_deg = 6.f;
    const Map m = as_map(lobe(o));
    const float wx = half_max_theta(m, 0), wy = half_max_theta(m, 1);
    EXPECT_NEAR(wx / wy, 4.f, 0.2f);
    EXPECT_NEAR(wx, 24.f, 0.4f);
    // Rotated by 90 degrees the long axis runs along t.
    o.angle_deg = 90.f;
    const Map r = as_map(lobe(o));
    EXPECT_NEAR(half_max_theta(r, 1) / half_max_theta(r, 0), 4.f, 0.2f);
}

TEST(SpecularLobe, RingPeaksAtRequestedTheta) {
    for (float theta : {30.f, 60.f}) {
        LobeOptions o;
        o.size = 513;
        o.shape = LobeShape::ring;
        o.theta_deg = theta;
        o.width_deg = 4.f;
        const Map m = as_map(lobe(o));
        int best = 256;
        for (int i = 256; i < 513; ++i)
            if (m.at(i, 256) > m.at(best, 256)) best = i;
        const float measured = 2.f * std::atan(m.s(float(best))) / kDeg;
        const float step = 2.f * std::atan(m.s(float(best) + 1.f)) / kDeg - measured;
        EXPECT_NEAR(measured, theta, step) << theta;
        EXPECT_LT(m.at(256, 256), 1e-3f);  // the centre is dark
        // The same along every azimuth.
        const auto [i, j] = texel(513, theta, 130.f);
        EXPECT_GT(m.at(i, j), 0.9f);
    }
}

TEST(SpecularLobe, PartialBelt) {
    LobeOptions o;
    o.size = 257;
    o.shape = LobeShape::ring;
    o.theta_deg = 50.f;
    o.width_deg = 8.f;
    o.partial = true;
    o.belt_start_deg = 0.f;
    o.belt_end_deg = 90.f;
    const Map m = as_map(lobe(o));
    auto at = [&](float phi) {
        const auto [i, j] = texel(257, 50.f, phi);
        return m.at(i, j);
    };
    EXPECT_GT(at(45.f), 0.9f);
    EXPECT_EQ(at(180.f), 0.f);
    EXPECT_EQ(at(300.f), 0.f);
    EXPECT_LT(at(89.f), at(45.f));  // softened near the end
}

TEST(SpecularLobe, OutsideDiscIsBlack) {
    const auto paint = test::make_image(64, 64, 3, [](int, int, int) { return 0.25f; });
    for (LobeShape s : {LobeShape::dot, LobeShape::ellipse, LobeShape::ring, LobeShape::color_belt}) {
        LobeOptions o;
        o.size = 100;
        o.shape = s;
        o.width_deg = 60.f;  // wide enough to reach the rim
        o.theta_deg = 85.f;
        const Map m = as_map(lobe(o, &paint, PaintMode::add));
        size_t inside = 0;
        for (int j = 0; j < 100; ++j)
            for (int i = 0; i < 100; ++i) {
                const float a = m.s(float(i)), b = m.s(float(j));
                for (int c = 0; c < 3; ++c) {
                    if (a * a + b * b > 1.f) {
                        ASSERT_EQ(m.at(i, j, c), 0.f) << i << "," << j;
                    } else {
                        ASSERT_GE(m.at(i, j, c), 0.25f - 1e-5f);
                        ++inside;
                    }
                }
            }
        EXPECT_GT(inside, 3u * 7000u);  // pi/4 of the texels
    }
}

TEST(SpecularLobe, ColorBeltHueFollowsAzimuth) {
    LobeOptions o;
    o.size = 257;
    o.shape = LobeShape::color_belt;
    o.theta_deg = 45.f;
    o.width_deg = 10.f;
    o.hue_offset_deg = 20.f;
    const Map m = as_map(lobe(o));
    for (float phi : {0.f, 70.f, 150.f, 200.f, 290.f}) {
        const auto [i, j] = texel(257, 45.f, phi);
        const float hue = render::rgb_to_rotation(m.at(i, j, 0), m.at(i, j, 1), m.at(i, j, 2)) / kDeg;
        // The texel's own azimuth differs from phi by less than a texel (~1 degree at this radius).
        float d = std::fmod(std::abs(hue - (phi + 20.f)), 360.f);
        d = std::min(d, 360.f - d);
        EXPECT_LT(d, 2.5f) << phi;
    }
}

TEST(SpecularLobe, PaintMultiplyAndErrors) {
    const auto zero = test::make_image(16, 16, 1, [](int, int, int) { return 0.f; });
    LobeOptions o;
    o.size = 32;
    for (float v : read_pixels(lobe(o, &zero, PaintMode::multiply))) ASSERT_EQ(v, 0.f);
    OIIO::ImageBuf out;
    std::string error;
    o.width_deg = 0.f;
    EXPECT_FALSE(specular_lobe(o, nullptr, PaintMode::add, out, error));
    o.width_deg = 10.f;
    o.theta_deg = 100.f;
    EXPECT_FALSE(specular_lobe(o, nullptr, PaintMode::add, out, error));
    EXPECT_NE(error.find("theta"), std::string::npos);
    o.theta_deg = 45.f;
    auto bad = test::make_image(32, 32, 3, [](int, int, int) { return 0.5f; });
    const float nan[3] = {std::nanf(""), 0.f, 0.f};
    bad.setpixel(1, 1, nan, 3);
    EXPECT_FALSE(specular_lobe(o, &bad, PaintMode::add, out, error));
    EXPECT_NE(error.find("paint"), std::string::npos);
}

TEST(SpecularLobe, DiscOutline) {
    OIIO::ImageBuf img = test::make_image(128, 128, 3, [](int, int, int) { return 0.f; });
    std::string error;
    ASSERT_TRUE(draw_disc_outline(img, {1.f, 0.f, 0.f}, 1.5f, {45.f}, error)) << error;
    const Map m = as_map(img);
    EXPECT_EQ(m.at(127, 64), 1.f);  // the rim, right edge of the middle row
    EXPECT_EQ(m.at(64, 0), 1.f);    // the rim, top
    EXPECT_EQ(m.at(64, 64), 0.f);   // centre untouched
    EXPECT_EQ(m.at(2, 2), 0.f);     // corner untouched
    const auto [i, j] = texel(128, 45.f, 0.f);
    EXPECT_EQ(m.at(i, j), 1.f);  // the 45-degree circle
    EXPECT_EQ(m.at(i, j, 1), 0.f);
    EXPECT_FALSE(draw_disc_outline(img, {1.f, 1.f, 1.f}, 0.f, {}, error));
}

TEST(SpecularLobe, Node) {
    const NodeDecl* d = Registry::global().find("specular_lobe");
    ASSERT_NE(d, nullptr);
    NodeContext ctx(*d, "lobe", {},
                    {{"size", 65}, {"shape", "ellipse"}, {"width_x", 30.0}, {"width_y", 10.0}}, {}, nullptr);
    ASSERT_TRUE(d->kernel(ctx)) << ctx.error();
    const auto img = ctx.outputs().at("map").shared<OIIO::ImageBuf>();
    ASSERT_EQ(img->spec().width, 65);
    ASSERT_EQ(img->spec().nchannels, 3);
    const Map m = as_map(*img);
    EXPECT_NEAR(m.at(32, 32), 1.f, 1e-5f);
    EXPECT_GT(half_max_theta(m, 0), 2.f * half_max_theta(m, 1));
}
