// The material: validation and the material folder (save / load round trip, atomic save, errors).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <OpenImageIO/imageio.h>

#include "render/material.h"
#include "render/rotation.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::render;
namespace fs = std::filesystem;

namespace {

ImagePtr img(int w, int h, int c, std::function<float(int, int, int)> f) {
    return std::make_shared<const OIIO::ImageBuf>(test::make_image(w, h, c, f));
}

// A material using every kind of map: images in range, an HDR specular map, K = 4 index, hue rotation.
Material full_material() {
    Material m;
    const int W = 24, H = 16;
    m.height = Map(img(W, H, 1, [](int x, int y, int) { return 0.5f + 0.4f * std::sin(x * 0.7f + y * 0.3f); }));
    m.diffuse = Map(img(W, H, 3, [](int x, int y, int c) { return (x * 7 + y * 13 + c * 29) % 97 / 96.0f; }));
    m.specular_mask = Map(img(W, H, 1, [](int x, int, int) { return x / 23.0f; }));
    m.fresnel = Map(std::vector<float>{0.04f});
    m.index = Map(img(W, H, 4, [](int x, int y, int c) { return ((x + y + c) % 4 == 0) ? 0.7f : 0.1f; }));
    m.rotation = Map(img(W, H, 1, [](int x, int y, int) { return float(x + y) * 0.3f; }));
    for (int k = 0; k < 3; ++k)
        m.specular_maps.push_back(Map(img(32, 32, 3, [k](int x, int y, int c) { return (x + y + c + k) % 5 / 4.0f; })));
    m.specular_maps.push_back(Map(img(16, 16, 3, [](int x, int, int c) { return 3.0f * x + c; })));  // HDR
    m.tilt.points = {{0, 0}, {0.3f, 0.5f}, {1, 1}};
    m.tilt.linear = true;
    m.depth = 0.05f;
    m.specular_scale = 1.5f;
    m.tiling_u = 2.f, m.tiling_v = 3.f;
    m.provenance = {{"tool", "test"}, {"source", "synthetic"}};
    return m;
}

std::vector<float> px(const Map& m) {
    if (!m.image) return m.constant;
    std::vector<float> v(size_t(m.image->spec().width) * m.image->spec().height * m.image->spec().nchannels);
    m.image->get_pixels(m.image->roi(), OIIO::TypeDesc::FLOAT, v.data());
    return v;
}

float max_diff(const Map& a, const Map& b) {
    const auto x = px(a), y = px(b);
    if (x.size() != y.size()) return INFINITY;
    float d = 0;
    for (size_t i = 0; i < x.size(); ++i) d = std::max(d, std::fabs(x[i] - y[i]));
    return d;
}

float max_angle_diff(const Map& a, const Map& b) {
    const auto x = px(a), y = px(b);
    if (x.size() != y.size()) return INFINITY;
    float d = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        float e = std::fmod(std::fabs(x[i] - y[i]), 2 * float(M_PI));
        d = std::max(d, std::min(e, 2 * float(M_PI) - e));
    }
    return d;
}

std::vector<unsigned short> file_pixels16(const fs::path& f) {
    auto in = OIIO::ImageInput::open(f.string());
    EXPECT_TRUE(in) << f;
    if (!in) return {};
    std::vector<unsigned short> v(size_t(in->spec().width) * in->spec().height * in->spec().nchannels);
    in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::UINT16, v.data());
    return v;
}

}  // namespace

TEST(Material, ValidateReportsEachProblemByMapName) {
    Material ok;
    ok.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    EXPECT_TRUE(ok.validate().empty());
    EXPECT_TRUE(full_material().validate().empty());

    auto has = [](const std::vector<std::string>& v, const std::string& s) {
        for (const auto& e : v)
            if (e.find(s) != std::string::npos) return true;
        return false;
    };
    Material m;
    EXPECT_TRUE(has(m.validate(), "specular"));
    m = full_material();
    m.height = Map(img(8, 8, 1, [](int, int, int) { return 0.5f; }));
    EXPECT_TRUE(has(m.validate(), "'height' is 8x8"));
    m = full_material();
    m.diffuse = Map(img(24, 16, 1, [](int, int, int) { return 0.5f; }));
    EXPECT_TRUE(has(m.validate(), "map 'diffuse': expected 3"));
    m = full_material();
    m.index = Map(img(24, 16, 3, [](int, int, int) { return 0.3f; }));
    EXPECT_TRUE(has(m.validate(), "map 'index': 3 channel(s) but 4"));
    m = full_material();
    m.index = Map();
    EXPECT_TRUE(has(m.validate(), "map 'index': missing"));
    m = full_material();
    m.specular_mask = Map(img(24, 16, 1, [](int x, int y, int) { return (x == 3 && y == 2) ? NAN : 0.5f; }));
    EXPECT_TRUE(has(m.validate(), "map 'specular_mask': 1 NaN/Inf"));
    m = full_material();
    m.specular_maps[2] = Map(std::vector<float>{1, 1});
    EXPECT_TRUE(has(m.validate(), "map 'specular_2'"));
    m = full_material();
    m.tilt.points = {{0, 0}, {0.5f, 1.5f}, {1, 1}};
    EXPECT_TRUE(has(m.validate(), "tilt"));
    m = full_material();
    m.tiling_u = 0;
    EXPECT_TRUE(has(m.validate(), "tiling"));
}

