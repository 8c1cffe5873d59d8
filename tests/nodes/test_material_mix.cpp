// mix_materials (nodes/material/material_mix.h) and the material_mix node.
#include <gtest/gtest.h>

#include <cmath>

#include "core/math.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/material/material_mix.h"
#include "nodes/material/material_nodes.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

ImagePtr img(int w, int h, int c, std::function<float(int, int, int)> f) {
    return std::make_shared<const OIIO::ImageBuf>(test::make_image(w, h, c, f));
}

ImagePtr specular_image(float level) {
    return img(8, 8, 3, [level](int x, int y, int c) { return level * (1 + c) * (x + y + 1) / 16.f; });
}

// A material with image maps of size 16 x 8 (values depend on `seed`) and K specular maps.
render::Material image_material(float seed, int K) {
    render::Material m;
    m.diffuse = render::Map(img(16, 8, 3, [seed](int x, int y, int c) { return seed * 0.1f + 0.02f * (x + y + c); }));
    m.height = render::Map(img(16, 8, 1, [seed](int x, int y, int) { return std::fmod(seed * 0.3f + 0.05f * x * y, 1.f); }));
    m.specular_mask = render::Map(img(16, 8, 1, [seed](int x, int, int) { return seed * 0.2f + 0.01f * x; }));
    m.fresnel = render::Map(img(16, 8, 1, [seed](int, int y, int) { return 0.02f + seed * 0.01f * y; }));
    m.rotation = render::Map(img(16, 8, 1, [seed](int x, int, int) { return seed + 0.1f * x; }));
    for (int k = 0; k < K; ++k) m.specular_maps.push_back(render::Map(specular_image(seed + k)));
    if (K > 1)
        m.index = render::Map(img(16, 8, K, [K](int x, int, int c) { return c == x % K ? 1.f : 0.f; }));
    m.depth = 0.01f * (1 + seed);
    return m;
}

// A material of constant maps.
render::Material constant_material(float d, float h, float mask, float r0, float rot_deg, float depth) {
    render::Material m;
    m.diffuse = render::Map(std::vector<float>{d, d * 0.5f, d * 0.25f});
    m.height = render::Map(std::vector<float>{h});
    m.specular_mask = render::Map(std::vector<float>{mask});
    m.fresnel = render::Map(std::vector<float>{r0});
    m.rotation = render::Map(std::vector<float>{rot_deg * kPi / 180.f});
    m.specular_maps.push_back(render::Map(specular_image(d)));
    m.depth = depth;
    return m;
}

float pixel(const render::Map& m, int x, int y, int c) {
    if (!m.image) return m.constant[size_t(c)];
    float v[64];
    m.image->getpixel(x, y, v);
    return v[c];
}

float circular_distance_deg(float a, float b) {
    float d = std::fmod(std::fabs(a - b), kTwoPi);
    return std::min(d, kTwoPi - d) * 180.f / kPi;
}

}  // namespace

TEST(MaterialMix, WeightZeroAndOneGiveTheInputsExactly) {
    const render::Material a = image_material(1.f, 2), b = image_material(2.f, 3);
    render::Material out;
    std::string e;
    MixOptions o;
    o.weight = 0.f;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_EQ(out.diffuse.image, a.diffuse.image);
    EXPECT_EQ(out.height.image, a.height.image);
    EXPECT_EQ(out.specular_maps.size(), 2u);
    EXPECT_EQ(out.depth, a.depth);
    o.weight = 1.f;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_EQ(out.diffuse.image, b.diffuse.image);
    EXPECT_EQ(out.index.image, b.index.image);
    EXPECT_EQ(out.specular_maps.size(), 3u);
    // A mask of zeros (ones) also gives a (b) itself; so does the height-aware option.
    o.weight = 1.f;
    o.mask = img(16, 8, 1, [](int, int, int) { return 0.f; });
    o.height_aware = true;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_EQ(out.rotation.image, a.rotation.image);
    o.mask = img(16, 8, 1, [](int, int, int) { return 1.f; });
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_EQ(out.fresnel.image, b.fresnel.image);
}

