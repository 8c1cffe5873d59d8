// segmentation_to_index: k-means in CIELAB on synthetic images with known colour regions.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <map>

#include <tbb/global_control.h>

#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/specular/segmentation.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

// Four flat linear colours (far apart in Lab: no three of them explain 90% of the variance) + mild
// deterministic noise, on diagonal bands of about equal area with unequal widths, so a wrong assignment
// shows.
const std::array<std::array<float, 3>, 4> kColours{{
    {0.35f, 0.03f, 0.03f},  // red, L* 37
    {0.04f, 0.30f, 0.04f},  // green, L* 55
    {0.03f, 0.05f, 0.50f},  // blue, L* 34
    {0.85f, 0.85f, 0.85f},  // light grey, L* 94
}};

int truth(int x, int y) {
    return ((x / 13) + (y / 9)) % 4;
}

float noise(int x, int y, int c) {
    uint32_t h = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u ^ uint32_t(c) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (float(h & 0xffff) / 65535.f - 0.5f) * 0.02f;  // +-0.01
}

OIIO::ImageBuf four_regions(int w = 128, int h = 128) {
    return test::make_image(w, h, 3,
                            [](int x, int y, int c) { return kColours[truth(x, y)][c] + noise(x, y, c); });
}

std::vector<float> pixels(const OIIO::ImageBuf& img) {
    return read_pixels(img);
}

// Fraction of pixels whose label equals the truth under the best one-to-one mapping (majority per class,
// which must be a permutation).
double agreement(const OIIO::ImageBuf& labels, int w, int h, int k) {
    const auto lab = pixels(labels);
    std::vector<std::vector<int>> conf(4, std::vector<int>(k, 0));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) conf[truth(x, y)][int(lab[size_t(y) * w + x])]++;
    std::vector<int> map(4);
    std::vector<bool> used(k, false);
    for (int t = 0; t < 4; ++t) {
        map[t] = int(std::max_element(conf[t].begin(), conf[t].end()) - conf[t].begin());
        if (used[map[t]]) return 0.0;  // two regions merged into one class
        used[map[t]] = true;
    }
    int good = 0;
    for (int t = 0; t < 4; ++t) good += conf[t][map[t]];
    return double(good) / (w * h);
}

void expect_weights_sum_to_one(const OIIO::ImageBuf& index, int k) {
    ASSERT_EQ(index.spec().nchannels, k);
    const auto w = pixels(index);
    float worst = 0.f;
    float lo = 1.f;
    for (size_t i = 0; i < w.size() / k; ++i) {
        float s = 0.f;
        for (int c = 0; c < k; ++c) {
            s += w[i * k + c];
            lo = std::min(lo, w[i * k + c]);
        }
        worst = std::max(worst, std::abs(s - 1.f));
    }
    EXPECT_LT(worst, 1e-5f);
    EXPECT_GE(lo, 0.f);
}

float lum(const float* rgb) {
    return 0.2126f * rgb[0] + 0.7152f * rgb[1] + 0.0722f * rgb[2];
}

}  // namespace

TEST(Segmentation, LabConversionKnownValues) {
    const auto white = linear_rgb_to_lab(1.f, 1.f, 1.f);
    EXPECT_NEAR(white[0], 100.f, 0.01f);
    EXPECT_NEAR(white[1], 0.f, 0.01f);
    EXPECT_NEAR(white[2], 0.f, 0.01f);
    const auto grey = linear_rgb_to_lab(0.18f, 0.18f, 0.18f);
    EXPECT_NEAR(grey[0], 49.5f, 0.1f);  // middle grey
    const auto red = linear_rgb_to_lab(1.f, 0.f, 0.f);
    EXPECT_NEAR(red[0], 53.24f, 0.05f);
    EXPECT_NEAR(red[1], 80.09f, 0.1f);
    EXPECT_NEAR(red[2], 67.20f, 0.1f);
    const auto black = linear_rgb_to_lab(0.f, 0.f, 0.f);
    EXPECT_NEAR(black[0], 0.f, 1e-4f);
}

