// Tests of nodes/height: Sobel normals (SPEC section 3), grayscale-to-height, encoding, convention detection.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <tbb/global_control.h>

#include "core/math.h"
#include "graph/evaluator.h"
#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "nodes/image/image_io.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {


std::vector<float> px_of(const OIIO::ImageBuf& img) { return read_pixels(img); }

// Pixel centre (x, y) -> texture coordinates (SPEC section 1).
double u_of(int x, int w) { return (x + 0.5) / w; }
double v_of(int y, int h) { return 1.0 - (y + 0.5) / h; }

double angle_deg(const float* n, double ex, double ey, double ez) {
    const double len = std::sqrt(ex * ex + ey * ey + ez * ez);
    double c = (n[0] * ex + n[1] * ey + n[2] * ez) /
               (len * std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]));
    c = std::min(1.0, std::max(-1.0, c));
    return std::acos(c) * 180.0 / kPiD;
}

// A smooth, exactly periodic surface and its analytic derivatives in u and v.
struct Waves {
    static double h(double u, double v) {
        return 0.5 + 0.2 * std::sin(2 * kPiD * u) * std::cos(2 * kPiD * v) + 0.05 * std::sin(2 * kPiD * (2 * u + v));
    }
    static double du(double u, double v) {
        return 0.2 * 2 * kPiD * std::cos(2 * kPiD * u) * std::cos(2 * kPiD * v) +
               0.05 * 4 * kPiD * std::cos(2 * kPiD * (2 * u + v));
    }
    static double dv(double u, double v) {
        return -0.2 * 2 * kPiD * std::sin(2 * kPiD * u) * std::sin(2 * kPiD * v) +
               0.05 * 2 * kPiD * std::cos(2 * kPiD * (2 * u + v));
    }
};

OIIO::ImageBuf plane(int w, int h, double a, double b, double c) {
    return test::make_image(w, h, 1, [=](int x, int y, int) { return float(a * u_of(x, w) + b * v_of(y, h) + c); });
}

}  // namespace

TEST(SobelNormal, ExactOnTiltedPlaneClampEverywhere) {
    const int W = 40, H = 28;  // not square: a swapped W/H would show
    const double a = 0.7, b = -0.4, depth = 0.3;
    SobelOptions o;
    o.depth = float(depth);
    o.border = Border::clamp;
    OIIO::ImageBuf n;
    std::string err;
    ASSERT_TRUE(sobel_normal(plane(W, H, a, b, 0.1), n, o, err)) << err;
    ASSERT_EQ(n.spec().nchannels, 3);
    const auto p = px_of(n);
    const double ex = -depth * a, ey = -depth * b, len = std::sqrt(ex * ex + ey * ey + 1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float* q = &p[(size_t(y) * W + x) * 3];
            ASSERT_NEAR(q[0], ex / len, 2e-5) << x << "," << y;
            ASSERT_NEAR(q[1], ey / len, 2e-5) << x << "," << y;
            ASSERT_NEAR(q[2], 1 / len, 2e-5) << x << "," << y;
        }
}

TEST(SobelNormal, ExactOnTiltedPlaneWrapInterior) {
    const int W = 33, H = 47;
    const double a = -1.3, b = 0.9, depth = 0.05;
    SobelOptions o;
    o.depth = float(depth);
    OIIO::ImageBuf n;
    std::string err;
    ASSERT_TRUE(sobel_normal(plane(W, H, a, b, 0.4), n, o, err)) << err;
    const auto p = px_of(n);
    const double ex = -depth * a, ey = -depth * b, len = std::sqrt(ex * ex + ey * ey + 1);
    for (int y = 1; y < H - 1; ++y)
        for (int x = 1; x < W - 1; ++x) {
            const float* q = &p[(size_t(y) * W + x) * 3];
            ASSERT_NEAR(q[0], ex / len, 2e-5);
            ASSERT_NEAR(q[1], ey / len, 2e-5);
            ASSERT_NEAR(q[2], 1 / len, 2e-5);
        }
    // A non-periodic plane wraps into a cliff: the border normals must differ (wrap really wraps).
    EXPECT_GT(std::abs(p[0] - ex / len), 0.05);
}

