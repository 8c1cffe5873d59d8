// Eq. 3 evaluation (SPEC section 4): finiteness, positivity, reciprocity, rotation and tilt behaviour.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/math.h"
#include "render/brdf.h"
#include "render/shading.h"
#include "render/tilt.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;
using matgraph::test::gaussian_lobe;
using matgraph::test::spherical;

namespace {

std::shared_ptr<const ShadingMaterial> build_or_die(const Material& m) {
    std::string err;
    auto s = ShadingMaterial::build(m, err);
    EXPECT_TRUE(s) << err;
    return s;
}

Material lobe_material(float sigma = 0.15f) {
    Material m;
    m.diffuse = Map(std::vector<float>{0.3f, 0.2f, 0.1f});
    m.specular_maps.push_back(Map(gaussian_lobe(64, 0, 0, sigma, sigma)));
    return m;
}


}  // namespace

TEST(Brdf, NeverNaNInfOrNegative) {
    std::mt19937 rng(7);
    std::vector<Material> mats;
    {
        Material m = lobe_material();
        mats.push_back(m);
        m.fresnel = Map(std::vector<float>{1.0f});
        m.specular_mask = Map(std::vector<float>{1.0f});
        m.specular_scale = 50.f;
        mats.push_back(m);
        m.specular_mask = Map(std::vector<float>{0.0f});
        mats.push_back(m);
    }
    {
        Material m;  // black everything
        m.diffuse = Map(std::vector<float>{0, 0, 0});
        m.specular_maps.push_back(Map(std::vector<float>{0, 0, 0}));
        mats.push_back(m);
        m.specular_maps[0] = Map(gaussian_lobe(16, 0, 0, 1e-4f, 1e-4f));  // zero-size lobe
        m.tilt.points = {{0, 0}, {0.3f, 0.8f}, {1, 1}};
        m.rotation = Map(std::vector<float>{2.0f});
        mats.push_back(m);
    }
    std::vector<glm::vec3> special = {glm::vec3(0), glm::vec3(0, 0, 1), glm::vec3(1, 0, 0), glm::vec3(0, 0, -1),
                                      glm::normalize(glm::vec3(1, 0, 1e-7f)), glm::vec3(0, 1, 0)};
    size_t count = 0;
    for (const auto& m : mats) {
        auto s = build_or_die(m);
        ASSERT_TRUE(s);
        const Eq3Brdf f = s->brdf_at({0.3f, 0.7f});
        auto check = [&](const glm::vec3& wo, const glm::vec3& wi) {
            const glm::vec3 a = f.eval(wo, wi), b = f.eval_cos(wo, wi), c = f.specular_cos(wo, wi);
            for (int k = 0; k < 3; ++k) {
                ASSERT_TRUE(std::isfinite(a[k]) && std::isfinite(b[k]) && std::isfinite(c[k]));
                ASSERT_GE(a[k], 0.f);
                ASSERT_GE(b[k], 0.f);
                ASSERT_GE(c[k], 0.f);
            }
            const float p = f.pdf(wo, wi);
            ASSERT_TRUE(std::isfinite(p) && p >= 0.f);
            ++count;
        };
        for (const auto& a : special)
            for (const auto& b : special) check(a, b);
        for (int i = 0; i < 200000; ++i) {
            glm::vec3 wo = test::random_sphere(rng), wi = test::random_sphere(rng);
            if (i % 4 == 1) wi.z = std::fabs(wi.z) * 1e-4f, wi = glm::normalize(wi);  // grazing
            if (i % 4 == 2) wo.z = std::fabs(wo.z) * 1e-6f, wo = glm::normalize(wo);
            check(wo, wi);
        }
    }
    EXPECT_GE(count, size_t(1000000));
}