TEST(Segmentation, FindsFourKnownRegions) {
    const auto img = four_regions();
    SegmentationOptions o;
    o.k = 4;
    o.max_samples = 5000;  // subsampled: exercises the sample-then-assign path
    SegmentationResult r;
    std::string error;
    ASSERT_TRUE(segmentation_to_index(img, o, r, error)) << error;
    EXPECT_EQ(r.k, 4);
    EXPECT_GT(agreement(r.labels, 128, 128, 4), 0.99);
    EXPECT_GT(r.explained, 0.95f);
    expect_weights_sum_to_one(r.index, 4);
    // Hard weights are one-hot on the label.
    const auto w = pixels(r.index), l = pixels(r.labels);
    for (size_t i = 0; i < l.size(); ++i) ASSERT_EQ(w[i * 4 + int(l[i])], 1.f);
}

TEST(Segmentation, ClassesOrderedByLuminance) {
    const auto img = four_regions();
    SegmentationOptions o;
    o.k = 4;
    SegmentationResult r;
    std::string error;
    ASSERT_TRUE(segmentation_to_index(img, o, r, error)) << error;
    for (int c = 1; c < r.k; ++c) EXPECT_LT(r.centres_lab[c - 1][0], r.centres_lab[c][0]);
    // The palette agrees: darkest first, and class 3 is the light grey band.
    const auto pal = pixels(r.palette);
    ASSERT_EQ(r.palette.spec().width, 4);
    for (int c = 1; c < 4; ++c) EXPECT_LT(lum(&pal[(c - 1) * 3]), lum(&pal[c * 3]));
    const auto l = pixels(r.labels);
    EXPECT_EQ(int(l[39]), 3);  // pixel (39, 0) is light grey
    EXPECT_EQ(int(l[0]), 1);   // pixel (0, 0) is red: the second darkest after blue
    EXPECT_NEAR(pal[9], kColours[3][0], 0.01f);
}