TEST(SobelNormal, SmoothPeriodicSurfaceInteriorAndWrapBorder) {
    const int N = 256;
    const double depth = 0.1;
    auto h = test::make_image(N, N, 1, [&](int x, int y, int) { return float(Waves::h(u_of(x, N), v_of(y, N))); });
    SobelOptions o;
    o.depth = float(depth);
    OIIO::ImageBuf n;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, n, o, err)) << err;
    const auto p = px_of(n);
    double interior = 0, col0 = 0, row0 = 0, worst = 0;
    int ni = 0;
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            const double u = u_of(x, N), v = v_of(y, N);
            const double e = angle_deg(&p[(size_t(y) * N + x) * 3], -depth * Waves::du(u, v),
                                       -depth * Waves::dv(u, v), 1.0);
            worst = std::max(worst, e);
            if (x == 0) col0 += e;
            if (y == 0) row0 += e;
            if (x > 0 && y > 0 && x < N - 1 && y < N - 1) interior += e, ++ni;
        }
    interior /= ni;
    col0 /= N;
    row0 /= N;
    EXPECT_LT(interior, 0.05);
    // Seamless: the wrapped border columns/rows are as good as the interior.
    EXPECT_LT(col0, 0.05);
    EXPECT_LT(row0, 0.05);
    EXPECT_LT(std::abs(col0 - interior), 0.02);
    EXPECT_LT(worst, 0.2);
}

TEST(SobelNormal, ClampBordersOneSidedOnCurvedSurface) {
    // On a non-periodic smooth surface, clamp's one-sided border differences stay accurate (replicate
    // padding would halve the border gradient: several degrees of error here).
    const int N = 128;
    const double depth = 0.2;
    auto f = [](double u, double v) { return 0.3 * u * u + 0.5 * v; };
    auto h = test::make_image(N, N, 1, [&](int x, int y, int) { return float(f(u_of(x, N), v_of(y, N))); });
    SobelOptions o;
    o.depth = float(depth);
    o.border = Border::clamp;
    OIIO::ImageBuf n;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, n, o, err)) << err;
    const auto p = px_of(n);
    double worst = 0;
    for (int y = 0; y < N; ++y)
        for (int x : {0, 1, N / 2, N - 1}) {
            const double u = u_of(x, N);
            worst = std::max(worst, angle_deg(&p[(size_t(y) * N + x) * 3], -depth * 0.6 * u, -depth * 0.5, 1.0));
        }
    EXPECT_LT(worst, 0.1);
}

TEST(SobelNormal, DirectXFlipsGreenOnly) {
    auto h = test::make_image(32, 24, 1, [](int x, int y, int) { return float(std::sin(x * 0.3) * std::cos(y * 0.2)); });
    SobelOptions gl, dx;
    gl.depth = dx.depth = 0.5f;
    dx.convention = NormalConvention::directx;
    OIIO::ImageBuf a, b;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, a, gl, err));
    ASSERT_TRUE(sobel_normal(h, b, dx, err));
    const auto pa = px_of(a), pb = px_of(b);
    double sum_y = 0;
    for (size_t i = 0; i < pa.size(); i += 3) {
        EXPECT_EQ(pa[i], pb[i]);
        EXPECT_EQ(pa[i + 1], -pb[i + 1]);
        EXPECT_EQ(pa[i + 2], pb[i + 2]);
        sum_y += std::abs(pa[i + 1]);
    }
    EXPECT_GT(sum_y, 1.0);  // the flip is visible
}

TEST(SobelNormal, GreenPointsUpTheImageInOpenGL) {
    // Height increasing towards the top of the image (v up): the surface faces down the image, so n.y < 0.
    auto h = test::make_image(16, 16, 1, [](int, int y, int) { return float(1.0 - y / 16.0); });
    OIIO::ImageBuf n;
    std::string err;
    SobelOptions o;
    o.depth = 1.f;
    ASSERT_TRUE(sobel_normal(h, n, o, err));
    const auto p = px_of(n);
    const float* mid = &p[(8 * 16 + 8) * 3];
    EXPECT_LT(mid[1], -0.5f);
    EXPECT_NEAR(mid[0], 0.f, 1e-6f);
}

