// Photometric stereo: accuracy on analytic surfaces (exact without shadows, with attached shadows and
// rejection, with noise), every failure mode, the lights file and the node in a graph.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <numbers>

#include <gtest/gtest.h>

#include "graph/document.h"
#include "graph/evaluator.h"
#include "nodes/common.h"
#include "nodes/photometric/photometric_stereo.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

// A height field in texels with its analytic gradient (x along columns, y up the image).
struct Surface {
    std::string name;
    std::function<void(double x, double y, double& p, double& q)> grad;
};

Surface peaks(int w, int h, double s) {
    return {
        "peaks", [=](double x, double y, double& p, double& q) {
            const double u = x / w * 6 - 3, v = y / h * 6 - 3;
            const double e1 = std::exp(-u * u - (v + 1) * (v + 1)), e2 = std::exp(-u * u - v * v),
                         e3 = std::exp(-(u + 1) * (u + 1) - v * v);
            const double a = 3 * (1 - u) * (1 - u) * e1, c = -e3 / 3, m = u / 5 - u * u * u - std::pow(v, 5);
            const double du = 3 * (-2 * (1 - u) - 2 * u * (1 - u) * (1 - u)) * e1 -
                              10 * ((0.2 - 3 * u * u) - 2 * u * m) * e2 + c * (-2 * (u + 1));
            const double dv = a * (-2 * (v + 1)) - 10 * (-5 * std::pow(v, 4) - 2 * v * m) * e2 + c * (-2 * v);
            p = s * du * 6 / w;
            q = s * dv * 6 / h;
        }};
}
Surface sphere_cap(int w, int h, double r) {
    return {"sphere cap", [=](double x, double y, double& p, double& q) {
                const double dx = x - w / 2.0, dy = y - h / 2.0, rr = dx * dx + dy * dy, cap = 0.95 * r;
                if (rr >= cap * cap) return void(p = q = 0);
                const double z = std::sqrt(r * r - rr);
                p = -dx / z, q = -dy / z;
            }};
}
Surface tilted_plane(double a, double b) {
    return {"tilted plane", [=](double, double, double& p, double& q) { p = a, q = b; }};
}
Surface sinusoid(int w, int h, double amp) {
    return {"sinusoid", [=](double x, double y, double& p, double& q) {
                const double kx = 2 * std::numbers::pi * 2 / w, ky = 2 * std::numbers::pi * 3 / h;
                p = amp * kx * std::cos(kx * x) * std::cos(ky * y);
                q = -amp * ky * std::sin(kx * x) * std::sin(ky * y);
            }};
}

std::vector<float> normals_of(const Surface& s, int w, int h) {
    std::vector<float> n(size_t(w) * h * 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            double p, q;
            s.grad(i + 0.5, h - j - 0.5, p, q);
            const double l = std::sqrt(p * p + q * q + 1);
            float* o = &n[(size_t(j) * w + i) * 3];
            o[0] = float(-p / l), o[1] = float(-q / l), o[2] = float(1 / l);
        }
    return n;
}

// Lights on a cone of the given elevation, evenly spread in azimuth.
std::vector<PhotometricLight> ring_lights(int count, double elevation_deg, double phase = 0.3) {
    std::vector<PhotometricLight> l(count);
    const double el = elevation_deg * std::numbers::pi / 180;
    for (int k = 0; k < count; ++k) {
        const double az = phase + 2 * std::numbers::pi * k / count;
        l[k].direction = {float(std::cos(el) * std::cos(az)), float(std::cos(el) * std::sin(az)),
                          float(std::sin(el))};
        l[k].intensity = 0.8f + 0.05f * k;
    }
    return l;
}

// Deterministic Gaussian noise (Box-Muller on a fixed LCG) so results match on every platform.
struct Noise {
    uint64_t state;
    explicit Noise(uint64_t seed) : state(seed) {}
    double uniform() {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return (double(state >> 11) + 0.5) / double(1ull << 53);
    }
    double gauss() {
        return std::sqrt(-2 * std::log(uniform())) * std::cos(2 * std::numbers::pi * uniform());
    }
};