TEST(Material, SaveLoadRoundTrip) {
    test::TempDir tmp("matgraph-material");
    const Material m = full_material();
    std::string err;
    ASSERT_TRUE(save_material(m, tmp / "a", err)) << err;
    Material l;
    ASSERT_TRUE(load_material(tmp / "a", l, err)) << err;

    // Values within quantisation: 16-bit data, 16-bit sRGB (<= 1e-4 linear), hue, exact HDR EXR.
    EXPECT_LE(max_diff(m.height, l.height), 0.5f / 65535 + 1e-7f);
    EXPECT_LE(max_diff(m.specular_mask, l.specular_mask), 0.5f / 65535 + 1e-7f);
    EXPECT_LE(max_diff(m.index, l.index), 0.5f / 65535 + 1e-7f);
    EXPECT_LE(max_diff(m.diffuse, l.diffuse), 1e-4f);
    for (int k = 0; k < 3; ++k) EXPECT_LE(max_diff(m.specular_maps[k], l.specular_maps[k]), 1e-4f);
    EXPECT_EQ(max_diff(m.specular_maps[3], l.specular_maps[3]), 0.f);
    EXPECT_LE(max_angle_diff(m.rotation, l.rotation), 1e-4f);
    EXPECT_EQ(l.fresnel.constant, m.fresnel.constant);
    EXPECT_EQ(l.index.channels(), 4);
    EXPECT_EQ(l.tilt.points, m.tilt.points);
    EXPECT_EQ(l.tilt.linear, true);
    EXPECT_EQ(l.depth, m.depth);
    EXPECT_EQ(l.specular_scale, m.specular_scale);
    EXPECT_EQ(l.tiling_u, 2.f);
    EXPECT_EQ(l.tiling_v, 3.f);
    EXPECT_EQ(l.provenance, m.provenance);
    EXPECT_TRUE(fs::exists(tmp / "a" / "diffuse.png"));
    EXPECT_TRUE(fs::exists(tmp / "a" / "specular_3.exr"));
    EXPECT_TRUE(fs::exists(tmp / "a" / "index_1.png"));
    EXPECT_FALSE(fs::exists(tmp / "a" / "fresnel.png"));  // constants stay constants

    // Load then save round-trips exactly: the second folder's pixels equal the first's, and loading it
    // gives the very same floats.
    ASSERT_TRUE(save_material(l, tmp / "b", err)) << err;
    for (const char* f : {"height.png", "diffuse.png", "specular_mask.png", "index_0.png", "index_1.png",
                          "rotation.png", "specular_0.png", "specular_2.png"})
        EXPECT_EQ(file_pixels16(tmp / "a" / f), file_pixels16(tmp / "b" / f)) << f;
    Material l2;
    ASSERT_TRUE(load_material(tmp / "b", l2, err)) << err;
    EXPECT_EQ(max_diff(l.height, l2.height), 0.f);
    EXPECT_EQ(max_diff(l.diffuse, l2.diffuse), 0.f);
    EXPECT_EQ(max_diff(l.index, l2.index), 0.f);
    EXPECT_EQ(max_diff(l.rotation, l2.rotation), 0.f);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(max_diff(l.specular_maps[k], l2.specular_maps[k]), 0.f);
}