TEST(SobelNormal, PaperMethodFailsWhereSlopeReachesOneDefaultNever) {
    const int N = 24;
    SobelOptions o;
    o.depth = 1.f;
    o.border = Border::clamp;
    // Slopes depth * a from 0.25 to 4.
    for (double a : {0.25, 0.9, 1.05, 1.5, 4.0}) {
        OIIO::ImageBuf d, pp;
        std::string err;
        o.method = SobelMethod::standard;
        ASSERT_TRUE(sobel_normal(plane(N, N, a, 0.0, 0.0), d, o, err));
        o.method = SobelMethod::paper;
        ASSERT_TRUE(sobel_normal(plane(N, N, a, 0.0, 0.0), pp, o, err));
        const auto pd = px_of(d), ppp = px_of(pp);
        for (size_t i = 0; i < pd.size(); i += 3) {
            ASSERT_GT(pd[i + 2], 0.f);
            const double len = std::sqrt(double(pd[i]) * pd[i] + pd[i + 1] * pd[i + 1] + pd[i + 2] * pd[i + 2]);
            ASSERT_NEAR(len, 1.0, 1e-5);
            if (a >= 1.0) ASSERT_LE(ppp[i + 2], 0.f) << "slope " << a;
            else ASSERT_GT(ppp[i + 2], 0.f) << "slope " << a;
            ASSERT_NEAR(ppp[i], -a, 1e-4);  // the paper's dx is the raw slope
        }
    }
}

TEST(SobelNormal, SameResultForAnyThreadCount) {
    auto h = test::make_image(300, 200, 1, [](int x, int y, int) { return float(std::sin(x * 0.05 + y * 0.11)); });
    SobelOptions o;
    OIIO::ImageBuf a, b;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, a, o, err));
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        ASSERT_TRUE(sobel_normal(h, b, o, err));
    }
    EXPECT_EQ(test::max_abs_diff(a, b), 0.f);
}

TEST(SobelNormal, BadInputsAreErrorsNamingThePort) {
    SobelOptions o;
    OIIO::ImageBuf n;
    std::string err;
    EXPECT_FALSE(sobel_normal(test::make_image(8, 8, 3, [](int, int, int) { return 0.5f; }), n, o, err));
    EXPECT_NE(err.find("'height'"), std::string::npos) << err;
    EXPECT_NE(err.find("1 channel"), std::string::npos) << err;
    err.clear();
    EXPECT_FALSE(sobel_normal(OIIO::ImageBuf(), n, o, err));
    EXPECT_NE(err.find("'height'"), std::string::npos) << err;
    err.clear();
    auto bad = test::make_image(8, 8, 1, [](int x, int y, int) {
        return x == 3 && y == 2 ? std::numeric_limits<float>::quiet_NaN()
                                : (x == 4 ? std::numeric_limits<float>::infinity() : 0.f);
    });
    EXPECT_FALSE(sobel_normal(bad, n, o, err));
    EXPECT_NE(err.find("9 NaN/Inf"), std::string::npos) << err;
}

TEST(SobelNormal, TinyImagesGiveFlatFiniteNormals) {
    for (auto [w, h] : {std::pair{1, 1}, std::pair{1, 5}, std::pair{2, 2}}) {
        for (Border b : {Border::wrap, Border::clamp}) {
            SobelOptions o;
            o.border = b;
            OIIO::ImageBuf n;
            std::string err;
            ASSERT_TRUE(sobel_normal(test::make_image(w, h, 1, [](int x, int y, int) { return float(x + y); }), n,
                                     o, err));
            EXPECT_TRUE(all_finite(n));
        }
    }
}

TEST(NormalEncoding, EncodeDecodeRoundTripAndDirectX) {
    auto h = test::make_image(20, 20, 1, [](int x, int y, int) { return float(std::sin(x * 0.4) + 0.3 * y / 20.0); });
    SobelOptions o;
    o.depth = 0.3f;
    OIIO::ImageBuf n, enc, dec, dx, dec_dx;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, n, o, err));
    ASSERT_TRUE(normal_encode(n, enc, err));
    for (float v : px_of(enc)) ASSERT_TRUE(v >= 0.f && v <= 1.f);
    ASSERT_TRUE(normal_decode(enc, dec, NormalConvention::opengl, err));
    EXPECT_LT(test::max_abs_diff(n, dec), 1e-5f);
    o.convention = NormalConvention::directx;
    ASSERT_TRUE(sobel_normal(h, dx, o, err));
    ASSERT_TRUE(normal_encode(dx, enc, err));
    ASSERT_TRUE(normal_decode(enc, dec_dx, NormalConvention::directx, err));
    EXPECT_LT(test::max_abs_diff(n, dec_dx), 1e-5f);  // a DirectX file decodes to the same in-memory normals
    EXPECT_FALSE(normal_encode(h, enc, err));
    EXPECT_NE(err.find("3 channels"), std::string::npos);
}

