// Per-object geometry for the path tracer (render/trace/tessellation.h): displacement tessellated to each
// object's projected size, normal mapping where the relief is below a pixel, and the report of what each
// object got (RenderResult::objects, the EXR header).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <OpenImageIO/imagebuf.h>

#include "core/math.h"
#include "render/shading.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/scene.h"
#include "render/trace/tessellation.h"
#include "support/test_support.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;
using namespace matgraph::render::trace;

namespace {

// A smooth height field (two sine waves, full 0..1 range) of `size` texels.
Map wavy_height(int size) {
    return Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(size, size, 1, [&](int x, int y, int) {
        return 0.5f + 0.5f * std::sin(2.f * kPi * 3.f * (x + 0.5f) / size) *
                          std::cos(2.f * kPi * 2.f * (y + 0.5f) / size);
    })));
}

Material relief_material(int height_texels, float depth) {
    Material m;
    m.diffuse = Map(std::vector<float>{0.6f, 0.5f, 0.4f});
    m.specular_maps = {Map(test::painted_map(32))};
    m.height = wavy_height(height_texels);
    m.depth = depth;
    return m;
}

Camera camera_above(float distance) {
    Camera c;
    c.position = glm::vec3(0.f, distance, 0.f);
    c.look_at = glm::vec3(0.f);
    c.up = glm::vec3(0, 0, -1);
    c.fov_y_deg = 40.f;
    return c;
}

// The level that makes the plane's longest edge (the diagonal of its one quad) one pixel per sub-edge, from
// the camera model: a pixel spans 2 tan(fov / 2) / height at unit distance.
int expected_screen_level(const TriMesh& plane, const Camera& c, int height) {
    float nearest = INFINITY;
    for (const glm::vec3& p : plane.positions) nearest = std::min(nearest, glm::length(p - c.position));
    const double pixel = nearest * 2.0 * std::tan(0.5 * c.fov_y_deg * kPi / 180.0) / height;
    return int(std::ceil(2.0 * std::sqrt(2.0) / pixel));
}

// Options of a small displaced render on two threads.
RenderOptions displaced_options(int size, int spp) {
    RenderOptions o;
    o.width = o.height = size;
    o.spp = spp;
    o.threads = 2;
    o.meso = MesoMode::displacement;
    return o;
}

MaterialSlot slot_for(const Material& m) {
    MaterialSlot slot;
    std::string err;
    EXPECT_TRUE(make_material_slot(m, "relief", slot, err)) << err;
    return slot;
}

}  // namespace

TEST(ObjectGeometry, DisplacementLevelFollowsTheProjectedSize) {
    const TriMesh plane = make_plane(2.f, 1);
    const Material m = relief_material(1024, 0.05f);
    const Camera c = camera_above(4.f);
    const ObjectGeometry big =
        plan_object_geometry("plane", plane, m, c, 128, 128, MesoMode::displacement, 0);
    const ObjectGeometry small =
        plan_object_geometry("plane", plane, m, c, 64, 64, MesoMode::displacement, 0);
    EXPECT_EQ(big.meso, MesoMode::displacement);
    EXPECT_EQ(big.reason, "one vertex per pixel");
    EXPECT_NEAR(big.level, expected_screen_level(plane, c, 128), 1);
    EXPECT_NEAR(small.level, expected_screen_level(plane, c, 64), 1);
    EXPECT_NEAR(double(big.level) / small.level, 2.0, 0.05);  // half the pixels, half the level
    EXPECT_EQ(big.triangles, plane.triangle_count() * size_t(big.level) * size_t(big.level));
    // The relief on screen: depth x texture width (2 units) x the map's range, over the nearest pixel.
    const double pixel = std::sqrt(16.0 + 2.0) * 2.0 * std::tan(20.0 * kPi / 180.0) / 128;
    EXPECT_NEAR(big.relief_px, 0.05 * 2.0 * 1.0 / pixel, 0.05 * big.relief_px);
}

TEST(ObjectGeometry, NoFinerThanTheHeightMapsTexels) {
    const TriMesh plane = make_plane(2.f, 1);
    const ObjectGeometry g = plan_object_geometry("plane", plane, relief_material(16, 0.05f),
                                                  camera_above(4.f), 128, 128, MesoMode::displacement, 0);
    // The longest UV edge is the diagonal: sqrt(2) x 16 texels.
    EXPECT_EQ(g.texel_level, int(std::ceil(std::sqrt(2.0) * 16)));
    EXPECT_EQ(g.level, g.texel_level);
    EXPECT_EQ(g.reason, "one vertex per texel");
}

TEST(ObjectGeometry, ReliefBelowAPixelIsNormalMappedAndAForcedLevelIsKept) {
    const TriMesh plane = make_plane(2.f, 1);
    const Material m = relief_material(256, 0.05f);
    const ObjectGeometry far =
        plan_object_geometry("plane", plane, m, camera_above(400.f), 128, 128, MesoMode::displacement, 0);
    EXPECT_EQ(far.meso, MesoMode::normal);
    EXPECT_LT(far.relief_px, kMinDisplacedReliefPx);
    EXPECT_EQ(far.triangles, plane.triangle_count());
    const ObjectGeometry forced =
        plan_object_geometry("plane", plane, m, camera_above(400.f), 128, 128, MesoMode::displacement, 5);
    EXPECT_EQ(forced.meso, MesoMode::displacement);
    EXPECT_EQ(forced.level, 5);
    // Without a height map, or with normal mapping requested, the mesh is used as modelled.
    Material plain = m;
    plain.height = Map(std::vector<float>{0.5f});
    EXPECT_EQ(
        plan_object_geometry("p", plane, plain, camera_above(4.f), 128, 128, MesoMode::displacement, 0).meso,
        MesoMode::flat);
    const ObjectGeometry normal =
        plan_object_geometry("p", plane, m, camera_above(4.f), 128, 128, MesoMode::normal, 0);
    EXPECT_EQ(normal.meso, MesoMode::normal);
    EXPECT_EQ(normal.level, 1);
}