// Lambertian renders with attached shadows: I = albedo * intensity * max(0, n.l) (+ noise).
std::vector<OIIO::ImageBuf> render_lambert(const std::vector<float>& n, int w, int h,
                                           const std::vector<PhotometricLight>& lights, int channels,
                                           double noise = 0, uint64_t seed = 1) {
    std::vector<OIIO::ImageBuf> out;
    Noise rng(seed);
    for (const auto& L : lights) {
        const double ll = std::sqrt(L.direction[0] * L.direction[0] + L.direction[1] * L.direction[1] +
                                    L.direction[2] * L.direction[2]);
        std::vector<float> px(size_t(w) * h * channels);
        for (size_t i = 0; i < size_t(w) * h; ++i) {
            const double d =
                (n[i * 3] * L.direction[0] + n[i * 3 + 1] * L.direction[1] + n[i * 3 + 2] * L.direction[2]) /
                ll;
            for (int c = 0; c < channels; ++c) {
                const double albedo = channels == 1 ? 0.7 : 0.3 + 0.2 * c + 0.1 * std::sin(0.1 * double(i));
                px[i * channels + c] = float(albedo * L.intensity * std::max(0.0, d) + noise * rng.gauss());
            }
        }
        out.push_back(image_from_pixels(w, h, channels, px));
    }
    return out;
}

std::vector<const OIIO::ImageBuf*> ptrs(const std::vector<OIIO::ImageBuf>& v) {
    std::vector<const OIIO::ImageBuf*> p;
    for (const auto& i : v) p.push_back(&i);
    return p;
}

struct AngleStats {
    double mean = 0, max = 0;
    size_t count = 0;
};
AngleStats angular_error(const PhotometricResult& r, const std::vector<float>& truth) {
    const auto n = read_pixels(r.normal), v = read_pixels(r.valid);
    AngleStats s;
    for (size_t i = 0; i < v.size(); ++i) {
        if (v[i] < 0.5f) continue;
        // atan2(|a x b|, a.b): acos loses everything below ~0.02 degrees to float rounding.
        const double a0 = n[i * 3], a1 = n[i * 3 + 1], a2 = n[i * 3 + 2];
        const double b0 = truth[i * 3], b1 = truth[i * 3 + 1], b2 = truth[i * 3 + 2];
        const double cx = a1 * b2 - a2 * b1, cy = a2 * b0 - a0 * b2, cz = a0 * b1 - a1 * b0;
        const double a = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), a0 * b0 + a1 * b1 + a2 * b2) *
                         180 / std::numbers::pi;
        s.mean += a, s.max = std::max(s.max, a), ++s.count;
    }
    if (s.count) s.mean /= double(s.count);
    return s;
}

constexpr int W = 64, H = 64;

std::vector<Surface> gentle_surfaces() {
    return {peaks(W, H, 1.5), sphere_cap(W, H, 80.0), tilted_plane(0.3, -0.2), sinusoid(W, H, 2.0)};
}

}  // namespace

TEST(PhotometricStereo, ExactWithoutShadows) {
    const auto lights = ring_lights(6, 60);
    for (const auto& s : gentle_surfaces()) {
        const auto truth = normals_of(s, W, H);
        for (int channels : {1, 3}) {
            const auto imgs = render_lambert(truth, W, H, lights, channels);
            PhotometricResult r;
            std::string err;
            ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, r, err)) << s.name << ": " << err;
            const auto e = angular_error(r, truth);
            EXPECT_EQ(r.flagged, 0u) << s.name;
            EXPECT_EQ(e.count, size_t(W * H)) << s.name;
            EXPECT_LT(e.max, 0.01) << s.name << " channels " << channels;
            EXPECT_EQ(r.albedo.spec().nchannels, channels);
            // Albedo: 0.7 for grey; per channel for colour (pixel 0: 0.3, 0.5, 0.7).
            const auto a = read_pixels(r.albedo);
            EXPECT_NEAR(a[0], channels == 1 ? 0.7f : 0.3f, 1e-4f) << s.name;
            if (channels == 3) {
                EXPECT_NEAR(a[2], 0.7f, 1e-4f) << s.name;
            }
            EXPECT_LT(read_pixels(r.residual)[W * H / 2], 1e-5f);
        }
    }
}

