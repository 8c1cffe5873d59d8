// The path tracer's BSDF with shading normals far from the geometric normal (render/trace/bsdf.h): samples
// stay above the geometric surface, follow pdf() (chi-square test over the geometric hemisphere), carry the
// pdf they were drawn with, and the folded BSDF reflects exactly what the shading-frame BRDF does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "core/math.h"
#include "render/shading.h"
#include "render/trace/bsdf.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;
using namespace matgraph::render::trace;
using matgraph::test::gamma_q;

namespace {

constexpr int kThetaBins = 16, kPhiBins = 32;

// Bins uniform in cos(theta) and phi about the geometric normal +z.
int bin_of(const glm::vec3& w) {
    const int t = std::clamp(int((1.f - w.z) * kThetaBins), 0, kThetaBins - 1);
    float phi = std::atan2(w.y, w.x);
    if (phi < 0) phi += kTwoPi;
    return t * kPhiBins + std::clamp(int(phi / kTwoPi * kPhiBins), 0, kPhiBins - 1);
}

// Midpoint rule over the geometric hemisphere, sub x sub points per bin; per bin.
template <class F>
std::vector<double> integrate_bins(F f, int sub) {
    std::vector<double> out(kThetaBins * kPhiBins, 0.0);
    const double dc = 1.0 / (kThetaBins * sub), dp = 2 * kPiD / (kPhiBins * sub);
    for (int i = 0; i < kThetaBins * sub; ++i) {
        const double c = 1.0 - (i + 0.5) * dc, s = std::sqrt(std::max(0.0, 1 - c * c));
        for (int j = 0; j < kPhiBins * sub; ++j) {
            const double p = (j + 0.5) * dp;
            const glm::vec3 w(float(s * std::cos(p)), float(s * std::sin(p)), float(c));
            out[size_t((i / sub) * kPhiBins + j / sub)] += f(w) * dc * dp;
        }
    }
    return out;
}

// p-value of observed counts against expected ones, bins under 5 expected pooled (pbrt's rule).
double chi_square_p(const std::vector<double>& observed, const std::vector<double>& expected,
                    std::string& note) {
    double chi2 = 0, pooled_e = 0, pooled_o = 0;
    int dof = 0;
    for (size_t i = 0; i < expected.size(); ++i) {
        if (expected[i] < 5) {
            pooled_e += expected[i];
            pooled_o += observed[i];
            continue;
        }
        const double d = observed[i] - expected[i];
        chi2 += d * d / expected[i];
        ++dof;
    }
    if (pooled_e > 0) {
        chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        ++dof;
    }
    note = "chi2 " + std::to_string(chi2) + " dof " + std::to_string(dof - 1);
    return gamma_q(0.5 * (dof - 1), 0.5 * chi2);
}

glm::vec3 dir(float theta_deg, float phi_deg) {
    const float t = theta_deg * kPi / 180.f, p = phi_deg * kPi / 180.f;
    return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

struct Case {
    std::string name;
    bool eq3;
    float ns_theta, ns_phi;  // the shading normal, degrees from the geometric normal +z
    float wo_theta, wo_phi;  // the viewer
};

std::vector<Case> cases() {
    return {
        {"lambert, ns 50 deg off, viewer on its side", false, 50, 0, 30, 0},
        {"lambert, ns 60 deg off, viewer behind ns (bent)", false, 60, 0, 70, 180},
        {"eq3, ns 45 deg off, viewer on its side", true, 45, 0, 35, 20},
        {"eq3, ns 55 deg off, viewer across", true, 55, 90, 60, 250},
        {"eq3, ns 60 deg off, viewer behind ns (bent)", true, 60, 0, 75, 180},
    };
}

Eq3Brdf eq3_brdf() {
    Material m;
    m.diffuse = Map(std::vector<float>{0.25f, 0.2f, 0.15f});
    m.specular_maps.push_back(
        Map(test::gaussian_lobe(48, 0.1f, -0.1f, 0.25f, 0.15f, glm::vec3(1.f, 0.8f, 0.6f))));
    m.fresnel = Map(std::vector<float>{0.5f});
    m.rotation = Map(std::vector<float>{0.6f});
    std::string err;
    static auto shading = ShadingMaterial::build(m, err);  // the BRDF points into it
    EXPECT_TRUE(shading) << err;
    return shading->brdf_at({0.5f, 0.5f});
}

Bsdf make_bsdf(const Case& c) {
    Bsdf b;
    b.eq3 = c.eq3;
    if (c.eq3)
        b.brdf = eq3_brdf();
    else
        b.diffuse = glm::vec3(0.7f, 0.5f, 0.3f);
    const glm::vec3 ns = dir(c.ns_theta, c.ns_phi);
    b.set_frame(ns, glm::vec3(1, 0, 0) - ns * ns.x, glm::vec3(0, 1, 0), glm::vec3(0, 0, 1),
                dir(c.wo_theta, c.wo_phi));
    return b;
}

// What n samples of b from wo (uniform numbers from a seeded generator) came to.
struct SampleRun {
    std::vector<double> observed = std::vector<double>(kThetaBins * kPhiBins, 0.0);  // per bin_of() bin
    int refused = 0;       // sample() returned false
    int below = 0;         // below the geometric surface
    int pdf_mismatch = 0;  // the sample's pdf is not pdf() of its direction
    int folded = 0;        // where mirrored samples land (the mirror image is above the shading horizon)
    glm::dvec3 weight_sum{0.0};  // of f_cos / pdf
};

SampleRun draw_samples(const Bsdf& b, const glm::vec3& wo, int n, uint32_t seed) {
    SampleRun r;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0.f, 1.f);
    for (int i = 0; i < n; ++i) {
        const float u0 = U(rng), u1 = U(rng), ul = U(rng);
        BsdfSample s;
        if (!b.sample(wo, {u0, u1}, ul, s)) {
            ++r.refused;
            continue;
        }
        if (s.wi.z <= 0.f) ++r.below;
        if (glm::dot(b.mirror(s.wi), b.n) > 0.f) ++r.folded;
        if (std::abs(s.pdf - b.pdf(wo, s.wi)) > 1e-3f * s.pdf) ++r.pdf_mismatch;
        r.observed[size_t(bin_of(s.wi))] += 1;
        r.weight_sum += glm::dvec3(s.f_cos / s.pdf);
    }
    return r;
}

// The counts n samples following pdf() put in each bin (quadrature).
std::vector<double> expected_counts(const Bsdf& b, const glm::vec3& wo, int n) {
    std::vector<double> e = integrate_bins([&](const glm::vec3& w) { return b.pdf(wo, w); }, 10);
    for (double& v : e) v *= n;
    return e;
}

}  // namespace

