// mask_fresnel_init: luminance of diffuse with independent brightness/contrast for mask and Fresnel r0.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/specular/mask_fresnel.h"
#include <algorithm>
#include <OpenImageIO/imagebufalgo.h>
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {
// A grey ramp 0..1 along x (so luminance = x/(w-1)), with a coloured row to check the Rec.709 weights.
OIIO::ImageBuf ramp(int w = 64, int h = 8) {
    return test::make_image(w, h, 3, [w](int x, int y, int c) {
        if (y == 0) return c == 1 ? 1.f : 0.f;  // pure green: luminance 0.7152
        return float(x) / float(w - 1);
    });
}
float at(const std::vector<float>& px, int w, int x, int y) {
    return px[size_t(y) * w + x];
}
}  // namespace

TEST(MaskFresnel, IdentityIsLuminance) {
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    ASSERT_TRUE(mask_fresnel_init(ramp(), {}, {}, mask, fresnel, error)) << error;
    ASSERT_EQ(mask.spec().nchannels, 1);
    ASSERT_EQ(fresnel.spec().width, 64);
    const auto m = read_pixels(mask);
    EXPECT_NEAR(at(m, 64, 10, 0), 0.7152f, 1e-5f);
    for (int x = 0; x < 64; ++x) EXPECT_NEAR(at(m, 64, x, 3), x / 63.f, 1e-6f);
    EXPECT_EQ(test::max_abs_diff(mask, fresnel), 0.f);
}

TEST(MaskFresnel, BrightnessContrastInvertBehave) {
    const Levels bright{0.2f, 1.f, false};
    const Levels contrast{0.f, 2.f, false};
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    ASSERT_TRUE(mask_fresnel_init(ramp(), bright, contrast, mask, fresnel, error)) << error;
    const auto m = read_pixels(mask), f = read_pixels(fresnel);
    for (int x = 0; x < 64; ++x) {
        const float y = x / 63.f;
        EXPECT_NEAR(at(m, 64, x, 4), std::min(1.f, y + 0.2f), 1e-6f);
        EXPECT_NEAR(at(f, 64, x, 4), std::clamp((y - 0.5f) * 2.f + 0.5f, 0.f, 1.f), 1e-6f);
    }
    // Contrast keeps 0.5 fixed and steepens the ramp; contrast 0 is flat.
    EXPECT_NEAR(apply_levels(0.5f, contrast), 0.5f, 1e-7f);
    EXPECT_GT(apply_levels(0.6f, contrast) - apply_levels(0.4f, contrast), 0.2f + 0.19f);
    EXPECT_FLOAT_EQ(apply_levels(0.9f, {0.1f, 0.f, false}), 0.6f);
    // Invert flips after clamping, and the two maps stay independent.
    const Levels inv{0.f, 1.f, true};
    ASSERT_TRUE(mask_fresnel_init(ramp(), {}, inv, mask, fresnel, error)) << error;
    const auto m2 = read_pixels(mask), f2 = read_pixels(fresnel);
    for (int x = 0; x < 64; ++x) EXPECT_NEAR(at(m2, 64, x, 5) + at(f2, 64, x, 5), 1.f, 1e-6f);
}

TEST(MaskFresnel, OutputsClampedToUnitRange) {
    // Out-of-range linear values (HDR highlights, negative from a colour transform) and strong settings.
    const auto img =
        test::make_image(32, 32, 3, [](int x, int y, int) { return (x - 8) * 0.3f + y * 0.01f; });
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    ASSERT_TRUE(mask_fresnel_init(img, {0.9f, 10.f, false}, {-0.9f, 20.f, true}, mask, fresnel, error))
        << error;
    for (const auto* im : {&mask, &fresnel}) {
        for (float v : read_pixels(*im)) {
            ASSERT_GE(v, 0.f);
            ASSERT_LE(v, 1.f);
        }
    }
    // A single channel image is taken as the luminance itself.
    const auto grey = test::make_image(4, 4, 1, [](int, int, int) { return 0.25f; });
    ASSERT_TRUE(mask_fresnel_init(grey, {}, {0.5f, 1.f, false}, mask, fresnel, error)) << error;
    EXPECT_FLOAT_EQ(read_pixels(mask)[0], 0.25f);
    EXPECT_FLOAT_EQ(read_pixels(fresnel)[0], 0.75f);
}

