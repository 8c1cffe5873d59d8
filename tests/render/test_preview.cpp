// The design sheet and the object preview (SPEC section 8).
#include <cmath>

#include <gtest/gtest.h>
#include <OpenImageIO/imagebufalgo.h>

#include "core/color.h"
#include "render/brdf.h"
#include "render/parabolic.h"
#include "render/preview/display.h"
#include "render/preview/preview.h"
#include "render/shading.h"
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

glm::vec3 pixel(const OIIO::ImageBuf& img, int x, int y) {
    float p[3];
    img.getpixel(x, y, p, 3);
    return {p[0], p[1], p[2]};
}

SheetLayout test_layout() {
    SheetLayout l = default_sheet_layout();
    l.viewport_size = 33;  // odd: a true centre pixel
    l.disc_size = 40;
    l.labels = false;
    return l;
}

}  // namespace

TEST(PreviewSheet, DefaultLayoutSpreadsNineHalfVectorsOverTheDisc) {
    const SheetLayout l = default_sheet_layout();
    ASSERT_EQ(l.viewports.size(), 9u);
    std::vector<glm::vec2> st;
    for (const auto& v : l.viewports) {
        EXPECT_GT(v.light.z, 0.f);
        EXPECT_GT(v.view.z, 0.f);
        EXPECT_NEAR(glm::length(v.light), 1.f, 1e-5f);
        EXPECT_NEAR(glm::length(v.view), 1.f, 1e-5f);
        st.push_back(direction_to_disc(glm::normalize(v.light + v.view)));
    }
    EXPECT_LT(glm::length(st[4]), 1e-5f);  // the centre viewport looks at H = N
    float min_d = 10.f, max_r = 0.f;
    for (size_t i = 0; i < st.size(); ++i) {
        max_r = std::max(max_r, glm::length(st[i]));
        for (size_t j = i + 1; j < st.size(); ++j) min_d = std::min(min_d, glm::length(st[i] - st[j]));
    }
    EXPECT_GT(min_d, 0.2f);
    EXPECT_GT(max_r, 0.45f);
    EXPECT_LT(max_r, 0.9f);
    // Grid position follows disc position: the top-right cell's H points to +s, +t.
    EXPECT_GT(st[2].x, 0.2f);
    EXPECT_GT(st[2].y, 0.2f);
    EXPECT_LT(st[6].x, -0.2f);
    EXPECT_LT(st[6].y, -0.2f);
}

TEST(PreviewSheet, LayoutJsonRoundTripsAndRejectsBelowHorizon) {
    SheetLayout l = default_sheet_layout();
    l.viewport_size = 64;
    l.viewports.resize(4);
    SheetLayout back;
    std::string err;
    ASSERT_TRUE(sheet_layout_from_json(sheet_layout_to_json(l), back, err)) << err;
    ASSERT_EQ(back.viewports.size(), 4u);
    EXPECT_EQ(back.viewport_size, 64);
    for (size_t i = 0; i < 4; ++i) EXPECT_LT(glm::length(back.viewports[i].light - l.viewports[i].light), 1e-5f);
    nlohmann::json bad = sheet_layout_to_json(l);
    bad["viewports"][2]["view"] = {0.3, 0.2, -0.5};
    EXPECT_FALSE(sheet_layout_from_json(bad, back, err));
    EXPECT_NE(err.find("viewports[2].view"), std::string::npos) << err;
}

