// Tests of nodes/image/image_edit: each edit does what its doc says on synthetic images.
#include <gtest/gtest.h>

#include <cmath>

#include "graph/evaluator.h"
#include "nodes/common.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

OIIO::ImageBuf noise_image(int w, int h, int c, uint32_t seed = 1) {
    return test::make_image(w, h, c, [=](int x, int y, int ch) mutable {
        uint32_t v = uint32_t(x * 73856093u) ^ uint32_t(y * 19349663u) ^ uint32_t(ch * 83492791u) ^ seed;
        v = v * 1664525u + 1013904223u;
        v ^= v >> 13;
        v *= 0x5bd1e995u;
        v ^= v >> 15;
        return float(v % 10000u) / 9999.f;
    });
}

std::vector<double> channel_means(const OIIO::ImageBuf& img) {
    const auto p = read_pixels(img);
    const int c = img.spec().nchannels;
    std::vector<double> m(c, 0.0);
    for (size_t i = 0; i < p.size(); ++i) m[i % c] += p[i];
    for (double& v : m) v /= double(p.size() / c);
    return m;
}

float hue_of(const float* p) {
    const float mx = std::max({p[0], p[1], p[2]}), mn = std::min({p[0], p[1], p[2]}), d = mx - mn;
    if (d <= 0) return 0;
    float h = mx == p[0] ? (p[1] - p[2]) / d : (mx == p[1] ? 2 + (p[2] - p[0]) / d : 4 + (p[0] - p[1]) / d);
    h /= 6;
    return h < 0 ? h + 1 : h;
}

// Distance between hues on the circle, in turns.
float hue_dist(float a, float b) {
    float d = std::abs(a - b);
    return std::min(d, 1 - d);
}

void hsv_rgb(float h, float* rgb) {
    h = (h - std::floor(h)) * 6;
    const int i = std::min(5, int(h));
    const float f = h - i;
    const float t[6][3] = {{1, f, 0}, {1 - f, 1, 0}, {0, 1, f}, {0, 1 - f, 1}, {f, 0, 1}, {1, 0, 1 - f}};
    for (int c = 0; c < 3; ++c) rgb[c] = t[i][c];
}

}  // namespace

TEST(ImageEdit, InvertTwiceIsIdentityAndKeepsAlpha) {
    auto img = noise_image(17, 9, 4);
    OIIO::ImageBuf a, b;
    std::string err;
    ASSERT_TRUE(invert(img, a, err));
    ASSERT_TRUE(invert(a, b, err));
    EXPECT_LT(test::max_abs_diff(img, b), 1e-6f);
    const auto p = read_pixels(img), q = read_pixels(a);
    EXPECT_NEAR(q[0], 1 - p[0], 1e-6f);
    EXPECT_EQ(q[3], p[3]);  // alpha
}

TEST(ImageEdit, BrightnessContrastFormula) {
    auto img = test::make_image(3, 1, 1, [](int x, int, int) { return 0.25f * (x + 1); });  // .25 .5 .75
    OIIO::ImageBuf out;
    std::string err;
    ASSERT_TRUE(brightness_contrast(img, out, 0.1f, 1.f, err));
    const auto p = read_pixels(out);
    EXPECT_NEAR(p[0], 0.1f, 1e-6f);
    EXPECT_NEAR(p[1], 0.6f, 1e-6f);
    EXPECT_NEAR(p[2], 1.1f, 1e-6f);  // no clamping
    EXPECT_FALSE(brightness_contrast(img, out, 0.f, -2.f, err));
}

TEST(ImageEdit, LevelsMapsBlackWhiteAndGamma) {
    auto img = test::make_image(5, 1, 1, [](int x, int, int) { return std::vector<float>{0.1f, 0.2f, 0.35f, 0.8f, 0.9f}[x]; });
    LevelsOptions o;
    o.in_black = 0.2f;
    o.in_white = 0.8f;
    o.gamma = 2.f;
    o.out_black = 0.1f;
    o.out_white = 0.9f;
    OIIO::ImageBuf out;
    std::string err;
    ASSERT_TRUE(levels(img, out, o, err));
    const auto p = read_pixels(out);
    EXPECT_NEAR(p[0], 0.1f, 1e-6f);                                 // below in_black clamps
    EXPECT_NEAR(p[1], 0.1f, 1e-6f);                                 // in_black -> out_black
    EXPECT_NEAR(p[2], 0.1f + 0.8f * std::sqrt(0.25f), 1e-5f);      // t = 0.25, gamma 2
    EXPECT_NEAR(p[3], 0.9f, 1e-6f);                                 // in_white -> out_white
    EXPECT_NEAR(p[4], 0.9f, 1e-6f);
    o.in_white = o.in_black;
    EXPECT_FALSE(levels(img, out, o, err));
}

