// `matgraph render --tile/--samples` and `matgraph merge`: a render split by pixels or by sample indices and
// merged is bit-identical to the whole render (exact float equality is the requirement here), and parts that
// do not belong together are refused, naming the file.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>

#include <OpenImageIO/imagebuf.h>

#include "render/trace/mesh.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

class SplitRender : public ::testing::Test {
  protected:
    void SetUp() override {
        std::string err;
        ASSERT_TRUE(render::trace::save_obj(render::trace::make_sphere(0.6f, 16, 8), dir_ / "ball.obj", err))
            << err;
        // Two bounces and an area-like environment, so the samples of a pixel differ and their order would
        // show in a floating-point sum.
        std::ofstream(dir_ / "scene.json") << R"({"format": "matgraph.scene", "version": 1,
          "image": {"width": 13, "height": 11}, "render": {"spp": 5, "max_depth": 3},
          "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 35},
          "materials": [{"name": "grey", "diffuse": [0.6, 0.5, 0.4]}],
          "objects": [{"mesh": "ball.obj", "material": "grey"}],
          "lights": [{"type": "directional", "direction": [0.3, 1, 1], "irradiance": 2}],
          "environment": {"type": "constant", "radiance": [0.3, 0.25, 0.2]}})";
    }
    std::string scene() const { return "'" + (dir_ / "scene.json").string() + "'"; }
    std::string file(const std::string& name) const { return (dir_ / name).string(); }
    int cli(const std::string& args) {
        const std::string cmd = std::string(MATGRAPH_CLI) + " " + args + " > '" + file("log.txt") + "' 2>&1";
        const int rc = std::system(cmd.c_str());
        return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    }
    std::string log() const {
        std::ifstream in(dir_ / "log.txt");
        return std::string(std::istreambuf_iterator<char>(in), {});
    }
    int render(const std::string& out, const std::string& extra, int threads = 2) {
        return cli("render " + scene() + " -o '" + file(out) + "' --quiet --threads " +
                   std::to_string(threads) + " " + extra);
    }
    int merge(const std::vector<std::string>& parts, const std::string& out) {
        std::string a = "merge --quiet -o '" + file(out) + "'";
        for (const auto& p : parts) a += " '" + file(p) + "'";
        return cli(a);
    }
    test::TempDir dir_{"split_render"};
};

