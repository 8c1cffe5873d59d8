// Tests of nodes/interchange/normal_convention: premultiplied alpha and the Y convention of normal-map files.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/math.h"
#include "graph/evaluator.h"
#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "nodes/image/image_io.h"
#include "nodes/interchange/normal_convention.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {


// A height with a mixed derivative (h_uv != 0): bumps, as on most real surfaces.
OIIO::ImageBuf bumps(int n) {
    return test::make_image(n, n, 1, [n](int x, int y, int) {
        const double u = (x + 0.5) / n, v = 1.0 - (y + 0.5) / n;
        return float(0.5 + 0.25 * std::sin(2 * kPiD * 3 * u) * std::cos(2 * kPiD * 2 * v) +
                     0.1 * std::sin(2 * kPiD * (5 * u + 3 * v)));
    });
}

// A normal-map file (0..1, quantised to 8 bits like the files artists exchange) of `height`.
OIIO::ImageBuf file_of(const OIIO::ImageBuf& height, NormalConvention c, float depth = 0.05f) {
    SobelOptions o;
    o.depth = depth;
    o.convention = c;
    OIIO::ImageBuf n, e;
    std::string err;
    EXPECT_TRUE(sobel_normal(height, n, o, err)) << err;
    EXPECT_TRUE(normal_encode(n, e, err)) << err;
    auto px = read_pixels(e);
    for (auto& v : px) v = std::round(v * 255.f) / 255.f;
    return image_from_pixels(e.spec().width, e.spec().height, 3, px);
}

// rgb * alpha, alpha = height, quantised again (how three of the shared texture sets store their normals).
OIIO::ImageBuf premultiply(const OIIO::ImageBuf& file, const OIIO::ImageBuf& alpha) {
    auto px = read_pixels(file);
    const auto a = read_pixels(alpha);
    for (size_t i = 0; i < px.size(); ++i) px[i] = std::round(px[i] * a[i / 3] * 255.f) / 255.f;
    return image_from_pixels(file.spec().width, file.spec().height, 3, px);
}

NormalConventionReport detect(const OIIO::ImageBuf& file, const OIIO::ImageBuf* height = nullptr) {
    NormalConventionReport r;
    std::string err;
    EXPECT_TRUE(detect_normal_convention(file, height, {}, r, err)) << err;
    return r;
}

}  // namespace

TEST(NormalConvention, CurlTellsOpenGLFromDirectX) {
    const auto h = bumps(128);
    const auto gl = detect(file_of(h, NormalConvention::opengl));
    EXPECT_EQ(gl.convention, "opengl");
    EXPECT_EQ(gl.method, "curl");
    EXPECT_GT(gl.curl.score, 0.8);
    EXPECT_LT(gl.curl.energy_opengl, gl.curl.energy_directx);
    const auto dx = detect(file_of(h, NormalConvention::directx));
    EXPECT_EQ(dx.convention, "directx");
    EXPECT_LT(dx.curl.score, -0.8);
    EXPECT_FALSE(dx.undone);
    // The output is in the in-memory OpenGL frame whichever way the file was written.
    OIIO::ImageBuf ref;
    std::string err;
    SobelOptions o;
    o.depth = 0.05f;
    ASSERT_TRUE(sobel_normal(h, ref, o, err));
    EXPECT_LT(test::max_abs_diff(dx.normal, ref), 0.02f);
    EXPECT_LT(test::max_abs_diff(gl.normal, ref), 0.02f);
}

TEST(NormalConvention, AbstainsWithoutMixedDerivative) {
    // h = f(u) + g(v): its curl is zero read either way, so nothing tells the sign of Y.
    const auto h = test::make_image(128, 128, 1, [](int x, int y, int) {
        return float(0.5 + 0.2 * std::sin(2 * kPiD * 3 * (x + 0.5) / 128) + 0.2 * std::cos(2 * kPiD * 2 * (y + 0.5) / 128));
    });
    const auto r = detect(file_of(h, NormalConvention::opengl));
    EXPECT_EQ(r.convention, "unknown");
    EXPECT_FALSE(r.curl.decided);
    EXPECT_LT(std::abs(r.curl.score), 0.15);
    EXPECT_EQ(r.confidence, 0.0);
    EXPECT_FALSE(r.note.empty());
    // With the height map the correlation test still decides.
    const auto dx = detect(file_of(h, NormalConvention::directx), &h);
    EXPECT_EQ(dx.convention, "directx");
    EXPECT_EQ(dx.method, "height");
}

TEST(NormalConvention, AbstainsOnNoise) {
    // Independent smooth random slopes: not the normals of any height field.
    constexpr int n = 128;
    std::mt19937 rng(7);
    std::normal_distribution<float> g(0.f, 1.f);
    std::vector<float> p(n * n), q(n * n);
    for (auto& v : p) v = g(rng);
    for (auto& v : q) v = g(rng);
    auto blur = [](std::vector<float>& f) {
        for (int pass = 0; pass < 3; ++pass) {
            std::vector<float> o(f.size());
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    float s = 0;
                    for (int d = -1; d <= 1; ++d)
                        s += f[((y + n + d) % n) * n + x] + f[y * n + (x + n + d) % n];
                    o[y * n + x] = s / 6.f;
                }
            f = o;
        }
    };
    blur(p);
    blur(q);
    const auto file = test::make_image(n, n, 3, [&](int x, int y, int c) {
        const float a = 0.5f * p[y * n + x], b = 0.5f * q[y * n + x], l = std::sqrt(a * a + b * b + 1.f);
        const float v = c == 0 ? -a / l : c == 1 ? -b / l : 1.f / l;
        return std::round((v * 0.5f + 0.5f) * 255.f) / 255.f;
    });
    const auto r = detect(file);
    EXPECT_EQ(r.convention, "unknown") << r.curl.score;
    EXPECT_LT(std::abs(r.curl.score), 0.15);
}