TEST(TraceBsdf, FramesBendOnlyWhereTheViewerIsBelowTheShadingHorizon) {
    for (const Case& c : cases()) {
        const Bsdf b = make_bsdf(c);
        const glm::vec3 wo = dir(c.wo_theta, c.wo_phi), ns = dir(c.ns_theta, c.ns_phi);
        EXPECT_EQ(b.bent, glm::dot(wo, ns) < Bsdf::kMinViewCos) << c.name;
        EXPECT_GE(glm::dot(wo, b.n), Bsdf::kMinViewCos - 1e-5f) << c.name;
        EXPECT_GT(glm::dot(b.n, b.ng), 0.f) << c.name;
        EXPECT_NEAR(glm::dot(b.t, b.n), 0.f, 1e-5f);
        EXPECT_NEAR(glm::dot(b.b, b.n), 0.f, 1e-5f);
        EXPECT_NEAR(glm::length(b.n), 1.f, 1e-5f);
        if (!b.bent) {
            EXPECT_LT(glm::length(b.n - ns), 1e-6f) << c.name;
        }
    }
}

TEST(TraceBsdf, ChiSquareOfFoldedSamplingWithFarShadingNormals) {
    const auto all = cases();
    const double alpha = 1 - std::pow(1 - 0.01, 1.0 / double(all.size()));  // Sidak over the cases
    for (const Case& c : all) {
        const Bsdf b = make_bsdf(c);
        const glm::vec3 wo = dir(c.wo_theta, c.wo_phi);
        const int N = 120000;
        const SampleRun r = draw_samples(b, wo, N, 99);
        EXPECT_EQ(r.below, 0) << c.name << ": samples below the geometric surface";
        EXPECT_GT(r.folded, N / 200) << c.name << ": the samples below ng come back folded";
        EXPECT_LT(r.pdf_mismatch, N / 1000) << c.name;
        std::string note;
        EXPECT_GT(chi_square_p(r.observed, expected_counts(b, wo, N), note), alpha) << c.name << ": " << note;

        // Nothing is lost by folding: the folded BSDF over the geometric hemisphere reflects what the
        // shading-frame BRDF reflects over its own (quadrature), and the sampler's estimate agrees.
        auto total = [&](const glm::vec3& n_axis, auto&& f) {
            glm::dvec3 acc(0.0);
            glm::vec3 t, bb;
            const glm::vec3 z = glm::normalize(n_axis);
            t = glm::normalize(glm::abs(z.x) < 0.9f ? glm::cross(z, glm::vec3(1, 0, 0))
                                                    : glm::cross(z, glm::vec3(0, 1, 0)));
            bb = glm::cross(z, t);
            const int M = 256;
            for (int i = 0; i < M; ++i)
                for (int j = 0; j < 2 * M; ++j) {
                    const double cth = 1.0 - (i + 0.5) / M, sth = std::sqrt(1 - cth * cth),
                                 ph = (j + 0.5) * kPiD / M;
                    const glm::vec3 w =
                        t * float(sth * std::cos(ph)) + bb * float(sth * std::sin(ph)) + z * float(cth);
                    acc += glm::dvec3(f(w)) * (1.0 / M) * (kPiD / M);
                }
            return acc;
        };
        const glm::dvec3 folded_total = total(b.ng, [&](const glm::vec3& w) { return b.eval_cos(wo, w); });
        const glm::vec3 lo = b.to_local(wo);
        const glm::dvec3 shading_total = total(b.n, [&](const glm::vec3& w) {
            const glm::vec3 l = b.to_local(w);
            return b.eq3 ? b.brdf.eval_cos(lo, l) : b.diffuse * (std::max(0.f, l.z) * kInvPi);
        });
        const glm::dvec3 estimate = r.weight_sum / double(N);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(folded_total[k], shading_total[k], 2e-3 * shading_total[k] + 1e-5)
                << c.name << " channel " << k;
            EXPECT_NEAR(estimate[k], shading_total[k], 0.02 * shading_total[k] + 1e-4)
                << c.name << " channel " << k;
            if (!c.eq3) {
                EXPECT_NEAR(shading_total[k], b.diffuse[k], 2e-3);
            }
        }
    }
}