TEST(PhotometricStereo, AttachedShadowsRejected) {
    // Low lights and a steep sphere cap: many samples are in attached shadow.
    const auto lights = ring_lights(8, 25);
    const Surface s = sphere_cap(W, H, 34.0);
    const auto truth = normals_of(s, W, H);
    const auto imgs = render_lambert(truth, W, H, lights, 1);
    PhotometricResult r;
    std::string err;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, r, err)) << err;
    const auto e = angular_error(r, truth);
    EXPECT_LT(e.max, 0.1);
    EXPECT_GT(e.count, size_t(0.95 * W * H));  // only where fewer than 3 lights see the surface is flagged

    // Without rejection the shadowed samples bias the solve.
    PhotometricOptions none;
    none.shadow_threshold = 0;
    none.highlight_reject = 0;
    PhotometricResult r0;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, none, r0, err)) << err;
    EXPECT_GT(angular_error(r0, truth).max, 5.0);
}

TEST(PhotometricStereo, NoiseOnePercentEightLights) {
    const auto lights = ring_lights(8, 45);
    for (const auto& s : gentle_surfaces()) {
        const auto truth = normals_of(s, W, H);
        const auto imgs = render_lambert(truth, W, H, lights, 1, 0.01, 7);
        PhotometricResult r;
        std::string err;
        ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, r, err)) << err;
        const auto e = angular_error(r, truth);
        EXPECT_LT(e.mean, 1.0) << s.name;
        EXPECT_GT(e.mean, 0.0) << s.name;  // the noise is really there
    }
}

TEST(PhotometricStereo, HighlightRejected) {
    // One light adds a specular-like spike where it is brightest: rejecting the brightest sample removes it.
    const auto lights = ring_lights(6, 50);
    const Surface s = peaks(W, H, 1.0);
    const auto truth = normals_of(s, W, H);
    auto imgs = render_lambert(truth, W, H, lights, 1);
    auto px = read_pixels(imgs[2]);
    for (float& v : px) v = v > 0.45f ? v * 2.5f : v;  // the highlight
    imgs[2] = image_from_pixels(W, H, 1, px);
    std::string err;
    PhotometricOptions no_reject;
    no_reject.highlight_reject = 0;
    PhotometricResult with, without;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, with, err)) << err;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, no_reject, without, err)) << err;
    EXPECT_GT(angular_error(without, truth).max, 5.0);
    EXPECT_LT(angular_error(with, truth).max, 0.01);
}

TEST(PhotometricStereo, FewerThanThreeImages) {
    const auto lights = ring_lights(2, 45);
    const auto imgs = render_lambert(normals_of(tilted_plane(0, 0), 8, 8), 8, 8, lights, 1);
    PhotometricResult r;
    std::string err;
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), lights, {}, r, err));
    EXPECT_NE(err.find("at least 3 images"), std::string::npos) << err;
}

TEST(PhotometricStereo, DifferentSizes) {
    const auto lights = ring_lights(4, 45);
    auto imgs = render_lambert(normals_of(tilted_plane(0, 0), 8, 8), 8, 8, lights, 1);
    imgs[2] = image_from_pixels(8, 6, 1, std::vector<float>(48, 0.5f));
    PhotometricResult r;
    std::string err;
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), lights, {}, r, err));
    EXPECT_NE(err.find("image 2"), std::string::npos) << err;
    EXPECT_NE(err.find("8 x 6"), std::string::npos) << err;
}