TEST(ImageEdit, CurvesMonotoneCubicThroughPointsWithoutOvershoot) {
    Curve c;
    c.points = {{0.f, 0.f}, {0.3f, 0.6f}, {0.35f, 0.62f}, {1.f, 1.f}};
    float prev = -1;
    for (int i = 0; i <= 1000; ++i) {
        const float y = eval_curve(c, i / 1000.f);
        ASSERT_GE(y, prev - 1e-6f);  // monotone data -> monotone curve
        ASSERT_LE(y, 1.f + 1e-6f);
        prev = y;
    }
    EXPECT_NEAR(eval_curve(c, 0.3f), 0.6f, 1e-6f);
    EXPECT_NEAR(eval_curve(c, 0.35f), 0.62f, 1e-6f);
    EXPECT_NEAR(eval_curve(c, -1.f), 0.f, 1e-6f);
    Curve lin;
    lin.points = {{0.f, 1.f}, {0.5f, 0.f}, {1.f, 0.5f}};
    lin.interpolation = "linear";
    EXPECT_NEAR(eval_curve(lin, 0.25f), 0.5f, 1e-6f);
    EXPECT_NEAR(eval_curve(lin, 0.75f), 0.25f, 1e-6f);

    auto img = noise_image(16, 16, 3);
    OIIO::ImageBuf out, id;
    std::string err;
    ASSERT_TRUE(curves(img, id, Curve{}, err));
    EXPECT_LT(test::max_abs_diff(img, id), 1e-5f);
    ASSERT_TRUE(curves(img, out, c, err));
    const auto p = read_pixels(img), q = read_pixels(out);
    for (size_t i = 0; i < p.size(); ++i) ASSERT_NEAR(q[i], eval_curve(c, p[i]), 2e-4f);
    Curve bad;
    bad.interpolation = "bezier";
    EXPECT_FALSE(curves(img, out, bad, err));
}

TEST(ImageEdit, BlurPreservesMeanOnWrapAndHasTheRightWidth) {
    auto img = noise_image(50, 40, 2);
    for (float sigma : {1.5f, 4.f, 20.f}) {  // 20 takes the three-box path
        OIIO::ImageBuf out;
        std::string err;
        BlurOptions o;
        o.sigma = sigma;
        ASSERT_TRUE(blur(img, out, o, err));
        const auto m0 = channel_means(img), m1 = channel_means(out);
        for (size_t c = 0; c < m0.size(); ++c) EXPECT_NEAR(m1[c], m0[c], 1e-5) << sigma;
    }
    // The impulse response's standard deviation is sigma, for both the exact and the box paths.
    for (float sigma : {2.f, 6.f, 12.f}) {
        const int N = 161;
        std::vector<float> px(size_t(N) * N, 0.f);
        px[size_t(80) * N + 80] = 1.f;
        blur_pixels(px, N, N, 1, sigma, Border::clamp);
        double sum = 0, var = 0;
        for (int y = 0; y < N; ++y)
            for (int x = 0; x < N; ++x) sum += px[size_t(y) * N + x], var += px[size_t(y) * N + x] * (x - 80.0) * (x - 80.0);
        EXPECT_NEAR(sum, 1.0, 1e-4);
        EXPECT_NEAR(std::sqrt(var / sum), sigma, 0.05 * sigma) << sigma;
    }
    // Wrap: an impulse in a corner spreads into the opposite corner; clamp does not.
    std::vector<float> w(64, 0.f), c(64, 0.f);
    w[0] = c[0] = 1.f;
    blur_pixels(w, 8, 8, 1, 1.f, Border::wrap);
    blur_pixels(c, 8, 8, 1, 1.f, Border::clamp);
    EXPECT_GT(w[63], 0.01f);
    EXPECT_LT(c[63], 1e-6f);
}

TEST(ImageEdit, SharpenKeepsFlatAreasAndSteepensEdges) {
    auto step = test::make_image(32, 8, 1, [](int x, int, int) { return x < 16 ? 0.2f : 0.8f; });
    OIIO::ImageBuf out;
    std::string err;
    ASSERT_TRUE(sharpen(step, out, 1.f, 1.f, Border::clamp, err));
    const auto p = read_pixels(out);
    EXPECT_NEAR(p[3], 0.2f, 1e-5f);   // far from the edge
    EXPECT_LT(p[15], 0.2f);            // undershoot before the edge
    EXPECT_GT(p[16], 0.8f);            // overshoot after it
}