// RenderOptions::fold_below_surface = false (Cycles' convention, for comparisons): what the shading-frame
// BRDF sends below ng is dropped, not folded. Sampling still follows pdf() (which now integrates to the kept
// fraction), and the surface reflects less than the shading-frame BRDF: the energy the fold keeps.
TEST(TraceBsdf, WithoutTheFoldDirectionsBelowTheSurfaceAreDropped) {
    const auto all = cases();
    const double alpha = 1 - std::pow(1 - 0.01, 1.0 / double(all.size()));
    for (const Case& c : all) {
        Bsdf folded = make_bsdf(c), b = folded;
        b.fold = false;
        const glm::vec3 wo = dir(c.wo_theta, c.wo_phi);
        const int N = 120000;
        const SampleRun r = draw_samples(b, wo, N, 7);
        EXPECT_EQ(r.below, 0) << c.name;
        EXPECT_GT(r.refused, N / 200) << c.name << ": the samples below ng are dropped";
        EXPECT_LT(r.pdf_mismatch, N / 1000) << c.name;
        const std::vector<double> expected = expected_counts(b, wo, N);
        std::string note;
        EXPECT_GT(chi_square_p(r.observed, expected, note), alpha) << c.name << ": " << note;
        double kept = 0;
        for (double e : expected) kept += e / N;
        EXPECT_NEAR(kept, 1.0 - double(r.refused) / N, 0.01)
            << c.name << ": pdf() is the kept samples' density";
        const auto reflected = [&](const Bsdf& x) {
            const auto bins =
                integrate_bins([&](const glm::vec3& w) { return double(x.eval_cos(wo, w).x); }, 10);
            double t = 0;
            for (double v : bins) t += v;
            return t;
        };
        const double dropped_total = reflected(b), folded_total = reflected(folded);
        EXPECT_LT(dropped_total, folded_total * 0.995) << c.name << ": dropping loses energy";
        EXPECT_NEAR(r.weight_sum.x / N, dropped_total, 0.02 * dropped_total + 1e-4) << c.name;
    }
}
