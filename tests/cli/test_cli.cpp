// Tests of the matgraph command line: exit codes (0 only on success), errors that name the culprit, the
// subcommands on real files, and that a failed `create` leaves an existing material untouched.
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "render/material.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

using test::CliResult;
using test::run_cli;

std::string slurp(const std::filesystem::path& p) { return test::read_text(p); }

void write_text(const std::filesystem::path& p, const std::string& text) {
    std::ofstream o(p);
    o << text;
}

// A small synthetic "photo": a few coloured regions with texture, written as an 8-bit PNG.
void write_photo(const std::filesystem::path& p, int size = 64) {
    auto img = test::make_image(size, size, 3, [&](int x, int y, int c) {
        const int region = (x * 2 / size) + 2 * (y * 2 / size);
        const float base[4][3] = {{0.7f, 0.5f, 0.3f}, {0.2f, 0.3f, 0.6f}, {0.5f, 0.5f, 0.5f}, {0.8f, 0.8f, 0.7f}};
        return base[region][c] * (0.85f + 0.15f * std::sin(0.7f * x + 0.3f * y));
    });
    ASSERT_TRUE(img.write(p.string(), OIIO::TypeDesc::UINT8)) << img.geterror();
}

}  // namespace

TEST(Cli, HelpAndUnknownCommands) {
    CliResult r = run_cli("--help");
    EXPECT_EQ(r.code, 0);
    for (const char* cmd : {"create", "run", "node", "nodes"}) EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
    r = run_cli("");
    EXPECT_EQ(r.code, 2);
    r = run_cli("frobnicate");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.err;
    r = run_cli("run --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("usage: matgraph run"), std::string::npos);
}

TEST(Cli, RunReportsGraphErrorsByName) {
    test::TempDir dir;
    CliResult r = run_cli("run '" + (dir / "missing.json").string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("missing.json"), std::string::npos) << r.err;

    write_text(dir / "broken.json", "{\"matgraph_graph\": 1, \"nodes\": {");
    r = run_cli("run '" + (dir / "broken.json").string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("malformed JSON"), std::string::npos) << r.err;

    write_text(dir / "unknown.json", R"({"matgraph_graph": 1, "nodes": {"n1": {"type": "warp_drive"}}})");
    r = run_cli("run '" + (dir / "unknown.json").string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("node 'n1': unknown node type 'warp_drive'"), std::string::npos) << r.err;

    write_text(dir / "ok.json", R"({"matgraph_graph": 1, "nodes": {"img": {"type": "load_image", "params": {"file": "nothere.png"}}},
                                    "outputs": {"image": "img.image"}})");
    r = run_cli("run '" + (dir / "ok.json").string() + "' --quiet");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("nothere.png"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("node 'img'"), std::string::npos) << r.err;
    r = run_cli("run '" + (dir / "ok.json").string() + "' --set img.nosuch=1");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("no parameter 'nosuch'"), std::string::npos) << r.err;
}

TEST(Cli, NodesListsDeclarationsAndPlugins) {
    CliResult r = run_cli("nodes --json", "MATGRAPH_PLUGIN_PATH='" + std::string(MATGRAPH_TEST_PLUGIN_DIR) + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    bool has_sobel = false, has_plugin = false;
    for (const auto& n : j) {
        has_sobel |= n["type"] == "sobel_normal";
        has_plugin |= n["type"] == "plugin_scale";
        EXPECT_FALSE(n["doc"].get<std::string>().empty()) << n["type"];
    }
    EXPECT_TRUE(has_sobel);
    EXPECT_TRUE(has_plugin);
    r = run_cli("nodes --markdown");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("### `sobel_normal`"), std::string::npos);
}

TEST(Cli, NodeRunsOneStepOnFiles) {
    test::TempDir dir;
    auto h = test::make_image(32, 32, 1, [](int x, int y, int) { return 0.5f + 0.4f * std::sin(x * 0.4f) * std::cos(y * 0.3f); });
    ASSERT_TRUE(h.write((dir / "h.png").string(), OIIO::TypeDesc::UINT16));
    CliResult r = run_cli("node sobel_normal --input height='" + (dir / "h.png").string() +
                          "' --set depth=0.05 --output normal='" + (dir / "n.exr").string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    OIIO::ImageBuf n((dir / "n.exr").string());
    ASSERT_TRUE(n.read());
    EXPECT_EQ(n.spec().nchannels, 3);
    EXPECT_EQ(n.spec().width, 32);

    r = run_cli("node sobel_normal --input height='" + (dir / "none.png").string() + "' --output normal=x.exr");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("none.png"), std::string::npos) << r.err;
    r = run_cli("node sobel_normal --input nosuchport=a.png --output normal=x.exr");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("no input 'nosuchport'"), std::string::npos) << r.err;
    r = run_cli("node not_a_node --output x=y.exr");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("unknown node type 'not_a_node'"), std::string::npos) << r.err;
}

TEST(Cli, CreateMakesALoadableMaterialAndFailuresKeepTheOldOne) {
    test::TempDir dir;
    write_photo(dir / "photo.png");
    const auto out = dir / "photo.material";
    CliResult r = run_cli("create '" + (dir / "photo.png").string() + "' -o '" + out.string() + "' --quiet");
    ASSERT_EQ(r.code, 0) << r.err;
    render::Material m;
    std::string error;
    ASSERT_TRUE(render::load_material(out, m, error)) << error;
    ASSERT_NE(m.diffuse.image, nullptr);
    EXPECT_EQ(m.diffuse.image->spec().width, 64);
    EXPECT_TRUE(m.validate().empty());
    const std::string manifest_before = slurp(out / "material.json");

    // A corrupt photo: the run fails, names the file, and the existing material is untouched.
    test::write_bytes(dir / "corrupt.png", "\x89PNG\r\n\x1a\n this is not really a png");
    r = run_cli("create '" + (dir / "corrupt.png").string() + "' -o '" + out.string() + "' --quiet");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("corrupt.png"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(out / "material.json"), manifest_before);
    render::Material again;
    EXPECT_TRUE(render::load_material(out, again, error)) << error;

    r = run_cli("create '" + (dir / "nothing.png").string() + "' -o '" + out.string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("nothing.png"), std::string::npos);
}