TEST(Brdf, EvalCosIsEvalTimesCosine) {
    auto s = build_or_die(lobe_material());
    const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
    std::mt19937 rng(3);
    for (int i = 0; i < 1000; ++i) {
        glm::vec3 wo = test::random_sphere(rng), wi = test::random_sphere(rng);
        wo.z = std::fabs(wo.z) + 0.05f, wi.z = std::fabs(wi.z) + 0.05f;
        wo = glm::normalize(wo), wi = glm::normalize(wi);
        const glm::vec3 a = f.eval(wo, wi) * wi.z, b = f.eval_cos(wo, wi);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], 1e-5f * (1 + b[k]));
    }
    // Below either horizon the specular term vanishes; the diffuse term needs only the light above.
    EXPECT_EQ(f.specular_cos(glm::vec3(0, 0, 1), glm::normalize(glm::vec3(1, 0, -0.1f))), glm::vec3(0.f));
    EXPECT_EQ(f.specular_cos(glm::normalize(glm::vec3(1, 0, -0.1f)), glm::vec3(0, 0, 1)), glm::vec3(0.f));
    EXPECT_EQ(f.eval_cos(glm::vec3(0, 0, 1), glm::normalize(glm::vec3(1, 0, -0.1f))), glm::vec3(0.f));
}

TEST(Brdf, MatchesEquation3AtNormalIncidence) {
    // L = V = N: H = N, a = b = 1, F = r0, f = C_d/pi + scale * mask * S(centre) * r0 / 1.
    Material m = lobe_material();
    m.fresnel = Map(std::vector<float>{0.25f});
    m.specular_mask = Map(std::vector<float>{0.5f});
    m.specular_scale = 2.0f;
    auto s = build_or_die(m);
    const Eq3Brdf f = s->brdf_at({0.1f, 0.1f});
    const glm::vec3 n(0, 0, 1);
    const glm::vec3 S = s->specular_tables()[0]->lookup(n);
    EXPECT_NEAR(S.x, 1.0f, 0.02f);  // the lobe peaks at the centre (between texel centres)
    const glm::vec3 got = f.eval(n, n);
    const glm::vec3 want = glm::vec3(0.3f, 0.2f, 0.1f) / kPi + 2.0f * 0.5f * S * 0.25f;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-5f);
    // Schlick at 60 degrees: the grazing part enters through (1 - L.H)^5.
    const glm::vec3 l = spherical(kPi / 3, 0.0f), v = spherical(kPi / 3, kPi);  // H = N, L.H = 0.5
    const float a = l.z, b = v.z;
    const float F = 0.25f + 0.75f * std::pow(0.5f, 5.0f);
    const glm::vec3 want2 = 2.0f * 0.5f * S * F * a / (a + b - a * b);
    const glm::vec3 got2 = f.specular_cos(v, l);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got2[k], want2[k], 1e-5f);
}

TEST(Brdf, ReciprocalWithIdentityTiltNotWithTilt) {
    Material m = lobe_material(0.3f);
    m.rotation = Map(std::vector<float>{0.7f});
    m.specular_maps[0] = Map(test::painted_map(64));
    auto s = build_or_die(m);
    const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
    std::mt19937 rng(11);
    float worst = 0.f;
    for (int i = 0; i < 5000; ++i) {
        glm::vec3 wo = test::random_sphere(rng), wi = test::random_sphere(rng);
        wo.z = std::fabs(wo.z), wi.z = std::fabs(wi.z);
        const glm::vec3 a = f.eval(wo, wi), b = f.eval(wi, wo);
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(a[k] - b[k]) / (1e-3f + a[k]));
    }
    EXPECT_LT(worst, 1e-4f);

    m.tilt.points = {{0, 0}, {0.5f, 0.75f}, {1, 1}};
    auto st = build_or_die(m);
    const Eq3Brdf g = st->brdf_at({0.5f, 0.5f});
    ASSERT_NE(g.tilt, nullptr);
    float diff = 0.f;
    for (int i = 0; i < 2000; ++i) {
        glm::vec3 wo = test::random_sphere(rng), wi = test::random_sphere(rng);
        wo.z = std::fabs(wo.z), wi.z = std::fabs(wi.z);
        const glm::vec3 a = g.eval(wo, wi), b = g.eval(wi, wo);
        diff = std::max(diff, std::fabs(a.x - b.x) / (1e-3f + a.x));
    }
    EXPECT_GT(diff, 1e-3f);  // L.H_T != V.H_T once tilted
}

