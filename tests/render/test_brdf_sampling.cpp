// Importance sampling of Eq. 3: chi-square test of sample() against pdf() (in the style of pbrt-v4 and
// Mitsuba), the pdf's normalisation against the sampler's success rate, and the estimator of the
// directional albedo against a numerical integral of eval_cos.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/math.h"
#include "render/brdf.h"
#include "render/shading.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;
using matgraph::test::gamma_q;
using matgraph::test::gaussian_lobe;
using matgraph::test::spherical;

namespace {


struct Case {
    std::string name;
    Material material;
    glm::vec3 wo;
};

std::vector<Case> cases() {
    std::vector<Case> out;
    auto wo = [](float theta_deg, float phi) { return spherical(theta_deg * float(kPiD) / 180.f, phi); };
    {
        Material m;
        m.diffuse = Map(std::vector<float>{0.3f, 0.3f, 0.3f});
        m.specular_maps.push_back(Map(gaussian_lobe(64, 0, 0, 0.2f, 0.2f)));
        out.push_back({"diffuse_plus_glossy", m, wo(30, 0.3f)});
    }
    {
        Material m;
        m.diffuse = Map(std::vector<float>{0.05f, 0.1f, 0.1f});
        m.specular_maps.push_back(Map(test::painted_map(48)));
        m.rotation = Map(std::vector<float>{1.1f});
        m.fresnel = Map(std::vector<float>{0.3f});
        out.push_back({"painted_rotated", m, wo(50, 0.7f)});
    }
    {
        Material m;
        m.diffuse = Map(std::vector<float>{0.1f, 0.1f, 0.1f});
        m.specular_maps.push_back(Map(test::painted_map(64)));
        m.rotation = Map(std::vector<float>{-2.0f});
        m.tilt.points = {{0, 0}, {0.4f, 0.6f}, {1, 1}};
        out.push_back({"painted_tilted_above", m, wo(20, 2.0f)});
    }
    {
        Material m;  // specular only: the sampler has no diffuse lobe to fall back on
        m.diffuse = Map(std::vector<float>{0, 0, 0});
        m.specular_maps.push_back(Map(gaussian_lobe(64, 0.3f, -0.2f, 0.25f, 0.08f, glm::vec3(1, 0.5f, 0.2f))));
        m.fresnel = Map(std::vector<float>{1.0f});
        out.push_back({"anisotropic_specular_only", m, wo(40, -1.0f)});
    }
    {
        Material m;
        m.diffuse = Map(std::vector<float>{0.2f, 0.1f, 0.05f});
        m.specular_maps.push_back(Map(gaussian_lobe(32, 0, 0, 0.12f, 0.12f)));
        m.specular_maps.push_back(Map(gaussian_lobe(40, -0.4f, 0.3f, 0.15f, 0.15f, glm::vec3(0.2f, 0.4f, 1.f))));
        m.index = Map(std::vector<float>{0.35f, 0.65f});
        m.tilt.points = {{0, 0}, {0.5f, 0.3f}, {1, 1}};
        m.tilt.linear = true;
        m.specular_scale = 3.f;
        out.push_back({"two_lobes_tilted_below", m, wo(35, 4.0f)});
    }
    {
        Material m;
        m.diffuse = Map(std::vector<float>{0.5f, 0.5f, 0.5f});
        m.specular_maps.push_back(Map(std::vector<float>{0.8f, 0.8f, 0.8f}));  // constant map
        out.push_back({"constant_map_grazing", m, wo(80, 1.0f)});
    }
    return out;
}

constexpr int kThetaBins = 20, kPhiBins = 40;

int bin_of(const glm::vec3& wi) {
    const int t = std::clamp(int((1.0f - wi.z) * kThetaBins), 0, kThetaBins - 1);  // uniform in cos theta
    float phi = std::atan2(wi.y, wi.x);
    if (phi < 0) phi += float(2 * kPiD);
    const int p = std::clamp(int(phi / float(2 * kPiD) * kPhiBins), 0, kPhiBins - 1);
    return t * kPhiBins + p;
}

// Integral of f(wi) over each (cos theta, phi) bin by a midpoint rule with sub x sub points per bin.
template <class F>
std::vector<double> integrate_bins(F f, int sub) {
    std::vector<double> out(kThetaBins * kPhiBins, 0.0);
    const double dc = 1.0 / (kThetaBins * sub), dp = 2 * kPiD / (kPhiBins * sub);
    for (int i = 0; i < kThetaBins * sub; ++i) {
        const double c = 1.0 - (i + 0.5) * dc, s = std::sqrt(std::max(0.0, 1 - c * c));
        for (int j = 0; j < kPhiBins * sub; ++j) {
            const double p = (j + 0.5) * dp;
            const glm::vec3 wi(float(s * std::cos(p)), float(s * std::sin(p)), float(c));
            out[size_t((i / sub) * kPhiBins + j / sub)] += f(wi) * dc * dp;
        }
    }
    return out;
}

}  // namespace