// Independent Eq. 3 for constant maps and a flat surface, straight from SPEC section 4.
TEST(PreviewSheet, CentrePixelEqualsEq3ForConstantMaterial) {
    Material m;
    m.diffuse = Map(std::vector<float>{0.6f, 0.4f, 0.2f});
    m.specular_mask = Map(std::vector<float>{0.8f});
    m.fresnel = Map(std::vector<float>{0.1f});
    m.specular_maps.push_back(Map(std::vector<float>{0.9f, 0.7f, 0.5f}));
    m.specular_scale = 1.5f;
    auto sm = build(m);
    ASSERT_TRUE(sm);
    const SheetLayout l = test_layout();
    PreviewOptions o;
    o.meso.mode = MesoMode::normal;
    OIIO::ImageBuf sheet;
    std::string err;
    ASSERT_TRUE(render_design_sheet(*sm, l, sheet, err, o)) << err;
    const glm::vec3 cd(0.6f, 0.4f, 0.2f), s(0.9f, 0.7f, 0.5f);
    for (int k = 0; k < 9; ++k) {
        const glm::vec3 L = l.viewports[k].light, V = l.viewports[k].view;
        const float a = L.z, b = V.z;
        const glm::vec3 H = glm::normalize(L + V);
        const float F = 0.1f + 0.9f * std::pow(1.f - std::max(glm::dot(L, H), 0.f), 5.f);
        const glm::vec3 expect = (cd / 3.14159265f * a + 1.5f * 0.8f * s * F * a / (a + b - a * b)) * 3.14159265f;
        const glm::ivec2 org = sheet_viewport_origin(l, k);
        const glm::vec3 got = pixel(sheet, org.x + 16, org.y + 16);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expect[c], 2e-4f * std::max(1.f, expect[c])) << "viewport " << k;
    }
}

// The labels are drawn from glyphs rasterised once: the same pixels as OIIO's render_text drawing each label
// on every frame (or, with no font installed, no labels at all in both).
TEST(PreviewSheet, LabelsMatchTheFontsTextDrawnOverTheUnlabelledSheet) {
    Material m;
    m.diffuse = Map(std::vector<float>{0.3f, 0.3f, 0.35f});
    m.specular_maps.push_back(Map(std::vector<float>{0.5f, 0.5f, 0.5f}));
    auto sm = build(m);
    ASSERT_TRUE(sm);
    SheetLayout l = test_layout();
    l.viewport_size = 120;
    OIIO::ImageBuf plain, labelled;
    std::string err;
    ASSERT_TRUE(render_design_sheet(*sm, l, plain, err)) << err;
    l.labels = true;
    for (int frame = 0; frame < 2; ++frame)  // the second frame draws from the cached glyphs
        ASSERT_TRUE(render_design_sheet(*sm, l, labelled, err)) << err;
    OIIO::ImageBuf reference;
    reference.copy(plain);
    const int vs = l.viewport_size;
    for (int v = 0; v < int(l.viewports.size()); ++v) {
        const glm::ivec2 org = sheet_viewport_origin(l, v);
        OIIO::ImageBufAlgo::render_text(reference, org.x + 4, org.y + std::max(10, vs / 11), std::to_string(v + 1),
                                        std::max(9, vs / 12), "DejaVuSans", {1.f, 1.f, 0.3f});
    }
    (void)reference.geterror();
    int differing_from_plain = 0;
    for (int v = 0; v < int(l.viewports.size()); ++v) {
        const glm::ivec2 org = sheet_viewport_origin(l, v);
        for (int y = org.y; y < org.y + vs; ++y)
            for (int x = org.x; x < org.x + vs; ++x) {
                const glm::vec3 got = pixel(labelled, x, y), want = pixel(reference, x, y);
                for (int c = 0; c < 3; ++c) ASSERT_NEAR(got[c], want[c], 1e-5f) << "viewport " << v << " at " << x << "," << y;
                differing_from_plain += glm::length(got - pixel(plain, x, y)) > 1e-3f;
            }
    }
    const bool font = OIIO::ImageBufAlgo::text_size("1", 12, "DejaVuSans").defined();
    if (font) {
        EXPECT_GT(differing_from_plain, 9 * 10) << "each viewport shows its number";
    }
}

