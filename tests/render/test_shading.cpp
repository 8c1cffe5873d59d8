// ShadingMaterial: textures, the runtime Sobel normal (SPEC section 3), build errors.
#include <gtest/gtest.h>

#include <cmath>

#include "render/shading.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;

TEST(Shading, TextureWrapAndClamp) {
    Texture t;
    t.width = 4, t.height = 1, t.channels = 1;
    t.pixels = {0.f, 1.f, 2.f, 3.f};
    float v;
    t.sample_wrap(0.5f / 4, 0.5f, &v);  // centre of texel 0
    EXPECT_FLOAT_EQ(v, 0.f);
    t.sample_wrap(0.0f, 0.5f, &v);  // halfway between texel 3 (wrapped) and texel 0
    EXPECT_FLOAT_EQ(v, 1.5f);
    t.sample_wrap(1.0f + 1.5f / 4, 0.5f, &v);  // tiling
    EXPECT_FLOAT_EQ(v, 1.f);
    t.sample_clamp(0.0f, 0.5f, &v);
    EXPECT_FLOAT_EQ(v, 0.f);
    t.sample_clamp(1.0f, 0.5f, &v);
    EXPECT_FLOAT_EQ(v, 3.f);
}

TEST(Shading, SobelNormalIsExactForAPlane) {
    // A tilted plane h = 0.3 u + 0.2 v (periodicity aside: interior texels only).
    const int W = 32, H = 16;
    Material m;
    m.depth = 0.5f;
    m.height = Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(W, H, 1, [&](int x, int y, int) {
        const float u = (x + 0.5f) / W, v = 1.0f - (y + 0.5f) / H;
        return 0.3f * u + 0.2f * v;
    })));
    m.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    std::string err;
    auto s = ShadingMaterial::build(m, err);
    ASSERT_TRUE(s) << err;
    const glm::vec3 want = glm::normalize(glm::vec3(-0.5f * 0.3f, -0.5f * 0.2f, 1.0f));
    const glm::vec3 got = s->normal_at({(10 + 0.5f) / W, 1.0f - (7 + 0.5f) / H});
    EXPECT_NEAR(got.x, want.x, 1e-5f);
    EXPECT_NEAR(got.y, want.y, 1e-5f);
    EXPECT_NEAR(got.z, want.z, 1e-5f);
    EXPECT_NEAR(s->height_at({(10 + 0.5f) / W, 1.0f - (7 + 0.5f) / H}), 0.3f * 10.5f / W + 0.2f * (1 - 7.5f / H), 1e-6f);
    // Wrap border: the seam sees the drop from 0.3 back to 0, so the normal leans the other way.
    EXPECT_GT(s->normal_at({0.5f / W, 0.5f}).x, 0.f);
    // Constant height: flat.
    Material flat;
    flat.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    auto sf = ShadingMaterial::build(flat, err);
    ASSERT_TRUE(sf);
    EXPECT_EQ(sf->normal_at({0.3f, 0.3f}), glm::vec3(0, 0, 1));
}

TEST(Shading, RotationInterpolatesAcrossTheWrap) {
    // Neighbouring texels at +0.1 and 2*pi - 0.1 rad: halfway is 0, not pi.
    Material m;
    m.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    m.rotation = Map(std::make_shared<const OIIO::ImageBuf>(
        test::make_image(2, 1, 1, [](int x, int, int) { return x == 0 ? 0.1f : 2 * float(M_PI) - 0.1f; })));
    std::string err;
    auto s = ShadingMaterial::build(m, err);
    ASSERT_TRUE(s) << err;
    EXPECT_NEAR(s->brdf_at({0.5f, 0.5f}).rotation(), 0.f, 1e-5f);
    EXPECT_NEAR(s->brdf_at({0.25f, 0.5f}).rotation(), 0.1f, 1e-5f);
}

TEST(Shading, BuildRejectsInvalidMaterialNamingTheMap) {
    Material m;
    std::string err;
    EXPECT_FALSE(ShadingMaterial::build(m, err));
    EXPECT_NE(err.find("specular"), std::string::npos) << err;
    m.specular_maps.push_back(Map(std::vector<float>{1, 1, 1}));
    m.fresnel = Map(std::vector<float>{0.1f, 0.2f});
    EXPECT_FALSE(ShadingMaterial::build(m, err));
    EXPECT_NE(err.find("fresnel"), std::string::npos) << err;
}

TEST(Shading, RebuildReusesWhatDidNotChange) {
    Material m;
    m.height = Map(std::make_shared<const OIIO::ImageBuf>(
        test::make_image(16, 16, 1, [](int x, int y, int) { return 0.5f + 0.3f * std::sin(x + 2.f * y); })));
    m.specular_maps.push_back(Map(test::painted_map(32)));
    m.specular_maps.push_back(Map(test::gaussian_lobe(32, 0, 0, 0.2f, 0.2f)));
    m.index = Map(std::vector<float>{0.5f, 0.5f});
    std::string err;
    auto a = ShadingMaterial::build(m, err);
    ASSERT_TRUE(a) << err;
    Material m2 = m;
    m2.specular_maps[1] = Map(test::gaussian_lobe(32, 0.3f, 0, 0.1f, 0.1f));  // one map changes
    m2.diffuse = Map(std::vector<float>{0.9f, 0.1f, 0.1f});
    auto b = ShadingMaterial::rebuild(a.get(), m2, err);
    auto c = ShadingMaterial::build(m2, err);
    ASSERT_TRUE(b && c) << err;
    EXPECT_EQ(b->tilt(), a->tilt());  // unchanged curve: shared LUT
    std::mt19937 rng(1);
    for (int i = 0; i < 500; ++i) {
        glm::vec3 wo = test::random_sphere(rng), wi = test::random_sphere(rng);
        wo.z = std::fabs(wo.z), wi.z = std::fabs(wi.z);
        const glm::vec2 uv(i / 500.f, 0.3f);
        EXPECT_EQ(b->brdf_at(uv).eval_cos(wo, wi), c->brdf_at(uv).eval_cos(wo, wi));
        EXPECT_EQ(b->normal_at(uv), c->normal_at(uv));
    }
    // The changed map really changed: the rebuilt material differs from the first.
    EXPECT_NE(b->specular_tables()[1]->luminance_integral(), a->specular_tables()[1]->luminance_integral());
}