// Every channel's floats, bit for bit.
void expect_bit_identical(const std::string& a, const std::string& b) {
    OIIO::ImageBuf x(a), y(b);
    ASSERT_TRUE(x.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << a;
    ASSERT_TRUE(y.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << b;
    ASSERT_EQ(x.spec().width, y.spec().width);
    ASSERT_EQ(x.spec().height, y.spec().height);
    ASSERT_EQ(x.spec().nchannels, 12);
    ASSERT_EQ(y.spec().nchannels, 12);
    EXPECT_EQ(x.spec().channelnames, y.spec().channelnames);
    const size_t n = size_t(x.spec().width) * x.spec().height * 12;
    std::vector<float> px(n), py(n);
    ASSERT_TRUE(x.get_pixels(x.roi(), OIIO::TypeDesc::FLOAT, px.data()));
    ASSERT_TRUE(y.get_pixels(y.roi(), OIIO::TypeDesc::FLOAT, py.data()));
    size_t differing = 0;
    for (size_t i = 0; i < n; ++i) differing += std::memcmp(&px[i], &py[i], sizeof(float)) != 0;
    EXPECT_EQ(differing, 0u) << a << " vs " << b;
    // Not trivially equal: the image has light and shade.
    float lo = 1e9f, hi = -1e9f;
    for (size_t i = 0; i < n; i += 12) lo = std::min(lo, px[i]), hi = std::max(hi, px[i]);
    EXPECT_GT(hi - lo, 0.05f);
}

}  // namespace

TEST_F(SplitRender, FourTilesMergeBitIdentical) {
    ASSERT_EQ(render("whole.exr", ""), 0) << log();
    // Uneven tiles, one thread each: neither the split nor the thread count shows in the merged image.
    ASSERT_EQ(render("t0.exr", "--tile 0,0,6,4", 1), 0) << log();
    ASSERT_EQ(render("t1.exr", "--tile 6,0,13,4", 1), 0) << log();
    ASSERT_EQ(render("t2.exr", "--tile 0,4,9,11", 1), 0) << log();
    ASSERT_EQ(render("t3.exr", "--tile 9,4,13,11", 1), 0) << log();
    OIIO::ImageBuf t3(file("t3.exr"));
    ASSERT_TRUE(t3.init_spec(file("t3.exr"), 0, 0));
    EXPECT_EQ(t3.spec().x, 9);  // data window inside the display window
    EXPECT_EQ(t3.spec().y, 4);
    EXPECT_EQ(t3.spec().width, 4);
    EXPECT_EQ(t3.spec().full_width, 13);
    EXPECT_EQ(t3.spec().full_height, 11);
    ASSERT_EQ(merge({"t2.exr", "t0.exr", "t3.exr", "t1.exr"}, "tiles.exr"), 0) << log();
    expect_bit_identical(file("whole.exr"), file("tiles.exr"));
}

TEST_F(SplitRender, AdaptiveTilesMergeBitIdenticalButRangesAreRefused) {
    // A pixel stops on its own samples only (passes of 8 from sample 0 in every tile): tiles stay exact.
    const std::string adaptive = "--spp 24 --min-spp 8 --target-error 0.01";
    ASSERT_EQ(render("whole.exr", adaptive), 0) << log();
    ASSERT_EQ(render("a.exr", adaptive + " --tile 0,0,13,5"), 0) << log();
    ASSERT_EQ(render("b.exr", adaptive + " --tile 0,5,13,11"), 0) << log();
    ASSERT_EQ(merge({"a.exr", "b.exr"}, "tiles.exr"), 0) << log();
    expect_bit_identical(file("whole.exr"), file("tiles.exr"));
    // Some pixels stopped early and some did not: adaptive sampling really acted.
    OIIO::ImageBuf w(file("whole.exr"));
    ASSERT_TRUE(w.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    const int spp = w.spec().channelindex("spp");
    ASSERT_GE(spp, 0);
    float lo = 1e9f, hi = 0.f;
    for (OIIO::ImageBuf::ConstIterator<float> it(w); !it.done(); ++it)
        lo = std::min(lo, it[spp]), hi = std::max(hi, it[spp]);
    EXPECT_LT(lo, 24.f);
    EXPECT_EQ(hi, 24.f);
    // A sample range cannot know where a pixel stops: refused.
    EXPECT_EQ(render("r.exr", adaptive + " --samples 8:16"), 1);
    EXPECT_NE(log().find("adaptive"), std::string::npos) << log();
}

TEST_F(SplitRender, SampleRangesAndMixedSplitsMergeBitIdentical) {
    ASSERT_EQ(render("whole.exr", ""), 0) << log();
    ASSERT_EQ(render("s0.exr", "--samples 0:3"), 0) << log();
    ASSERT_EQ(render("s1.exr", "--samples 3:2"), 0) << log();
    OIIO::ImageBuf s1(file("s1.exr"));
    ASSERT_TRUE(s1.init_spec(file("s1.exr"), 0, 0));
    EXPECT_EQ(s1.spec().get_int_attribute("matgraph:sample_first"), 3);
    EXPECT_EQ(s1.spec().get_int_attribute("matgraph:sample_count"), 2);
    EXPECT_EQ(s1.spec().get_int_attribute("matgraph:spp_total"), 5);
    ASSERT_EQ(merge({"s1.exr", "s0.exr"}, "ranges.exr"), 0) << log();
    expect_bit_identical(file("whole.exr"), file("ranges.exr"));
    // A part's own beauty is the mean of its samples: different from the whole render's.
    // Tiles and ranges together: the left half in one range, the right half in two.
    ASSERT_EQ(render("l.exr", "--tile 0,0,7,11"), 0) << log();
    ASSERT_EQ(render("r0.exr", "--tile 7,0,13,11 --samples 0:1"), 0) << log();
    ASSERT_EQ(render("r1.exr", "--tile 7,0,13,11 --samples 1:4"), 0) << log();
    ASSERT_EQ(merge({"r1.exr", "l.exr", "r0.exr"}, "mixed.exr"), 0) << log();
    expect_bit_identical(file("whole.exr"), file("mixed.exr"));
}

TEST_F(SplitRender, MismatchedPartsAreRefusedNamingTheFile) {
    ASSERT_EQ(render("a.exr", "--tile 0,0,7,11"), 0) << log();
    ASSERT_EQ(render("b.exr", "--tile 7,0,13,11"), 0) << log();
    ASSERT_EQ(render("c.exr", "--tile 5,0,13,11"), 0) << log();           // overlaps a.exr
    ASSERT_EQ(render("d.exr", "--tile 7,0,13,11 --spp 6"), 0) << log();   // another spp
    ASSERT_EQ(render("e.exr", "--tile 7,0,13,11 --seed 9"), 0) << log();  // another render key
    ASSERT_EQ(render("g.exr", "--tile 7,0,13,11 --light-choice geometric"), 0) << log();  // and another
    ASSERT_EQ(render("whole.exr", ""), 0) << log();

    EXPECT_EQ(merge({"a.exr"}, "m.exr"), 1);  // right half missing
    EXPECT_NE(log().find("a part is missing"), std::string::npos) << log();
    EXPECT_EQ(merge({"a.exr", "c.exr"}, "m.exr"), 1);
    EXPECT_NE(log().find("c.exr' overlaps"), std::string::npos) << log();
    EXPECT_EQ(merge({"a.exr", "d.exr"}, "m.exr"), 1);
    EXPECT_NE(log().find("d.exr' is not a part of the same render"), std::string::npos) << log();
    EXPECT_NE(log().find("spp 6 vs 5"), std::string::npos) << log();
    EXPECT_EQ(merge({"a.exr", "e.exr"}, "m.exr"), 1);
    EXPECT_NE(log().find("e.exr'"), std::string::npos) << log();
    EXPECT_EQ(merge({"a.exr", "g.exr"}, "m.exr"), 1);
    EXPECT_NE(log().find("g.exr' is not a part of the same render"), std::string::npos) << log();
    EXPECT_EQ(merge({"a.exr", "whole.exr"}, "m.exr"), 1);  // a whole render carries no sums
    EXPECT_NE(log().find("whole.exr' is not a render part"), std::string::npos) << log();
    EXPECT_FALSE(std::filesystem::exists(file("m.exr")));
    EXPECT_EQ(merge({"a.exr", "b.exr"}, "m.exr"), 0) << log();

    // Bad split options are usage errors.
    EXPECT_EQ(render("x.exr", "--tile 3,3,2,5"), 2);
    EXPECT_EQ(render("x.exr", "--samples 2"), 2);
    EXPECT_EQ(render("x.exr", "--samples 4:3"), 1);  // past --spp 5
    EXPECT_NE(log().find("samples 4..6"), std::string::npos) << log();
    EXPECT_EQ(render("x.exr", "--tile 0,0,14,11"), 1);  // outside the image
    EXPECT_NE(log().find("outside"), std::string::npos) << log();
    EXPECT_EQ(render("x.png", "--tile 0,0,2,2"), 2);  // a part needs EXR for its sums
}
