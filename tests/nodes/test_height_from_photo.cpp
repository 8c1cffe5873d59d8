// height_from_photo (nodes/height/height_from_photo.h): each estimator on synthetic photos the test makes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/math.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/height/height_from_photo.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

constexpr int kSize = 128;

// Bumps of a 16-texel period (exactly periodic on 128).
float bumps(int x, int y) {
    return 0.5f + 0.25f * std::sin(kTwoPi * x / 16.f) * std::cos(kTwoPi * y / 16.f);
}

// Deterministic per-texel noise in [0, 1).
float hash01(int x, int y) {
    uint32_t v = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u;
    v ^= v >> 13, v *= 0x5bd1e995u, v ^= v >> 15;
    return float(v & 0xffffu) / 65536.f;
}

std::vector<float> field(float (*f)(int, int)) {
    std::vector<float> v(size_t(kSize) * kSize);
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) v[size_t(y) * kSize + x] = f(x, y);
    return v;
}

double corr_with(const OIIO::ImageBuf& height, float (*truth)(int, int)) {
    return pearson_correlation(read_pixels(height), field(truth));
}

}  // namespace

// The bumps lit unevenly (a smooth, periodic falloff from 1 to 0.2): the band-pass drops the lighting with
// the residual above its coarsest band; plain luminance keeps it.
TEST(HeightFromPhoto, BandpassRemovesUnevenLighting) {
    const auto photo = test::make_image(kSize, kSize, 3, [](int x, int y, int) {
        const float light = 0.6f + 0.4f * std::cos(kTwoPi * x / kSize);
        return light * (0.3f + 0.6f * bumps(x, y));
    });
    OIIO::ImageBuf plain, band;
    std::string e;
    ASSERT_TRUE(grayscale_to_height(photo, plain, GrayToHeightOptions{}, e)) << e;
    BandpassOptions o;
    o.bands = 3;  // coarsest band at sigma 4 px: the 128 px lighting wave lies above it
    ASSERT_TRUE(bandpass_height(photo, band, o, false, e)) << e;
    const double r_plain = corr_with(plain, bumps), r_band = corr_with(band, bumps);
    EXPECT_GT(r_band, 0.9) << r_band;
    EXPECT_GT(r_band, r_plain + 0.1) << r_band << " vs " << r_plain;
    // 1 channel, 0..1, deterministic.
    ASSERT_EQ(band.spec().nchannels, 1);
    const auto px = read_pixels(band);
    EXPECT_GE(*std::min_element(px.begin(), px.end()), 0.f);
    EXPECT_LE(*std::max_element(px.begin(), px.end()), 1.f);
    OIIO::ImageBuf again;
    ASSERT_TRUE(bandpass_height(photo, again, o, false, e));
    EXPECT_EQ(read_pixels(again), px);
}

// Fine albedo noise over coarse bumps: a positive slope weighs the coarse bands up and finds the bumps.
TEST(HeightFromPhoto, BandWeightsFavourTheScaleOfTheRelief) {
    const auto photo = test::make_image(kSize, kSize, 1, [](int x, int y, int) {
        return 0.2f + 0.4f * bumps(x, y) + 0.4f * hash01(x, y);
    });
    BandpassOptions coarse, fine;
    coarse.bands = fine.bands = 4;
    coarse.slope = 1.f;
    fine.slope = -0.5f;
    OIIO::ImageBuf hc, hf;
    std::string e;
    ASSERT_TRUE(bandpass_height(photo, hc, coarse, false, e)) << e;
    ASSERT_TRUE(bandpass_height(photo, hf, fine, false, e)) << e;
    const double rc = corr_with(hc, bumps), rf = corr_with(hf, bumps);
    EXPECT_GT(rc, 0.6) << rc;  // the noise is strong: 0.4 against the bumps' 0.1 amplitude
    EXPECT_GT(rc, rf + 0.3) << rc << " vs " << rf;
    // Explicit weights replace the slope: one band only is that band.
    BandpassOptions one;
    one.bands = 3;
    one.weights = {0.f, 0.f, 1.f};
    ASSERT_TRUE(bandpass_height(photo, hc, one, false, e)) << e;
    one.weights = {1.f, 0.f};
    EXPECT_FALSE(bandpass_height(photo, hc, one, false, e));
    EXPECT_NE(e.find("weights"), std::string::npos) << e;
}