TEST(NormalConvention, UndoesPremultipliedAlpha) {
    const auto h = bumps(128);
    const auto alpha = test::make_image(128, 128, 1, [](int x, int y, int) {
        return float(0.3 + 0.7 * (x + y) / 254.0);  // 0.3 .. 1
    });
    const auto plain = file_of(h, NormalConvention::directx);
    const auto pre = premultiply(plain, alpha);
    PremultipliedInfo info;
    std::string err;
    ASSERT_TRUE(detect_premultiplied_normal(plain, info, err)) << err;
    EXPECT_FALSE(info.premultiplied);
    EXPECT_NEAR(info.median_length, 1.0, 0.02);
    ASSERT_TRUE(detect_premultiplied_normal(pre, info, err));
    EXPECT_TRUE(info.premultiplied);
    EXPECT_NEAR(info.median_alpha, 0.65, 0.05);

    OIIO::ImageBuf un, a;
    ASSERT_TRUE(unpremultiply_normal(pre, un, a, err)) << err;
    EXPECT_LT(test::max_abs_diff(a, alpha), 0.03f);
    EXPECT_LT(test::max_abs_diff(un, plain), 0.04f);

    const auto r = detect(pre);
    EXPECT_TRUE(r.undone);
    EXPECT_EQ(r.convention, "directx");
    EXPECT_LT(r.curl.score, -0.7);
    // Read naively, the premultiplied file hides its convention much more.
    NormalConventionReport naive;
    DetectConventionOptions no;
    no.premultiplied = "no";
    ASSERT_TRUE(detect_normal_convention(pre, nullptr, no, naive, err));
    EXPECT_GT(naive.curl.score, r.curl.score + 0.2);
}

TEST(NormalConvention, HeightAndCurlAgree) {
    const auto h = bumps(96);
    const auto r = detect(file_of(h, NormalConvention::opengl), &h);
    EXPECT_EQ(r.convention, "opengl");
    EXPECT_EQ(r.method, "curl+height");
    EXPECT_TRUE(r.height.confident);
    EXPECT_GT(r.confidence, 0.8);
    // A height map that belongs to a different surface makes the tests disagree or the height test weak.
    const auto other = test::make_image(96, 96, 1, [](int x, int y, int) { return float(0.5 + 0.4 * std::sin(y * 0.7 + x * 0.1)); });
    const auto flipped = detect(file_of(h, NormalConvention::directx), &other);
    EXPECT_NE(flipped.convention, "opengl");
}

TEST(NormalConvention, BadInputsAreErrors) {
    NormalConventionReport r;
    std::string err;
    const auto one = test::make_image(8, 8, 1, [](int, int, int) { return 0.5f; });
    EXPECT_FALSE(detect_normal_convention(one, nullptr, {}, r, err));
    EXPECT_NE(err.find("'normal'"), std::string::npos) << err;
    const auto file = file_of(bumps(16), NormalConvention::opengl);
    const auto small = test::make_image(8, 8, 1, [](int, int, int) { return 0.5f; });
    EXPECT_FALSE(detect_normal_convention(file, &small, {}, r, err));
    EXPECT_NE(err.find("size"), std::string::npos) << err;
    DetectConventionOptions bad;
    bad.premultiplied = "maybe";
    EXPECT_FALSE(detect_normal_convention(file, nullptr, bad, r, err));
    const auto tiny = test::make_image(2, 2, 3, [](int, int, int) { return 0.5f; });
    CurlConvention c;
    EXPECT_FALSE(curl_normal_convention(tiny, nullptr, 0.15, c, err));
}

TEST(NormalConvention, NodeRunsInAGraph) {
    test::TempDir dir("detect-node");
    std::string err;
    SaveOptions so;
    so.kind = ImageKind::data;
    so.bits = SaveBits::u8;
    ASSERT_TRUE(save_image(dir / "n.png", file_of(bumps(64), NormalConvention::directx), so, err)) << err;
    GraphDocument doc;
    doc.base_dir = dir.path();
    auto& load = doc.add_node("load", "load_image");
    load.params["file"] = "n.png";
    load.params["kind"] = "data";
    doc.add_node("detect", "detect_normal_convention");
    doc.connect("load.image", "detect", "normal");
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {"detect.convention", "detect.confidence", "detect.normal"}, res);
    ASSERT_TRUE(rep.ok) << (rep.errors.empty() ? "" : rep.errors[0]);
    EXPECT_EQ(res.at("detect.convention").as<std::string>(), "directx");
    EXPECT_GT(res.at("detect.confidence").as<float>(), 0.8f);
    EXPECT_EQ(res.at("detect.normal").as<OIIO::ImageBuf>().spec().nchannels, 3);
}
