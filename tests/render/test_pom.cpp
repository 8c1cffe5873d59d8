// Parallax occlusion mapping and its soft self-shadow (render/preview/pom.h).
#include <cmath>

#include <gtest/gtest.h>

#include "render/preview/preview.h"
#include "render/preview_test_util.h"

using namespace matgraph;
using namespace matgraph::render;

namespace {

std::shared_ptr<const ShadingMaterial> build(const Material& m) {
    std::string err;
    auto sm = ShadingMaterial::build(m, err);
    EXPECT_TRUE(sm) << err;
    return sm;
}

OIIO::ImageBuf patch(const ShadingMaterial& sm, const SheetViewport& vp, int n, const PreviewOptions& o) {
    OIIO::ImageBuf out;
    std::string err;
    EXPECT_TRUE(render_patch(sm, vp, n, o, out, err)) << err;
    return out;
}

SheetViewport oblique() {
    SheetViewport vp;
    vp.light = glm::normalize(glm::vec3(-0.4f, 0.3f, 0.8f));
    vp.view = glm::normalize(glm::vec3(0.6f, -0.2f, 0.5f));
    return vp;
}

// A square plateau in the middle of a flat floor.
Material plateau(float depth) {
    Material m;
    m.height = Map(test::share(test::make_image(64, 64, 1, [](int x, int y, int) {
        return (x >= 24 && x < 40 && y >= 24 && y < 40) ? 1.f : 0.f;
    })));
    m.diffuse = Map(std::vector<float>{0.5f, 0.5f, 0.5f});
    m.specular_mask = Map(std::vector<float>{0.f});
    m.specular_maps.push_back(test::glossy_lobe(16));
    m.depth = depth;
    return m;
}

}  // namespace

TEST(Pom, FlatHeightMapGivesExactlyTheNormalMappedImage) {
    Material m = test::textured_material();
    m.height = Map(test::share(test::make_image(64, 64, 1, [](int, int, int) { return 0.37f; })));
    m.depth = 0.2f;
    auto sm = build(m);
    ASSERT_TRUE(sm);
    PreviewOptions pom, normal;
    pom.meso.mode = MesoMode::pom;
    normal.meso.mode = MesoMode::normal;
    const OIIO::ImageBuf a = patch(*sm, oblique(), 48, pom), b = patch(*sm, oblique(), 48, normal);
    EXPECT_EQ(test::max_abs_diff(a, b), 0.f);
    // ... while real relief moves the image (so the equality above is not vacuous).
    auto bumpy = build(test::textured_material(64, 0.08f));
    ASSERT_TRUE(bumpy);
    EXPECT_GT(test::max_abs_diff(patch(*bumpy, oblique(), 48, pom), patch(*bumpy, oblique(), 48, normal)), 0.01f);
}

TEST(Pom, SelfShadowDarkensTheSideAwayFromTheLight) {
    auto sm = build(plateau(0.05f));
    ASSERT_TRUE(sm);
    SheetViewport vp;
    vp.view = {0.f, 0.f, 1.f};                               // from above: no parallax shift
    vp.light = glm::normalize(glm::vec3(1.f, 0.f, 0.35f));  // low light from +u
    PreviewOptions lit, shadowed;
    lit.meso.self_shadow = false;
    const int n = 64;
    const OIIO::ImageBuf on = patch(*sm, vp, n, shadowed), off = patch(*sm, vp, n, lit);
    double away = 0, away_off = 0, toward = 0, toward_off = 0;
    for (int y = 26; y < 38; ++y)
        for (int x = 0; x < n; ++x) {
            float a[3], b[3];
            on.getpixel(x, y, a, 3);
            off.getpixel(x, y, b, 3);
            EXPECT_LE(a[0], b[0] + 1e-6f) << "shadow never brightens (" << x << ", " << y << ")";
            if (x >= 17 && x < 22) away += a[0], away_off += b[0];      // floor on the dark side (-u)
            if (x >= 44 && x < 52) toward += a[0], toward_off += b[0];  // floor on the lit side (+u)
        }
    EXPECT_LT(away, 0.5 * away_off);
    EXPECT_DOUBLE_EQ(toward, toward_off);
    EXPECT_GT(toward, 0.0);
}

TEST(Pom, LayersAdaptToViewAngleAndConvergeToTheReference) {
    MesoOptions o;
    o.min_layers = 8;
    o.max_layers = 32;
    EXPECT_EQ(adaptive_layers(o, 1.f), 8);
    EXPECT_EQ(adaptive_layers(o, 0.f), 32);
    EXPECT_GT(adaptive_layers(o, 0.3f), adaptive_layers(o, 0.9f));

    auto sm = build(test::textured_material(64, 0.08f));
    ASSERT_TRUE(sm);
    const HeightField hf = make_height_field(*sm);
    const glm::vec3 grazing = glm::normalize(glm::vec3(0.9f, 0.1f, 0.25f));
    const ParallaxHit h = parallax_march(hf, {0.3f, 0.6f}, grazing, o);
    EXPECT_GT(h.steps, 0);
    EXPECT_LE(h.steps, adaptive_layers(o, grazing.z));

    PreviewOptions ref, coarse, fine;
    ref.forced_layers = 256;
    coarse.forced_layers = 4;
    fine.forced_layers = 64;
    SheetViewport vp = oblique();
    vp.view = grazing;
    const OIIO::ImageBuf r = patch(*sm, vp, 48, ref);
    const float e_coarse = test::max_abs_diff(patch(*sm, vp, 48, coarse), r);
    const float e_fine = test::max_abs_diff(patch(*sm, vp, 48, fine), r);
    EXPECT_LT(e_fine, e_coarse);
}

TEST(Pom, HeightFieldSamplesLikeTheTextureAndWraps) {
    auto sm = build(plateau(0.05f));
    ASSERT_TRUE(sm);
    const HeightField hf = make_height_field(*sm);
    EXPECT_EQ(hf.h_min, 0.f);
    EXPECT_EQ(hf.h_max, 1.f);
    EXPECT_TRUE(hf.has_relief());
    EXPECT_FLOAT_EQ(hf.sample({32.5f / 64.f, 1.f - 32.5f / 64.f}), 1.f);
    EXPECT_FLOAT_EQ(hf.sample({1.5f / 64.f, 0.5f}), 0.f);
    EXPECT_FLOAT_EQ(hf.sample({0.3f, 0.6f}), hf.sample({1.3f, -0.4f}));
}
