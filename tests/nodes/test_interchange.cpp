// Tests of nodes/interchange: texture roles from names, roughness levels and hat weights, the GGX lobe fit
// and its inverse, the metallic split.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "nodes/common.h"
#include "nodes/interchange/export_maps.h"
#include "nodes/interchange/pbr_fit.h"
#include "nodes/interchange/pbr_import.h"
#include "nodes/interchange/texture_roles.h"
#include "render/tilt.h"

using namespace matgraph::nodes;

TEST(TextureRoles, NamesAndVariants) {
    std::string v;
    EXPECT_EQ(role_of_filename("Brick_BaseColor.png", v), "albedo");
    EXPECT_EQ(role_of_filename("brick-base-color.jpg", v), "albedo");
    EXPECT_EQ(role_of_filename("rock_nrm_dx.tga", v), "normal");
    EXPECT_EQ(v, "directx");
    EXPECT_EQ(role_of_filename("Rock_NormalGL.png", v), "normal");
    EXPECT_EQ(v, "opengl");
    EXPECT_EQ(role_of_filename("rock_normal.png", v), "normal");
    EXPECT_EQ(v, "");
    EXPECT_EQ(role_of_filename("metal_Glossiness.exr", v), "gloss");
    EXPECT_EQ(role_of_filename("metal_SMOOTHNESS.png", v), "gloss");
    EXPECT_EQ(role_of_filename("wood_disp.png", v), "height");
    EXPECT_EQ(role_of_filename("wood_Metalness.png", v), "metallic");
    EXPECT_EQ(role_of_filename("wood_AmbientOcclusion.png", v), "ao");
    EXPECT_EQ(role_of_filename("wood_Roughness.png", v), "roughness");
    EXPECT_EQ(role_of_filename("preview.png", v), "");
    RoleAssignment r;
    std::string err;
    ASSERT_TRUE(assign_roles({"a/x_diffuse.png", "a/y_albedo.png", "a/readme.txt", "a/thumb.png"},
                             {{"height", "b/h.png"}}, r, err));
    EXPECT_EQ(r.files["albedo"], "a/x_diffuse.png");  // first in name order, the other noted
    EXPECT_EQ(r.notes.size(), 1u);
    EXPECT_EQ(r.files["height"], "b/h.png");
    ASSERT_EQ(r.unmatched.size(), 1u);
    EXPECT_FALSE(assign_roles({}, {{"shininess", "s.png"}}, r, err));
    EXPECT_NE(err.find("shininess"), std::string::npos);
}

TEST(PbrFit, LevelsAndHatWeightsGiveRoughnessBack) {
    std::vector<float> r;
    for (int i = 0; i < 1000; ++i) r.push_back(0.2f + 0.6f * i / 999.f);
    const auto levels = roughness_levels(r, 4);
    ASSERT_EQ(levels.size(), 4u);
    EXPECT_FLOAT_EQ(levels.front(), 0.2f);
    EXPECT_FLOAT_EQ(levels.back(), 0.8f);
    for (float x : {0.2f, 0.33f, 0.5f, 0.71f, 0.8f}) {
        float w[4];
        hat_weights(x, levels, w);
        float sum = 0.f, back = 0.f;
        for (int k = 0; k < 4; ++k) {
            EXPECT_GE(w[k], 0.f);
            sum += w[k];
            back += w[k] * levels[k];
        }
        EXPECT_NEAR(sum, 1.f, 1e-6f);
        EXPECT_NEAR(back, x, 1e-6f);
    }
    EXPECT_EQ(roughness_levels(std::vector<float>(10, 0.4f), 4).size(), 1u);
}

TEST(PbrFit, FittedMapsAreRecoveredAndCloseToGgx) {
    // A rougher lobe is wider and lower; the export's fit finds the roughness the import used.
    for (float rough : {0.3f, 0.6f, 0.9f}) {
        OIIO::ImageBuf map;
        std::string err;
        ASSERT_TRUE(ggx_specular_map(rough, {1.f, 1.f, 1.f}, 128, map, err)) << err;
        LobeFit fit;
        ASSERT_TRUE(fit_specular_map(map, fit, err)) << err;
        EXPECT_NEAR(fit.lobe.roughness, rough, 0.03f);
        EXPECT_NEAR(fit.lobe.anisotropy, 0.f, 1e-3f);
        EXPECT_NEAR(fit.color[1], 1.f, 0.05f);
        FitError e;
        ASSERT_TRUE(eq3_vs_ggx_error({&map}, {1.f}, rough, 6, e, err)) << err;
        EXPECT_GT(e.reference_rms, 0.0);
        EXPECT_LT(e.relative(), 0.9);  // Eq. 3 cannot follow GGX at grazing view (docs/interchange.md)
        // A wrong roughness fits worse.
        FitError wrong;
        ASSERT_TRUE(eq3_vs_ggx_error({&map}, {1.f}, rough < 0.5f ? 0.8f : 0.2f, 6, wrong, err));
        EXPECT_GT(wrong.relative(), e.relative());
    }
    OIIO::ImageBuf map;
    std::string err;
    EXPECT_FALSE(ggx_specular_map(1.5f, {1.f, 1.f, 1.f}, 64, map, err));
    EXPECT_FALSE(ggx_specular_map(0.5f, {1.f, 1.f, 1.f}, 4, map, err));
}