// Shaded bumps on a checkerboard of two colours (different luminance too): the albedo's steps follow the
// chromaticity, which the guided filter removes; the plain band-pass keeps them.
TEST(HeightFromPhoto, IntrinsicRemovesColouredAlbedo) {
    const auto photo = test::make_image(kSize, kSize, 3, [](int x, int y, int c) {
        const bool red = ((x / 24) + (y / 24)) % 2 == 0;
        const float albedo_red[3] = {0.8f, 0.3f, 0.2f}, albedo_blue[3] = {0.15f, 0.25f, 0.9f};
        const float shading = 0.4f + 0.6f * bumps(x, y);
        return shading * (red ? albedo_red[c] : albedo_blue[c]);
    });
    BandpassOptions b;
    b.bands = 3;
    b.slope = 0.5f;
    b.log_offset = 0.02f;  // both in log luminance: only the albedo removal differs
    IntrinsicOptions io;
    io.chroma_tolerance = 0.02f;
    io.chroma_sigma = 8.f;  // windows wide enough to see both colours near each edge
    OIIO::ImageBuf hi, hb;
    std::string e;
    ASSERT_TRUE(intrinsic_height(photo, hi, io, b, false, e)) << e;
    ASSERT_TRUE(bandpass_height(photo, hb, b, false, e)) << e;
    const double ri = corr_with(hi, bumps), rb = corr_with(hb, bumps);
    EXPECT_GT(ri, 0.95) << ri;
    EXPECT_GT(ri, rb + 0.15) << ri << " vs " << rb;
}

TEST(HeightFromPhoto, MethodsAndErrors) {
    const auto photo = test::make_image(32, 16, 3, [](int x, int y, int c) { return 0.1f + 0.02f * (x ^ y) + 0.1f * c; });
    PhotoHeightOptions o;
    o.method = PhotoHeightMethod::grayscale;
    o.grayscale.highpass = true;
    OIIO::ImageBuf a, b;
    std::string e;
    ASSERT_TRUE(height_from_photo(photo, a, o, e)) << e;
    ASSERT_TRUE(grayscale_to_height(photo, b, o.grayscale, e)) << e;
    EXPECT_EQ(read_pixels(a), read_pixels(b));  // the paper's method is grayscale_to_height itself
    o.method = PhotoHeightMethod::bandpass;
    o.invert = true;
    ASSERT_TRUE(height_from_photo(photo, a, o, e)) << e;
    o.invert = false;
    ASSERT_TRUE(height_from_photo(photo, b, o, e)) << e;
    const auto pa = read_pixels(a), pb = read_pixels(b);
    for (size_t i = 0; i < pa.size(); ++i) ASSERT_FLOAT_EQ(pa[i], 1.f - pb[i]);

    PhotoHeightMethod m;
    EXPECT_TRUE(parse_photo_height_method("intrinsic", m));
    EXPECT_EQ(m, PhotoHeightMethod::intrinsic);
    EXPECT_FALSE(parse_photo_height_method("magic", m));
    const auto nan = test::make_image(8, 8, 3, [](int x, int, int) { return x == 3 ? NAN : 0.5f; });
    EXPECT_FALSE(bandpass_height(nan, a, BandpassOptions{}, false, e));
    EXPECT_NE(e.find("NaN"), std::string::npos);
    EXPECT_FALSE(intrinsic_height(OIIO::ImageBuf(), a, IntrinsicOptions{}, BandpassOptions{}, false, e));
    BandpassOptions bad;
    bad.bands = 0;
    EXPECT_FALSE(bandpass_height(photo, a, bad, false, e));
}

