// Shading normals in the path tracer, tested statistically in the style of Mitsuba 3: a smooth-shaded
// low-poly sphere under a uniform sky against a reference the test renders itself, pixel by pixel and
// region by region, with z-tests at significance 0.01, Sidak-corrected over all the tests.
//
// The reference is the same polyhedron with flat (geometric) normals. A convex Lambertian object under a
// uniform sky of radiance S reflects exactly albedo * S at every point, so the flat render is the closed form
// albedo * S over the covered part of each pixel, with the same silhouette as the smooth one (a finely
// tessellated sphere would have a different outline, and its silhouette pixels would differ for reasons of
// geometry, not shading). Smooth normals must not change that: the shading-frame BRDF reflects albedo * S
// whatever its normal, as long as no direction is lost between the shading and the geometric hemisphere.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/math.h"
#include "render/trace/integrator.h"
#include "render/trace/scene.h"

using namespace matgraph;
using namespace matgraph::render::trace;

namespace {

constexpr int kSize = 40;
constexpr float kAlbedo = 0.6f, kSky = 1.0f, kDistance = 3.2f, kFov = 45.f;

// Every triangle with its own vertices and its face normal.
TriMesh flat_copy(const TriMesh& m) {
    TriMesh f;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const uint32_t i[3] = {m.indices[t], m.indices[t + 1], m.indices[t + 2]};
        const glm::vec3 n = glm::normalize(
            glm::cross(m.positions[i[1]] - m.positions[i[0]], m.positions[i[2]] - m.positions[i[0]]));
        for (uint32_t k : i) {
            f.indices.push_back(uint32_t(f.positions.size()));
            f.positions.push_back(m.positions[k]);
            f.normals.push_back(n);
            f.uvs.push_back(m.uvs[k]);
        }
    }
    compute_tangents(f);
    return f;
}

Scene sky_scene(const TriMesh& mesh) {
    Scene s;
    MaterialSlot slot;
    slot.diffuse = glm::vec3(kAlbedo);
    s.materials.push_back(slot);
    s.objects.push_back(SceneObject{"sphere", std::make_shared<const TriMesh>(mesh), 0});
    s.environment = Environment::constant(glm::vec3(kSky));
    s.camera.position = glm::vec3(0.3f, 0.8f, kDistance);
    s.camera.look_at = glm::vec3(0.f);
    s.camera.fov_y_deg = kFov;
    return s;
}

RenderResult render_sky(const TriMesh& mesh, Strategy strategy, int spp, uint32_t seed) {
    RenderOptions o;
    o.width = o.height = kSize;
    o.spp = spp;
    o.seed = seed;
    o.threads = 2;
    o.strategy = strategy;
    RenderResult r;
    std::string err;
    EXPECT_TRUE(render::trace::render(sky_scene(mesh), o, r, err)) << err;
    return r;
}

// Pixel index sets tested as regions besides every pixel: bands of the distance from the sphere's image
// centre (inside, towards the rim, the rim with the silhouette) and the partially covered pixels.
std::vector<std::pair<std::string, std::vector<int>>> regions(const RenderResult& ref) {
    const glm::vec3 cam(0.3f, 0.8f, kDistance);
    const float half = std::asin(1.f / glm::length(cam));  // the unit sphere's angular radius
    const float radius_px = std::tan(half) / std::tan(0.5f * kFov * kPi / 180.f) * 0.5f * kSize;
    std::vector<std::pair<std::string, std::vector<int>>> out = {
        {"centre", {}}, {"towards the rim", {}}, {"rim", {}}, {"partly covered", {}}, {"image", {}}};
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const int k = y * kSize + x;
            const float r = std::hypot(x + 0.5f - 0.5f * kSize, y + 0.5f - 0.5f * kSize) / radius_px;
            if (r < 0.6f)
                out[0].second.push_back(k);
            else if (r < 0.85f)
                out[1].second.push_back(k);
            else if (r < 1.1f)
                out[2].second.push_back(k);
            if (ref.variance[k] > 0.f && ref.beauty[3 * k] < kSky * 0.999f) out[3].second.push_back(k);
            out[4].second.push_back(k);
        }
    return out;
}

struct Verdict {
    bool pass = true;
    std::string why;  // the most significant failing test
};