TEST(MaskFresnel, BadInputIsAnError) {
    auto img = ramp();
    const float nan[3] = {0.f, std::nanf(""), 0.f};
    img.setpixel(5, 6, nan, 3);
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    EXPECT_FALSE(mask_fresnel_init(img, {}, {}, mask, fresnel, error));
    EXPECT_NE(error.find("NaN"), std::string::npos);
    EXPECT_NE(error.find("row 6"), std::string::npos);
    const float inf[3] = {INFINITY, 0.f, 0.f};
    auto img2 = ramp();
    img2.setpixel(1, 1, inf, 3);
    EXPECT_FALSE(mask_fresnel_init(img2, {}, {}, mask, fresnel, error));
    EXPECT_FALSE(mask_fresnel_init(ramp(), {0.f, -1.f, false}, {}, mask, fresnel, error));
    EXPECT_NE(error.find("contrast"), std::string::npos);
    EXPECT_FALSE(mask_fresnel_init(OIIO::ImageBuf(), {}, {}, mask, fresnel, error));
}

TEST(MaskFresnel, Node) {
    const NodeDecl* d = Registry::global().find("mask_fresnel_init");
    ASSERT_NE(d, nullptr);
    std::map<std::string, std::vector<Value>> in{{"diffuse", {make_image(ramp())}}};
    NodeContext ctx(*d, "mf", in, {{"mask_brightness", 0.1}, {"fresnel_invert", true}}, {}, nullptr);
    ASSERT_TRUE(d->kernel(ctx)) << ctx.error();
    const auto m = read_pixels(*ctx.outputs().at("mask").shared<OIIO::ImageBuf>());
    const auto f = read_pixels(*ctx.outputs().at("fresnel").shared<OIIO::ImageBuf>());
    EXPECT_NEAR(at(m, 64, 21, 2), 21 / 63.f + 0.1f, 1e-6f);
    EXPECT_NEAR(at(f, 64, 21, 2), 1.f - 21 / 63.f, 1e-6f);
}

// A dark photo (linear luminance ~0.01..0.05, as real photos are) clamps to a constant with fixed levels;
// normalisation stretches it to use the whole range, and keeps the order of pixels.
TEST(MaskFresnel, NormalizeStretchesADarkPhoto) {
    using namespace matgraph;
    OIIO::ImageBuf dark(OIIO::ImageSpec(64, 64, 3, OIIO::TypeDesc::FLOAT));
    std::vector<float> px(64 * 64 * 3);
    for (int i = 0; i < 64 * 64; ++i)
        for (int c = 0; c < 3; ++c) px[i * 3 + c] = 0.01f + 0.04f * float(i) / (64 * 64 - 1);
    dark.set_pixels(dark.roi(), OIIO::TypeDesc::FLOAT, px.data());
    const nodes::Levels identity{};
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    ASSERT_TRUE(nodes::mask_fresnel_init(dark, identity, identity, mask, fresnel, error, false)) << error;
    std::vector<float> m(64 * 64);
    mask.get_pixels(mask.roi(), OIIO::TypeDesc::FLOAT, m.data());
    EXPECT_LT(*std::max_element(m.begin(), m.end()), 0.06f);  // stays dark without normalisation
    ASSERT_TRUE(nodes::mask_fresnel_init(dark, identity, identity, mask, fresnel, error, true)) << error;
    mask.get_pixels(mask.roi(), OIIO::TypeDesc::FLOAT, m.data());
    EXPECT_LT(m.front(), 0.02f);
    EXPECT_GT(m.back(), 0.98f);
    EXPECT_NEAR(m[64 * 32], 0.5f, 0.03f);
    for (size_t i = 1; i < m.size(); ++i) ASSERT_GE(m[i], m[i - 1]);
    // A flat image has no range: normalisation leaves it alone instead of dividing by zero.
    OIIO::ImageBuf flat(OIIO::ImageSpec(8, 8, 1, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::fill(flat, {0.3f});
    ASSERT_TRUE(nodes::mask_fresnel_init(flat, identity, identity, mask, fresnel, error, true)) << error;
    std::vector<float> f(64);
    mask.get_pixels(mask.roi(), OIIO::TypeDesc::FLOAT, f.data());
    for (float v : f) EXPECT_NEAR(v, 0.3f, 1e-6f);
}
