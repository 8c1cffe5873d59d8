// Rotation maps: hue <-> angle <-> (cos, sin), filtering through (cos, sin), and the angle fields.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include <OpenImageIO/imagebufalgo.h>

#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/specular/rotation_ops.h"
#include "render/rotation.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {
constexpr float kPi = std::numbers::pi_v<float>;

// Circular distance between two angles, in radians, in [0, pi].
float adist(float a, float b) {
    float d = std::fmod(std::abs(a - b), 2.f * kPi);
    return std::min(d, 2.f * kPi - d);
}

OIIO::ImageBuf angle_field(RotationField f, int w, int h, float cu = 0.5f, float cv = 0.5f,
                           bool invert = false, float offset = 0.f, float angle = 0.f) {
    RotationFieldOptions o;
    o.field = f;
    o.width = w;
    o.height = h;
    o.centre_u = cu;
    o.centre_v = cv;
    o.invert = invert;
    o.offset_deg = offset;
    o.angle_deg = angle;
    OIIO::ImageBuf out;
    std::string error;
    EXPECT_TRUE(rotation_angle_field(o, nullptr, out, error)) << error;
    return out;
}

float pixel(const OIIO::ImageBuf& img, int x, int y, int c = 0) {
    float v[4];
    img.getpixel(x, y, v, 4);
    return v[c];
}

// A hue RGB image from a function giving the hue (0..1) of each pixel.
OIIO::ImageBuf hue_image(int w, int h, const std::function<float(int, int)>& hue) {
    return test::make_image(
        w, h, 3, [&](int x, int y, int c) { return render::rotation_to_rgb(2.f * kPi * hue(x, y))[c]; });
}
}  // namespace

TEST(Rotation, EncodeDecodeRoundTrip) {
    // 360 angles over the full turn, encoded as hue and decoded again.
    const auto angles =
        test::make_image(360, 1, 1, [](int x, int, int) { return (x + 0.25f) * 2.f * kPi / 360.f; });
    const OIIO::ImageBuf hue = rotation_angle_to_hue(angles);
    ASSERT_EQ(hue.spec().nchannels, 3);
    const OIIO::ImageBuf back = rotation_hue_to_angle(hue);
    const OIIO::ImageBuf cs = rotation_hue_to_cossin(hue);
    for (int x = 0; x < 360; ++x) {
        const float a = (x + 0.25f) * 2.f * kPi / 360.f;
        ASSERT_LT(adist(pixel(back, x, 0), a), 1e-4f) << x;
        EXPECT_GE(pixel(back, x, 0), 0.f);
        EXPECT_LT(pixel(back, x, 0), 2.f * kPi);
        EXPECT_NEAR(pixel(cs, x, 0, 0), std::cos(a), 1e-4f);
        EXPECT_NEAR(pixel(cs, x, 0, 1), std::sin(a), 1e-4f);
    }
    // (cos, sin) of any length goes back to the same hue; a zero vector means no rotation.
    const auto scaled = test::make_image(3, 1, 2, [](int x, int, int c) {
        const float v[3][2] = {{0.f, 3.f}, {-0.2f, 0.f}, {0.f, 0.f}};
        return v[x][c];
    });
    const OIIO::ImageBuf a2 = rotation_hue_to_angle(rotation_cossin_to_hue(scaled));
    EXPECT_LT(adist(pixel(a2, 0, 0), 0.5f * kPi), 1e-4f);
    EXPECT_LT(adist(pixel(a2, 1, 0), kPi), 1e-4f);
    EXPECT_LT(adist(pixel(a2, 2, 0), 0.f), 1e-6f);
    // Achromatic pixels (grey, black, white) are rotation 0.
    const auto grey = test::make_image(3, 1, 3, [](int x, int, int) { return 0.5f * x; });
    const OIIO::ImageBuf ga = rotation_hue_to_angle(grey), gc = rotation_hue_to_cossin(grey);
    for (int x = 0; x < 3; ++x) {
        EXPECT_EQ(pixel(ga, x, 0), 0.f);
        EXPECT_EQ(pixel(gc, x, 0, 0), 1.f);
        EXPECT_EQ(pixel(gc, x, 0, 1), 0.f);
    }
}