TEST(PhotometricStereo, CoplanarAndIllConditionedLights) {
    std::vector<PhotometricLight> lights(4);
    // All in the plane x = 0: coplanar.
    for (int k = 0; k < 4; ++k)
        lights[k].direction = {0.f, std::cos(0.5f + 0.6f * k), std::sin(0.5f + 0.6f * k)};
    const auto n = normals_of(tilted_plane(0, 0), 8, 8);
    const auto imgs = render_lambert(n, 8, 8, lights, 1);
    PhotometricResult r;
    std::string err;
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), lights, {}, r, err));
    EXPECT_NE(err.find("coplanar or ill-conditioned"), std::string::npos) << err;
    EXPECT_NE(err.find("condition number infinite"), std::string::npos) << err;

    // Nearly coplanar: a finite condition number above the limit, reported in the message.
    auto near = ring_lights(4, 89);
    const double cond =
        light_condition_number({near[0].direction, near[1].direction, near[2].direction, near[3].direction});
    EXPECT_GT(cond, 50.0);
    EXPECT_TRUE(std::isfinite(cond));
    err.clear();
    EXPECT_FALSE(photometric_stereo(ptrs(render_lambert(n, 8, 8, near, 1)), near, {}, r, err));
    std::ostringstream os;
    os.precision(4);
    os << cond;
    EXPECT_NE(err.find("condition number " + os.str()), std::string::npos) << err;
    // A looser limit accepts the same lights.
    PhotometricOptions loose;
    loose.max_condition = 1e4f;
    EXPECT_TRUE(photometric_stereo(ptrs(render_lambert(n, 8, 8, near, 1)), near, loose, r, err)) << err;
}

TEST(PhotometricStereo, RejectsNonLinearInput) {
    const auto lights = ring_lights(4, 45);
    auto imgs = render_lambert(normals_of(tilted_plane(0, 0), 8, 8), 8, 8, lights, 3);
    imgs[1].specmod().attribute("oiio:ColorSpace", "sRGB");
    PhotometricResult r;
    std::string err;
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), lights, {}, r, err));
    EXPECT_NE(err.find("image 1"), std::string::npos) << err;
    EXPECT_NE(err.find("not linear"), std::string::npos) << err;
    EXPECT_TRUE(is_nonlinear_colorspace("sRGB"));
    EXPECT_TRUE(is_nonlinear_colorspace("Gamma2.2"));
    EXPECT_FALSE(is_nonlinear_colorspace("linear"));
    EXPECT_FALSE(is_nonlinear_colorspace("Raw"));
}

TEST(PhotometricStereo, DarkPixelsAndBadValuesFlagged) {
    const auto lights = ring_lights(5, 45);
    const auto n = normals_of(tilted_plane(0.1, 0.1), 16, 16);
    auto imgs = render_lambert(n, 16, 16, lights, 1);
    // Pixel (3,2) is black in every photo; pixel (5,5) is lit by only two lights.
    for (size_t k = 0; k < imgs.size(); ++k) {
        auto px = read_pixels(imgs[k]);
        px[2 * 16 + 3] = 0.f;
        if (k >= 2) px[5 * 16 + 5] = 0.f;
        imgs[k] = image_from_pixels(16, 16, 1, px);
    }
    PhotometricResult r;
    std::string err;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, r, err)) << err;
    EXPECT_EQ(r.flagged, 2u);
    EXPECT_EQ(r.dark, 1u);
    const auto v = read_pixels(r.valid), nn = read_pixels(r.normal), a = read_pixels(r.albedo);
    EXPECT_EQ(v[2 * 16 + 3], 0.f);
    EXPECT_EQ(v[5 * 16 + 5], 0.f);
    EXPECT_EQ(v[0], 1.f);
    EXPECT_EQ(nn[(5 * 16 + 5) * 3 + 2], 1.f);  // flagged: a flat placeholder, not a guess from 2 lights
    EXPECT_EQ(a[5 * 16 + 5], 0.f);
    for (float x : nn) EXPECT_TRUE(std::isfinite(x));

    // Every pixel dark: an error, not a flat normal map.
    std::vector<OIIO::ImageBuf> dark;
    for (int k = 0; k < 5; ++k) dark.push_back(image_from_pixels(4, 4, 1, std::vector<float>(16, 0.f)));
    EXPECT_FALSE(photometric_stereo(ptrs(dark), lights, {}, r, err));
    EXPECT_NE(err.find("dark"), std::string::npos) << err;

    // NaN input is an error naming the image.
    auto px = read_pixels(imgs[3]);
    px[7] = std::nanf("");
    imgs[3] = image_from_pixels(16, 16, 1, px);
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), lights, {}, r, err));
    EXPECT_NE(err.find("image 3"), std::string::npos) << err;
    EXPECT_NE(err.find("NaN"), std::string::npos) << err;
}

