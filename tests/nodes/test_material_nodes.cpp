// material_assemble / save_material / load_material / material_split, and their free functions.
#include <gtest/gtest.h>

#include <cmath>

#include "graph/evaluator.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/material/material_nodes.h"
#include "render/rotation.h"
#include "support/test_support.h"

using namespace matgraph;
namespace fs = std::filesystem;

namespace {

ImagePtr img(int w, int h, int c, std::function<float(int, int, int)> f) {
    return std::make_shared<const OIIO::ImageBuf>(test::make_image(w, h, c, f));
}

ImagePtr lobe() { return std::make_shared<const OIIO::ImageBuf>(nodes::default_specular_map(32)); }

std::map<std::string, Value> basic_inputs() {
    return {{"diffuse", make_image(img(16, 8, 3, [](int x, int, int c) { return 0.1f * c + x / 40.f; }))},
            {"height", make_image(img(16, 8, 1, [](int x, int y, int) { return (x + y) / 30.f; }))}};
}

bool run(const char* type, std::map<std::string, Value> inputs, nlohmann::json params, NodeContext** keep,
         std::unique_ptr<NodeContext>& holder) {
    const NodeDecl* d = Registry::global().find(type);
    EXPECT_NE(d, nullptr) << type;
    if (!d) return false;
    // "specular[k]" entries form the list input "specular", in k order.
    std::map<std::string, std::vector<Value>> ins;
    for (auto& [port, v] : inputs) {
        const auto bracket = port.find('[');
        ins[bracket == std::string::npos ? port : port.substr(0, bracket)].push_back(std::move(v));
    }
    holder = std::make_unique<NodeContext>(*d, type, std::move(ins), std::move(params), fs::path{}, nullptr);
    *keep = holder.get();
    return d->kernel(*holder);
}

}  // namespace

TEST(MaterialNodes, AssembleDefaultsAndConstants) {
    std::unique_ptr<NodeContext> h;
    NodeContext* ctx;
    ASSERT_TRUE(run("material_assemble", basic_inputs(), {{"fresnel_constant", 0.1}, {"depth", 0.05}}, &ctx, h))
        << ctx->error();
    const auto* m = ctx->outputs()["material"].get<render::Material>();
    ASSERT_NE(m, nullptr);
    EXPECT_TRUE(m->validate().empty());
    EXPECT_EQ(m->fresnel.constant, std::vector<float>{0.1f});
    EXPECT_EQ(m->specular_mask.constant, std::vector<float>{1.0f});
    EXPECT_EQ(m->depth, 0.05f);
    ASSERT_EQ(m->specular_maps.size(), 1u);  // the default soft white lobe
    ASSERT_TRUE(m->specular_maps[0].image);
    EXPECT_EQ(m->specular_maps[0].image->spec().width, 64);
    float centre[3], rim[3];
    m->specular_maps[0].image->getpixel(32, 32, centre);
    m->specular_maps[0].image->getpixel(63, 32, rim);
    EXPECT_GT(centre[0], 0.9f);
    EXPECT_LT(rim[0], 0.01f);
    EXPECT_TRUE(m->tilt.is_identity());
}

TEST(MaterialNodes, AssembleDepthConnectedFromUpstream) {
    // Connecting the 'depth' parameter (e.g. to normal_integrate.depth) replaces the old depth_from port.
    std::map<std::string, std::vector<Value>> in;
    for (auto& [port, v] : basic_inputs()) in[port] = {v};
    in["depth"] = {make_float(0.125f)};
    EvalResults out;
    auto rep = run_node("material_assemble", in, nlohmann::json::object(), out);
    ASSERT_TRUE(rep.ok) << (rep.errors.empty() ? "" : rep.errors[0]);
    EXPECT_EQ(out.at("material").get<render::Material>()->depth, 0.125f);
    for (float bad : {-0.5f, NAN, 11.f}) {
        in["depth"] = {make_float(bad)};
        rep = run_node("material_assemble", in, nlohmann::json::object(), out);
        ASSERT_FALSE(rep.ok);
        EXPECT_NE(rep.errors[0].find("parameter 'depth' (connected to 'depth.value')"), std::string::npos)
            << rep.errors[0];
    }
}

TEST(MaterialNodes, AssembleRotationHueAndTilt) {
    auto in = basic_inputs();
    const auto rgb = render::rotation_to_rgb(1.0f);
    in["rotation"] = make_image(img(16, 8, 3, [&](int, int, int c) { return rgb[c]; }));
    Curve c;
    c.points = {{0, 0}, {0.5f, 0.7f}, {1, 1}};
    c.interpolation = "linear";
    in["tilt"] = make_curve(c);
    in["specular[0]"] = make_image(lobe());
    in["specular[1]"] = make_image(lobe());
    in["index"] = make_image(img(16, 8, 2, [](int x, int, int c) { return (x % 2 == c) ? 1.f : 0.f; }));
    std::unique_ptr<NodeContext> h;
    NodeContext* ctx;
    ASSERT_TRUE(run("material_assemble", in, nlohmann::json::object(), &ctx, h)) << ctx->error();
    const auto* m = ctx->outputs()["material"].get<render::Material>();
    ASSERT_NE(m, nullptr);
    float a;
    m->rotation.image->getpixel(3, 3, &a);
    EXPECT_NEAR(a, 1.0f, 1e-5f);
    EXPECT_TRUE(m->tilt.linear);
    EXPECT_EQ(m->tilt.points.size(), 3u);
    EXPECT_EQ(m->specular_maps.size(), 2u);
    EXPECT_EQ(m->index.channels(), 2);
}

