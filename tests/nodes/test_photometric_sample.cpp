// The multi-photo sample shipped in samples/multi_photo: its photos reproduce its known height through
// photometric_stereo and normal_integrate, and its graph is the documented flow.
#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nodes/common.h"
#include "nodes/photometric/normal_integrate.h"
#include "nodes/photometric/photometric_stereo.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

TEST(PhotometricSample, PhotosReproduceTheKnownHeight) {
    const std::filesystem::path dir = std::filesystem::path(MATGRAPH_SOURCE_DIR) / "samples" / "multi_photo";
    std::vector<PhotometricLight> lights;
    std::string err;
    ASSERT_TRUE(read_lights_file(dir / "lights.json", lights, err)) << err;
    ASSERT_GE(lights.size(), 3u);
    std::vector<OIIO::ImageBuf> photos(lights.size());
    std::vector<const OIIO::ImageBuf*> ptrs;
    for (size_t k = 0; k < lights.size(); ++k) {
        ASSERT_TRUE(load_linear_photo(lights[k].file, lights[k].colorspace, photos[k], err)) << err;
        ptrs.push_back(&photos[k]);
    }
    PhotometricResult ps;
    ASSERT_TRUE(photometric_stereo(ptrs, lights, {}, ps, err)) << err;
    EXPECT_LT(ps.flagged, size_t(ps.normal.spec().width) * ps.normal.spec().height / 100);
    IntegrateOptions opt;
    opt.normalize = true;
    IntegrateResult hi;
    ASSERT_TRUE(normal_integrate(ps.normal, opt, hi, err)) << err;
    // The photos were rendered with depth 0.03 (graph file): integration finds it within 10%.
    const auto graph = nlohmann::json::parse(test::read_text(dir / "multi_photo.json"));
    const float depth = graph["nodes"]["material"]["params"]["depth"].get<float>();
    EXPECT_NEAR(hi.depth, depth, 0.1f * depth);
    // Height in texels against the known field (mean removed).
    OIIO::ImageBuf truth((dir / "height_truth.png").string());
    ASSERT_TRUE(truth.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    const auto t = read_pixels(truth), z = read_pixels(hi.height);
    ASSERT_EQ(t.size(), z.size());
    const double w = truth.spec().width;
    double mt = 0, mz = 0;
    for (size_t i = 0; i < t.size(); ++i) mt += t[i] * depth * w, mz += z[i] * hi.scale;
    mt /= double(t.size()), mz /= double(t.size());
    double s = 0;
    for (size_t i = 0; i < t.size(); ++i) {
        const double d = (z[i] * hi.scale - mz) - (t[i] * depth * w - mt);
        s += d * d;
    }
    EXPECT_LT(std::sqrt(s / double(t.size())), 0.25);  // texels, of ~5.8 texels of relief
    // The graph is the documented flow: photos -> photometric_stereo -> normal_integrate -> material.
    EXPECT_EQ(graph["nodes"]["ps"]["type"], "photometric_stereo");
    EXPECT_EQ(graph["nodes"]["height"]["inputs"]["normal"], "ps.normal");
    EXPECT_EQ(graph["nodes"]["material"]["inputs"]["height"], "height.height");
    EXPECT_EQ(graph["nodes"]["photo_0"]["type"], "load_image");
}