// Textured maps and normal mapping: the centre pixel is Eq. 3 evaluated at the centre's uv in the frame of N'.
TEST(PreviewSheet, CentrePixelEqualsEq3AtItsUvForTexturedMaterial) {
    Material m = test::textured_material();
    m.tiling_u = 2.f;
    auto sm = build(m);
    ASSERT_TRUE(sm);
    const SheetLayout l = test_layout();
    PreviewOptions o;
    o.meso.mode = MesoMode::normal;
    OIIO::ImageBuf sheet;
    std::string err;
    ASSERT_TRUE(render_design_sheet(*sm, l, sheet, err, o)) << err;
    const glm::vec2 uv(16.5f / 33.f, 1.f - 16.5f / 33.f);
    const glm::vec3 n = sm->normal_at(uv);
    const glm::vec3 t = glm::normalize(glm::vec3(1, 0, 0) - n.x * n), b = glm::cross(n, t);
    const Eq3Brdf brdf = sm->brdf_at(uv);
    float max_seen = 0.f;
    for (int k = 0; k < 9; ++k) {
        const glm::vec3 L = l.viewports[k].light, V = l.viewports[k].view;
        const glm::vec3 wi(glm::dot(L, t), glm::dot(L, b), glm::dot(L, n)), wo(glm::dot(V, t), glm::dot(V, b), glm::dot(V, n));
        const glm::vec3 expect = brdf.eval_cos(wo, wi) * 3.14159265f;
        const glm::ivec2 org = sheet_viewport_origin(l, k);
        const glm::vec3 got = pixel(sheet, org.x + 16, org.y + 16);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expect[c], 1e-5f * std::max(1.f, expect[c])) << "viewport " << k;
        max_seen = std::max(max_seen, expect.x);
    }
    EXPECT_GT(max_seen, 0.05f);  // the comparison is not between two black images
}

TEST(PreviewSheet, SpecularBlockShowsTheMapAndRedDotsAtHalfVectors) {
    Material m = test::textured_material();
    auto sm = build(m);
    ASSERT_TRUE(sm);
    SheetLayout l = test_layout();
    l.disc_size = 120;
    OIIO::ImageBuf sheet;
    std::string err;
    ASSERT_TRUE(render_design_sheet(*sm, l, sheet, err)) << err;
    const glm::ivec2 size = sheet_size(l, 1);
    EXPECT_EQ(sheet.spec().width, size.x);
    EXPECT_EQ(sheet.spec().height, size.y);
    const glm::ivec2 org = sheet_disc_origin(l, 0);
    for (int k = 0; k < 9; ++k) {
        const glm::vec2 st = viewport_half_vector_disc(*sm, l.viewports[k]);
        const int x = org.x + int((st.x + 1.f) * 0.5f * 120.f), y = org.y + int((1.f - (st.y + 1.f) * 0.5f) * 120.f);
        const glm::vec3 p = pixel(sheet, x, y);
        EXPECT_EQ(p, glm::vec3(1, 0, 0)) << "viewport " << k;
    }
    // Away from the dots the disc shows S_k: at (s, t) = (0.1, 0.75) it is the lobe's value there.
    const glm::vec2 st(0.1f, 0.75f);
    const int x = org.x + int((st.x + 1.f) * 0.5f * 120.f), y = org.y + int((1.f - (st.y + 1.f) * 0.5f) * 120.f);
    const glm::vec2 centre((x - org.x + 0.5f) / 60.f - 1.f, 1.f - (y - org.y + 0.5f) / 60.f);
    const glm::vec3 want = sm->specular_tables()[0]->lookup(disc_to_direction(centre));
    EXPECT_LT(glm::length(pixel(sheet, x, y) - want), 1e-5f);
}