TEST(ImageEdit, HsvNoiseIsDeterministicAndSeeded) {
    auto img = test::make_image(24, 24, 3, [](int x, int, int c) { return 0.3f + 0.02f * c + 0.01f * x; });
    HsvNoiseOptions o;
    o.hue = 0.1f;
    o.saturation = 0.2f;
    o.value = 0.1f;
    o.size = 3.f;
    o.seed = 7;
    OIIO::ImageBuf a, b, c, z;
    std::string err;
    ASSERT_TRUE(hsv_noise(img, a, o, err));
    ASSERT_TRUE(hsv_noise(img, b, o, err));
    EXPECT_EQ(test::max_abs_diff(a, b), 0.f);
    o.seed = 8;
    ASSERT_TRUE(hsv_noise(img, c, o, err));
    EXPECT_GT(test::max_abs_diff(a, c), 0.01f);
    EXPECT_TRUE(all_finite(a));
    HsvNoiseOptions none;
    ASSERT_TRUE(hsv_noise(img, z, none, err));
    EXPECT_LT(test::max_abs_diff(img, z), 1e-5f);
    EXPECT_FALSE(hsv_noise(test::make_image(4, 4, 1, [](int, int, int) { return 0.f; }), z, o, err));
}

TEST(ImageEdit, ResizeSizesAndConstants) {
    auto img = test::make_image(64, 32, 3, [](int, int, int c) { return 0.1f * (c + 1); });
    OIIO::ImageBuf out;
    std::string err;
    ResizeOptions o;
    o.width = 16;
    ASSERT_TRUE(resize(img, out, o, err)) << err;
    EXPECT_EQ(out.spec().width, 16);
    EXPECT_EQ(out.spec().height, 8);  // aspect kept
    const auto m = channel_means(out);
    EXPECT_NEAR(m[2], 0.3, 1e-4);
    o.width = 0;
    o.scale = 2.f;
    ASSERT_TRUE(resize(img, out, o, err));
    EXPECT_EQ(out.spec().width, 128);
    EXPECT_EQ(out.spec().height, 64);
    o.scale = 0.f;
    EXPECT_FALSE(resize(img, out, o, err));
}

TEST(ImageEdit, RotationModeKeepsHue099Next001NearZero) {
    // Columns alternate hue 0.99 and 0.01: neighbours on the circle. Averaging the hue (or angle) would give
    // 0.5; the (cos, sin) path keeps them at hue ~0.
    const int N = 16;
    auto img = test::make_image(N, N, 3, [](int x, int, int c) {
        float rgb[3];
        hsv_rgb((x % 2) ? 0.01f : 0.99f, rgb);
        return rgb[c];
    });
    std::string err;
    OIIO::ImageBuf small, blurred;
    ResizeOptions ro;
    ro.width = N / 4;
    ro.mode = FilterMode::rotation;
    ASSERT_TRUE(resize(img, small, ro, err)) << err;
    ASSERT_EQ(small.spec().nchannels, 3);
    BlurOptions bo;
    bo.sigma = 2.f;
    bo.mode = FilterMode::rotation;
    ASSERT_TRUE(blur(img, blurred, bo, err)) << err;
    for (const OIIO::ImageBuf* im : {&small, &blurred}) {
        const auto p = read_pixels(*im);
        for (size_t i = 0; i < p.size(); i += 3) ASSERT_LT(hue_dist(hue_of(&p[i]), 0.f), 0.02f) << i;
    }
    // Rotation mode needs a hue image.
    EXPECT_FALSE(blur(test::make_image(4, 4, 1, [](int, int, int) { return 0.f; }), blurred, bo, err));
    EXPECT_NE(err.find("rotation"), std::string::npos);
}