TEST(Material, FileCacheRereadsOnlyChangedMaps) {
    test::TempDir tmp("matgraph-material");
    const Material m = full_material();
    std::string err;
    ASSERT_TRUE(save_material(m, tmp / "a", err)) << err;
    MaterialFileCache cache;
    Material first, again, plain;
    ASSERT_TRUE(load_material(tmp / "a", first, err, &cache)) << err;
    const size_t files = cache.reads();
    EXPECT_GE(files, 8u);
    EXPECT_EQ(cache.hits(), 0u);
    ASSERT_TRUE(load_material(tmp / "a", again, err, &cache)) << err;
    EXPECT_EQ(cache.reads(), files);  // nothing changed: nothing read
    EXPECT_EQ(cache.hits(), files);
    EXPECT_EQ(max_diff(first.diffuse, again.diffuse), 0.f);
    EXPECT_EQ(max_diff(first.specular_maps[1], again.specular_maps[1]), 0.f);

    // A specular map repainted and renamed into place (new inode) is read again, alone, and its new pixels
    // arrive; an untouched map still comes from the cache.
    const fs::path spec = tmp / "a" / "specular_1.png", painted = tmp / "painted.png";
    {
        auto in = OIIO::ImageInput::open(spec.string());
        ASSERT_TRUE(in);
        OIIO::ImageSpec s = in->spec();
        std::vector<uint16_t> px(size_t(s.width) * s.height * s.nchannels, 65535);
        in->close();
        auto out = OIIO::ImageOutput::create(painted.string());
        s.set_format(OIIO::TypeDesc::UINT16);
        ASSERT_TRUE(out && out->open(painted.string(), s) && out->write_image(OIIO::TypeDesc::UINT16, px.data()));
        out->close();
    }
    fs::rename(painted, spec);
    Material after;
    ASSERT_TRUE(load_material(tmp / "a", after, err, &cache)) << err;
    EXPECT_EQ(cache.reads(), files + 1);
    ASSERT_TRUE(load_material(tmp / "a", plain, err)) << err;  // the same folder without a cache
    EXPECT_EQ(max_diff(after.specular_maps[1], plain.specular_maps[1]), 0.f);
    EXPECT_GT(max_diff(after.specular_maps[1], first.specular_maps[1]), 0.1f);
    EXPECT_EQ(max_diff(after.diffuse, plain.diffuse), 0.f);
}

TEST(Material, EightBitRoundTripAndOddIndexCounts) {
    test::TempDir tmp("matgraph-material");
    for (int K : {1, 2, 5}) {
        Material m;
        m.diffuse = Map(img(8, 8, 3, [](int x, int y, int c) { return (x + y * 8 + c) / 70.0f; }));
        for (int k = 0; k < K; ++k) m.specular_maps.push_back(Map(std::vector<float>{1, 0.5f, 0.25f}));
        if (K > 1) m.index = Map(img(8, 8, K, [K](int x, int, int c) { return (x + c) % K == 0 ? 1.f : 0.f; }));
        SaveOptions o;
        o.sixteen_bit = false;
        std::string err;
        const fs::path d = tmp.path() / (std::string("k") + std::to_string(K));
        ASSERT_TRUE(save_material(m, d, err, o)) << err;
        Material l;
        ASSERT_TRUE(load_material(d, l, err)) << err;
        EXPECT_EQ(l.specular_maps.size(), size_t(K));
        EXPECT_EQ(l.index.channels(), K > 1 ? K : 0);
        if (K > 1) {
            EXPECT_EQ(max_diff(m.index, l.index), 0.f);  // 0 and 1 are exact in 8 bits
        }
        EXPECT_LE(max_diff(m.diffuse, l.diffuse), 0.01f);
        ASSERT_TRUE(save_material(l, d, err, o)) << err;  // overwrite in place
        Material l2;
        ASSERT_TRUE(load_material(d, l2, err)) << err;
        EXPECT_EQ(max_diff(l.diffuse, l2.diffuse), 0.f);
    }
}

TEST(Material, InterruptedSaveKeepsTheOldMaterial) {
    test::TempDir tmp("matgraph-material");
    const fs::path d = tmp / "mat";
    Material old_m;
    old_m.specular_maps.push_back(Map(std::vector<float>{0.2f, 0.3f, 0.4f}));
    old_m.depth = 0.123f;
    std::string err;
    ASSERT_TRUE(save_material(old_m, d, err)) << err;
    for (int after : {0, 1, 3, 6}) {
        SaveOptions o;
        o.fail_after_files = after;
        EXPECT_FALSE(save_material(full_material(), d, err, o));
        EXPECT_NE(err.find("interrupted"), std::string::npos) << err;
        Material l;
        ASSERT_TRUE(load_material(d, l, err)) << err;
        EXPECT_EQ(l.depth, 0.123f);
        EXPECT_EQ(l.specular_maps[0].constant, old_m.specular_maps[0].constant);
    }
    // Nothing but the material is left beside it: no temporary or old folders.
    int entries = 0;
    for (const auto& e : fs::directory_iterator(tmp.path())) {
        ++entries;
        EXPECT_EQ(e.path().filename(), "mat");
    }
    EXPECT_EQ(entries, 1);
    // A successful save then replaces it.
    ASSERT_TRUE(save_material(full_material(), d, err)) << err;
    Material l;
    ASSERT_TRUE(load_material(d, l, err)) << err;
    EXPECT_EQ(l.specular_maps.size(), 4u);
}