TEST(HeightFromPhoto, Node) {
    const NodeDecl* d = Registry::global().find("height_from_photo");
    ASSERT_NE(d, nullptr);
    const auto photo = std::make_shared<const OIIO::ImageBuf>(
        test::make_image(kSize, kSize, 3, [](int x, int y, int) { return 0.2f + 0.6f * bumps(x, y); }));
    for (const char* method : {"grayscale", "bandpass", "intrinsic"}) {
        NodeContext ctx(*d, "height_from_photo", {{"image", {make_image(photo)}}}, {{"method", method}},
                        std::filesystem::path{}, nullptr);
        ASSERT_TRUE(d->kernel(ctx)) << method << ": " << ctx.error();
        const OIIO::ImageBuf* h = ctx.outputs()["height"].get<OIIO::ImageBuf>();
        ASSERT_NE(h, nullptr) << method;
        EXPECT_GT(corr_with(*h, bumps), 0.9) << method;
    }
}

// The pyramid band-pass against the reference from exact Gaussians, band by band, on noise (every scale
// present) and on a 96 x 80 plane that halves only to 48 x 40 and 24 x 20 (the exact blurs take over below).
TEST(HeightFromPhoto, PyramidBandsAgreeWithExactGaussians) {
    for (const auto& [w, h] : {std::pair{128, 128}, std::pair{96, 80}}) {
        std::vector<float> noise(size_t(w) * h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) noise[size_t(y) * w + x] = hash01(x, y);
        for (int k = 0; k < 6; ++k) {
            BandpassOptions o;
            o.bands = 6;
            o.log_offset = 0.f;
            o.weights.assign(6, 0.f);
            o.weights[size_t(k)] = 1.f;
            std::vector<float> fast = noise, exact = noise;
            bandpass_pixels(fast, w, h, o);
            o.exact = true;
            bandpass_pixels(exact, w, h, o);
            double diff = 0, energy = 0;
            for (size_t i = 0; i < fast.size(); ++i)
                diff += double(fast[i] - exact[i]) * (fast[i] - exact[i]), energy += double(exact[i]) * exact[i];
            const double rel = std::sqrt(diff / energy);
            EXPECT_LT(rel, 0.08) << w << "x" << h << " band " << k;
            EXPECT_GT(pearson_correlation(fast, exact), 0.995) << w << "x" << h << " band " << k;
        }
        // All bands with weight 1 telescope to the signal minus its coarsest blur, constants vanish.
        BandpassOptions all;
        all.bands = 4, all.slope = 0.f, all.log_offset = 0.f;
        std::vector<float> flat(size_t(w) * h, 0.7f);
        bandpass_pixels(flat, w, h, all);
        for (float v : flat) ASSERT_NEAR(v, 0.f, 1e-5f);
    }
}

// blur, brightness and contrast edit the bandpass/intrinsic height as grayscale_to_height's edit its own.
TEST(HeightFromPhoto, EditsApplyToEveryMethod) {
    const auto photo = test::make_image(kSize, kSize, 3, [](int x, int y, int) { return 0.2f + 0.6f * bumps(x, y); });
    PhotoHeightOptions o;
    OIIO::ImageBuf plain, edited;
    std::string e;
    ASSERT_TRUE(height_from_photo(photo, plain, o, e)) << e;
    o.contrast = 1.f, o.brightness = 0.1f;
    ASSERT_TRUE(height_from_photo(photo, edited, o, e)) << e;
    const auto a = read_pixels(plain), b = read_pixels(edited);
    for (size_t i = 0; i < a.size(); ++i) ASSERT_FLOAT_EQ(b[i], std::clamp((a[i] - 0.5f) * 2.f + 0.5f + 0.1f, 0.f, 1.f));
    o.contrast = o.brightness = 0.f;
    o.blur = 2.f;
    ASSERT_TRUE(height_from_photo(photo, edited, o, e)) << e;
    std::vector<float> blurred = a;
    blur_pixels(blurred, kSize, kSize, 1, 2.f, Border::wrap);
    EXPECT_EQ(read_pixels(edited), blurred);
    o.contrast = -2.f;
    EXPECT_FALSE(height_from_photo(photo, edited, o, e));
    EXPECT_NE(e.find("contrast"), std::string::npos) << e;
}