TEST(MaterialNodes, AssembleErrorsNameThePort) {
    std::unique_ptr<NodeContext> h;
    NodeContext* ctx;
    auto expect_fail = [&](std::map<std::string, Value> in, const std::string& needle) {
        EXPECT_FALSE(run("material_assemble", std::move(in), nlohmann::json::object(), &ctx, h));
        EXPECT_NE(ctx->error().find(needle), std::string::npos) << ctx->error();
    };
    auto in = basic_inputs();
    in["height"] = make_image(img(8, 8, 1, [](int, int, int) { return 0.5f; }));
    expect_fail(in, "input 'height': 8x8 but 'diffuse' is 16x8");
    in = basic_inputs();
    in["specular_mask"] = make_image(img(16, 8, 3, [](int, int, int) { return 0.5f; }));
    expect_fail(in, "input 'specular_mask': expected 1 channel");
    in = basic_inputs();
    in["specular[0]"] = make_image(lobe());
    in["specular[1]"] = make_image(lobe());
    in["index"] = make_image(img(16, 8, 3, [](int, int, int) { return 0.3f; }));
    expect_fail(in, "input 'index': 3 channel(s) but 2");
    in.erase("index");
    expect_fail(in, "input 'index': not connected");
    in = basic_inputs();
    in["specular[0]"] = make_image(img(8, 8, 1, [](int, int, int) { return 0.5f; }));
    expect_fail(in, "input 'specular[0]': expected 3 channel(s)");
    in = basic_inputs();
    in["fresnel"] = make_image(img(16, 8, 1, [](int x, int, int) { return x == 2 ? NAN : 0.1f; }));
    expect_fail(in, "input 'fresnel': NaN/Inf");
    Curve bad;
    bad.points = {{0, 0}, {0.6f, 0.5f}, {0.4f, 0.7f}, {1, 1}};
    in = basic_inputs();
    in["tilt"] = make_curve(bad);
    expect_fail(in, "input 'tilt'");
}

TEST(MaterialNodes, SaveLoadSplit) {
    test::TempDir tmp("matgraph-matnodes");
    std::unique_ptr<NodeContext> h1, h2, h3;
    NodeContext *a, *s, *l;
    ASSERT_TRUE(run("material_assemble", basic_inputs(), nlohmann::json::object(), &a, h1)) << a->error();
    const std::string dir = (tmp / "out.material").string();
    ASSERT_TRUE(run("save_material", {{"material", a->outputs()["material"]}}, {{"dir", dir}}, &s, h2)) << s->error();
    const auto* out_dir = s->outputs()["dir"].get<std::string>();
    ASSERT_NE(out_dir, nullptr);
    EXPECT_TRUE(fs::exists(fs::path(*out_dir) / "material.json"));
    ASSERT_TRUE(run("load_material", {}, {{"dir", dir}}, &l, h3)) << l->error();
    const auto* m = l->outputs()["material"].get<render::Material>();
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->diffuse.image->spec().width, 16);

    std::unique_ptr<NodeContext> h4;
    NodeContext* sp;
    ASSERT_TRUE(run("material_split", {{"material", l->outputs()["material"]}}, nlohmann::json::object(), &sp, h4))
        << sp->error();
    auto out = [&](const char* p) { return sp->outputs()[p].get<OIIO::ImageBuf>(); };
    ASSERT_NE(out("fresnel"), nullptr);
    EXPECT_EQ(out("fresnel")->spec().width, 16);  // constant expanded to the material's size
    float r0;
    out("fresnel")->getpixel(5, 5, &r0);
    EXPECT_FLOAT_EQ(r0, 0.04f);
    EXPECT_EQ(out("normal")->spec().nchannels, 3);
    EXPECT_EQ(out("rotation_hue")->spec().nchannels, 3);
    EXPECT_EQ(out("specular_0")->spec().width, 64);
    EXPECT_EQ(out("specular_1")->spec().width, 1);
    EXPECT_EQ(*sp->outputs()["specular_count"].get<int64_t>(), 1);

    std::unique_ptr<NodeContext> h5;
    NodeContext* bad;
    EXPECT_FALSE(run("load_material", {}, {{"dir", (tmp / "nothing").string()}}, &bad, h5));
    EXPECT_NE(bad->error().find("material.json"), std::string::npos);
}