namespace {
// Azimuth of the highlight (circular mean of specular_cos over phi, above half its peak) for V = N and
// half vectors at inclination theta_h. The mean, not the argmax: a bilinear map peaks at texel centres.
float peak_phi(const Eq3Brdf& f, float theta_h) {
    const glm::vec3 wo(0, 0, 1);
    std::vector<float> v(3600);
    float best = 0.f;
    for (int i = 0; i < 3600; ++i) {
        const glm::vec3 h = spherical(theta_h, 2 * kPi * i / 3600.f);
        v[i] = f.specular_cos(wo, 2 * glm::dot(wo, h) * h - wo).y;
        best = std::max(best, v[i]);
    }
    double cx = 0, cy = 0;
    for (int i = 0; i < 3600; ++i)
        if (v[i] > 0.5f * best) cx += v[i] * std::cos(2 * kPi * i / 3600.0), cy += v[i] * std::sin(2 * kPi * i / 3600.0);
    return float(std::atan2(cy, cx));
}
float angle_diff(float a, float b) {
    float d = std::fmod(a - b, 2 * kPi);
    if (d > kPi) d -= 2 * kPi;
    if (d < -kPi) d += 2 * kPi;
    return d;
}
}  // namespace

TEST(Brdf, RotationTurnsTheHighlight) {
    // An off-centre lobe at azimuth 0 (disc point (0.4, 0)).
    Material m;
    m.specular_maps.push_back(Map(gaussian_lobe(128, 0.4f, 0.0f, 0.06f, 0.06f)));
    const float theta_h = 2 * std::atan(0.4f);  // parabolic radius r = tan(theta/2)
    for (float dphi : {0.0f, 0.5f, 1.3f, 3.0f, -2.0f}) {
        m.rotation = Map(std::vector<float>{dphi});
        auto s = build_or_die(m);
        const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
        // H_RT = phi_H + dphi hits the painted azimuth 0 when phi_H = -dphi.
        EXPECT_NEAR(angle_diff(peak_phi(f, theta_h), -dphi), 0.f, 0.01f) << "dphi " << dphi;
    }
}

namespace {
// Solid angle of the half vectors where specular_cos (with V = N) exceeds half its peak.
double highlight_area(const Eq3Brdf& f) {
    const glm::vec3 wo(0, 0, 1);
    const int nt = 400, np = 64;
    double peak = 0, area = 0;
    std::vector<float> vals(nt * np);
    for (int i = 0; i < nt; ++i)
        for (int j = 0; j < np; ++j) {
            const float th = (i + 0.5f) / nt * (kPi / 4), ph = (j + 0.5f) / np * 2 * kPi;
            const glm::vec3 h = spherical(th, ph), wi = 2 * glm::dot(wo, h) * h - wo;
            vals[i * np + j] = f.specular_cos(wo, wi).x;
            peak = std::max(peak, double(vals[i * np + j]));
        }
    for (int i = 0; i < nt; ++i)
        for (int j = 0; j < np; ++j)
            if (vals[i * np + j] > 0.5 * peak)
                area += std::sin((i + 0.5) / nt * (kPi / 4)) * (kPi / 4 / nt) * (2 * kPi / np);
    return area;
}
}  // namespace