TEST(NormalEncoding, GradientsInvertTheSobelFormula) {
    const double a = 0.8, b = -0.3, depth = 0.25;
    SobelOptions o;
    o.depth = float(depth);
    o.border = Border::clamp;
    OIIO::ImageBuf n, g;
    std::string err;
    ASSERT_TRUE(sobel_normal(plane(16, 12, a, b, 0), n, o, err));
    ASSERT_TRUE(normal_to_height_gradients(n, float(depth), g, err)) << err;
    const auto p = px_of(g);
    for (size_t i = 0; i < p.size(); i += 2) {
        ASSERT_NEAR(p[i], a, 1e-4);
        ASSERT_NEAR(p[i + 1], b, 1e-4);
    }
}

TEST(NormalConventionDetect, TellsOpenGLFromDirectX) {
    auto h = test::make_image(64, 64, 1, [](int x, int y, int) {
        return float(0.5 + 0.3 * std::sin(x * 0.21) * std::cos(y * 0.17 + 0.3) + 0.1 * std::sin(y * 0.5));
    });
    for (NormalConvention c : {NormalConvention::opengl, NormalConvention::directx}) {
        SobelOptions o;
        o.depth = 0.2f;
        o.convention = c;
        OIIO::ImageBuf n, enc;
        std::string err;
        ASSERT_TRUE(sobel_normal(h, n, o, err));
        ASSERT_TRUE(normal_encode(n, enc, err));
        ConventionGuess g;
        ASSERT_TRUE(normal_convention_detect(enc, h, g, err)) << err;
        EXPECT_EQ(g.convention, c);
        EXPECT_TRUE(g.confident);
        EXPECT_GT(std::abs(g.correlation_y), 0.9);
        EXPECT_GT(g.correlation_x, 0.9);
    }
    OIIO::ImageBuf n;
    ConventionGuess g;
    std::string err;
    EXPECT_FALSE(normal_convention_detect(test::make_image(8, 8, 3, [](int, int, int) { return 0.5f; }), h, g, err));
    EXPECT_NE(err.find("differ in size"), std::string::npos) << err;
}

TEST(GrayscaleToHeight, RangeInvertAndChannels) {
    auto img = test::make_image(32, 32, 3, [](int x, int y, int c) { return float((x + y + c) % 7) / 6.f; });
    GrayToHeightOptions o;
    OIIO::ImageBuf h, hi;
    std::string err;
    ASSERT_TRUE(grayscale_to_height(img, h, o, err)) << err;
    ASSERT_EQ(h.spec().nchannels, 1);
    o.invert = true;
    ASSERT_TRUE(grayscale_to_height(img, hi, o, err));
    const auto a = px_of(h), b = px_of(hi);
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_GE(a[i], 0.f);
        ASSERT_LE(a[i], 1.f);
        ASSERT_NEAR(a[i] + b[i], 1.f, 1e-6f);
    }
    o.invert = false;
    o.contrast = 3.f;
    o.brightness = 0.4f;
    ASSERT_TRUE(grayscale_to_height(img, h, o, err));
    for (float v : px_of(h)) ASSERT_TRUE(v >= 0.f && v <= 1.f);  // clamped
}