TEST(MaterialMix, HalfOfTwoConstantMaterialsIsTheClosedFormAverage) {
    const render::Material a = constant_material(0.2f, 0.3f, 0.4f, 0.04f, 30.f, 0.02f);
    const render::Material b = constant_material(0.6f, 0.9f, 0.8f, 0.5f, 90.f, 0.06f);
    render::Material out;
    std::string e;
    MixOptions o;
    o.weight = 0.5f;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_TRUE(out.validate().empty());
    // Constants stay constants.
    ASSERT_TRUE(out.diffuse.is_constant());
    EXPECT_NEAR(out.diffuse.constant[0], 0.4f, 1e-6f);
    EXPECT_NEAR(out.diffuse.constant[1], 0.2f, 1e-6f);
    EXPECT_NEAR(out.diffuse.constant[2], 0.1f, 1e-6f);
    EXPECT_NEAR(out.specular_mask.constant[0], 0.6f, 1e-6f);
    EXPECT_NEAR(out.fresnel.constant[0], 0.27f, 1e-6f);
    // The surfaces are averaged: depth 0.04, z = (0.3 * 0.02 + 0.9 * 0.06) / 2 = 0.03, h = z / depth = 0.75.
    EXPECT_NEAR(out.depth, 0.04f, 1e-7f);
    EXPECT_NEAR(out.height.constant[0], 0.75f, 1e-6f);
    EXPECT_NEAR(circular_distance_deg(out.rotation.constant[0], 60.f * kPi / 180.f), 0.f, 1e-3f);
    // One specular map each: blended in the parabolic domain, texel by texel.
    ASSERT_EQ(out.specular_maps.size(), 1u);
    EXPECT_TRUE(out.index.is_constant() && out.index.constant.empty());
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(pixel(out.specular_maps[0], 3, 5, c),
                    0.5f * (pixel(a.specular_maps[0], 3, 5, c) + pixel(b.specular_maps[0], 3, 5, c)), 1e-6f);
}

TEST(MaterialMix, RotationsBlendOnTheCircle) {
    const render::Material a = constant_material(0.2f, 0.5f, 1.f, 0.04f, 350.f, 0.02f);
    const render::Material b = constant_material(0.2f, 0.5f, 1.f, 0.04f, 10.f, 0.02f);
    render::Material out;
    std::string e;
    ASSERT_TRUE(mix_materials(a, b, MixOptions{}, out, e)) << e;
    EXPECT_LT(circular_distance_deg(out.rotation.constant[0], 0.f), 1e-3f);  // not 180
    EXPECT_GE(out.rotation.constant[0], 0.f);
    EXPECT_LT(out.rotation.constant[0], kTwoPi);
    // A quarter of the way: the direction of 0.75 (cos, sin)(-10) + 0.25 (cos, sin)(10), about 355 degrees.
    MixOptions q;
    q.weight = 0.25f;
    ASSERT_TRUE(mix_materials(a, b, q, out, e)) << e;
    const float ten = 10.f * kPi / 180.f, expected = std::atan2(-0.5f * std::sin(ten), std::cos(ten));
    EXPECT_LT(circular_distance_deg(out.rotation.constant[0], expected), 1e-3f);
    EXPECT_LT(circular_distance_deg(out.rotation.constant[0], 355.f * kPi / 180.f), 0.05f);
}

TEST(MaterialMix, MaskImageWeighsEachTexel) {
    const render::Material a = image_material(1.f, 1), b = image_material(2.f, 1);
    render::Material out;
    std::string e;
    MixOptions o;
    o.weight = 1.f;
    o.mask = img(16, 8, 1, [](int x, int, int) { return x < 8 ? 0.f : (x < 12 ? 0.25f : 1.f); });
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_TRUE(out.validate().empty()) << out.validate().front();
    for (int x : {2, 9, 14})
        for (int c = 0; c < 3; ++c) {
            const float t = x < 8 ? 0.f : (x < 12 ? 0.25f : 1.f);
            EXPECT_NEAR(pixel(out.diffuse, x, 3, c), pixel(a.diffuse, x, 3, c) * (1 - t) + pixel(b.diffuse, x, 3, c) * t,
                        1e-6f);
        }
    EXPECT_EQ(pixel(out.fresnel, 2, 5, 0), pixel(a.fresnel, 2, 5, 0));  // weight 0: a's value exactly
    EXPECT_EQ(pixel(out.fresnel, 14, 5, 0), pixel(b.fresnel, 14, 5, 0));
    // The surface is kept where one material wins: z = h * depth.
    EXPECT_NEAR(pixel(out.height, 2, 5, 0) * out.depth, pixel(a.height, 2, 5, 0) * a.depth, 1e-6f);
    EXPECT_NEAR(pixel(out.height, 14, 5, 0) * out.depth, pixel(b.height, 14, 5, 0) * b.depth, 1e-6f);
    // A spatial weight cannot blend the lobes themselves: both maps kept, index (1 - t, t).
    ASSERT_EQ(out.specular_maps.size(), 2u);
    EXPECT_EQ(out.specular_maps[0].image, a.specular_maps[0].image);
    EXPECT_EQ(out.specular_maps[1].image, b.specular_maps[0].image);
    EXPECT_FLOAT_EQ(pixel(out.index, 9, 1, 0), 0.75f);
    EXPECT_FLOAT_EQ(pixel(out.index, 9, 1, 1), 0.25f);

    // Wrong size and channel count are errors naming the input.
    o.mask = img(8, 8, 1, [](int, int, int) { return 0.5f; });
    EXPECT_FALSE(mix_materials(a, b, o, out, e));
    EXPECT_NE(e.find("mask"), std::string::npos) << e;
    o.mask = img(16, 8, 3, [](int, int, int) { return 0.5f; });
    EXPECT_FALSE(mix_materials(a, b, o, out, e));
}