// Welch-style z-tests of `test` against `ref` (luminance of the pixel means, variance of the means from
// the renders) for every pixel and every region, significance `alpha` shared by Sidak's correction.
// `scale` multiplies the test image in `biased` pixels (to check the tests' power).
Verdict compare(const RenderResult& test, const RenderResult& ref, double alpha = 0.01,
                const std::vector<int>& biased = {}, float scale = 1.f) {
    const auto regs = regions(ref);
    const size_t n = size_t(kSize) * kSize;
    std::vector<double> value(n);
    for (size_t k = 0; k < n; ++k) value[k] = test.beauty[3 * k];
    for (int k : biased) value[size_t(k)] *= scale;
    // Pixels where both renders have no variance (the sphere's inside, the sky) must agree to rounding.
    auto variance = [&](size_t k) {
        const double floor = 1e-5 * std::max(1e-3, double(ref.beauty[3 * k]));
        return double(test.variance[k]) * scale * scale + double(ref.variance[k]) + floor * floor;
    };
    const double tests = double(n + regs.size());
    const double alpha1 = 1.0 - std::pow(1.0 - alpha, 1.0 / tests);
    Verdict v;
    double worst = 1.0;
    auto check = [&](const std::string& what, double diff, double var) {
        const double z = diff / std::sqrt(var), p = std::erfc(std::abs(z) / std::sqrt(2.0));
        if (p < alpha1 && p < worst) {
            worst = p;
            v.pass = false;
            v.why = what + ": z = " + std::to_string(z) + ", p = " + std::to_string(p) + " < " +
                    std::to_string(alpha1);
        }
    };
    for (size_t k = 0; k < n; ++k)
        check("pixel " + std::to_string(k % kSize) + "," + std::to_string(k / kSize),
              value[k] - ref.beauty[3 * k], variance(k));
    for (const auto& [name, px] : regs) {
        double diff = 0, var = 0;
        for (int k : px) {
            diff += value[size_t(k)] - ref.beauty[3 * size_t(k)];
            var += variance(size_t(k));
        }
        const double m = double(std::max<size_t>(1, px.size()));
        check("region '" + name + "' (" + std::to_string(px.size()) + " px, mean bias " +
                  std::to_string(diff / m) + ")",
              diff / m, var / (m * m));
    }
    return v;
}

}  // namespace

// A 10 x 5 sphere: shading normals up to about 30 degrees from the faces, and silhouettes where the camera
// sees many smooth normals from behind.
TEST(TraceShadingNormals, SmoothLowPolySphereUnderSkyMatchesFlatClosedFormEverywhere) {
    const TriMesh smooth = make_sphere(1.f, 10, 5);
    const TriMesh flat = flat_copy(smooth);
    for (Strategy strategy : {Strategy::mis, Strategy::light}) {
        const RenderResult ref = render_sky(flat, strategy, 256, 101);
        const RenderResult img = render_sky(smooth, strategy, 64, 7);
        const Verdict v = compare(img, ref);
        EXPECT_TRUE(v.pass) << (strategy == Strategy::mis ? "mis: " : "light: ") << v.why;
        // The flat reference is the closed form: inside the sphere albedo * sky, exactly where only BSDF
        // sampling sees the sky (MIS leaves a constant sky over Lambert to it), within noise otherwise.
        const int centre = (kSize / 2) * kSize + kSize / 2;
        const bool exact = strategy == Strategy::mis;
        EXPECT_NEAR(ref.beauty[3 * centre], kAlbedo * kSky,
                    exact ? 1e-4f : 4.f * std::sqrt(ref.variance[centre]));
        EXPECT_NEAR(img.beauty[3 * centre], kAlbedo * kSky,
                    exact ? 1e-4f : 4.f * std::sqrt(img.variance[centre]));
    }
}

// The comparison has the power the brief asks for: a 1% bias in any one region fails it, and two
// renders of the same thing with different seeds pass.
TEST(TraceShadingNormals, StatisticalComparisonDetectsAOnePercentRegionBias) {
    const TriMesh flat = flat_copy(make_sphere(1.f, 10, 5));
    const RenderResult ref = render_sky(flat, Strategy::mis, 256, 101);
    const RenderResult img = render_sky(flat, Strategy::mis, 64, 7);
    EXPECT_TRUE(compare(img, ref).pass) << compare(img, ref).why;
    for (const auto& [name, px] : regions(ref)) {
        const Verdict v = compare(img, ref, 0.01, px, 0.99f);
        EXPECT_FALSE(v.pass) << "a 1% bias in region '" << name << "' (" << px.size()
                             << " px) went unnoticed";
    }
}
