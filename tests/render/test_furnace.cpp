// White furnace tests of the path tracer: a closed, energy-conserving setup whose answer is known exactly.
#include <gtest/gtest.h>

#include <cmath>

#include "render/trace/integrator.h"
#include "render/trace/scene.h"

using namespace matgraph::render::trace;

namespace {

Scene furnace_scene(glm::vec3 albedo, glm::vec3 env) {
    Scene s;
    s.materials.push_back(MaterialSlot{"white", albedo, nullptr, {}});
    s.objects.push_back(SceneObject{"sphere", std::make_shared<const TriMesh>(make_sphere(1.f, 48, 24)), 0});
    s.environment = Environment::constant(env);
    s.camera.position = glm::vec3(0, 0, 4);
    s.camera.look_at = glm::vec3(0, 0, 0);
    s.camera.fov_y_deg = 35.f;
    return s;
}

RenderOptions small(int spp, Strategy st) {
    RenderOptions o;
    o.width = o.height = 32;
    o.spp = spp;
    o.max_depth = 16;
    o.strategy = st;
    o.threads = 2;
    return o;
}

double mean_channel(const RenderResult& r, int c) {
    double s = 0;
    for (int k = 0; k < r.width * r.height; ++k) s += r.beauty[3 * k + c];
    return s / (r.width * r.height);
}

}  // namespace

// Diffuse albedo 1 under a uniform environment of radiance 1 is indistinguishable from the environment:
// every pixel is 1. With MIS the estimate is noisy but unbiased: the image mean is 1 within 0.5%.
TEST(TraceFurnace, WhiteSphereRendersOneWithMis) {
    Scene s = furnace_scene(glm::vec3(1.f), glm::vec3(1.f));
    RenderResult r;
    std::string err;
    ASSERT_TRUE(render(s, small(64, Strategy::mis), r, err)) << err;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean_channel(r, c), 1.0, 0.005) << "channel " << c;
    // The sphere's pixels alone, too (the background is exactly 1 by construction).
    double sum = 0;
    int n = 0;
    for (int k = 0; k < 32 * 32; ++k)
        if (r.depth[k] > 0.f) {
            sum += r.beauty[3 * k + 1];
            ++n;
        }
    ASSERT_GT(n, 200);
    EXPECT_NEAR(sum / n, 1.0, 0.005);
}

// With cosine sampling of a Lambertian BRDF, f cos / pdf = albedo exactly, so each pixel is 1 at 1 spp:
// a test of the sampler's weights, not of averaging.
TEST(TraceFurnace, WhiteSphereBsdfSamplingIsExactPerPixel) {
    Scene s = furnace_scene(glm::vec3(1.f), glm::vec3(1.f));
    RenderResult r;
    std::string err;
    RenderOptions o = small(4, Strategy::bsdf);
    o.rr_depth = 100;  // no roulette noise
    ASSERT_TRUE(render(s, o, r, err)) << err;
    // Away from the silhouette every pixel is exactly 1, but for the rare grazing sample that the smooth
    // normal allows and the facet below it does not (the path is then dropped, not bent).
    int n = 0, exact = 0;
    for (int k = 0; k < 32 * 32; ++k) {
        if (r.depth[k] > 0.f && r.normal[3 * k + 2] < 0.5f) continue;
        ++n;
        bool ok = true;
        for (int c = 0; c < 3; ++c) ok = ok && std::abs(r.beauty[3 * k + c] - 1.0f) < 1e-4f;
        exact += ok;
    }
    EXPECT_GT(n, 600);
    EXPECT_GE(exact, n - n / 100);
}

// A grey sphere: the light that leaves it is albedo times the environment, for each channel separately.
TEST(TraceFurnace, ColouredSphereReflectsItsAlbedo) {
    Scene s = furnace_scene(glm::vec3(0.25f, 0.5f, 0.75f), glm::vec3(2.f));
    RenderResult r;
    std::string err;
    ASSERT_TRUE(render(s, small(32, Strategy::light), r, err)) << err;
    const float expect[3] = {0.5f, 1.0f, 1.5f};
    for (int c = 0; c < 3; ++c) {
        double sum = 0;
        int n = 0;
        for (int k = 0; k < 32 * 32; ++k)
            if (r.depth[k] > 0.f && r.normal[3 * k + 2] > 0.5f) {  // pixels wholly on the sphere
                sum += r.beauty[3 * k + c];
                ++n;
            }
        EXPECT_NEAR(sum / n, expect[c], 0.01 * expect[c]) << "channel " << c;
    }
}
