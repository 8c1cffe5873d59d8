// `matgraph ps` on synthetic files (exit codes, outputs, errors naming the culprit). The multi-photo sample
// is tested in tests/nodes/test_photometric_sample.cpp.
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nodes/common.h"
#include "nodes/photometric/normal_integrate.h"
#include "nodes/photometric/photometric_stereo.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

using CliRun = test::CliResult;

CliRun run_ps(const test::TempDir& dir, const std::string& args) { return test::run_cli("ps " + args); }

// A bump lit by `count` lights, written as float EXR photos with a lights file. Returns the true normals.
std::vector<float> write_set(const test::TempDir& dir, int count, int w = 40, int h = 32) {
    std::vector<float> n(size_t(w) * h * 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const double x = (i + 0.5) / w - 0.5, y = 0.5 - (j + 0.5) / h;
            const double e = 3.0 * std::exp(-(x * x + y * y) / 0.05);  // z = 0.15 w exp(...)
            const double p = -e * 2 * x / 0.05 * 0.05 * w / w, q = -e * 2 * y / 0.05 * 0.05 * w / h;
            const double l = std::sqrt(p * p + q * q + 1);
            float* o = &n[(size_t(j) * w + i) * 3];
            o[0] = float(-p / l), o[1] = float(-q / l), o[2] = float(1 / l);
        }
    nlohmann::json j;
    for (int k = 0; k < count; ++k) {
        const double az = 0.4 + 2 * std::numbers::pi * k / count, el = 0.9;
        const double d[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
        std::vector<float> px(size_t(w) * h * 3);
        for (size_t i = 0; i < size_t(w) * h; ++i) {
            const double s = std::max(0.0, n[i * 3] * d[0] + n[i * 3 + 1] * d[1] + n[i * 3 + 2] * d[2]);
            for (int c = 0; c < 3; ++c) px[i * 3 + c] = float((0.4 + 0.2 * c) * s);
        }
        const std::string f = "photos/p" + std::to_string(k) + ".exr";
        std::filesystem::create_directories(dir / "photos");
        EXPECT_TRUE(image_from_pixels(w, h, 3, px).write((dir / f).string(), OIIO::TypeDesc::FLOAT));
        j["images"].push_back(
            {{"file", f}, {"direction", {d[0], d[1], d[2]}}, {"intensity", 1.0}, {"note", "x"}});
    }
    std::ofstream(dir / "lights.json") << j.dump(1);
    return n;
}

OIIO::ImageBuf read_file(const std::filesystem::path& p) {
    OIIO::ImageBuf b(p.string());
    EXPECT_TRUE(b.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << p;
    return b;
}

}  // namespace

TEST(PhotometricCli, WritesNormalsAlbedoHeight) {
    test::TempDir dir("mg-pscli");
    const auto truth = write_set(dir, 6);
    const auto lights = (dir / "lights.json").string(), o = dir.path().string();
    CliRun r = run_ps(dir, "'" + lights + "' -o '" + o + "/n.exr' --albedo '" + o + "/a.exr' --height '" + o +
                               "/h.exr' --integrator fc --valid '" + o + "/v.exr'");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto n = read_pixels(read_file(dir / "n.exr"));
    ASSERT_EQ(n.size(), truth.size());
    for (size_t i = 0; i < n.size(); ++i) ASSERT_NEAR(n[i], truth[i], 1e-4f) << i;
    const auto a = read_file(dir / "a.exr");
    EXPECT_EQ(a.spec().nchannels, 3);
    EXPECT_NEAR(read_pixels(a)[1], 0.6f, 1e-3f);
    const auto h = read_file(dir / "h.exr");
    EXPECT_EQ(h.spec().nchannels, 1);
    EXPECT_EQ(h.spec().get_float_attribute("matgraph:height_scale"), 1.f);  // texels by default
    EXPECT_NE(r.out.find("condition number"), std::string::npos);

    // The DCT integrator and a normalised height record their scale.
    r = run_ps(dir, "'" + lights + "' -o '" + o + "/n2.exr' --height '" + o + "/h2.exr' --normalize-height");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto h2 = read_file(dir / "h2.exr");
    EXPECT_GT(h2.spec().get_float_attribute("matgraph:height_scale"), 1.f);
    EXPECT_NE(r.out.find("material depth"), std::string::npos) << r.out;
}

TEST(PhotometricCli, Errors) {
    test::TempDir dir("mg-pscli");
    write_set(dir, 2);
    const auto o = dir.path().string();
    CliRun r = run_ps(dir, "'" + o + "/lights.json' -o '" + o + "/n.exr'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("at least 3 images"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "n.exr"));

    // A usage error (exit code 2) names the option.
    r = run_ps(dir, "'" + o + "/lights.json' -o '" + o + "/n.exr' --integrator poisson");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("--integrator"), std::string::npos) << r.err;

    write_set(dir, 4);
    std::filesystem::remove(dir / "photos" / "p2.exr");
    r = run_ps(dir, "'" + o + "/lights.json' -o '" + o + "/n.exr'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("p2.exr"), std::string::npos) << r.err;
}