TEST(Material, SaveRefusesToReplaceForeignFoldersAndInvalidMaterials) {
    test::TempDir tmp("matgraph-material");
    fs::create_directories(tmp / "docs");
    test::write_bytes(tmp / "docs" / "thesis.txt", "precious");
    Material m;
    m.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    std::string err;
    EXPECT_FALSE(save_material(m, tmp / "docs", err));
    EXPECT_TRUE(fs::exists(tmp / "docs" / "thesis.txt"));
    EXPECT_NE(err.find("docs"), std::string::npos);
    Material bad;
    EXPECT_FALSE(save_material(bad, tmp / "bad", err));
    EXPECT_NE(err.find("specular"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(tmp / "bad"));
}

TEST(Material, LoadErrorsNameTheFile) {
    test::TempDir tmp("matgraph-material");
    std::string err;
    Material l;
    EXPECT_FALSE(load_material(tmp / "none", l, err));
    EXPECT_NE(err.find("material.json"), std::string::npos);
    fs::create_directories(tmp / "m");
    test::write_bytes(tmp / "m" / "material.json", "{not json");
    EXPECT_FALSE(load_material(tmp / "m", l, err));
    EXPECT_NE(err.find("not valid JSON"), std::string::npos);
    test::write_bytes(tmp / "m" / "material.json",
                      R"({"matgraph_material": 1, "maps": {"diffuse": {"file": "missing.png", "encoding": "srgb"},
                          "specular": [{"constant": [1,1,1]}]}})");
    EXPECT_FALSE(load_material(tmp / "m", l, err));
    EXPECT_NE(err.find("missing.png"), std::string::npos) << err;
    EXPECT_NE(err.find("diffuse"), std::string::npos) << err;
    test::write_bytes(tmp / "m" / "material.json", R"({"matgraph_material": 99, "maps": {}})");
    EXPECT_FALSE(load_material(tmp / "m", l, err));
    EXPECT_NE(err.find("newer"), std::string::npos) << err;
    test::write_bytes(tmp / "m" / "missing.png", "garbage bytes, not a png");
    test::write_bytes(tmp / "m" / "material.json",
                      R"({"matgraph_material": 1, "maps": {"diffuse": {"file": "missing.png", "encoding": "srgb"},
                          "specular": [{"constant": [1,1,1]}]}})");
    EXPECT_FALSE(load_material(tmp / "m", l, err));
    EXPECT_NE(err.find("missing.png"), std::string::npos) << err;
}

TEST(Material, LoadsMapsEditedInAPaintProgram) {
    // A grey + alpha diffuse and an RGBA (8-bit) mask, as a paint program may save them.
    test::TempDir tmp("matgraph-material");
    const fs::path d = tmp / "m";
    fs::create_directories(d);
    auto write = [&](const char* name, int c, std::function<float(int, int, int)> f) {
        auto out = OIIO::ImageOutput::create((d / name).string());
        ASSERT_TRUE(out);
        OIIO::ImageSpec spec(4, 4, c, OIIO::TypeDesc::UINT8);
        spec.alpha_channel = c - 1;
        std::vector<unsigned char> px(16 * c);
        for (int i = 0; i < 16 * c; ++i) px[i] = (unsigned char)std::lround(f(i / c % 4, i / c / 4, i % c) * 255);
        ASSERT_TRUE(out->open((d / name).string(), spec));
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
        out->close();
    };
    write("diffuse.png", 2, [](int x, int, int c) { return c == 0 ? x / 3.f : 0.5f; });  // alpha 0.5
    write("mask.png", 4, [](int, int y, int c) { return c == 3 ? 0.2f : y / 3.f; });
    test::write_bytes(d / "material.json", R"({"matgraph_material": 1, "maps": {
        "diffuse": {"file": "diffuse.png", "encoding": "srgb"},
        "specular_mask": {"file": "mask.png", "encoding": "data"},
        "specular": [{"constant": [1, 1, 1]}]}})");
    Material l;
    std::string err;
    ASSERT_TRUE(load_material(d, l, err)) << err;
    float c[3];
    l.diffuse.image->getpixel(3, 0, c);  // grey 1.0 everywhere in RGB, alpha neither premultiplied nor used
    EXPECT_FLOAT_EQ(c[0], 1.f);
    EXPECT_FLOAT_EQ(c[1], 1.f);
    EXPECT_FLOAT_EQ(c[2], 1.f);
    float m;
    l.specular_mask.image->getpixel(0, 3, &m);
    EXPECT_FLOAT_EQ(m, 1.f);  // not premultiplied by the 0.2 alpha
    EXPECT_EQ(l.specular_mask.channels(), 1);
}