TEST(PreviewObject, SphereIsLitOnTheLightSideAndFiniteEverywhere) {
    Material m = test::textured_material();
    auto sm = build(m);
    ASSERT_TRUE(sm);
    ObjectPreviewOptions o;
    o.size = 96;
    o.light_azimuth_deg = 90.f;  // from the right
    o.light_elevation_deg = 0.f;
    OIIO::ImageBuf img;
    std::string err;
    ASSERT_TRUE(render_object_preview(*sm, o, img, err)) << err;
    double right = 0, left = 0;
    for (int y = 0; y < 96; ++y)
        for (int x = 0; x < 96; ++x) {
            const glm::vec3 p = pixel(img, x, y);
            ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
            (x < 48 ? left : right) += p.x + p.y + p.z;
        }
    EXPECT_GT(right, 10 * left + 1.0);
    EXPECT_EQ(pixel(img, 0, 0), o.shading.background);  // corner is outside the sphere
    o.shape = PreviewShape::plane;
    o.light_elevation_deg = 30.f;  // a horizontal light grazes the plane: black
    ASSERT_TRUE(render_object_preview(*sm, o, img, err)) << err;
    EXPECT_GT(pixel(img, 48, 48).x, 0.f);
}

TEST(PreviewObject, MeshMatchesThePlaneItDescribes) {
    // A unit quad facing the camera, uv over the square: with the light along +z it is the patch view.
    Material m = test::textured_material();
    auto sm = build(m);
    ASSERT_TRUE(sm);
    PreviewMesh mesh;
    mesh.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
    mesh.normals.assign(4, {0, 0, 1});
    mesh.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
    ObjectPreviewOptions o;
    o.shape = PreviewShape::mesh;
    o.mesh = &mesh;
    o.size = 64;
    o.light_azimuth_deg = 0;
    o.light_elevation_deg = 30;
    o.shading.meso.mode = MesoMode::normal;
    OIIO::ImageBuf img;
    std::string err;
    ASSERT_TRUE(render_object_preview(*sm, o, img, err)) << err;
    const HeightField hf = make_height_field(*sm);
    const glm::vec3 L = preview_light_direction(0, 30);
    // Pixel (32, 32) maps to the quad point at 0.95-scaled coordinates.
    const float qx = (2.f * 32.5f / 64.f - 1.f) / 0.95f, qy = (1.f - 2.f * 32.5f / 64.f) / 0.95f;
    const glm::vec2 uv((qx + 1.f) * 0.5f, (qy + 1.f) * 0.5f);
    const glm::vec3 want = shade_point(*sm, hf, uv, {0, 0, 1}, L, o.shading);
    EXPECT_LT(glm::length(pixel(img, 32, 32) - want), 1e-3f);
    mesh.triangles.push_back({0, 1, 9});
    EXPECT_FALSE(render_object_preview(*sm, o, img, err));
    EXPECT_NE(err.find("vertex"), std::string::npos);
}

TEST(PreviewDisplay, SrgbCurveAndFiles) {
    EXPECT_FLOAT_EQ(srgb_encode(0.f), 0.f);
    EXPECT_FLOAT_EQ(srgb_encode(1.f), 1.f);
    EXPECT_NEAR(srgb_encode(0.18f), 0.4613f, 1e-3f);
    test::TempDir dir("preview-display");
    OIIO::ImageBuf img = test::make_image(8, 8, 3, [](int x, int, int) { return x / 7.f * 2.f; });
    std::string err;
    ASSERT_TRUE(write_preview_image(img, dir / "a.exr", err)) << err;
    DisplayOptions curve;
    curve.use_ocio = false;  // the exact sRGB curve, whatever $OCIO says
    ASSERT_TRUE(write_preview_image(img, dir / "a.png", err, curve)) << err;
    OIIO::ImageBuf exr((dir / "a.exr").string()), png((dir / "a.png").string());
    float e[3], p[3];
    exr.getpixel(7, 0, e, 3);
    png.getpixel(7, 0, p, 3);
    EXPECT_NEAR(e[0], 2.f, 1e-3f);  // EXR stays linear, above 1 kept
    EXPECT_NEAR(p[0], 1.f, 1e-3f);  // PNG is display-encoded and clipped
    png.getpixel(1, 0, p, 3);
    EXPECT_NEAR(p[0], srgb_encode(2.f / 7.f), 2.f / 255.f);
}