TEST(GrayscaleToHeight, HighPassRemovesUnevenLighting) {
    const int N = 128;
    auto pattern = [](int x, int y) { return 0.5 + 0.25 * std::sin(x * 0.7) * std::sin(y * 0.9); };
    // A tileable uneven light: bright on one side, dark on the other, over a whole period (a smooth offset
    // far stronger than the relief, plus a milder change of contrast).
    auto lit = test::make_image(N, N, 3, [&](int x, int y, int) {
        const double light = std::cos(2 * kPiD * x / N);
        return float(pattern(x, y) * (0.8 + 0.2 * light) + 0.5 * light + 0.5);
    });
    std::vector<float> truth(size_t(N) * N);
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) truth[size_t(y) * N + x] = float(pattern(x, y));
    GrayToHeightOptions o;
    OIIO::ImageBuf plain, hp;
    std::string err;
    ASSERT_TRUE(grayscale_to_height(lit, plain, o, err));
    o.highpass = true;
    o.highpass_sigma = 6.f;
    ASSERT_TRUE(grayscale_to_height(lit, hp, o, err));
    const double c_plain = pearson_correlation(px_of(plain), truth);
    const double c_hp = pearson_correlation(px_of(hp), truth);
    EXPECT_GT(c_hp, 0.9);
    EXPECT_GT(c_hp, c_plain + 0.1);
    float lo = 1, hi = 0;
    for (float v : px_of(hp)) lo = std::min(lo, v), hi = std::max(hi, v);
    EXPECT_EQ(lo, 0.f);
    EXPECT_EQ(hi, 1.f);
}

TEST(GrayscaleToHeight, NaNInputIsAnError) {
    auto img = test::make_image(8, 8, 1, [](int x, int, int) { return x == 2 ? NAN : 0.5f; });
    OIIO::ImageBuf h;
    std::string err;
    EXPECT_FALSE(grayscale_to_height(img, h, {}, err));
    EXPECT_NE(err.find("NaN"), std::string::npos);
}

TEST(HeightNodes, LoadSobelSaveThroughTheGraph) {
    test::TempDir dir("height-graph");
    auto h = test::make_image(64, 48, 1, [](int x, int y, int) {
        return float(0.5 + 0.4 * std::sin(2 * kPiD * x / 64.0) * std::cos(2 * kPiD * y / 48.0));
    });
    std::string err;
    SaveOptions so;
    so.kind = ImageKind::data;
    so.bits = SaveBits::u16;
    ASSERT_TRUE(save_image(dir / "height.png", h, so, err)) << err;

    GraphDocument doc;
    doc.base_dir = dir.path();
    auto& load = doc.add_node("load", "load_image");
    load.params["file"] = "height.png";
    load.params["kind"] = "data";
    auto& sob = doc.add_node("sobel", "sobel_normal");
    sob.params["depth"] = 0.1;
    sob.params["encode"] = true;
    doc.connect("load.image", "sobel", "height");
    auto& save = doc.add_node("save", "save_image");
    save.params["file"] = "out/normal.png";
    save.params["kind"] = "data";
    doc.connect("sobel.normal", "save", "image");
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {"save.file", "sobel.normal"}, res);
    ASSERT_TRUE(rep.ok) << rep.summary() << (rep.errors.empty() ? "" : rep.errors[0]);
    ASSERT_TRUE(std::filesystem::exists(dir / "out/normal.png"));

    // The file holds the encoded Sobel normals of the (16-bit quantised) height.
    OIIO::ImageBuf expect_n, expect_enc, got;
    SobelOptions o;
    o.depth = 0.1f;
    OIIO::ImageBuf h16;
    LoadOptions lo;
    lo.kind = ImageKind::data;
    ASSERT_TRUE(load_image(dir / "height.png", h16, lo, err));
    ASSERT_TRUE(sobel_normal(h16, expect_n, o, err));
    ASSERT_TRUE(normal_encode(expect_n, expect_enc, err));
    ASSERT_TRUE(load_image(dir / "out/normal.png", got, lo, err)) << err;
    EXPECT_LT(test::max_abs_diff(got, expect_enc), 0.5f / 255.f + 1e-6f);

    // A 3-channel image on sobel_normal's input is an error naming the node's port.
    auto& rgb = doc.add_node("rgb", "load_image");
    ASSERT_TRUE(save_image(dir / "rgb.png", test::make_image(8, 8, 3, [](int, int, int) { return 0.5f; }), {}, err));
    rgb.params["file"] = "rgb.png";
    doc.connect("rgb.image", "sobel", "height");
    rep = ev.evaluate(doc, {"sobel.normal"}, res);
    ASSERT_FALSE(rep.ok);
    std::string all;
    for (auto& e : rep.errors) all += e + "\n";
    EXPECT_NE(all.find("'height'"), std::string::npos) << all;
}
