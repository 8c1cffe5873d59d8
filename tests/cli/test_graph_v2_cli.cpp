// The graph-core v2 features through `matgraph run`: the shipped single-photo flow (three sub-graphs and one
// value.float driving sobel_normal.depth and material_assemble.depth, a two-element specular list) gives the
// same maps as the equivalent flat graph; old files with numbered ports still run, with a warning.
#include <fstream>

#include <gtest/gtest.h>
#include <OpenImageIO/imagebuf.h>

#include "support/test_support.h"

using namespace matgraph;
namespace fs = std::filesystem;

namespace {

const fs::path kSource = MATGRAPH_SOURCE_DIR;

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// The flat equivalent of samples/graphs/single_photo.json, with `depth` written on both nodes.
std::string flat_flow(const std::string& photo, double depth, const std::string& specular_inputs) {
    const std::string d = std::to_string(depth);
    return R"({"matgraph_graph": 1, "nodes": {
    "photo": {"type": "load_image", "params": {"file": ")" + photo + R"(", "kind": "color"}},
    "diffuse": {"type": "levels", "inputs": {"image": "photo.image"}, "params": {"out_white": 0.85}},
    "height": {"type": "height_from_photo", "inputs": {"image": "photo.image"},
               "params": {"method": "bandpass", "bands": 7, "slope": -0.25}},
    "normal": {"type": "sobel_normal", "inputs": {"height": "height.height"}, "params": {"depth": )" + d + R"(}},
    "index": {"type": "segmentation_to_index", "inputs": {"diffuse": "diffuse.image"},
              "params": {"k": 2, "mode": "feathered", "feather": 8.0, "max_samples": 16384, "restarts": 3}},
    "maskfresnel": {"type": "mask_fresnel_init", "inputs": {"diffuse": "diffuse.image"},
                    "params": {"normalize": true, "mask_contrast": 1.2, "mask_brightness": -0.1,
                               "fresnel_contrast": 0.08, "fresnel_brightness": -0.42}},
    "lobe_broad": {"type": "specular_lobe", "params": {"shape": "dot", "width": 22.0, "intensity": 0.35,
                                                       "color": [1.0, 0.8, 0.6], "size": 128}},
    "lobe_sharp": {"type": "specular_lobe", "params": {"shape": "dot", "width": 7.0, "intensity": 1.5, "size": 128}},
    "tilt": {"type": "tilt_curve", "params": {"preset": "identity"}},
    "material": {"type": "material_assemble",
                 "inputs": {"diffuse": "diffuse.image", "height": "height.height", "index": "index.index",
                            "specular_mask": "maskfresnel.mask", "fresnel": "maskfresnel.fresnel",
                            )" + specular_inputs + R"(, "tilt": "tilt.curve"},
                 "params": {"depth": )" + d + R"(}}},
  "outputs": {"material": "material.material", "normal": "normal.normal", "height": "height.height"}})";
}

OIIO::ImageBuf read(const fs::path& p) {
    OIIO::ImageBuf img(p.string());
    img.read(0, 0, true, OIIO::TypeDesc::FLOAT);
    return img;
}

// Every map file of two material folders (and the two normal/height EXRs) agree exactly.
void expect_same_outputs(const fs::path& a, const fs::path& b) {
    for (const char* f : {"normal.exr", "height.exr"})
        EXPECT_EQ(test::max_abs_diff(read(a / f), read(b / f)), 0.f) << f;
    int maps = 0;
    for (const auto& e : fs::directory_iterator(a / "material.material")) {
        if (e.path().extension() == ".json") continue;
        ++maps;
        EXPECT_EQ(test::max_abs_diff(read(e.path()), read(b / "material.material" / e.path().filename())), 0.f)
            << e.path().filename();
    }
    EXPECT_GE(maps, 7);
    // Both elements of the specular list made it into the material (the second lobe is HDR: EXR).
    EXPECT_TRUE(fs::exists(a / "material.material" / "specular_0.png"));
    EXPECT_TRUE(fs::exists(a / "material.material" / "specular_1.exr"));
}

}  // namespace

TEST(GraphCli, SubgraphFlowWithOneDepthSliderMatchesTheFlatGraph) {
    test::TempDir dir;
    const std::string photo = (kSource / "samples/photos/rusty_metal.png").string();
    write_text(dir / "flat.json", flat_flow(photo, 0.035, R"("specular": ["lobe_broad.map", "lobe_sharp.map"])"));
    const std::string outs = " --output material --output normal --output height --quiet";
    auto r = test::run_cli("run '" + (kSource / "samples/graphs/single_photo.json").string() + "' --set photo.file='" +
                           photo + "' --set depth.value=0.035 -o '" + (dir / "sub").string() + "'" + outs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = test::run_cli("run '" + (dir / "flat.json").string() + "' -o '" + (dir / "flat").string() + "'" + outs);
    ASSERT_EQ(r.code, 0) << r.err;
    expect_same_outputs(dir / "sub", dir / "flat");
}

TEST(GraphCli, NumberedSpecularPortsStillRunWithADeprecationWarning) {
    test::TempDir dir;
    const std::string photo = (kSource / "samples/photos/rusty_metal.png").string();
    write_text(dir / "new.json", flat_flow(photo, 0.02, R"("specular": ["lobe_broad.map", "lobe_sharp.map"])"));
    write_text(dir / "old.json", flat_flow(photo, 0.02, R"("specular_0": "lobe_broad.map", "specular_1": "lobe_sharp.map")"));
    const std::string outs = " --output material --output normal --output height --quiet";
    auto r = test::run_cli("run '" + (dir / "old.json").string() + "' -o '" + (dir / "old").string() + "'" + outs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("old.json: node 'material': inputs specular_0, specular_1 are deprecated"), std::string::npos)
        << r.err;
    r = test::run_cli("run '" + (dir / "new.json").string() + "' -o '" + (dir / "new").string() + "'" + outs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err.find("deprecated"), std::string::npos) << r.err;
    expect_same_outputs(dir / "old", dir / "new");
}

TEST(GraphCli, SubgraphInterfaceParametersAreSetLikeAnyParameter) {
    test::TempDir dir;
    const std::string graph = (kSource / "samples/graphs/single_photo.json").string();
    auto r = test::run_cli("run '" + graph + "' --set height.contrast=50 --output normal --quiet");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("height.contrast=50"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("out of range"), std::string::npos) << r.err;
    write_text(dir / "g.json", R"({"matgraph_graph": 1, "nodes": {"s": {"type": "graph:missing_sub.json"}}})");
    r = test::run_cli("run '" + (dir / "g.json").string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("node 's': sub-graph file"), std::string::npos) << r.err;
}

TEST(GraphCli, NodesListsListInputsAndGraphNodesFromThePluginPath) {
    test::TempDir dir;
    fs::copy_file(kSource / "samples/graphs/flow/height.json", dir / "photo_height.graph.json");
    auto r = test::run_cli("nodes --json", "MATGRAPH_PLUGIN_PATH='" + dir.path().string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("\"type\": \"photo_height\""), std::string::npos);
    EXPECT_NE(r.out.find("\"connectable_as\""), std::string::npos);
    r = test::run_cli("nodes");
    EXPECT_NE(r.out.find("in   specular : image list"), std::string::npos) << r.out.substr(0, 400);
}