TEST(Segmentation, DeterministicAcrossRunsAndThreadCounts) {
    const auto img = four_regions();
    SegmentationOptions o;
    o.k = 5;                // one class more than regions: the split of a region depends on every reduction
    o.max_samples = 12000;  // several reduction chunks
    o.feather = 3.f;
    auto run = [&](int threads) {
        tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
        SegmentationResult r;
        std::string error;
        EXPECT_TRUE(segmentation_to_index(img, o, r, error)) << error;
        return r;
    };
    const SegmentationResult a = run(1), b = run(2), c = run(2);
    const auto ia = pixels(a.index), ib = pixels(b.index), ic = pixels(c.index);
    ASSERT_EQ(ia.size(), ib.size());
    EXPECT_EQ(0, std::memcmp(ia.data(), ib.data(), ia.size() * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(ib.data(), ic.data(), ib.size() * sizeof(float)));
    for (int k = 0; k < 5; ++k)
        for (int j = 0; j < 3; ++j) EXPECT_EQ(a.centres_lab[k][j], b.centres_lab[k][j]);
    // A different seed is allowed to differ but must still be a valid segmentation.
    o.seed = 99;
    const SegmentationResult d = run(2);
    expect_weights_sum_to_one(d.index, 5);
}

TEST(Segmentation, RestartsNeverWorse) {
    // A smooth colour ramp has no natural clusters, so starts differ; the first start is the single-start
    // run, so keeping the best can only raise the explained variance.
    const auto ramp = test::make_image(96, 64, 3, [](int x, int y, int c) {
        return c == 0 ? x / 95.f : c == 1 ? y / 63.f : 0.5f * (x + y) / 159.f;
    });
    SegmentationOptions o;
    o.k = 6;
    SegmentationResult one, many;
    std::string error;
    ASSERT_TRUE(segmentation_to_index(ramp, o, one, error)) << error;
    o.restarts = 4;
    ASSERT_TRUE(segmentation_to_index(ramp, o, many, error)) << error;
    EXPECT_GE(many.explained, one.explained);
    o.restarts = 0;
    EXPECT_FALSE(segmentation_to_index(ramp, o, many, error));
    EXPECT_NE(error.find("restarts"), std::string::npos);
}

TEST(Segmentation, FeatheredAndSmoothedWeightsSumToOne) {
    const auto img = four_regions();
    SegmentationOptions o;
    o.k = 4;
    o.feather = 30.f;  // the nearest other colour is >= 72 Delta E away: weights well below 1
    SegmentationResult soft;
    std::string error;
    ASSERT_TRUE(segmentation_to_index(img, o, soft, error)) << error;
    expect_weights_sum_to_one(soft.index, 4);
    // Feathered weights are soft, but the largest weight stays on the label.
    const auto w = pixels(soft.index), l = pixels(soft.labels);
    size_t soft_pixels = 0;
    for (size_t i = 0; i < l.size(); ++i) {
        const float* wi = &w[i * 4];
        EXPECT_EQ(int(std::max_element(wi, wi + 4) - wi), int(l[i]));
        if (wi[int(l[i])] < 0.95f) ++soft_pixels;
    }
    EXPECT_EQ(soft_pixels, l.size());

    o.feather = 0.f;
    o.smooth_radius = 3;
    SegmentationResult smooth;
    ASSERT_TRUE(segmentation_to_index(img, o, smooth, error)) << error;
    expect_weights_sum_to_one(smooth.index, 4);
    // Smoothing mixes weights at region borders only: a pixel deep inside a band stays one-hot.
    const auto ws = pixels(smooth.index);
    size_t mixed = 0;
    for (size_t i = 0; i < ws.size() / 4; ++i)
        if (*std::max_element(&ws[i * 4], &ws[i * 4 + 4]) < 0.99f) ++mixed;
    EXPECT_GT(mixed, 100u);
    EXPECT_FLOAT_EQ(*std::max_element(&ws[(4 * 128 + 6) * 4], &ws[(4 * 128 + 6) * 4 + 4]), 1.f);
}

TEST(Segmentation, AutoKPicksFour) {
    const auto img = four_regions();
    SegmentationOptions o;
    o.auto_k = true;
    o.explained = 0.9f;
    SegmentationResult r;
    std::string error;
    ASSERT_TRUE(segmentation_to_index(img, o, r, error)) << error;
    EXPECT_EQ(r.k, 4);
    ASSERT_EQ(r.explained_by_k.size(), 4u);
    EXPECT_LT(r.explained_by_k[2], 0.9f);
    EXPECT_GE(r.explained_by_k[3], 0.9f);
    EXPECT_GT(agreement(r.labels, 128, 128, 4), 0.99);
    // A flat image is explained by one class.
    const auto flat = test::make_image(32, 32, 3, [](int, int, int) { return 0.4f; });
    ASSERT_TRUE(segmentation_to_index(flat, o, r, error)) << error;
    EXPECT_EQ(r.k, 1);
    expect_weights_sum_to_one(r.index, 1);
}

TEST(Segmentation, DegenerateAndBadInput) {
    std::string error;
    SegmentationResult r;
    SegmentationOptions o;
    // More classes than colours: no NaN, weights still sum to 1.
    const auto flat = test::make_image(16, 16, 3, [](int, int, int) { return 0.2f; });
    o.k = 4;
    o.feather = 2.f;
    ASSERT_TRUE(segmentation_to_index(flat, o, r, error)) << error;
    EXPECT_TRUE(all_finite(r.index));
    expect_weights_sum_to_one(r.index, 4);

    auto bad = four_regions(16, 16);
    const float nan = std::nanf("");
    bad.setpixel(3, 4, &nan, 1);
    EXPECT_FALSE(segmentation_to_index(bad, o, r, error));
    EXPECT_NE(error.find("NaN"), std::string::npos);
    o.k = 9;
    EXPECT_FALSE(segmentation_to_index(flat, o, r, error));
    EXPECT_NE(error.find("'k'"), std::string::npos);
    o.k = 2;
    EXPECT_FALSE(segmentation_to_index(OIIO::ImageBuf(), o, r, error));
}

TEST(Segmentation, Node) {
    const NodeDecl* d = Registry::global().find("segmentation_to_index");
    ASSERT_NE(d, nullptr);
    std::map<std::string, std::vector<Value>> in{{"diffuse", {make_image(four_regions())}}};
    NodeContext ctx(*d, "seg", in, {{"k", 4}, {"mode", "feathered"}, {"feather", 4.0}}, {}, nullptr);
    ASSERT_TRUE(d->kernel(ctx)) << ctx.error();
    const auto idx = ctx.outputs().at("index").shared<OIIO::ImageBuf>();
    ASSERT_TRUE(idx);
    expect_weights_sum_to_one(*idx, 4);
    const auto labels = ctx.outputs().at("labels").shared<OIIO::ImageBuf>();
    EXPECT_GT(agreement(*labels, 128, 128, 4), 0.99);
    EXPECT_EQ(ctx.outputs().at("palette").shared<OIIO::ImageBuf>()->spec().width, 4);

    NodeContext missing(*d, "seg", {}, nlohmann::json::object(), {}, nullptr);
    EXPECT_FALSE(d->kernel(missing));
    EXPECT_NE(missing.error().find("diffuse"), std::string::npos);
}