TEST(PhotometricStereo, BadLights) {
    auto lights = ring_lights(4, 45);
    const auto imgs = render_lambert(normals_of(tilted_plane(0, 0), 4, 4), 4, 4, lights, 1);
    PhotometricResult r;
    std::string err;
    auto l = lights;
    l[1].direction = {0.5f, 0.f, -0.5f};
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), l, {}, r, err));
    EXPECT_NE(err.find("below the surface"), std::string::npos) << err;
    l = lights;
    l[0].direction = {0.f, 0.f, 0.f};
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), l, {}, r, err));
    EXPECT_NE(err.find("image 0"), std::string::npos) << err;
    l = lights;
    l[3].intensity = 0.f;
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), l, {}, r, err));
    EXPECT_NE(err.find("intensity"), std::string::npos) << err;
    l.pop_back();
    EXPECT_FALSE(photometric_stereo(ptrs(imgs), l, {}, r, err));
    EXPECT_NE(err.find("4 images but 3 lights"), std::string::npos) << err;
}

TEST(PhotometricStereo, ManyLightsUntabulated) {
    // More lights than the precomputed subset table holds: per-pixel solves give the same accuracy.
    auto lights = ring_lights(10, 30);
    const auto more = ring_lights(8, 65, 0.1);
    lights.insert(lights.end(), more.begin(), more.end());
    const Surface s = sphere_cap(32, 32, 20.0);
    const auto truth = normals_of(s, 32, 32);
    const auto imgs = render_lambert(truth, 32, 32, lights, 1);
    PhotometricResult r;
    std::string err;
    ASSERT_TRUE(photometric_stereo(ptrs(imgs), lights, {}, r, err)) << err;
    const auto e = angular_error(r, truth);
    EXPECT_LT(e.max, 0.1);
    EXPECT_EQ(e.count, size_t(32 * 32));
}

TEST(PhotometricLightsFile, ParsesAndResolves) {
    test::TempDir dir("mg-ps");
    std::filesystem::create_directories(dir / "sub");
    {
        std::ofstream o(dir / "sub" / "lights.json");
        o << R"({"comment": "x", "images": [
              {"file": "00.exr", "direction": [0, 0, 1], "intensity": 2.0, "extra": [1, 2]},
              {"file": "/abs/01.png", "direction": [1, 0, 1], "colorspace": "sRGB"}]})";
    }
    std::vector<PhotometricLight> l;
    std::string err;
    ASSERT_TRUE(read_lights_file(dir / "sub" / "lights.json", l, err)) << err;
    ASSERT_EQ(l.size(), 2u);
    EXPECT_EQ(l[0].file, dir / "sub" / "00.exr");
    EXPECT_EQ(l[0].intensity, 2.f);
    EXPECT_EQ(l[1].file, std::filesystem::path("/abs/01.png"));
    EXPECT_EQ(l[1].intensity, 1.f);
    EXPECT_EQ(l[1].colorspace, "sRGB");
    EXPECT_EQ(l[1].direction[0], 1.f);

    for (const std::string bad :
         {R"({"images": [{"file": "a.exr", "direction": [0, 1]}]})",
          R"({"images": [{"direction": [0, 0, 1]}]})", R"({"lights": []})", "{oops"}) {
        std::ofstream(dir / "bad.json") << bad;
        EXPECT_FALSE(read_lights_file(dir / "bad.json", l, err)) << bad;
        EXPECT_NE(err.find("bad.json"), std::string::npos) << err;
    }
    EXPECT_FALSE(read_lights_file(dir / "missing.json", l, err));
    EXPECT_NE(err.find("missing.json"), std::string::npos) << err;
}

