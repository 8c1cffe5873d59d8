// `matgraph render` and the `render` node: the path tracer from the command line and from a graph.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include <OpenImageIO/imagebuf.h>

#include "graph/registry.h"
#include "nodes/common.h"
#include "render/trace/mesh.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

void write_scene(const std::filesystem::path& dir, const std::string& mesh_line) {
    std::string err;
    ASSERT_TRUE(render::trace::save_obj(render::trace::make_sphere(0.5f, 12, 6), dir / "ball.obj", err)) << err;
    std::ofstream(dir / "scene.json") << R"({"format": "matgraph.scene", "version": 1,
      "image": {"width": 12, "height": 10}, "render": {"spp": 2},
      "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 30},
      "materials": [{"name": "grey", "diffuse": [0.5, 0.5, 0.5]}],
      "objects": [{)" + mesh_line + R"(, "material": "grey"}],
      "lights": [{"type": "directional", "direction": [0, 1, 1], "irradiance": 2}],
      "environment": {"type": "constant", "radiance": [0.2, 0.2, 0.2]}})";
}

int run(const std::string& args, const std::filesystem::path& log) {
    const std::string cmd = std::string(MATGRAPH_CLI) + " render " + args + " > '" + log.string() + "' 2>&1";
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const std::filesystem::path& f) {
    std::ifstream in(f);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST(TraceCli, RendersAnExrAndPng) {
    test::TempDir dir("trace_cli");
    write_scene(dir.path(), R"("mesh": "ball.obj")");
    const auto exr = dir / "out.exr", png = dir / "out.png";
    ASSERT_EQ(run("'" + (dir / "scene.json").string() + "' -o '" + exr.string() + "' --png '" + png.string() +
                      "' --spp 3 --threads 2 --time-limit 60",
                  dir / "log.txt"),
              0)
        << slurp(dir / "log.txt");
    OIIO::ImageBuf in(exr.string());
    ASSERT_TRUE(in.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    EXPECT_EQ(in.spec().width, 12);
    EXPECT_EQ(in.spec().height, 10);
    EXPECT_EQ(in.spec().get_int_attribute("matgraph:spp"), 3);
    EXPECT_TRUE(std::filesystem::exists(png));
    EXPECT_NE(slurp(dir / "log.txt").find("100%"), std::string::npos);  // the progress bar
}

TEST(TraceCli, SceneErrorsAreMessagesAndExitCodes) {
    test::TempDir dir("trace_cli_err");
    write_scene(dir.path(), R"("mesh": "missing.obj")");
    EXPECT_EQ(run("'" + (dir / "scene.json").string() + "' -o '" + (dir / "o.exr").string() + "'", dir / "log.txt"), 1);
    const std::string log = slurp(dir / "log.txt");
    EXPECT_NE(log.find("matgraph render:"), std::string::npos) << log;
    EXPECT_NE(log.find("missing.obj"), std::string::npos) << log;
    EXPECT_FALSE(std::filesystem::exists(dir / "o.exr"));
    EXPECT_EQ(run("'" + (dir / "scene.json").string() + "'", dir / "log2.txt"), 2);  // no -o
    EXPECT_NE(slurp(dir / "log2.txt").find("-o"), std::string::npos);
    write_scene(dir.path(), R"("mesh": "ball.obj")");
    EXPECT_EQ(run("'" + (dir / "scene.json").string() + "' -o '" + (dir / "o.exr").string() + "' --width 0", dir / "log3.txt"), 1);
    EXPECT_NE(slurp(dir / "log3.txt").find("empty"), std::string::npos) << slurp(dir / "log3.txt");
    EXPECT_EQ(run("'" + (dir / "scene.json").string() + "' -o x.exr --spp many", dir / "log4.txt"), 2);
}

// The render node: a graph can end in a render. The material input replaces the scene's first material.
TEST(TraceNode, RendersTheInputMaterial) {
    nodes::ensure_registered();
    const NodeDecl* decl = Registry::global().find("render");
    ASSERT_NE(decl, nullptr);
    test::TempDir dir("trace_node");
    write_scene(dir.path(), R"("shape": "plane", "size": 2, "transform": {"rotate": [90, 0, 0]})");
    // Plain call (no material input): the scene's grey.
    {
        NodeContext ctx(*decl, "r", {}, nlohmann::json{{"scene", "scene.json"}, {"spp", 2}, {"width", 8}, {"height", 6}},
                        dir.path(), nullptr);
        ASSERT_TRUE(decl->kernel(ctx)) << ctx.error();
        const ImagePtr img = ctx.outputs().at("image").shared<OIIO::ImageBuf>();
        ASSERT_TRUE(img);
        EXPECT_EQ(img->spec().width, 8);
        EXPECT_EQ(img->spec().height, 6);
        EXPECT_EQ(img->spec().nchannels, 3);
    }
    // With a bright red material the centre pixel turns red.
    render::Material m;
    m.diffuse = render::Map(std::vector<float>{0.9f, 0.0f, 0.0f});
    m.specular_maps = {render::Map(std::vector<float>{0.f, 0.f, 0.f})};
    NodeContext ctx(*decl, "r", {{"material", {nodes::make_material(m)}}},
                    nlohmann::json{{"scene", "scene.json"}, {"spp", 2}, {"width", 8}, {"height", 6}}, dir.path(), nullptr);
    ASSERT_TRUE(decl->kernel(ctx)) << ctx.error();
    const ImagePtr img = ctx.outputs().at("image").shared<OIIO::ImageBuf>();
    float px[3];
    img->getpixel(4, 3, px, 3);
    EXPECT_GT(px[0], 0.05f);
    EXPECT_LT(px[1], 0.25f * px[0]);
    // A bad scene path is the node's error, naming the parameter.
    NodeContext bad(*decl, "r", {}, nlohmann::json{{"scene", "nope.json"}}, dir.path(), nullptr);
    EXPECT_FALSE(decl->kernel(bad));
    EXPECT_NE(bad.error().find("scene"), std::string::npos) << bad.error();
}
