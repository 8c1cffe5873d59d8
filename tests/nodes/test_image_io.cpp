// Tests of nodes/image/image_io: round trips, colour decoding, bad files, atomic writes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include <OpenImageIO/imageio.h>

#include "core/color.h"
#include "graph/evaluator.h"
#include "nodes/common.h"
#include "nodes/image/image_io.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;
namespace fs = std::filesystem;

namespace {

OIIO::ImageBuf ramp(int w, int h, int c, int levels) {
    return test::make_image(w, h, c, [=](int x, int y, int ch) {
        return float((x * 7 + y * 13 + ch * 29) % (levels + 1)) / float(levels);
    });
}

bool load(const fs::path& f, OIIO::ImageBuf& out, ImageKind kind, std::string& err,
          const std::string& cs = "auto") {
    LoadOptions o;
    o.kind = kind;
    o.colorspace = cs;
    return load_image(f, out, o, err);
}

bool save(const fs::path& f, const OIIO::ImageBuf& img, ImageKind kind, SaveBits bits, std::string& err) {
    SaveOptions o;
    o.kind = kind;
    o.bits = bits;
    return save_image(f, img, o, err);
}

int count_files(const fs::path& dir) {
    int n = 0;
    for (auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
    return n;
}

}  // namespace

// The OCIO transform that loads and saves sRGB files agrees with core/color.h's exact curve.
TEST(ImageIo, OcioSrgbAgreesWithTheExactCurve) {
    auto img = test::make_image(256, 1, 3, [](int x, int, int) { return x / 255.f; });
    std::string err;
    ASSERT_TRUE(convert_srgb(img, true, err)) << err;
    const auto p = read_pixels(img);
    for (int x = 0; x < 256; ++x) ASSERT_NEAR(p[x * 3], srgb_decode(x / 255.f), 2e-5f) << x;
    ASSERT_TRUE(convert_srgb(img, false, err));
    const auto q = read_pixels(img);
    for (int x = 0; x < 256; ++x) ASSERT_NEAR(q[x * 3 + 1], x / 255.f, 5e-5f) << x;
}

TEST(ImageIo, DataRoundTripsAreExact) {
    test::TempDir dir("io-data");
    std::string err;
    struct Case {
        const char* name;
        SaveBits bits;
        int levels;
        float tol;
    };
    for (const Case& c : {Case{"a8.png", SaveBits::u8, 255, 1e-7f}, Case{"a16.png", SaveBits::u16, 65535, 1e-7f},
                          Case{"a8.tif", SaveBits::u8, 255, 1e-7f}, Case{"a16.tif", SaveBits::u16, 65535, 1e-7f},
                          Case{"af.tif", SaveBits::f32, 1000, 0.f}, Case{"ah.exr", SaveBits::half, 1024, 0.f},
                          Case{"af.exr", SaveBits::f32, 997, 0.f}}) {
        for (int nc : {1, 4}) {
            auto img = ramp(37, 21, nc, c.levels);
            const fs::path f = dir / (std::to_string(nc) + c.name);
            ASSERT_TRUE(save(f, img, ImageKind::data, c.bits, err)) << f << ": " << err;
            OIIO::ImageBuf back;
            ASSERT_TRUE(load(f, back, ImageKind::data, err)) << err;
            ASSERT_EQ(back.spec().nchannels, nc);
            ASSERT_EQ(back.spec().width, 37);
            EXPECT_LE(test::max_abs_diff(img, back), c.tol) << f;
        }
    }
}

TEST(ImageIo, ColourRoundTripsThroughSrgbFiles) {
    test::TempDir dir("io-colour");
    std::string err;
    // Linear values: what the file holds is sRGB-encoded, so the round trip error is the quantisation of the
    // encoded value, mapped back through the curve.
    auto img = test::make_image(64, 8, 3, [](int x, int y, int c) { return float(x + 64 * y + c) / 600.f; });
    for (auto [name, bits, q] : {std::tuple{"c8.png", SaveBits::u8, 255.f}, std::tuple{"c16.png", SaveBits::u16, 65535.f},
                                 std::tuple{"c16.tif", SaveBits::u16, 65535.f}}) {
        const fs::path f = dir / name;
        ASSERT_TRUE(save(f, img, ImageKind::color, bits, err)) << err;
        OIIO::ImageBuf raw, back;
        ASSERT_TRUE(load(f, raw, ImageKind::data, err)) << err;
        ASSERT_TRUE(load(f, back, ImageKind::color, err)) << err;
        const auto p = read_pixels(img), r = read_pixels(raw), b = read_pixels(back);
        for (size_t i = 0; i < p.size(); ++i) {
            ASSERT_NEAR(r[i], std::round(srgb_encode(p[i]) * q) / q, 1.f / q + 1e-6f) << name << " " << i;
            ASSERT_NEAR(b[i], srgb_decode(r[i]), 3e-5f) << name;
            ASSERT_NEAR(b[i], p[i], q < 300 ? 0.01f : 1e-4f) << name;
        }
    }
    // Half/float files stay linear.
    for (auto [name, bits, tol] : {std::tuple{"c.exr", SaveBits::half, 1e-3f}, std::tuple{"cf.exr", SaveBits::f32, 0.f}}) {
        ASSERT_TRUE(save(dir / name, img, ImageKind::color, bits, err)) << err;
        OIIO::ImageBuf back;
        ASSERT_TRUE(load(dir / name, back, ImageKind::color, err));
        EXPECT_LE(test::max_abs_diff(back, img), tol) << name;
    }
}

TEST(ImageIo, SrgbDecodeOfKnownFileValues) {
    test::TempDir dir("io-srgb");
    std::string err;
    // 16-bit value 32768 = sRGB 0.5 -> 0.2140 linear; 8-bit 0 and 255 -> 0 and 1.
    auto img = test::make_image(3, 1, 1, [](int x, int, int) { return x == 0 ? 32768.f / 65535.f : (x == 1 ? 0.f : 1.f); });
    ASSERT_TRUE(save(dir / "g.png", img, ImageKind::data, SaveBits::u16, err));
    OIIO::ImageBuf back, data;
    ASSERT_TRUE(load(dir / "g.png", back, ImageKind::color, err));
    auto p = read_pixels(back);  // a grey colour image comes back as RGB: pixel k is p[3k .. 3k+2]
    ASSERT_EQ(back.spec().nchannels, 3);
    EXPECT_NEAR(p[0], 0.2140f, 1e-4f);
    EXPECT_NEAR(p[3], 0.f, 1e-7f);
    EXPECT_NEAR(p[6], 1.f, 1e-5f);
    // Data maps are untouched; an explicit "linear" colour space also leaves the values.
    ASSERT_TRUE(load(dir / "g.png", data, ImageKind::data, err));
    EXPECT_NEAR(read_pixels(data)[0], 32768.f / 65535.f, 1e-7f);
    ASSERT_TRUE(load(dir / "g.png", data, ImageKind::color, err, "linear"));
    EXPECT_NEAR(read_pixels(data)[0], 32768.f / 65535.f, 1e-7f);
    // An unknown colour space without an OCIO config is an error naming the file.
    EXPECT_FALSE(load(dir / "g.png", data, ImageKind::color, err, "no_such_space"));
    EXPECT_NE(err.find("g.png"), std::string::npos) << err;
}

TEST(ImageIo, AlphaStaysUnassociatedAndUnconverted) {
    test::TempDir dir("io-alpha");
    std::string err;
    auto img = test::make_image(4, 4, 4, [](int x, int, int c) { return c == 3 ? 0.25f * x : 0.5f; });
    ASSERT_TRUE(save(dir / "a.png", img, ImageKind::color, SaveBits::u16, err)) << err;
    OIIO::ImageBuf back;
    ASSERT_TRUE(load(dir / "a.png", back, ImageKind::color, err));
    const auto p = read_pixels(back);
    for (int x = 0; x < 4; ++x) {
        EXPECT_NEAR(p[x * 4 + 3], 0.25f * x, 1e-4f);  // alpha not curved
        if (x > 0) EXPECT_NEAR(p[x * 4 + 0], 0.5f, 1e-3f);  // colour not premultiplied
    }
}

TEST(ImageIo, BadFilesAreClearErrors) {
    test::TempDir dir("io-bad");
    OIIO::ImageBuf img;
    std::string err;
    EXPECT_FALSE(load(dir / "missing.png", img, ImageKind::color, err));
    EXPECT_NE(err.find("missing.png"), std::string::npos) << err;
    EXPECT_NE(err.find("does not exist"), std::string::npos) << err;

    std::string noise;
    uint32_t s = 12345;
    for (int i = 0; i < 4096; ++i) noise += char((s = s * 1664525u + 1013904223u) >> 24);
    test::write_bytes(dir / "corrupt.png", noise);
    EXPECT_FALSE(load(dir / "corrupt.png", img, ImageKind::color, err));
    EXPECT_NE(err.find("corrupt.png"), std::string::npos) << err;

    test::write_bytes(dir / "empty.png", "");
    EXPECT_FALSE(load(dir / "empty.png", img, ImageKind::color, err));
    EXPECT_NE(err.find("empty.png"), std::string::npos) << err;
    EXPECT_NE(err.find("0 bytes"), std::string::npos) << err;

    // A PNG cut in half.
    ASSERT_TRUE(save(dir / "whole.png", ramp(128, 128, 3, 255), ImageKind::data, SaveBits::u8, err));
    std::ifstream in(dir / "whole.png", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    test::write_bytes(dir / "cut.png", bytes.substr(0, bytes.size() / 2));
    EXPECT_FALSE(load(dir / "cut.png", img, ImageKind::color, err));
    EXPECT_NE(err.find("cut.png"), std::string::npos) << err;

    EXPECT_FALSE(load(dir.path(), img, ImageKind::color, err));
    EXPECT_NE(err.find("folder"), std::string::npos) << err;
}

TEST(ImageIo, NonFinitePixelsAreErrorsWithTheirCount) {
    test::TempDir dir("io-nan");
    auto img = test::make_image(8, 8, 3, [](int x, int y, int c) {
        if (x == 1 && y == 1) return std::numeric_limits<float>::quiet_NaN();        // 3 values
        if (x == 2 && y == 5 && c == 0) return std::numeric_limits<float>::infinity();  // 1 value
        return 0.5f;
    });
    // Write it behind save_image's back (save_image refuses it, see below).
    ASSERT_TRUE(img.write((dir / "nan.exr").string(), OIIO::TypeDesc::FLOAT));
    OIIO::ImageBuf back;
    std::string err;
    EXPECT_FALSE(load(dir / "nan.exr", back, ImageKind::color, err));
    EXPECT_NE(err.find("nan.exr"), std::string::npos) << err;
    EXPECT_NE(err.find("4 NaN/Inf"), std::string::npos) << err;

    EXPECT_FALSE(save(dir / "out.exr", img, ImageKind::color, SaveBits::f32, err));
    EXPECT_NE(err.find("4 NaN/Inf"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

TEST(ImageIo, SaveIsAtomicAndRefusesWhatItCannotStore) {
    test::TempDir dir("io-atomic");
    std::string err;
    auto img = ramp(16, 16, 3, 255);
    ASSERT_TRUE(save(dir / "keep.png", img, ImageKind::data, SaveBits::u8, err));
    const auto before = fs::file_size(dir / "keep.png");
    // Failed saves leave the older file as it was and no temporary behind.
    auto bad = test::make_image(16, 16, 3, [](int, int, int) { return NAN; });
    EXPECT_FALSE(save(dir / "keep.png", bad, ImageKind::data, SaveBits::u8, err));
    EXPECT_FALSE(save(dir / "keep.png", img, ImageKind::data, SaveBits::half, err));
    EXPECT_NE(err.find("PNG"), std::string::npos) << err;
    EXPECT_FALSE(save(dir / "x.exr", img, ImageKind::data, SaveBits::u8, err));
    EXPECT_FALSE(save(dir / "x.nosuchformat", img, ImageKind::data, SaveBits::u8, err));
    EXPECT_NE(err.find("x.nosuchformat"), std::string::npos) << err;
    EXPECT_FALSE(save(dir / "empty.png", OIIO::ImageBuf(), ImageKind::data, SaveBits::u8, err));
    // Renaming onto a folder fails after the write: the temporary must be cleaned up.
    fs::create_directories(dir / "taken.png" / "inside");
    EXPECT_FALSE(save(dir / "taken.png", img, ImageKind::data, SaveBits::u8, err));
    EXPECT_NE(err.find("taken.png"), std::string::npos) << err;
    EXPECT_EQ(fs::file_size(dir / "keep.png"), before);
    EXPECT_EQ(count_files(dir.path()), 1);
    // Overwriting works and creates parent folders.
    ASSERT_TRUE(save(dir / "keep.png", ramp(8, 8, 1, 255), ImageKind::data, SaveBits::u8, err)) << err;
    ASSERT_TRUE(save(dir / "sub/deeper/n.tif", img, ImageKind::color, SaveBits::automatic, err)) << err;
    OIIO::ImageBuf back;
    ASSERT_TRUE(load(dir / "keep.png", back, ImageKind::data, err));
    EXPECT_EQ(back.spec().width, 8);
    EXPECT_EQ(count_files(dir.path()), 1);
}

TEST(ImageIoNodes, LoadAndSaveThroughTheGraph) {
    test::TempDir dir("io-nodes");
    std::string err;
    ASSERT_TRUE(save(dir / "in.png", ramp(12, 10, 3, 255), ImageKind::color, SaveBits::u8, err));
    GraphDocument doc;
    doc.base_dir = dir.path();
    auto& l = doc.add_node("l", "load_image");
    l.params["file"] = "in.png";
    auto& s = doc.add_node("s", "save_image");
    s.params["file"] = "out.exr";
    s.params["bits"] = "float";
    doc.connect("l.image", "s", "image");
    Evaluator ev;
    EvalResults res;
    auto rep = ev.evaluate(doc, {"s.file"}, res);
    ASSERT_TRUE(rep.ok) << rep.summary();
    OIIO::ImageBuf a, b;
    ASSERT_TRUE(load(dir / "in.png", a, ImageKind::color, err));
    ASSERT_TRUE(load(dir / "out.exr", b, ImageKind::color, err));
    EXPECT_LT(test::max_abs_diff(a, b), 1e-6f);

    l.params["file"] = "nope.png";
    rep = ev.evaluate(doc, {"s.file"}, res);
    ASSERT_FALSE(rep.ok);
    std::string all;
    for (auto& e : rep.errors) all += e;
    EXPECT_NE(all.find("nope.png"), std::string::npos) << all;
}