TEST(Rotation, HueWrapSurvivesResizeAndBlur) {
    // Columns alternate between hue 0.99 and 0.01: neighbours on the hue circle, both near rotation 0.
    const OIIO::ImageBuf hue = hue_image(32, 32, [](int x, int) { return x % 2 ? 0.01f : 0.99f; });
    OIIO::ImageBuf small;
    std::string error;
    ASSERT_TRUE(rotation_resize(hue, 8, 8, small, error)) << error;
    ASSERT_EQ(small.spec().width, 8);
    const OIIO::ImageBuf a = rotation_hue_to_angle(small);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) ASSERT_LT(adist(pixel(a, x, y), 0.f), 0.02f * 2.f * kPi) << x << "," << y;

    // A blur of (cos, sin) stays near 0 as well, where a blur of the angle itself lands near pi (hue 0.5).
    const OIIO::ImageBuf cs = rotation_hue_to_cossin(hue);
    OIIO::ImageBuf kernel = OIIO::ImageBufAlgo::make_kernel("box", 4, 4);
    const OIIO::ImageBuf csb = OIIO::ImageBufAlgo::convolve(cs, kernel);
    const OIIO::ImageBuf ab = rotation_hue_to_angle(rotation_cossin_to_hue(csb));
    EXPECT_LT(adist(pixel(ab, 16, 16), 0.f), 0.02f * 2.f * kPi);
    const OIIO::ImageBuf naive = OIIO::ImageBufAlgo::convolve(rotation_hue_to_angle(hue), kernel);
    EXPECT_GT(adist(pixel(naive, 16, 16), 0.f), 0.4f * 2.f * kPi);  // the failure the contract avoids
    EXPECT_EQ(csb.spec().nchannels, 2);
}

TEST(Rotation, ConstantRadialCircularFields) {
    // 101 x 101: the centre (0.5, 0.5) is the centre of pixel (50, 50); axis pixels are exact.
    const OIIO::ImageBuf c = angle_field(RotationField::constant, 16, 8, 0.5f, 0.5f, false, 0.f, 30.f);
    EXPECT_EQ(c.spec().width, 16);
    EXPECT_EQ(c.spec().height, 8);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 16; ++x) ASSERT_NEAR(pixel(c, x, y), 30.f * kPi / 180.f, 1e-6f);

    const OIIO::ImageBuf r = angle_field(RotationField::radial, 101, 101);
    EXPECT_LT(adist(pixel(r, 90, 50), 0.f), 1e-5f);          // right of the centre: +u
    EXPECT_LT(adist(pixel(r, 50, 10), 0.5f * kPi), 1e-5f);   // above (row 10 has v > 0.5): +v
    EXPECT_LT(adist(pixel(r, 10, 50), kPi), 1e-5f);          // left
    EXPECT_LT(adist(pixel(r, 50, 90), 1.5f * kPi), 1e-5f);   // below
    EXPECT_LT(adist(pixel(r, 80, 20), 0.25f * kPi), 1e-5f);  // up-right diagonal
    EXPECT_EQ(pixel(r, 50, 50), 0.f);                        // the centre itself

    const OIIO::ImageBuf ci = angle_field(RotationField::circular, 101, 101);
    EXPECT_LT(adist(pixel(ci, 90, 50), 0.5f * kPi), 1e-5f);  // counter-clockwise tangent
    EXPECT_LT(adist(pixel(ci, 50, 10), kPi), 1e-5f);
    EXPECT_LT(adist(pixel(ci, 10, 50), 1.5f * kPi), 1e-5f);

    // An off-centre radial field: the centre (0.255, 0.745) is the centre of pixel (25, 25) of 100 x 100, so
    // pixels of row 25 to its right point along +u and those of column 25 below it along -v.
    const OIIO::ImageBuf off = angle_field(RotationField::radial, 100, 100, 0.255f, 0.745f);
    EXPECT_LT(adist(pixel(off, 80, 25), 0.f), 1e-4f);
    EXPECT_LT(adist(pixel(off, 25, 70), 1.5f * kPi), 1e-4f);
}

TEST(Rotation, InvertNegatesAndOffsetAdds) {
    const OIIO::ImageBuf r = angle_field(RotationField::radial, 33, 33);
    const OIIO::ImageBuf inv = angle_field(RotationField::radial, 33, 33, 0.5f, 0.5f, true);
    const OIIO::ImageBuf off = angle_field(RotationField::radial, 33, 33, 0.5f, 0.5f, false, 45.f);
    for (int y = 0; y < 33; y += 4)
        for (int x = 0; x < 33; x += 3) {
            const float a = pixel(r, x, y);
            ASSERT_LT(adist(pixel(inv, x, y), -a), 1e-5f);
            ASSERT_LT(adist(pixel(off, x, y), a + 0.25f * kPi), 1e-5f);
            ASSERT_GE(pixel(inv, x, y), 0.f);
        }
}