TEST(PbrFit, MetallicSplit) {
    float m, base[3], spec[3];
    const float d[3] = {0.5f, 0.4f, 0.3f}, f0[3] = {0.04f, 0.04f, 0.04f};
    split_metallic(d, f0, m, base, spec);
    EXPECT_EQ(m, 0.f);
    EXPECT_FLOAT_EQ(base[0], 0.5f);
    EXPECT_NEAR(spec[1], 1.f, 1e-5f);
    // Gold-like: black diffuse, coloured F0 -> metal with that base colour.
    const float d2[3] = {0.f, 0.f, 0.f}, f2[3] = {1.f, 0.78f, 0.34f};
    split_metallic(d2, f2, m, base, spec);
    EXPECT_EQ(m, 1.f);
    EXPECT_NEAR(base[1], 0.78f, 1e-5f);
    // Half metal: the luminance of F0 = 0.04 (1 - m) + L(albedo) m comes back.
    const float a[3] = {0.8f, 0.8f, 0.8f};
    const float d3[3] = {0.4f, 0.4f, 0.4f}, f3[3] = {0.42f, 0.42f, 0.42f};
    split_metallic(d3, f3, m, base, spec);
    EXPECT_NEAR(m, 0.5f, 1e-3f);
    EXPECT_NEAR(base[0], a[0], 2e-3f);
}

TEST(PbrFit, ATiltCurveIsCarriedByTheFittedLobes) {
    // A tilt of slope c near the normal looks the map up at c times the angle, so the lobe Eq. 3 shades with
    // is 1/c as wide: GGX's alpha scales by 1/c and its roughness by 1/sqrt(c). An export must fit that lobe,
    // not the map as painted. Slope 1/2 widens the highlight, slope 3/2 narrows it.
    OIIO::ImageBuf map;
    std::string err;
    ASSERT_TRUE(ggx_specular_map(0.3f, {1.f, 1.f, 1.f}, 128, map, err)) << err;
    const matgraph::render::TiltLut identity(matgraph::render::TiltCurve{});
    OIIO::ImageBuf same;
    ASSERT_TRUE(tilted_specular_map(map, identity, same, err)) << err;
    const auto a = read_pixels(map), b = read_pixels(same);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) ASSERT_FLOAT_EQ(a[i], b[i]);
    LobeFit painted;
    ASSERT_TRUE(fit_specular_map(map, painted, err)) << err;
    EXPECT_NEAR(painted.lobe.roughness, 0.3f, 0.02f);
    painted.lobe.weight = painted.color[1];

    for (float slope : {0.5f, 1.5f}) {
        SCOPED_TRACE("tilt slope " + std::to_string(slope));
        matgraph::render::TiltCurve curve;
        curve.points = {{0.f, 0.f}, {0.5f, 0.5f * slope}, {1.f, 1.f}};
        curve.linear = true;
        const matgraph::render::TiltLut tilt(curve);
        OIIO::ImageBuf seen;
        ASSERT_TRUE(tilted_specular_map(map, tilt, seen, err)) << err;
        LobeFit tilted;
        ASSERT_TRUE(fit_specular_map(seen, tilted, err)) << err;
        EXPECT_NEAR(tilted.lobe.roughness, 0.3f / std::sqrt(slope), 0.02f);
        EXPECT_NEAR(tilted.lobe.anisotropy, 0.f, 1e-3f);

        // Against Eq. 3 with the tilt, the tilted fit loses less than the painted one, and about what an
        // untilted map of the same width loses (the floor of Eq. 3 vs GGX, docs/interchange.md).
        OIIO::ImageBuf wide;
        ASSERT_TRUE(ggx_specular_map(tilted.lobe.roughness, {1.f, 1.f, 1.f}, 128, wide, err)) << err;
        LobeFit untilted;
        ASSERT_TRUE(fit_specular_map(wide, untilted, err)) << err;
        for (LobeFit* f : {&tilted, &untilted}) f->lobe.weight = f->color[1];
        FitError with_tilt, ignoring_tilt, floor;
        ASSERT_TRUE(eq3_vs_lobes_error({&map}, {1.f}, 0.f, {tilted.lobe}, 6, true, with_tilt, err, &tilt))
            << err;
        ASSERT_TRUE(
            eq3_vs_lobes_error({&map}, {1.f}, 0.f, {painted.lobe}, 6, true, ignoring_tilt, err, &tilt));
        ASSERT_TRUE(eq3_vs_lobes_error({&wide}, {1.f}, 0.f, {untilted.lobe}, 6, true, floor, err));
        EXPECT_LT(with_tilt.relative(), ignoring_tilt.relative());
        EXPECT_LT(with_tilt.relative(), 1.1 * floor.relative());
        std::printf("slope %.1f: relative RMSE %.3f with the tilt folded in, %.3f ignoring it, floor %.3f\n",
                    slope, with_tilt.relative(), ignoring_tilt.relative(), floor.relative());

        // material_to_pbr folds the material's tilt into its roughness the same way.
        matgraph::render::Material m;
        m.specular_maps = {matgraph::render::Map(std::make_shared<const OIIO::ImageBuf>(map))};
        m.tilt = curve;
        PbrExport bent;
        ASSERT_TRUE(material_to_pbr(m, 4, bent, err)) << err;
        EXPECT_NEAR(bent.lobes[0].lobe.roughness, tilted.lobe.roughness, 1e-4f);
        EXPECT_NEAR(bent.roughness[0], tilted.lobe.roughness, 1e-4f);
    }
}