// Two copies of one object, near and far, get their own geometry in one render; the report says so, in
// the result and in the EXR header.
TEST(ObjectGeometry, EachObjectOfARenderGetsItsOwnLevelAndIsReported) {
    Scene s;
    s.materials.push_back(slot_for(relief_material(512, 0.05f)));
    TriMesh near = make_plane(2.f, 1), far = make_plane(2.f, 1);
    transform_mesh(far, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.f, -60.f, 0.f, 1));
    s.objects.push_back(SceneObject{"near", std::make_shared<const TriMesh>(near), 0});
    s.objects.push_back(SceneObject{"far", std::make_shared<const TriMesh>(far), 0});
    s.camera = camera_above(4.f);
    s.environment = Environment::constant(glm::vec3(1.f));
    RenderOptions o = displaced_options(32, 1);
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    ASSERT_EQ(r.objects.size(), 2u);
    EXPECT_EQ(r.objects[0].name, "near");
    EXPECT_EQ(r.objects[0].meso, MesoMode::displacement);
    EXPECT_NEAR(r.objects[0].level, expected_screen_level(near, s.camera, 32), 1);
    EXPECT_EQ(r.objects[0].triangles, 2u * size_t(r.objects[0].level) * size_t(r.objects[0].level));
    EXPECT_EQ(r.objects[1].meso, MesoMode::normal);  // 64 units away: relief 0.07 px
    EXPECT_EQ(r.objects[1].triangles, 2u);

    test::TempDir dir("tessellation");
    const auto file = dir.path() / "r.exr";
    ASSERT_TRUE(write_exr(r, file, err)) << err;
    OIIO::ImageBuf back(file.string());
    ASSERT_TRUE(back.init_spec(file.string(), 0, 0));
    const std::string header = back.spec().get_string_attribute("matgraph:objects");
    EXPECT_NE(header.find("near: displaced, level " + std::to_string(r.objects[0].level)), std::string::npos)
        << header;
    EXPECT_NE(header.find("far: normal-mapped"), std::string::npos) << header;
}

// Where the relief is below a pixel, normal mapping stands in for displacement: the normal-mapped render
// is much closer to the displaced one (64^2 times the triangles) than the flat render is (0.24x its
// error), and its mean agrees within 1% (0.3%).
TEST(ObjectGeometry, NormalMappingStandsInForSubPixelRelief) {
    Scene s;
    s.materials.push_back(slot_for(relief_material(128, 0.03f)));
    s.objects.push_back(SceneObject{"plane", std::make_shared<const TriMesh>(make_plane(2.f, 1)), 0});
    s.camera = camera_above(4.f);
    s.camera.position = glm::vec3(0.f, 3.5f, 2.f);
    s.lights.push_back(Light::make_directional(glm::vec3(0.6f, 0.5f, 0.3f), glm::vec3(2.f), 0.f));
    RenderOptions o = displaced_options(32, 16);
    o.max_depth = 1;
    RenderResult automatic, displaced, flat;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, automatic, err)) << err;
    ASSERT_EQ(automatic.objects[0].meso, MesoMode::normal) << describe(automatic.objects[0]);
    EXPECT_GT(automatic.objects[0].relief_px, 0.5f);  // close to a pixel: the bumps shade visibly
    o.displacement_level = 64;
    ASSERT_TRUE(trace::render(s, o, displaced, err)) << err;
    ASSERT_EQ(displaced.objects[0].triangles, 2u * 64u * 64u);
    o.meso = MesoMode::flat;
    ASSERT_TRUE(trace::render(s, o, flat, err)) << err;
    auto rmse = [&](const RenderResult& a) {
        double e = 0;
        for (size_t i = 0; i < a.beauty.size(); ++i)
            e += std::pow(double(a.beauty[i]) - displaced.beauty[i], 2.0);
        return std::sqrt(e / double(a.beauty.size()));
    };
    double a = 0, b = 0;
    for (size_t i = 0; i < automatic.beauty.size(); ++i) a += automatic.beauty[i], b += displaced.beauty[i];
    EXPECT_GT(a, 0.0);
    EXPECT_NEAR(a / b, 1.0, 0.01);
    EXPECT_LT(rmse(automatic), 0.5 * rmse(flat)) << rmse(automatic) << " vs flat " << rmse(flat);
}

// The plan depends on the full image only, so a tile of a displaced render is the whole render's pixels.
TEST(ObjectGeometry, ATileOfADisplacedRenderIsTheWholeRendersPixels) {
    Scene s;
    s.materials.push_back(slot_for(relief_material(256, 0.05f)));
    s.objects.push_back(SceneObject{"plane", std::make_shared<const TriMesh>(make_plane(2.f, 1)), 0});
    s.camera = camera_above(4.f);
    s.environment = Environment::constant(glm::vec3(1.f));
    RenderOptions o = displaced_options(24, 2);
    RenderResult whole, tile;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, whole, err)) << err;
    o.tile_x0 = 4, o.tile_y0 = 8, o.tile_x1 = 16, o.tile_y1 = 20;
    ASSERT_TRUE(trace::render(s, o, tile, err)) << err;
    EXPECT_EQ(tile.objects[0].level, whole.objects[0].level);
    for (int y = 8; y < 20; ++y)
        for (int x = 4; x < 16; ++x)
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(tile.beauty[3 * ((y - 8) * 12 + (x - 4)) + c], whole.beauty[3 * (y * 24 + x) + c])
                    << x << "," << y;
}