TEST(ImageEdit, MixOverChannelPickLuminance) {
    auto a = test::make_image(4, 4, 3, [](int, int, int) { return 0.2f; });
    auto b = test::make_image(4, 4, 3, [](int, int, int) { return 0.6f; });
    auto mask = test::make_image(4, 4, 1, [](int x, int, int) { return x < 2 ? 0.f : 1.f; });
    OIIO::ImageBuf out;
    std::string err;
    ASSERT_TRUE(mix(a, b, nullptr, 0.25f, out, err));
    EXPECT_NEAR(read_pixels(out)[0], 0.3f, 1e-6f);
    ASSERT_TRUE(mix(a, b, &mask, 1.f, out, err));
    auto p = read_pixels(out);
    EXPECT_NEAR(p[0], 0.2f, 1e-6f);
    EXPECT_NEAR(p[3 * 3], 0.6f, 1e-6f);
    EXPECT_FALSE(mix(a, test::make_image(5, 4, 3, [](int, int, int) { return 0.f; }), nullptr, 0.5f, out, err));
    EXPECT_NE(err.find("'b'"), std::string::npos) << err;

    auto fg = test::make_image(3, 1, 4, [](int x, int, int c) { return c == 3 ? 0.5f * x : 1.f; });
    auto bg = test::make_image(3, 1, 3, [](int, int, int) { return 0.f; });
    ASSERT_TRUE(over(fg, bg, out, err)) << err;
    p = read_pixels(out);
    ASSERT_EQ(out.spec().nchannels, 3);
    EXPECT_NEAR(p[0], 0.f, 1e-6f);
    EXPECT_NEAR(p[3], 0.5f, 1e-6f);
    EXPECT_NEAR(p[6], 1.f, 1e-6f);
    EXPECT_FALSE(over(bg, bg, out, err));  // no alpha on fg

    auto rgba = test::make_image(2, 2, 4, [](int, int, int c) { return 0.1f * (c + 1); });
    ASSERT_TRUE(channel_pick(rgba, "b,g,r", out, err)) << err;
    p = read_pixels(out);
    EXPECT_NEAR(p[0], 0.3f, 1e-6f);
    EXPECT_NEAR(p[2], 0.1f, 1e-6f);
    ASSERT_TRUE(channel_pick(rgba, "A", out, err)) << err;
    EXPECT_EQ(out.spec().nchannels, 1);
    EXPECT_NEAR(read_pixels(out)[0], 0.4f, 1e-6f);
    ASSERT_TRUE(channel_pick(rgba, "0, =0.75", out, err)) << err;
    EXPECT_NEAR(read_pixels(out)[1], 0.75f, 1e-6f);
    EXPECT_FALSE(channel_pick(rgba, "r,q", out, err));
    EXPECT_NE(err.find("'q'"), std::string::npos) << err;
    EXPECT_FALSE(channel_pick(rgba, "7", out, err));

    auto red = test::make_image(1, 1, 3, [](int, int, int c) { return c == 0 ? 1.f : 0.f; });
    ASSERT_TRUE(luminance(red, out, err));
    EXPECT_EQ(out.spec().nchannels, 1);
    EXPECT_NEAR(read_pixels(out)[0], 0.2126f, 1e-6f);
}

TEST(ImageEditNodes, EditChainThroughTheGraph) {
    test::TempDir dir("edit-nodes");
    std::string err;
    SaveOptions so;
    so.kind = ImageKind::data;
    ASSERT_TRUE(save_image(dir / "in.png", noise_image(32, 32, 3), so, err));
    GraphDocument doc;
    doc.base_dir = dir.path();
    auto& l = doc.add_node("l", "load_image");
    l.params["file"] = "in.png";
    l.params["kind"] = "data";
    doc.add_node("inv", "invert");
    doc.connect("l.image", "inv", "image");
    auto& r = doc.add_node("rs", "resize");
    r.params["width"] = 8;
    doc.connect("inv.image", "rs", "image");
    doc.add_node("lum", "luminance");
    doc.connect("rs.image", "lum", "image");
    Evaluator ev;
    EvalResults res;
    auto rep = ev.evaluate(doc, {"lum.image", "l.image"}, res);
    ASSERT_TRUE(rep.ok) << rep.summary();
    ImagePtr lum = res.at("lum.image").shared<OIIO::ImageBuf>();
    ImagePtr src = res.at("l.image").shared<OIIO::ImageBuf>();
    ASSERT_TRUE(lum && src);
    EXPECT_EQ(lum->spec().width, 8);
    EXPECT_EQ(lum->spec().nchannels, 1);
    // Mean luminance of the inverted image is 1 - mean luminance of the source.
    const auto ms = channel_means(*src);
    const double expect = 1.0 - (0.2126 * ms[0] + 0.7152 * ms[1] + 0.0722 * ms[2]);
    EXPECT_NEAR(channel_means(*lum)[0], expect, 0.01);
}