TEST(PhotometricLightsFile, PhotosAreLinearised) {
    test::TempDir dir("mg-ps");
    auto img = test::make_image(4, 4, 3, [](int, int, int) { return 0.5f; });
    ASSERT_TRUE(img.write((dir / "p.png").string(), OIIO::TypeDesc::UINT8));
    ASSERT_TRUE(img.write((dir / "p.exr").string(), OIIO::TypeDesc::FLOAT));
    OIIO::ImageBuf out;
    std::string err;
    ASSERT_TRUE(load_linear_photo(dir / "p.png", "", out, err)) << err;
    // 8-bit 128/255 sRGB -> linear 0.2158.
    EXPECT_NEAR(read_pixels(out)[0], 0.2158f, 2e-3f);
    EXPECT_EQ(std::string(out.spec().get_string_attribute("oiio:ColorSpace")), "linear");
    ASSERT_TRUE(load_linear_photo(dir / "p.exr", "", out, err)) << err;
    EXPECT_NEAR(read_pixels(out)[0], 0.5f, 1e-6f);
    ASSERT_TRUE(load_linear_photo(dir / "p.png", "linear", out, err)) << err;  // explicit override
    EXPECT_NEAR(read_pixels(out)[0], 128.f / 255.f, 1e-6f);
    EXPECT_FALSE(load_linear_photo(dir / "none.png", "", out, err));
    EXPECT_NE(err.find("none.png"), std::string::npos) << err;
}

TEST(PhotometricNode, GraphFromLightsFile) {
    test::TempDir dir("mg-ps");
    const int w = 24, h = 20;
    const auto lights = ring_lights(5, 50);
    const auto truth = normals_of(peaks(w, h, 0.5), w, h);
    const auto imgs = render_lambert(truth, w, h, lights, 3);
    nlohmann::json j;
    for (size_t k = 0; k < lights.size(); ++k) {
        const std::string f = "img_" + std::to_string(k) + ".exr";
        ASSERT_TRUE(imgs[k].write((dir / f).string(), OIIO::TypeDesc::FLOAT));
        j["images"].push_back(
            {{"file", f},
             {"direction", {lights[k].direction[0], lights[k].direction[1], lights[k].direction[2]}},
             {"intensity", lights[k].intensity}});
    }
    std::ofstream(dir / "lights.json") << j.dump();
    GraphDocument doc;
    doc.base_dir = dir.path();
    doc.add_node("ps", "photometric_stereo").params["lights"] = "lights.json";
    doc.add_node("int", "normal_integrate");
    doc.connect("ps.normal", "int", "normal");
    Evaluator ev;
    EvalResults res;
    auto rep = ev.evaluate(doc, {"ps.normal", "ps.albedo", "ps.condition", "int.height", "int.depth"}, res);
    ASSERT_TRUE(rep.ok) << (rep.errors.empty() ? "" : rep.errors[0]);
    const auto n = read_pixels(res.at("ps.normal").as<OIIO::ImageBuf>());
    for (size_t i = 0; i < n.size(); ++i) EXPECT_NEAR(n[i], truth[i], 1e-4f);
    EXPECT_GT(res.at("ps.condition").as<float>(), 1.f);
    const auto hgt = read_pixels(res.at("int.height").as<OIIO::ImageBuf>());
    EXPECT_NEAR(*std::max_element(hgt.begin(), hgt.end()), 1.f, 1e-6f);  // normalised by default
    EXPECT_GT(res.at("int.depth").as<float>(), 0.f);

    // A missing photo is reported through the node, naming the file.
    std::filesystem::remove(dir / "img_3.exr");
    ev.clear_cache();
    rep = ev.evaluate(doc, {"ps.normal"}, res);
    EXPECT_FALSE(rep.ok);
    ASSERT_FALSE(rep.errors.empty());
    EXPECT_NE(rep.errors[0].find("img_3.exr"), std::string::npos) << rep.errors[0];
}