TEST(MaterialMix, DifferingLobeCountsMergeTheIndexMaps) {
    const render::Material a = image_material(1.f, 2), b = image_material(2.f, 3);
    render::Material out;
    std::string e;
    MixOptions o;
    o.weight = 0.25f;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_TRUE(out.validate().empty()) << out.validate().front();
    ASSERT_EQ(out.specular_maps.size(), 5u);
    ASSERT_EQ(out.index.channels(), 5);
    for (int x = 0; x < 16; ++x) {
        float sum = 0;
        for (int k = 0; k < 2; ++k) {
            EXPECT_FLOAT_EQ(pixel(out.index, x, 2, k), 0.75f * pixel(a.index, x, 2, k));
            sum += pixel(out.index, x, 2, k);
        }
        for (int k = 0; k < 3; ++k) {
            EXPECT_FLOAT_EQ(pixel(out.index, x, 2, 2 + k), 0.25f * pixel(b.index, x, 2, k));
            sum += pixel(out.index, x, 2, 2 + k);
        }
        EXPECT_NEAR(sum, 1.f, 1e-6f);  // each side's weights summed to 1
    }
    EXPECT_EQ(out.specular_maps[4].image, b.specular_maps[2].image);
}

TEST(MaterialMix, HeightAwareLetsTheHigherSurfaceWin) {
    render::Material a = constant_material(0.2f, 0.5f, 1.f, 0.04f, 0.f, 0.02f);
    render::Material b = constant_material(0.8f, 0.5f, 1.f, 0.04f, 0.f, 0.02f);
    a.height = render::Map(img(4, 1, 1, [](int x, int, int) { return x < 2 ? 0.9f : 0.1f; }));
    b.height = render::Map(img(4, 1, 1, [](int, int, int) { return 0.5f; }));
    render::Material out;
    std::string e;
    MixOptions o;
    o.height_aware = true;
    o.transition = 0.1f;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_NEAR(pixel(out.diffuse, 0, 0, 0), 0.2f, 1e-6f);  // a is higher: a wins
    EXPECT_NEAR(pixel(out.diffuse, 3, 0, 0), 0.8f, 1e-6f);  // b is higher: b wins
    o.height_aware = false;
    ASSERT_TRUE(mix_materials(a, b, o, out, e)) << e;
    EXPECT_NEAR(pixel(out.diffuse, 0, 0, 0), 0.5f, 1e-6f);
}

TEST(MaterialMix, TiltCurvesBlend) {
    render::Material a = constant_material(0.2f, 0.5f, 1.f, 0.04f, 0.f, 0.02f), b = a;
    b.tilt.points = {{0.f, 0.f}, {0.5f, 0.8f}, {1.f, 1.f}};
    b.tilt.linear = true;
    render::Material out;
    std::string e;
    ASSERT_TRUE(mix_materials(a, b, MixOptions{}, out, e)) << e;
    EXPECT_TRUE(out.validate().empty());
    float y = -1;
    for (const auto& [px, py] : out.tilt.points)
        if (std::fabs(px - 0.5f) < 1e-6f) y = py;
    EXPECT_NEAR(y, 0.65f, 1e-5f);
}

TEST(MaterialMix, RejectsBadInput) {
    const render::Material a = image_material(1.f, 1);
    render::Material b = image_material(2.f, 1), out;
    std::string e;
    MixOptions o;
    o.weight = 1.5f;
    EXPECT_FALSE(mix_materials(a, b, o, out, e));
    EXPECT_NE(e.find("weight"), std::string::npos);
    o.weight = 0.5f;
    b.diffuse = render::Map(img(4, 4, 3, [](int, int, int) { return 0.1f; }));
    EXPECT_FALSE(mix_materials(a, b, o, out, e));
    EXPECT_NE(e.find("diffuse"), std::string::npos) << e;
}

TEST(MaterialMix, NodeMixesTwoMaterials) {
    const NodeDecl* d = Registry::global().find("material_mix");
    ASSERT_NE(d, nullptr);
    std::map<std::string, std::vector<Value>> inputs{
        {"a", {make_material(constant_material(0.2f, 0.3f, 0.4f, 0.04f, 30.f, 0.02f))}},
        {"b", {make_material(constant_material(0.6f, 0.9f, 0.8f, 0.5f, 90.f, 0.06f))}}};
    NodeContext ctx(*d, "material_mix", std::move(inputs), {{"weight", 0.5}}, std::filesystem::path{}, nullptr);
    ASSERT_TRUE(d->kernel(ctx)) << ctx.error();
    const auto* m = ctx.outputs()["material"].get<render::Material>();
    ASSERT_NE(m, nullptr);
    EXPECT_NEAR(m->fresnel.constant[0], 0.27f, 1e-6f);
}