TEST(Brdf, TiltAboveIdentityShrinksBelowGrows) {
    Material m = lobe_material(0.1f);
    auto s0 = build_or_die(m);
    const double a0 = highlight_area(s0->brdf_at({0.5f, 0.5f}));
    m.tilt.points = {{0, 0}, {1, 1}};
    auto s1 = build_or_die(m);
    EXPECT_EQ(s1->brdf_at({0.5f, 0.5f}).tilt, nullptr);
    EXPECT_NEAR(highlight_area(s1->brdf_at({0.5f, 0.5f})), a0, 1e-9);
    m.tilt.points = {{0, 0}, {0.3f, 0.5f}, {1, 1}};
    const double above = highlight_area(build_or_die(m)->brdf_at({0.5f, 0.5f}));
    m.tilt.points = {{0, 0}, {0.5f, 0.3f}, {1, 1}};
    const double below = highlight_area(build_or_die(m)->brdf_at({0.5f, 0.5f}));
    EXPECT_LT(above, 0.7 * a0);
    EXPECT_GT(below, 1.3 * a0);
}

TEST(Brdf, IndexKeepsLargestWeights) {
    Material m;
    const int K = 6;
    for (int k = 0; k < K; ++k) m.specular_maps.push_back(Map(std::vector<float>{float(k + 1), 0.f, 0.f}));
    m.index = Map(std::vector<float>{0.05f, 0.3f, 0.0f, 0.2f, 0.25f, 0.2f});
    auto s = build_or_die(m);
    const Eq3Brdf f = s->brdf_at({0.2f, 0.9f});
    ASSERT_EQ(f.lobe_count, kMaxLobesPerPoint);
    EXPECT_FLOAT_EQ(f.weights[0], 0.3f);
    EXPECT_EQ(f.maps[0], s->specular_tables()[1].get());
    EXPECT_FLOAT_EQ(f.weights[1], 0.25f);
    EXPECT_EQ(f.maps[1], s->specular_tables()[4].get());
    EXPECT_FLOAT_EQ(f.weights[2], 0.2f);
    EXPECT_FLOAT_EQ(f.weights[3], 0.2f);
    for (int k = 0; k < kMaxLobesPerPoint; ++k) EXPECT_NE(f.maps[k], s->specular_tables()[0].get());
    // One map, no index: weight 1.
    auto s1 = build_or_die(lobe_material());
    const Eq3Brdf g = s1->brdf_at({0.f, 0.f});
    EXPECT_EQ(g.lobe_count, 1);
    EXPECT_EQ(g.weights[0], 1.0f);
}

TEST(Brdf, DirectionalAlbedoDiagnostic) {
    Material lam;
    lam.diffuse = Map(std::vector<float>{0.5f, 0.25f, 0.125f});
    lam.specular_maps.push_back(Map(std::vector<float>{0, 0, 0}));
    auto s = build_or_die(lam);
    const glm::vec3 wo = spherical(0.6f, 1.0f);
    const glm::vec3 a = directional_albedo(s->brdf_at({0.5f, 0.5f}), wo);
    EXPECT_NEAR(a.x, 0.5f, 1e-4f);
    EXPECT_NEAR(a.z, 0.125f, 1e-4f);

    // Against a fine numerical integral of eval_cos, for a glossy lobe.
    Material m = lobe_material(0.2f);
    auto sg = build_or_die(m);
    const Eq3Brdf f = sg->brdf_at({0.5f, 0.5f});
    double ref = 0;
    for (int i = 0; i < 400; ++i)
        for (int j = 0; j < 800; ++j) {
            const float c = 1 - (i + 0.5f) / 400, p = (j + 0.5f) / 800 * 2 * kPi;
            ref += f.eval_cos(wo, spherical(std::acos(c), p)).x * (1.0 / 400) * (2 * kPi / 800);
        }
    EXPECT_NEAR(directional_albedo(f, wo, 64).x, ref, 0.02 * ref);

    // The map marks where the albedo exceeds 1.
    m.specular_scale = 30.f;
    auto hot = build_or_die(m);
    const Texture am = albedo_map(*hot, glm::vec3(0, 0, 1), 4, 4);
    ASSERT_EQ(am.pixels.size(), 16u);
    for (float v : am.pixels) EXPECT_GT(v, 1.0f);
    m.specular_scale = 0.2f;
    const Texture cool = albedo_map(*build_or_die(m), glm::vec3(0, 0, 1), 4, 4);
    for (float v : cool.pixels) EXPECT_LT(v, 1.0f);
}
