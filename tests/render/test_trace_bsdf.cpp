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
    Bsdf::Kind kind;
    float ns_theta, ns_phi;  // the shading normal, degrees from the geometric normal +z
    float wo_theta, wo_phi;  // the viewer
};

std::vector<Case> cases() {
    return {
        {"lambert, ns 50 deg off, viewer on its side", Bsdf::Kind::lambert, 50, 0, 30, 0},
        {"lambert, ns 60 deg off, viewer behind ns (bent)", Bsdf::Kind::lambert, 60, 0, 70, 180},
        {"eq3, ns 45 deg off, viewer on its side", Bsdf::Kind::eq3, 45, 0, 35, 20},
        {"eq3, ns 55 deg off, viewer across", Bsdf::Kind::eq3, 55, 90, 60, 250},
        {"eq3, ns 60 deg off, viewer behind ns (bent)", Bsdf::Kind::eq3, 60, 0, 75, 180},
        {"ggx, ns 45 deg off, viewer across ng (mirror below ng)", Bsdf::Kind::ggx, 45, 0, 10, 180},
        {"ggx, ns 60 deg off, viewer behind ns (bent)", Bsdf::Kind::ggx, 60, 0, 75, 180},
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
    b.kind = c.kind;
    if (c.kind == Bsdf::Kind::eq3) b.brdf = eq3_brdf();
    b.diffuse = glm::vec3(0.7f, 0.5f, 0.3f);
    b.ggx.color = glm::vec3(0.9f, 0.8f, 0.6f);
    b.ggx.alpha = 0.3f;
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
        const glm::dvec3 shading_total =
            total(b.n, [&](const glm::vec3& w) { return b.local_eval_cos(lo, b.to_local(w)); });
        const glm::dvec3 estimate = r.weight_sum / double(N);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(folded_total[k], shading_total[k], 2e-3 * shading_total[k] + 1e-5)
                << c.name << " channel " << k;
            EXPECT_NEAR(estimate[k], shading_total[k], 0.02 * shading_total[k] + 1e-4)
                << c.name << " channel " << k;
            if (c.kind == Bsdf::Kind::lambert) {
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

// The GGX reflector itself (render/ggx.h), in its own frame. Weak white furnace (Heitz 2014): the visible
// normals' density, D(h) G1(wo) / (4 cos wo) over the whole sphere of wi, integrates to 1, which holds only
// when D is normalised and G1 is the Smith masking that belongs to it.
TEST(GgxBrdf, WeakWhiteFurnaceIntegratesToOne) {
    for (float alpha : {0.1f, 0.3f, 0.7f, 1.f})
        for (float theta : {0.f, 30.f, 60.f, 80.f}) {
            GgxBrdf g;
            g.alpha = alpha;
            const glm::vec3 wo = dir(theta, 40.f);
            const int M = 1024;
            double total = 0;
            for (int i = 0; i < M; ++i) {
                const double c = 1.0 - 2.0 * (i + 0.5) / M, sn = std::sqrt(std::max(0.0, 1 - c * c));
                for (int j = 0; j < 2 * M; ++j) {
                    const double p = (j + 0.5) * kPiD / M;
                    const glm::vec3 wi(float(sn * std::cos(p)), float(sn * std::sin(p)), float(c));
                    const glm::vec3 h = glm::normalize(wo + wi);
                    total += g.distribution(h) * g.masking(wo) / (4.0 * wo.z) * (2.0 / M) * (kPiD / M);
                }
            }
            EXPECT_NEAR(total, 1.0, 5e-3) << "alpha " << alpha << " theta " << theta;
        }
}

// Sampling follows pdf() (chi-square), pdf() integrates to the fraction of samples that stay above the
// surface, the sample's weight is f_cos / pdf = color * G1(wi), and f is reciprocal.
TEST(GgxBrdf, SamplesFollowPdfAndCarryTheirWeight) {
    struct G {
        float alpha, theta, phi;
    };
    const std::vector<G> all = {
        {0.15f, 20.f, 0.f}, {0.3f, 50.f, 120.f}, {0.6f, 75.f, 200.f}, {1.f, 40.f, 300.f}};
    const double sig = 1 - std::pow(1 - 0.01, 1.0 / double(all.size()));
    for (const G& c : all) {
        Bsdf b;  // flat frame: ns = ng = +z, so Bsdf's bins are the BRDF's own
        b.kind = Bsdf::Kind::ggx;
        b.ggx.color = glm::vec3(0.9f, 0.7f, 0.5f);
        b.ggx.alpha = c.alpha;
        b.set_frame({0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, dir(c.theta, c.phi));
        const glm::vec3 wo = dir(c.theta, c.phi);
        const std::string name = "alpha " + std::to_string(c.alpha) + " theta " + std::to_string(c.theta);
        const int N = 150000;
        const SampleRun r = draw_samples(b, wo, N, 3);
        EXPECT_EQ(r.folded, 0) << name;
        EXPECT_LT(r.pdf_mismatch, N / 1000) << name;
        const std::vector<double> expected = expected_counts(b, wo, N);
        std::string note;
        EXPECT_GT(chi_square_p(r.observed, expected, note), sig) << name << ": " << note;
        double kept = 0;
        for (double e : expected) kept += e / N;
        EXPECT_NEAR(kept, 1.0 - double(r.refused) / N, 0.01) << name;

        std::mt19937 rng(11);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        for (int i = 0; i < 2000; ++i) {
            const auto s = b.ggx.sample(wo, {U(rng), U(rng)});
            if (!s) continue;
            const glm::vec3 w = s->f_cos / s->pdf;
            EXPECT_NEAR(w.x, b.ggx.color.x * b.ggx.masking(s->wi), 1e-3f) << name;
            const glm::vec3 there = b.ggx.eval_cos(wo, s->wi) / s->wi.z,
                            back = b.ggx.eval_cos(s->wi, wo) / wo.z;
            EXPECT_NEAR(there.y, back.y, 1e-4f * std::max(1.f, there.y)) << name << ": f(wo, wi) = f(wi, wo)";
        }
    }
}

// The concentric map without libm's trigonometry lands where the polar form r (cos phi, sin phi) puts it.
TEST(TraceBsdf, CosineSamplesLieOnTheConcentricMap) {
    double worst = 0;
    for (int i = 0; i <= 64; ++i)
        for (int j = 0; j <= 64; ++j) {
            const glm::vec2 u(std::min(i / 64.f, 0.9999999f), std::min(j / 64.f, 0.9999999f));
            const double a = 2.0 * u.x - 1.0, c = 2.0 * u.y - 1.0;
            double r = 0, phi = 0;
            if (std::abs(a) > std::abs(c))
                r = a, phi = kPiD / 4 * (c / a);
            else if (c != 0)
                r = c, phi = kPiD / 2 - kPiD / 4 * (a / c);
            const glm::vec3 w = sample_cosine_hemisphere(u);
            worst = std::max({worst, std::abs(w.x - r * std::cos(phi)), std::abs(w.y - r * std::sin(phi))});
            EXPECT_NEAR(glm::length(w), 1.0, 1e-5) << u.x << " " << u.y;
            EXPECT_GE(w.z, 0.f);
        }
    EXPECT_LT(worst, 1e-6);
}
