// `matgraph preview --watch` and the folder watch loop behind it.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "render/material.h"
#include "core/watch.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

void write_text(const std::filesystem::path& f, const std::string& s) {
    std::ofstream out(f, std::ios::binary | std::ios::trunc);
    out << s;
}

// A tiny valid material: 8x8 diffuse of one colour, one 8x8 specular map.
render::Material small_material(float red) {
    render::Material m;
    m.diffuse = render::Map(std::make_shared<const OIIO::ImageBuf>(
        test::make_image(8, 8, 3, [=](int, int, int c) { return c == 0 ? red : 0.2f; })));
    m.specular_maps.push_back(render::Map(std::make_shared<const OIIO::ImageBuf>(
        test::make_image(8, 8, 3, [](int x, int y, int) { return (x == 3 || x == 4) && (y == 3 || y == 4) ? 1.f : 0.f; }))));
    return m;
}

}  // namespace

TEST(PreviewWatch, OneChangeTriggersExactlyOneRerender) {
    test::TempDir dir("preview-watch");
    write_text(dir / "a.txt", "one");
    write_text(dir / "b.txt", "two");
    WatchOptions o;
    o.poll_ms = 20;
    o.settle_ms = 40;
    o.timeout_s = 1.5;  // long enough for many polls after the change
    int calls = 0;
    const auto res = watch_folder(dir.path(), o, [&](int index) {
        EXPECT_EQ(index, calls);
        if (calls++ == 0) write_text(dir / "b.txt", "changed, and longer");
        return true;
    });
    EXPECT_EQ(res.renders, 2);
    EXPECT_EQ(calls, 2);
    EXPECT_TRUE(res.timed_out);
}

TEST(PreviewWatch, NoChangeMeansNoRerenderAndLimitsStopTheLoop) {
    test::TempDir dir("preview-watch");
    write_text(dir / "a.txt", "one");
    WatchOptions o;
    o.poll_ms = 20;
    o.timeout_s = 0.3;
    EXPECT_EQ(watch_folder(dir.path(), o, [](int) { return true; }).renders, 1);
    // max_renders stops before the timeout: every render edits a file, so each poll finds a change.
    o.timeout_s = 20;
    o.max_renders = 3;
    int n = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const auto res = watch_folder(dir.path(), o, [&](int) {
        write_text(dir / "a.txt", std::string(size_t(++n), 'x'));
        return n != 2;  // a failing render does not end the watch
    });
    EXPECT_EQ(res.renders, 3);
    EXPECT_EQ(res.failures, 1);
    EXPECT_FALSE(res.timed_out);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
}

// Reads one pixel straight from the file: ImageBuf(filename) goes through OIIO's shared ImageCache, which can
// hand back the previous contents of a file rewritten under the same name.
static bool read_pixel_uncached(const std::filesystem::path& file, int x, int y, float* rgb) {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) return false;
    const auto& spec = in->spec();
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data())) return false;
    for (int c = 0; c < 3; ++c) rgb[c] = px[(size_t(y) * spec.width + x) * spec.nchannels + std::min(c, spec.nchannels - 1)];
    return true;
}

TEST(PreviewWatch, CliRerendersWhenAMapFileChanges) {
    test::TempDir dir("preview-watch-cli");
    const auto mat = dir / "mat";
    const auto sheet = dir / "sheet.exr";
    std::string err;
    ASSERT_TRUE(render::save_material(small_material(0.1f), mat, err)) << err;
    const std::string cmd = std::string(MATGRAPH_CLI) + " preview '" + mat.string() + "' -o '" + sheet.string() +
                            "' --meso normal --watch --max-renders 2 --timeout 60 --poll-ms 50 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    char line[512];
    ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
    EXPECT_EQ(std::string(line).rfind("rendered 1", 0), 0u) << line;
    float before[3] = {0, 0, 0};
    ASSERT_TRUE(read_pixel_uncached(sheet, 4 + 85, 4 + 85, before));  // centre of the first viewport
    // Repaint the diffuse map in place, as a paint program would.
    std::filesystem::path diffuse;
    for (const auto& e : std::filesystem::directory_iterator(mat))
        if (e.path().stem() == "diffuse") diffuse = e.path();
    ASSERT_FALSE(diffuse.empty()) << "save_material wrote no diffuse map";
    {
        OIIO::ImageBuf red = test::make_image(8, 8, 3, [](int, int, int c) { return c == 0 ? 0.9f : 0.2f; });
        ASSERT_TRUE(red.write(diffuse.string())) << red.geterror();
    }
    std::string rest;
    while (std::fgets(line, sizeof line, p)) rest += line;
    const int rc = ::pclose(p);
    EXPECT_EQ(rc, 0) << rest;
    EXPECT_NE(rest.find("rendered 2"), std::string::npos) << rest;
    EXPECT_EQ(rest.find("rendered 3"), std::string::npos) << rest;
    float after[3];
    ASSERT_TRUE(read_pixel_uncached(sheet, 4 + 85, 4 + 85, after));
    // The second render saw the repainted map: the sheet changed.
    EXPECT_GT(std::abs(after[0] - before[0]), 0.02f);
}
