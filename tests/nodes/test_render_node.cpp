// The `render` node: a graph can end in a path-traced render of its material.
#include <gtest/gtest.h>

#include <fstream>

#include <OpenImageIO/imagebuf.h>

#include "graph/registry.h"
#include "nodes/common.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

// A grey plane facing the camera under one light: the smallest scene the node can render.
void write_plane_scene(const std::filesystem::path& dir) {
    std::ofstream(dir / "scene.json") << R"({"format": "matgraph.scene", "version": 1,
      "image": {"width": 12, "height": 10}, "render": {"spp": 2},
      "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 30},
      "materials": [{"name": "grey", "diffuse": [0.5, 0.5, 0.5]}],
      "objects": [{"shape": "plane", "size": 2, "transform": {"rotate": [90, 0, 0]}, "material": "grey"}],
      "lights": [{"type": "directional", "direction": [0, 1, 1], "irradiance": 2}],
      "environment": {"type": "constant", "radiance": [0.2, 0.2, 0.2]}})";
}

}  // namespace

// The render node: a graph can end in a render. The material input replaces the scene's first material.
TEST(TraceNode, RendersTheInputMaterial) {
    nodes::ensure_registered();
    const NodeDecl* decl = Registry::global().find("render");
    ASSERT_NE(decl, nullptr);
    test::TempDir dir("trace_node");
    write_plane_scene(dir.path());
    // Plain call (no material input): the scene's grey.
    {
        NodeContext ctx(*decl, "r", {},
                        nlohmann::json{{"scene", "scene.json"}, {"spp", 2}, {"width", 8}, {"height", 6}},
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
                    nlohmann::json{{"scene", "scene.json"}, {"spp", 2}, {"width", 8}, {"height", 6}},
                    dir.path(), nullptr);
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