TEST(BrdfSampling, ChiSquareSampledMatchesPdf) {
    const auto all = cases();
    const double alpha = 1 - std::pow(1 - 0.01, 1.0 / double(all.size()));  // Sidak over the cases
    for (const auto& c : all) {
        std::string err;
        auto s = ShadingMaterial::build(c.material, err);
        ASSERT_TRUE(s) << err;
        const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
        const int N = 150000;
        std::vector<double> observed(kThetaBins * kPhiBins, 0.0);
        std::mt19937 rng(1234);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        int pdf_mismatch = 0;
        for (int i = 0; i < N; ++i) {
            const float ul = U(rng), u0 = U(rng), u1 = U(rng);
            const auto smp = f.sample(c.wo, {u0, u1}, ul);
            if (!smp) continue;
            ASSERT_GT(smp->pdf, 0.f);
            ASSERT_GT(smp->wi.z, 0.f);
            // The pdf returned with a sample is the mixture pdf of that direction.
            if (std::fabs(smp->pdf - f.pdf(c.wo, smp->wi)) > 1e-3f * smp->pdf) ++pdf_mismatch;
            observed[size_t(bin_of(smp->wi))] += 1;
        }
        EXPECT_LT(pdf_mismatch, N / 1000) << c.name;
        std::vector<double> expected = integrate_bins([&](const glm::vec3& wi) { return f.pdf(c.wo, wi); }, 12);
        for (double& e : expected) e *= N;
        // Pool bins with small expectations (pbrt's rule) and compute the statistic.
        std::vector<int> order(expected.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
        std::sort(order.begin(), order.end(), [&](int a, int b) { return expected[a] < expected[b]; });
        double pooled_e = 0, pooled_o = 0, chi2 = 0;
        int dof = 0;
        for (int i : order) {
            if (expected[i] == 0) {
                EXPECT_EQ(observed[i], 0) << c.name << ": samples where the pdf is 0 (bin " << i << ")";
                continue;
            }
            if (expected[i] < 5) {
                pooled_e += expected[i], pooled_o += observed[i];
                continue;
            }
            const double d = observed[i] - expected[i];
            chi2 += d * d / expected[i];
            ++dof;
        }
        if (pooled_e > 0) {
            const double d = pooled_o - pooled_e;
            chi2 += d * d / pooled_e;
            ++dof;
        }
        dof -= 1;
        const double p = gamma_q(0.5 * dof, 0.5 * chi2);
        EXPECT_GT(p, alpha) << c.name << ": chi2 " << chi2 << " dof " << dof;
    }
}

TEST(BrdfSampling, PdfIntegralEqualsSuccessRate) {
    for (const auto& c : cases()) {
        std::string err;
        auto s = ShadingMaterial::build(c.material, err);
        ASSERT_TRUE(s) << err;
        const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
        double total = 0;
        for (double v : integrate_bins([&](const glm::vec3& wi) { return f.pdf(c.wo, wi); }, 8)) total += v;
        std::mt19937 rng(99);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        const int N = 100000;
        int ok = 0;
        for (int i = 0; i < N; ++i) ok += f.sample(c.wo, {U(rng), U(rng)}, U(rng)).has_value();
        EXPECT_LE(total, 1.0 + 5e-3) << c.name;
        EXPECT_NEAR(total, double(ok) / N, 6e-3) << c.name;
        EXPECT_GT(double(ok) / N, 0.5) << c.name;  // the sampler does not waste most of its samples
    }
}

// specular_probability() (the path tracer's light choice reads it) is the share of samples sample() takes
// from the specular branch: u_lobe below it picks that branch, whatever else sampling does.
TEST(BrdfSampling, SpecularProbabilityIsTheSpecularBranchsShare) {
    for (const auto& c : cases()) {
        std::string err;
        auto s = ShadingMaterial::build(c.material, err);
        ASSERT_TRUE(s) << err;
        const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
        const float p = f.specular_probability(c.wo);
        EXPECT_GE(p, 0.f) << c.name;
        EXPECT_LE(p, 1.f) << c.name;
        std::mt19937 rng(7);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        int specular = 0, taken = 0;
        for (int i = 0; i < 20000; ++i) {
            const float u_lobe = (i + 0.5f) / 20000.f;  // in order over [0, 1)
            const auto smp = f.sample(c.wo, {U(rng), U(rng)}, u_lobe);
            if (!smp) continue;
            ++taken;
            specular += smp->from_specular;
            if (smp->from_specular)
                EXPECT_LT(u_lobe, p + 1e-4f) << c.name;
            else
                EXPECT_GT(u_lobe, p - 1e-4f) << c.name;
        }
        ASSERT_GT(taken, 0) << c.name;
        if (p >= 1.f)
            EXPECT_EQ(specular, taken) << c.name;  // specular only
        else
            EXPECT_GT(specular, 0) << c.name;
    }
}

TEST(BrdfSampling, EstimatorMatchesNumericalAlbedo) {
    for (const auto& c : cases()) {
        std::string err;
        auto s = ShadingMaterial::build(c.material, err);
        ASSERT_TRUE(s) << err;
        const Eq3Brdf f = s->brdf_at({0.5f, 0.5f});
        // Numerical directional albedo: a fine (cos theta, phi) midpoint grid.
        glm::dvec3 ref(0.0);
        const int nc = 400, np = 800;
        for (int i = 0; i < nc; ++i) {
            const double cth = 1.0 - (i + 0.5) / nc, sth = std::sqrt(1 - cth * cth);
            for (int j = 0; j < np; ++j) {
                const double p = (j + 0.5) / np * 2 * kPiD;
                const glm::vec3 wi(float(sth * std::cos(p)), float(sth * std::sin(p)), float(cth));
                ref += glm::dvec3(f.eval_cos(c.wo, wi)) * (1.0 / nc) * (2 * kPiD / np);
            }
        }
        std::mt19937 rng(5);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        const int N = 100000;
        glm::dvec3 est(0.0);
        for (int i = 0; i < N; ++i) {
            const auto smp = f.sample(c.wo, {U(rng), U(rng)}, U(rng));
            if (smp) est += glm::dvec3(smp->f_cos) / double(smp->pdf);
        }
        est /= double(N);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(est[k], ref[k], 0.015 * ref[k] + 1e-4) << c.name << " channel " << k;
    }
}

TEST(BrdfSampling, TableSampleHalfAgreesWithPdfHalf) {
    SpecularMapTable t{Map(test::painted_map(32))};
    EXPECT_GT(t.luminance_integral(), 0.f);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> U(0.f, 1.f);
    int n_ok = 0;
    for (int i = 0; i < 20000; ++i) {
        float pdf = 0;
        const glm::vec3 h = t.sample_half({U(rng), U(rng)}, pdf);
        if (pdf == 0) continue;
        ++n_ok;
        EXPECT_NEAR(glm::length(h), 1.f, 1e-5f);
        EXPECT_GE(h.z, 0.f);
        EXPECT_NEAR(t.pdf_half(h), pdf, 1e-3f * pdf);
    }
    EXPECT_GT(n_ok, 19000);
    // A black map has nothing to sample.
    SpecularMapTable black{Map(std::vector<float>{0, 0, 0})};
    float pdf = 1;
    black.sample_half({0.5f, 0.5f}, pdf);
    EXPECT_EQ(pdf, 0.f);
    EXPECT_EQ(black.pdf_half(glm::vec3(0, 0, 1)), 0.f);
    // The integral of luminance over the hemisphere: a constant map of 1 integrates to 2 pi.
    SpecularMapTable white{Map(std::vector<float>{1, 1, 1})};
    EXPECT_NEAR(white.luminance_integral(), 2 * kPiD, 0.01);
}