TEST(Rotation, DirectionImageField) {
    // A flow map of known angles, stored signed and as an encoded (v*0.5+0.5) normal-map-like file.
    auto ang = [](int x, int y) { return 0.1f * x + 0.7f * y - 2.f; };
    const auto flow = test::make_image(16, 16, 2, [&](int x, int y, int c) {
        return 0.6f * (c == 0 ? std::cos(ang(x, y)) : std::sin(ang(x, y)));
    });
    const auto encoded = test::make_image(16, 16, 3, [&](int x, int y, int c) {
        const float v = c == 0 ? std::cos(ang(x, y)) : c == 1 ? std::sin(ang(x, y)) : 1.f;
        return 0.5f * 0.7f * v + 0.5f;
    });
    RotationFieldOptions o;
    o.field = RotationField::direction;
    OIIO::ImageBuf a, b, dx;
    std::string error;
    ASSERT_TRUE(rotation_angle_field(o, &flow, a, error)) << error;
    o.direction_encoded = true;
    ASSERT_TRUE(rotation_angle_field(o, &encoded, b, error)) << error;
    o.direction_directx = true;
    ASSERT_TRUE(rotation_angle_field(o, &encoded, dx, error)) << error;
    EXPECT_EQ(a.spec().width, 16);
    for (int y = 0; y < 16; y += 3)
        for (int x = 0; x < 16; x += 2) {
            ASSERT_LT(adist(pixel(a, x, y), ang(x, y)), 1e-4f);
            ASSERT_LT(adist(pixel(b, x, y), ang(x, y)), 2e-3f);
            ASSERT_LT(adist(pixel(dx, x, y), -ang(x, y)), 2e-3f);  // y flipped: the angle mirrors
        }
    // Missing or broken direction input is an error.
    o.direction_encoded = o.direction_directx = false;
    EXPECT_FALSE(rotation_angle_field(o, nullptr, a, error));
    EXPECT_NE(error.find("direction"), std::string::npos);
    auto bad = flow;
    const float nan[2] = {std::nanf(""), 0.f};
    bad.setpixel(2, 2, nan, 2);
    EXPECT_FALSE(rotation_angle_field(o, &bad, a, error));
    EXPECT_NE(error.find("NaN"), std::string::npos);
    o.field = RotationField::constant;
    o.width = 0;
    EXPECT_FALSE(rotation_angle_field(o, nullptr, a, error));
}

TEST(Rotation, EncodeDecodeNodes) {
    const NodeDecl* enc = Registry::global().find("hsv_rotation_encode");
    const NodeDecl* dec = Registry::global().find("hsv_rotation_decode");
    ASSERT_NE(enc, nullptr);
    ASSERT_NE(dec, nullptr);
    NodeContext e(*enc, "enc", {}, {{"field", "circular"}, {"width", 41}, {"height", 41}, {"invert", true}},
                  {}, nullptr);
    ASSERT_TRUE(enc->kernel(e)) << e.error();
    const auto hue = e.outputs().at("rotation").shared<OIIO::ImageBuf>();
    const auto angle = e.outputs().at("angle").shared<OIIO::ImageBuf>();
    ASSERT_EQ(hue->spec().nchannels, 3);
    NodeContext d(*dec, "dec", {{"rotation", {e.outputs().at("rotation")}}}, nlohmann::json::object(), {},
                  nullptr);
    ASSERT_TRUE(dec->kernel(d)) << d.error();
    const auto back = d.outputs().at("angle").shared<OIIO::ImageBuf>();
    const auto cs = d.outputs().at("cossin").shared<OIIO::ImageBuf>();
    EXPECT_EQ(cs->spec().nchannels, 2);
    for (int y = 0; y < 41; y += 5)
        for (int x = 0; x < 41; x += 5) ASSERT_LT(adist(pixel(*back, x, y), pixel(*angle, x, y)), 1e-4f);
    // Inverted circular = clockwise: right of the centre the angle is -90 degrees.
    EXPECT_LT(adist(pixel(*angle, 35, 20), -0.5f * kPi), 1e-5f);

    NodeContext nodir(*enc, "enc", {}, {{"field", "direction_image"}}, {}, nullptr);
    EXPECT_FALSE(enc->kernel(nodir));
    EXPECT_NE(nodir.error().find("direction"), std::string::npos);
}
