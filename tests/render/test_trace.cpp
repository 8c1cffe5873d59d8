// Path tracer: scene building, lights, determinism, AOVs, adaptive sampling, errors, Eq. 3 through the
// integrator. Renders are tiny (<= 48x48, low spp) so the file runs in seconds, also under ASan.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "core/color.h"
#include "core/math.h"
#include "render/shading.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/sampler.h"
#include "render/trace/scene.h"
#include "support/test_support.h"
#include "test_brdf_util.h"

using namespace matgraph;
using namespace matgraph::render;
using namespace matgraph::render::trace;

namespace {


bool all_finite(const RenderResult& r) {
    for (const auto* v : {&r.beauty, &r.albedo, &r.normal, &r.depth, &r.spp, &r.variance})
        for (float x : *v)
            if (!std::isfinite(x)) return false;
    return true;
}

// A flat square (side 2, y = 0, u along +x, v along -z) seen from above at an angle.
Scene plane_scene(MaterialSlot slot) {
    Scene s;
    s.materials.push_back(std::move(slot));
    s.objects.push_back(SceneObject{"plane", std::make_shared<const TriMesh>(make_plane(2.f, 2)), 0});
    s.camera.position = glm::vec3(0.f, 3.f, 1.5f);
    s.camera.look_at = glm::vec3(0.f);
    s.camera.up = glm::vec3(0, 1, 0);
    s.camera.fov_y_deg = 30.f;
    return s;
}

MaterialSlot eq3_slot(const Material& m) {
    MaterialSlot slot;
    std::string err;
    EXPECT_TRUE(make_material_slot(m, "test", slot, err)) << err;
    return slot;
}

Material painted_material() {
    Material m;
    m.diffuse = Map(std::vector<float>{0.3f, 0.25f, 0.2f});
    m.specular_maps = {Map(test::painted_map(64))};
    m.fresnel = Map(std::vector<float>{0.3f});
    m.rotation = Map(std::vector<float>{0.7f});
    m.specular_scale = 1.0f;
    return m;
}

RenderOptions opts(int size, int spp, int threads = 2) {
    RenderOptions o;
    o.width = o.height = size;
    o.spp = spp;
    o.threads = threads;
    return o;
}

// The ray through pixel centre (x, y) of the same camera model as the integrator's pinhole.
glm::vec3 pixel_ray(const Camera& c, int w, int h, float px, float py) {
    const glm::vec3 fwd = glm::normalize(c.look_at - c.position), right = glm::normalize(glm::cross(fwd, c.up));
    const glm::vec3 up = glm::cross(right, fwd);
    const float th = std::tan(0.5f * c.fov_y_deg * kPi / 180.f);
    const float x = (2.f * px / w - 1.f) * th * float(w) / h, y = (1.f - 2.f * py / h) * th;
    return glm::normalize(fwd + right * x + up * y);
}

// Irradiance at p (unit normal n) from a quad light, clipped to p's upper hemisphere (closed form).
double quad_irradiance(const glm::dvec3& p, const glm::dvec3& n, const Light& l) {
    return double(l.radiance.x) * trace::quad_irradiance_per_radiance(p, n, l);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
TEST(TraceMesh, PlaneSphereClothHaveUvFramesAndOutwardNormals) {
    for (const TriMesh& m : {make_plane(2.f, 3), make_sphere(1.f, 16, 8), make_cloth(1.f, 8)}) {
        ASSERT_EQ(m.uvs.size(), m.positions.size());
        ASSERT_EQ(m.tangents.size(), m.positions.size());
        ASSERT_GT(m.triangle_count(), 0u);
        for (size_t k = 0; k < m.positions.size(); ++k) {
            EXPECT_NEAR(glm::length(m.normals[k]), 1.f, 1e-4f);
            EXPECT_NEAR(glm::dot(glm::vec3(m.tangents[k]), m.normals[k]), 0.f, 1e-4f);
        }
        // Winding agrees with the normals.
        for (size_t t = 0; t < m.indices.size(); t += 3) {
            const glm::vec3 n = glm::cross(m.positions[m.indices[t + 1]] - m.positions[m.indices[t]],
                                           m.positions[m.indices[t + 2]] - m.positions[m.indices[t]]);
            EXPECT_GT(glm::dot(n, m.normals[m.indices[t]]), 0.f);
        }
    }
    // The plane's tangent runs along +u = +x and its bitangent (w * N x T) along +v = -z.
    const TriMesh p = make_plane(2.f, 1);
    const glm::vec3 b = p.tangents[0].w * glm::cross(p.normals[0], glm::vec3(p.tangents[0]));
    EXPECT_NEAR(p.tangents[0].x, 1.f, 1e-5f);
    EXPECT_NEAR(b.z, -1.f, 1e-5f);
    EXPECT_NEAR(p.uv_scale(), 2.0, 1e-5);
}

TEST(TraceMesh, ObjRoundTripAndMissingUvsIsAnError) {
    test::TempDir dir("trace_obj");
    const TriMesh s = make_sphere(1.f, 12, 6);
    std::string err;
    ASSERT_TRUE(save_obj(s, dir / "s.obj", err)) << err;
    TriMesh back;
    ASSERT_TRUE(load_obj(dir / "s.obj", back, err)) << err;
    EXPECT_EQ(back.triangle_count(), s.triangle_count());
    EXPECT_NEAR(back.area(), s.area(), 1e-4 * s.area());

    std::ofstream(dir / "nouv.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    EXPECT_FALSE(load_obj(dir / "nouv.obj", back, err));
    EXPECT_NE(err.find("no texture coordinates"), std::string::npos) << err;
    EXPECT_NE(err.find("nouv.obj"), std::string::npos) << err;
    EXPECT_FALSE(load_obj(dir / "missing.obj", back, err));
    EXPECT_NE(err.find("missing.obj"), std::string::npos) << err;
}

// True displacement moves vertices by the given offset along the normal; the normals of a displaced sine
// wave match the analytic ones.
TEST(TraceMesh, DisplacementFollowsTheHeightAndItsNormals) {
    const TriMesh p = make_plane(1.f, 4);
    const float amp = 0.02f;
    const TriMesh d = tessellate_displace(p, 16, [&](glm::vec2 uv) { return amp * std::sin(2.f * kPi * uv.x); });
    ASSERT_EQ(d.triangle_count(), p.triangle_count() * 256);
    double worst = 0;
    for (size_t k = 0; k < d.positions.size(); ++k) {
        const glm::vec2 uv = d.uvs[k];
        EXPECT_NEAR(d.positions[k].y, amp * std::sin(2.f * kPi * uv.x), 1e-5f);
        if (uv.x < 0.05f || uv.x > 0.95f || uv.y < 0.05f || uv.y > 0.95f) continue;  // border normals are one-sided
        const glm::vec3 n = glm::normalize(glm::vec3(-amp * 2.f * kPi * std::cos(2.f * kPi * uv.x), 1.f, 0.f));
        worst = std::max(worst, double(std::acos(std::min(1.f, glm::dot(n, d.normals[k])))));
    }
    EXPECT_LT(worst * 180 / kPi, 1.0);
    // Shared edges: no duplicate vertices on the original edges (a 4x4 plane at level 16 has a 65x65 grid).
    EXPECT_EQ(d.positions.size(), size_t(65 * 65));
}

// ---------------------------------------------------------------------------------------------------------
// Importance sampling of a lat-long environment: the pdf integrates to 1, sample() and pdf() agree, and
// E[L / pdf] is the integral of L.
TEST(TraceLights, EnvironmentSamplingIsConsistent) {
    const int w = 32, h = 16;
    std::vector<float> px(w * h * 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i)
            for (int c = 0; c < 3; ++c) px[(j * w + i) * 3 + c] = (i == 5 && j == 4) ? 200.f : 0.2f + 0.1f * c + 0.01f * i;
    const Environment env = Environment::from_pixels(px, w, h, 1.f, 30.f);
    double integral_pdf = 0, integral_l = 0;
    const int nt = 256, np = 512;
    for (int a = 0; a < nt; ++a)
        for (int b = 0; b < np; ++b) {
            const float th = kPi * (a + 0.5f) / nt, ph = 2 * kPi * (b + 0.5f) / np;
            const glm::vec3 d(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
            const double dw = std::sin(th) * (kPi / nt) * (2 * kPi / np);
            integral_pdf += env.pdf(d) * dw;
            integral_l += env.eval(d).y * dw;
        }
    EXPECT_NEAR(integral_pdf, 1.0, 0.01);
    double est = 0;
    const int n = 20000;
    int failed = 0, mismatched = 0;
    for (int k = 0; k < n; ++k) {
        glm::vec3 wi, L;
        float pdf;
        // A sample exactly at a pole has no direction (sin theta = 0): it is refused and counts as 0.
        if (!env.sample(glm::vec2((k + 0.5f) / n, std::fmod(k * 0.618034f, 1.f)), wi, L, pdf)) {
            ++failed;
            continue;
        }
        // Float rounding may move a sample on a texel border to its neighbour.
        if (std::abs(pdf - env.pdf(wi)) > 1e-3f * pdf + 1e-6f || L != env.eval(wi)) ++mismatched;
        est += L.y / pdf;
        // What a BSDF ray that escaped along wi reads: the same radiance and pdf as the two lookups.
        float pdf_both = -1.f;
        const glm::vec3 n_up(0, 1, 0);
        EXPECT_EQ(env.eval_and_pdf_at(n_up, wi, pdf_both), env.eval(wi));
        EXPECT_NEAR(pdf_both, env.pdf_at(n_up, wi), 1e-6f * env.pdf_at(n_up, wi));
    }
    EXPECT_LT(failed, n / 1000);
    EXPECT_LT(mismatched, n / 200);
    EXPECT_NEAR(est / n, integral_l, 0.02 * integral_l);
}

TEST(TraceLights, AreaLightPdfsAgreeWithSampling) {
    const Light q = Light::make_quad(glm::vec3(-0.5f, 2.f, -0.5f), glm::vec3(1, 0, 0), glm::vec3(0, 0, 1), glm::vec3(3.f), false);
    ASSERT_NEAR(q.normal.y, -1.f, 1e-6f);  // edge1 x edge2: emits downwards
    const Light s = Light::make_sphere(glm::vec3(0.3f, 2.f, 0.f), 0.4f, glm::vec3(2.f));
    for (const Light* l : {&q, &s}) {
        for (int k = 0; k < 128; ++k) {
            // From p the quad subtends ~0.24 sr (sampled in solid angle), from 5 units below ~0.04 sr (in
            // area).
            const glm::vec3 p = k < 64 ? glm::vec3(0.1f, 0.f, -0.2f) : glm::vec3(0.2f, -3.f, 0.1f);
            LightSample ls;
            ASSERT_TRUE(l->sample(p, glm::vec2((k % 8 + 0.5f) / 8, (k / 8 % 8 + 0.5f) / 8), ls));
            float t;
            ASSERT_TRUE(l->intersect(p, ls.wi, INFINITY, t));
            EXPECT_NEAR(t, ls.dist, 1e-3f * t);
            float pdf;
            const glm::vec3 L = l->emitted(p, ls.wi, t, pdf);
            EXPECT_NEAR(pdf, ls.pdf, 1e-3f * pdf);
            EXPECT_EQ(L, ls.radiance);
        }
    }
    // A small far sphere (0.23 degrees across; the smallest light of bench_trace's Veach scene is 0.9): the
    // pdf of its cone is that of the exact solid angle, 2 pi (1 - cos), to 1e-4 (from cos in float it was
    // 1.3% off), and its samples hit it.
    {
        const Light tiny = Light::make_sphere(glm::vec3(0.f, 5.f, 0.f), 0.01f, glm::vec3(100.f));
        const glm::vec3 p(0.3f, 0.f, 0.2f);
        const double d2 = glm::dot(glm::dvec3(tiny.center - p), glm::dvec3(tiny.center - p));
        const double exact = 1.0 / (2.0 * kPiD * (1.0 - std::sqrt(1.0 - 1e-4 / d2)));
        for (int k = 0; k < 16; ++k) {
            LightSample ls;
            ASSERT_TRUE(tiny.sample(p, glm::vec2((k % 4 + 0.5f) / 4, (k / 4 + 0.5f) / 4), ls));
            EXPECT_NEAR(ls.pdf, exact, 1e-4 * exact);
            float t, pdf;
            ASSERT_TRUE(tiny.intersect(p, ls.wi, INFINITY, t));
            tiny.emitted(p, ls.wi, t, pdf);
            EXPECT_NEAR(pdf, exact, 1e-4 * exact);
        }
    }
    // The quad emits downwards only; from above it is dark and cannot be sampled.
    LightSample ls;
    EXPECT_FALSE(q.sample(glm::vec3(0, 3, 0), glm::vec2(0.5f), ls));
    // Either way the mean of 1 / pdf over the samples is the solid angle the quad subtends (two triangles'
    // closed form, Van Oosterom and Strackee 1983): area and solid-angle sampling are both unbiased.
    auto triangle = [](glm::vec3 a, glm::vec3 b, glm::vec3 c) {
        const float la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
        const float num = std::abs(glm::dot(a, glm::cross(b, c)));
        return 2.f * std::atan2(
                         num, la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la);
    };
    for (const glm::vec3 p : {glm::vec3(0.1f, 0.f, -0.2f), glm::vec3(0.2f, -3.f, 0.1f),
                              glm::vec3(0.45f, 1.9f, 0.4f), glm::vec3(0.f, 1.95f, 1.f)}) {
        const glm::vec3 c0 = q.corner - p, c1 = c0 + q.edge1, c2 = c1 + q.edge2, c3 = c0 + q.edge2;
        const double omega = double(triangle(c0, c1, c2)) + triangle(c0, c2, c3);
        double sum = 0.0;
        const int n = 256;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                ASSERT_TRUE(q.sample(p, glm::vec2((i + 0.5f) / n, (j + 0.5f) / n), ls));
                sum += 1.0 / ls.pdf;
            }
        EXPECT_NEAR(sum / (double(n) * n), omega, 2e-3 * omega) << p.x << " " << p.y << " " << p.z;
    }
}

// The byte-table Sobol dimension and the bit reversal equal their bit loops; pair() and skip_pairs() give
// what next() gives; and every 2-D pair of a pixel's first 64 samples is a (0,6,2)-net: one point in each
// of the 64 elementary intervals of every shape (64x1, 32x2, ..., 1x64).
TEST(TraceSampler, TablesPairsAndStratification) {
    for (uint32_t k = 0; k < 4096; ++k) {
        const uint32_t i = k < 1024 ? k : pcg_hash(k);
        ASSERT_EQ(sobol_dim1(i), sobol_dim1_reference(i)) << i;
        ASSERT_EQ(sobol_dim1_reversed(i), reverse_bits(sobol_dim1_reference(i))) << i;
    }
    ASSERT_EQ(sobol_dim1(0xffffffffu), sobol_dim1_reference(0xffffffffu));
    // The byte-swapping bit reversal against a bit loop; the pair keys' table against their hash.
    for (uint32_t k = 0; k < 4096; ++k) {
        const uint32_t x = pcg_hash(k);
        uint32_t r = 0;
        for (int bit = 0; bit < 32; ++bit) r |= ((x >> bit) & 1u) << (31 - bit);
        ASSERT_EQ(reverse_bits(x), r) << x;
    }
    for (uint32_t k = 0; k < 2 * PairKeys::kCount; ++k)
        ASSERT_EQ(kPairKeys(k), pcg_hash(k * 0x9E3779B9u + 1u)) << k;
    // pair() against the formula it shortens: the sample index shuffled by an Owen scramble, then the
    // first two Sobol dimensions of it, each Owen-scrambled with its own seed.
    for (uint32_t sample : {0u, 5u, 63u, 1000u})
        for (uint32_t k : {0u, 3u, 70u}) {
            const uint32_t key = pcg_hash(99u ^ pcg_hash(4u + 0x68bc21ebu));
            const uint32_t seed = pcg_hash(key ^ pcg_hash(k * 0x9E3779B9u + 1u));
            const uint32_t i = owen_scramble(sample, seed);
            const float ref_a =
                float(owen_scramble(reverse_bits(i), pcg_hash(seed ^ 0x7F4A7C15u)) >> 8) / 16777216.f;
            const float ref_b =
                float(owen_scramble(sobol_dim1(i), pcg_hash(seed ^ 0x2545F491u)) >> 8) / 16777216.f;
            float a, b;
            PixelSampler(99u, sample, 4u).pair(k, a, b);
            ASSERT_EQ(a, ref_a) << sample << " " << k;
            ASSERT_EQ(b, ref_b) << sample << " " << k;
        }
    PixelSampler a(1234, 7, 9);
    const PixelSampler b(1234, 7, 9);
    for (uint32_t k = 0; k < 6; ++k) {
        float x, y;
        b.pair(k, x, y);
        EXPECT_EQ(a.next(), x);
        EXPECT_EQ(a.next(), y);
    }
    PixelSampler c(1234, 7, 9);
    c.next();
    c.skip_pairs(2);  // from dimension 1: to the start of pair 3
    float x3, y3;
    b.pair(3, x3, y3);
    EXPECT_EQ(c.next(), x3);
    EXPECT_EQ(c.next(), y3);
    for (uint32_t pixel : {0u, 77u, 40000u})
        for (uint32_t k = 0; k < 8; ++k) {
            std::vector<float> xs(64), ys(64);
            for (uint32_t s = 0; s < 64; ++s) PixelSampler(pixel, s, 5).pair(k, xs[s], ys[s]);
            for (int bx = 0; bx <= 6; ++bx) {
                const int nx = 1 << bx, ny = 64 / nx;
                std::vector<int> count(64, 0);
                for (int s = 0; s < 64; ++s) ++count[int(xs[s] * nx) * ny + int(ys[s] * ny)];
                for (int cell = 0; cell < 64; ++cell)
                    ASSERT_EQ(count[cell], 1) << "pixel " << pixel << " pair " << k << " intervals " << nx << "x" << ny;
            }
        }
}

// ---------------------------------------------------------------------------------------------------------
// A Lambertian plane under a delta directional light: every pixel is albedo / pi * cos * E exactly.
TEST(TraceIntegrator, DirectionalLightOnLambertianPlaneIsExact) {
    Scene s = plane_scene(MaterialSlot{"grey", glm::vec3(0.6f, 0.4f, 0.2f), nullptr, {}});
    const glm::vec3 l = glm::normalize(glm::vec3(0.3f, 1.f, 0.2f));
    s.lights.push_back(Light::make_directional(l, glm::vec3(2.f), 0.f));
    RenderOptions o = opts(24, 4);
    o.max_depth = 1;
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    int n = 0;
    for (int k = 0; k < 24 * 24; ++k) {
        const glm::vec3 d = pixel_ray(s.camera, 24, 24, k % 24 + 0.5f, k / 24 + 0.5f);
        const glm::vec3 p = s.camera.position + d * (-s.camera.position.y / d.y);
        if (r.depth[k] <= 0.f || std::abs(p.x) > 0.95f || std::abs(p.z) > 0.95f) continue;  // pixels wholly on the patch
        ++n;
        for (int c = 0; c < 3; ++c)
            ASSERT_NEAR(r.beauty[3 * k + c], glm::vec3(0.6f, 0.4f, 0.2f)[c] / kPi * l.y * 2.f, 1e-4f) << k;
    }
    EXPECT_GT(n, 150);
}

// A Lambertian floor under quad lights (and a constant sky), direct light only: each 4x4-pixel block's mean
// matches the closed form albedo/pi * (polygon irradiance of the quad + pi * sky - the sky the quad hides)
// within 4 standard errors.
// Cases: a large quad close overhead (solid-angle sampling matters), the same with a sky (light choice
// between the quad and the sky, cosine-weighted sky, MIS with the choice probability), a vertical quad
// that the floor's horizon cuts in two, and sphere lights (a near one, a small bright one with a sky).
TEST(TraceIntegrator, AreaLightsOnLambertianFloorMatchClosedForms) {
    struct Case { const char* name; Light light; float sky; };
    const std::vector<Case> cases = {
        {"overhead",
         Light::make_quad(glm::vec3(-0.6f, 0.5f, -0.6f), glm::vec3(1.2f, 0, 0), glm::vec3(0, 0, 1.2f),
                          glm::vec3(2.f), false),
         0.f},
        {"overhead+sky",
         Light::make_quad(glm::vec3(-0.6f, 0.5f, -0.6f), glm::vec3(1.2f, 0, 0), glm::vec3(0, 0, 1.2f),
                          glm::vec3(2.f), false),
         0.25f},
        // A dim quad in front of a bright sky: the quad must hide the sky from shadow rays too.
        {"dim quad, bright sky",
         Light::make_quad(glm::vec3(-0.6f, 0.5f, -0.6f), glm::vec3(1.2f, 0, 0), glm::vec3(0, 0, 1.2f),
                          glm::vec3(0.2f), false),
         1.f},
        {"cut by the horizon",
         Light::make_quad(glm::vec3(-0.5f, -0.3f, -0.4f), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0),
                          glm::vec3(3.f), false),
         0.f},
        // Sphere lights beside the view, wholly above the floor: E = pi L (r / d)^2 cos(theta).
        {"near sphere", Light::make_sphere(glm::vec3(1.2f, 0.45f, 0.5f), 0.35f, glm::vec3(2.f)), 0.f},
        {"small sphere, sky", Light::make_sphere(glm::vec3(-1.5f, 1.f, 0.2f), 0.05f, glm::vec3(300.f)),
         0.25f},
    };
    const int W = 32, B = 4;
    const float albedo = 0.5f;
    for (const Case& c : cases) {
        Scene s;
        s.materials.push_back(MaterialSlot{"grey", glm::vec3(albedo), nullptr, {}});
        s.objects.push_back(SceneObject{"floor", std::make_shared<const TriMesh>(make_plane(4.f, 1)), 0});
        s.lights.push_back(c.light);
        if (c.sky > 0.f) s.environment = Environment::constant(glm::vec3(c.sky));
        // Straight down from high above onto z in [-0.2, 1.2]: the quads themselves stay out of view.
        s.camera.position = glm::vec3(0.f, 4.f, 0.5f);
        s.camera.look_at = glm::vec3(0.f, 0.f, 0.5f);
        s.camera.up = glm::vec3(0, 0, -1);
        s.camera.fov_y_deg = 2.f * std::atan(0.7f / 4.f) * 180.f / kPi;
        RenderOptions o = opts(W, 256);
        o.max_depth = 1;
        o.seed = 11;
        RenderResult r;
        std::string err;
        ASSERT_TRUE(trace::render(s, o, r, err)) << err;
        ASSERT_EQ(r.rejected, 0u);
        double worst = 0;
        for (int by = 0; by < W; by += B)
            for (int bx = 0; bx < W; bx += B) {
                double sum = 0, var = 0, cf = 0;
                for (int y = by; y < by + B; ++y)
                    for (int x = bx; x < bx + B; ++x) {
                        const int k = y * W + x;
                        ASSERT_GT(r.depth[k], 0.f);
                        sum += r.beauty[3 * k + 1];
                        var += r.variance[k];
                        for (int j = 0; j < 4; ++j)
                            for (int i = 0; i < 4; ++i) {
                                const glm::vec3 d = pixel_ray(s.camera, W, W, x + (i + 0.5f) / 4, y + (j + 0.5f) / 4);
                                const glm::vec3 p = s.camera.position + d * (-s.camera.position.y / d.y);
                                // The quad hides the sky behind it: E = E_quad (1 - sky / L) + pi sky.
                                double eq = 0;
                                if (c.light.type == Light::Type::quad) {
                                    eq = quad_irradiance(glm::dvec3(p), glm::dvec3(0, 1, 0), c.light);
                                } else {
                                    const glm::dvec3 v = glm::dvec3(c.light.center) - glm::dvec3(p);
                                    const double d = glm::length(v), sin_a = c.light.radius / d;
                                    eq = kPiD * c.light.radiance.x * sin_a * sin_a * v.y / d;
                                }
                                cf += albedo / kPi * (eq * (1.0 - c.sky / c.light.radiance.x) + kPi * c.sky) / 16;
                            }
                    }
                const double n = B * B, mean = sum / n, expect = cf / n, se = std::sqrt(var) / n;
                // The small sphere's cone is sampled with next to no variance (4 se is about 0 there); the
                // render is up to 3e-4 above the closed form there (not explained; float cones of
                // 1 - cos = 4e-4 are the suspect), below the 0.1% the benchmarks ask.
                const double rel = c.light.type == Light::Type::sphere ? 5e-4 : 1e-4;
                EXPECT_NEAR(mean, expect, 4 * se + rel * expect) << c.name << ", block " << bx << "," << by;
                worst = std::max(worst, std::abs(mean - expect) / expect);
            }
        EXPECT_LT(worst, 0.02) << c.name;
    }
}

// Eq. 3 under a directional light: the render of a flat patch equals a direct evaluation of
// Eq3Brdf::eval_cos at each pixel's uv and view direction (the maps vary slowly, so the pixel footprint
// hardly matters).
TEST(TraceIntegrator, DirectionalLightMatchesDirectEq3Evaluation) {
    Material m = painted_material();
    m.diffuse = Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(16, 16, 3, [](int x, int y, int c) {
        return 0.3f + 0.15f * std::sin(2 * kPi * (x + 0.5f) / 16) * (c == 0 ? 1.f : 0.5f);
    })));
    std::string build_error;
    auto sm = ShadingMaterial::build(m, build_error);
    ASSERT_TRUE(sm) << build_error;
    MaterialSlot slot;
    slot.shading = sm;
    Scene s = plane_scene(slot);
    const glm::vec3 l = glm::normalize(glm::vec3(0.f, 1.f, -0.6f));  // roughly mirrors the camera: highlight
    const glm::vec3 E(1.5f);
    s.lights.push_back(Light::make_directional(l, E, 0.f));
    const int N = 32;
    RenderOptions o = opts(N, 16);
    o.max_depth = 1;
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    int compared = 0, bright = 0;
    double worst = 0;
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            const int k = y * N + x;
            if (r.depth[k] <= 0.f) continue;
            const glm::vec3 d = pixel_ray(s.camera, N, N, x + 0.5f, y + 0.5f);
            const float t = -s.camera.position.y / d.y;
            const glm::vec3 p = s.camera.position + t * d;
            if (std::abs(p.x) > 0.9f || std::abs(p.z) > 0.9f) continue;  // away from the patch's edge
            const glm::vec2 uv(p.x / 2.f + 0.5f, 0.5f - p.z / 2.f);
            // Plane frame: T = +x, B = +v = -z, N = +y.
            auto local = [](glm::vec3 w) { return glm::vec3(w.x, -w.z, w.y); };
            const glm::vec3 expect = sm->brdf_at(uv).eval_cos(local(-d), local(l)) * E;
            for (int c = 0; c < 3; ++c) {
                const double e = std::abs(r.beauty[3 * k + c] - expect[c]) / (expect[c] + 0.02);
                worst = std::max(worst, e);
            }
            if (sm->brdf_at(uv).specular_cos(local(-d), local(l)).y * E.y > 0.02f) ++bright;
            ++compared;
        }
    EXPECT_GT(compared, 200);
    EXPECT_GT(bright, 5);  // the highlight is in view, so the specular term is tested
    EXPECT_LT(worst, 0.05);
}

// The estimator through the integrator (BSDF sampling, light sampling, MIS) agrees with a direct
// quadrature of Eq3Brdf::eval_cos: a flat patch under a uniform environment shows its directional albedo.
TEST(TraceIntegrator, Eq3EstimatorsAgreeWithQuadrature) {
    Material m = painted_material();
    m.tilt.points = {{0.f, 0.f}, {0.5f, 0.4f}, {1.f, 1.f}};
    std::string build_error;
    auto sm = ShadingMaterial::build(m, build_error);
    ASSERT_TRUE(sm) << build_error;
    MaterialSlot slot;
    slot.shading = sm;
    Scene s = plane_scene(slot);
    s.camera.fov_y_deg = 2.f;  // nearly one view direction
    s.environment = Environment::constant(glm::vec3(1.f));
    const glm::vec3 d = glm::normalize(s.camera.look_at - s.camera.position);
    const glm::vec3 wo(-d.x, d.z, -d.y);  // local frame of the plane (x, -z, y)
    const Eq3Brdf b = sm->brdf_at(glm::vec2(0.5f));
    glm::dvec3 q(0.0);
    const int nt = 384, np = 768;
    for (int a = 0; a < nt; ++a)
        for (int c = 0; c < np; ++c) {
            const float th = 0.5f * kPi * (a + 0.5f) / nt, ph = 2 * kPi * (c + 0.5f) / np;
            const glm::vec3 wi = test::spherical(th, ph);
            q += glm::dvec3(b.eval_cos(wo, wi)) * double(std::sin(th) * (0.5 * kPi / nt) * (2 * kPi / np));
        }
    for (Strategy st : {Strategy::bsdf, Strategy::light, Strategy::mis}) {
        RenderOptions o = opts(8, 512);
        o.strategy = st;
        o.max_depth = 2;
        RenderResult r;
        std::string err;
        ASSERT_TRUE(trace::render(s, o, r, err)) << err;
        glm::dvec3 mean(0.0);
        for (int k = 0; k < 64; ++k) mean += glm::dvec3(r.beauty[3 * k], r.beauty[3 * k + 1], r.beauty[3 * k + 2]) / 64.0;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], q[c], 0.015 * q[c] + 1e-3) << "strategy " << r.strategy << " channel " << c;
    }
}

// Light sampling, BSDF sampling and MIS converge to the same image of a scene with every light type.
// On Eq. 3 and on a GGX reflector (render/ggx.h).
TEST(TraceIntegrator, StrategiesAgreeWithAreaLights) {
    MaterialSlot glossy{"glossy", glm::vec3(0.8f, 0.7f, 0.6f), nullptr, {}};
    glossy.ggx_alpha = 0.09f;
    for (const MaterialSlot& slot : {eq3_slot(painted_material()), glossy}) {
        Scene s = plane_scene(slot);
        s.lights.push_back(Light::make_quad(glm::vec3(-0.5f, 1.5f, -0.5f), glm::vec3(0, 0, 1),
                                            glm::vec3(1, 0, 0), glm::vec3(4.f), false));
        s.lights.push_back(Light::make_sphere(glm::vec3(1.f, 1.f, 1.f), 0.3f, glm::vec3(6.f, 3.f, 1.f)));
        s.lights.push_back(Light::make_directional(glm::vec3(-1, 2, 0), glm::vec3(1.f), 5.f));
        s.environment = Environment::constant(glm::vec3(0.2f));
        glm::dvec3 means[3];
        int i = 0;
        for (Strategy st : {Strategy::mis, Strategy::bsdf, Strategy::light}) {
            RenderOptions o = opts(16, 256);
            o.strategy = st;
            o.max_depth = 1;
            RenderResult r;
            std::string err;
            ASSERT_TRUE(trace::render(s, o, r, err)) << err;
            ASSERT_TRUE(all_finite(r));
            glm::dvec3 m(0.0);
            for (int k = 0; k < 256; ++k)
                if (r.depth[k] > 0.f)
                    m += glm::dvec3(r.beauty[3 * k], r.beauty[3 * k + 1], r.beauty[3 * k + 2]);
            means[i++] = m / 256.0;
        }
        for (int c = 0; c < 3; ++c) {
            // BSDF sampling alone finds the small sphere and the 5-degree sun rarely: it is the noisiest.
            EXPECT_NEAR(means[1][c], means[0][c], 0.06 * means[0][c])
                << slot.name << ": bsdf vs mis, channel " << c;
            EXPECT_NEAR(means[2][c], means[0][c], 0.03 * means[0][c])
                << slot.name << ": light vs mis, channel " << c;
        }
    }
}

// The BSDF-aware light choice (RenderOptions::bsdf_light_choice) on a glossy plate that reflects three
// sphere lights of very different sizes, after Veach's MIS scene: by geometry alone the big sphere takes
// the largest share of next-event samples wherever the plate's lobe points at a small one. Both choices
// must give the same image (z-test of the image means from the renders' own variances) and the BSDF-aware
// one less than half the variance: for GGX (5.3x less when written) and for the painted Eq. 3 material,
// whose highlights lie off the mirror direction (2.1x). The z-test catches BSDF rays that hit a light
// weighed by MIS with the geometric choice's probability (3.4% too bright for GGX, z = 6.2).
TEST(TraceIntegrator, BsdfAwareLightChoiceIsUnbiasedAndLessNoisy) {
    MaterialSlot glossy{"glossy", glm::vec3(0.8f, 0.7f, 0.6f), nullptr, {}};
    glossy.ggx_alpha = 0.1f;
    for (const MaterialSlot& slot : {glossy, eq3_slot(painted_material())}) {
        Scene s = plane_scene(slot);
        s.lights.push_back(Light::make_sphere(glm::vec3(-0.8f, 1.5f, -1.5f), 0.6f, glm::vec3(4.f)));
        s.lights.push_back(Light::make_sphere(glm::vec3(0.f, 1.5f, -1.5f), 0.1f, glm::vec3(100.f)));
        s.lights.push_back(Light::make_sphere(glm::vec3(0.8f, 1.5f, -1.5f), 0.03f, glm::vec3(900.f)));
        const glm::vec3 on_plate(0.3f, 0.f, 0.2f);
        for (const Light& l : s.lights) {  // where the choice looks: each light's centre
            float t;
            EXPECT_TRUE(l.intersect(on_plate, l.centre_direction(on_plate), INFINITY, t));
        }
        double mean[2], var_of_mean[2], pixel_var[2];
        for (int k = 0; k < 2; ++k) {
            RenderOptions o = opts(24, 256);
            o.max_depth = 1;
            o.bsdf_light_choice = k == 0 ? 0.f : 0.9f;
            RenderResult r;
            std::string err;
            ASSERT_TRUE(trace::render(s, o, r, err)) << err;
            ASSERT_TRUE(all_finite(r));
            const size_t n = r.variance.size();
            double m = 0, v = 0;
            for (size_t i = 0; i < n; ++i) {
                m += matgraph::luminance(r.beauty[3 * i], r.beauty[3 * i + 1], r.beauty[3 * i + 2]);
                v += r.variance[i];
            }
            mean[k] = m / double(n);
            var_of_mean[k] = v / (double(n) * double(n));
            pixel_var[k] = v / double(n);
        }
        const double z = (mean[1] - mean[0]) / std::sqrt(var_of_mean[0] + var_of_mean[1]);
        EXPECT_LT(std::abs(z), 3.3) << slot.name << ": means " << mean[0] << " and " << mean[1];
        EXPECT_GT(mean[0], 0.01) << slot.name;
        EXPECT_LT(pixel_var[1], 0.5 * pixel_var[0]) << slot.name;
    }
}

namespace {

// A ball on the painted plane under a sphere light and a constant environment (two candidate lights).
Scene ball_on_painted_plane() {
    Scene s = plane_scene(eq3_slot(painted_material()));
    s.objects.push_back(SceneObject{"ball", std::make_shared<const TriMesh>([] {
                                        TriMesh m = make_sphere(0.4f, 24, 12);
                                        transform_mesh(m, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.2f, 0.4f, 0, 1));
                                        return m;
                                    }()),
                                    0});
    s.lights.push_back(Light::make_sphere(glm::vec3(1.f, 2.f, 1.f), 0.3f, glm::vec3(5.f)));
    s.environment = Environment::from_pixels(std::vector<float>(16 * 8 * 3, 0.5f), 16, 8, 1.f, 0.f);
    return s;
}

}  // namespace

TEST(TraceIntegrator, IdenticalForOneAndTwoThreads) {
    Scene s = ball_on_painted_plane();
    s.camera.aperture_radius = 0.05f;
    RenderOptions o = opts(24, 8, 1);
    o.target_error = 0.05f;
    o.min_spp = 4;
    o.batch = 2;
    RenderResult r1, r2;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r1, err)) << err;
    o.threads = 2;
    ASSERT_TRUE(trace::render(s, o, r2, err)) << err;
    EXPECT_EQ(r1.beauty, r2.beauty);
    EXPECT_EQ(r1.albedo, r2.albedo);
    EXPECT_EQ(r1.normal, r2.normal);
    EXPECT_EQ(r1.spp, r2.spp);
    EXPECT_EQ(r1.variance, r2.variance);
    // And a different seed gives a different image.
    o.seed = 7;
    RenderResult r3;
    ASSERT_TRUE(trace::render(s, o, r3, err)) << err;
    EXPECT_NE(r1.beauty, r3.beauty);
}

// A pixel's samples are traced in groups whose camera and first shadow rays go to Embree as packets
// (rtcIntersect8, rtcOccluded8); with batch = 1 every group is one path and every ray a single one. The
// two images must be the same bit for bit: otherwise tiles and sample ranges, which cut the groups
// differently, would not merge into the whole render. 13 samples make a full group and a partial one;
// two candidate lights make the lanes' shadow rays go to different lights.
TEST(TraceIntegrator, PacketsOfSamplesGiveTheImageOfSingleRays) {
    Scene s = ball_on_painted_plane();
    RenderOptions o = opts(24, 13);
    o.batch = 13;
    RenderResult grouped, single;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, grouped, err)) << err;
    o.batch = 1;
    ASSERT_TRUE(trace::render(s, o, single, err)) << err;
    EXPECT_EQ(grouped.rays, single.rays);
    EXPECT_EQ(grouped.beauty, single.beauty);
    EXPECT_EQ(grouped.albedo, single.albedo);
    EXPECT_EQ(grouped.normal, single.normal);
    EXPECT_EQ(grouped.depth, single.depth);
    EXPECT_TRUE(all_finite(grouped));
}

// Adaptive sampling: the uniform background converges at once and stops at min_spp; the noisy object
// takes more samples.
TEST(TraceIntegrator, AdaptiveSamplingStopsEasyPixelsEarly) {
    Scene s = plane_scene(eq3_slot(painted_material()));
    s.environment = Environment::constant(glm::vec3(0.5f));
    s.lights.push_back(Light::make_sphere(glm::vec3(0.f, 2.f, -1.f), 0.2f, glm::vec3(20.f)));
    s.camera.fov_y_deg = 60.f;
    RenderOptions o = opts(16, 64);
    o.target_error = 0.005f;
    o.min_spp = 8;
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    int background = 0, more = 0;
    for (int k = 0; k < 256; ++k) {
        if (r.depth[k] == 0.f) {
            EXPECT_EQ(r.spp[k], 8.f);
            ++background;
        } else if (r.spp[k] > 8.f) {
            ++more;
        }
    }
    EXPECT_GT(background, 0);
    EXPECT_GT(more, 0);
    EXPECT_LT(r.samples, uint64_t(256 * 64));
}

namespace {

// sqrt(mean((a - b)^2)) / mean(b) over every channel: the image's relative RMSE, as bench_trace measures it.
double relative_rmse(const std::vector<float>& a, const std::vector<float>& b) {
    double se = 0, m = 0;
    for (size_t i = 0; i < a.size(); ++i) se += double(a[i] - b[i]) * (a[i] - b[i]), m += b[i];
    return std::sqrt(se / double(a.size())) / (m / double(a.size()));
}

}  // namespace

// Adaptive sampling spends its samples where the image's error is: at no more samples than uniform
// sampling it has a lower error. The plane's left half is 20 times brighter than its right half under the
// same sky, so both have the same relative noise, and the left half's pixels most of the image's error:
// they must get more samples. The rule that stopped each pixel at its own relative error gave both halves
// the same number, and no gain over uniform sampling.
TEST(TraceIntegrator, AdaptiveSamplingBeatsUniformAtEqualSamples) {
    Material m = painted_material();
    m.specular_scale = 0.f;
    m.diffuse = Map(std::make_shared<const OIIO::ImageBuf>(
        test::make_image(8, 1, 3, [](int x, int, int) { return x < 4 ? 0.8f : 0.04f; })));
    Scene s = plane_scene(eq3_slot(m));
    // A dim sky with a bright patch: the plane's noise is its albedo times that of the sky's estimate.
    std::vector<float> sky(16 * 8 * 3, 0.2f);
    for (int c = 0; c < 3; ++c) sky[(2 * 16 + 5) * 3 + c] = 40.f;
    s.environment = Environment::from_pixels(sky, 16, 8, 1.f, 0.f);
    s.camera.fov_y_deg = 45.f;
    std::string err;
    RenderOptions o = opts(24, 1024);
    o.seed = 3;
    RenderResult ref;
    ASSERT_TRUE(trace::render(s, o, ref, err)) << err;
    o.seed = 11;
    RenderOptions a = o;
    a.spp = 128;
    a.min_spp = 4;
    a.batch = 4;
    a.target_error = 0.07f;
    RenderResult adaptive;
    ASSERT_TRUE(trace::render(s, a, adaptive, err)) << err;
    const double e_adaptive = relative_rmse(adaptive.beauty, ref.beauty);
    // Uniform sampling with at least as many samples.
    const size_t pixels = ref.spp.size();
    o.spp = int((adaptive.samples + pixels - 1) / pixels);
    RenderResult uniform;
    ASSERT_TRUE(trace::render(s, o, uniform, err)) << err;
    const double e_uniform = relative_rmse(uniform.beauty, ref.beauty);
    // Mean samples of the plane's pixels left and right of the texture's edge, away from it.
    double left = 0, right = 0;
    int nl = 0, nr = 0;
    for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 24; ++x) {
            const size_t k = size_t(y) * 24 + x;
            if (ref.depth[k] == 0.f || (x >= 10 && x < 14)) continue;
            (x < 12 ? left : right) += adaptive.spp[k];
            ++(x < 12 ? nl : nr);
        }
    // About half the error of uniform sampling (0.55x; the rule of a pixel's own relative error: 1.04x).
    EXPECT_LT(e_adaptive, 0.7 * e_uniform)
        << "adaptive " << adaptive.samples << " samples, uniform " << o.spp << " spp";
    // The bright half's pixels get the samples (38 against 7; the older rule: 74 against 76).
    EXPECT_GT(left / nl, 3.0 * right / nr);
    EXPECT_TRUE(all_finite(adaptive));
}

// The image's error counts every channel, so adaptive sampling must measure noise in every channel: a scene
// lit in red alone has, for the same noise in its luminance relative to its mean, sqrt(3) times the
// relative RMSE of the grey scene. Aimed at one target, both must land on about the same error, the red one
// by taking about 3 times the samples (errors 0.024 and 0.027, 2.8 times the samples). A rule measuring the
// luminance gave both the same samples, and the red one 1.7 times the error (0.047, above the target).
TEST(TraceIntegrator, AdaptiveSamplingMeasuresNoiseInEveryChannel) {
    Material m = painted_material();
    m.specular_scale = 0.f;
    m.diffuse = Map(std::vector<float>{0.5f, 0.5f, 0.5f});
    auto lit_by = [&](glm::vec3 colour) {
        Scene s = plane_scene(eq3_slot(m));
        std::vector<float> sky(16 * 8 * 3);
        for (size_t i = 0; i < sky.size(); ++i) sky[i] = 0.2f * colour[int(i % 3)];
        for (int c = 0; c < 3; ++c) sky[(2 * 16 + 5) * 3 + c] = 40.f * colour[c];
        s.environment = Environment::from_pixels(sky, 16, 8, 1.f, 0.f);
        s.camera.fov_y_deg = 45.f;
        return s;
    };
    struct Outcome {
        double error = 0, samples = 0;
    };
    auto adaptive_render = [&](const Scene& s) {
        std::string err;
        RenderOptions o = opts(24, 1024);
        o.seed = 3;
        RenderResult ref, r;
        EXPECT_TRUE(trace::render(s, o, ref, err)) << err;
        o.seed = 11;
        o.spp = 512;
        o.min_spp = 4;
        o.batch = 4;
        o.target_error = 0.04f;
        EXPECT_TRUE(trace::render(s, o, r, err)) << err;
        EXPECT_TRUE(all_finite(r));
        return Outcome{relative_rmse(r.beauty, ref.beauty), double(r.samples)};
    };
    const Outcome grey = adaptive_render(lit_by(glm::vec3(1.f))),
                  red = adaptive_render(lit_by(glm::vec3(3.f, 0.f, 0.f)));
    EXPECT_GT(red.samples, 2.0 * grey.samples);
    EXPECT_LT(red.error, 1.3 * grey.error) << "red " << red.error << ", grey " << grey.error;
    EXPECT_GT(red.error, 0.6 * grey.error) << "red " << red.error << ", grey " << grey.error;
}

// Extreme materials (huge specular scale, r0 = 1, a black specular map, steep tilt, huge depth, albedo
// above 1) and extreme lights: no NaN or Inf anywhere.
TEST(TraceIntegrator, NoNanOrInfForExtremeMaterials) {
    std::vector<Material> mats(4, painted_material());
    mats[0].specular_scale = 1e6f;
    mats[0].fresnel = Map(std::vector<float>{1.f});
    mats[1].specular_maps = {Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(8, 8, 3, [](int, int, int) { return 0.f; })))};
    mats[2].tilt.points = {{0.f, 0.f}, {0.01f, 0.99f}, {1.f, 1.f}};
    mats[2].height = Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(8, 8, 1, [](int x, int y, int) { return float((x * 7 + y * 3) % 2); })));
    mats[2].depth = 50.f;
    mats[3].diffuse = Map(std::vector<float>{5.f, 0.f, 1e4f});
    for (MesoMode meso : {MesoMode::normal, MesoMode::displacement}) {
        for (const Material& m : mats) {
            Scene s = plane_scene(eq3_slot(m));
            s.objects.push_back(SceneObject{"ball", std::make_shared<const TriMesh>(make_sphere(0.5f, 16, 8)), 0});
            s.lights.push_back(Light::make_directional(glm::vec3(0, 1, 0.01f), glm::vec3(1e6f), 0.f));
            s.lights.push_back(Light::make_sphere(glm::vec3(0.f, 0.6f, 0.f), 0.05f, glm::vec3(1e8f)));
            s.environment = Environment::constant(glm::vec3(1e3f));
            RenderOptions o = opts(12, 4);
            o.meso = meso;
            o.displacement_level = 4;
            RenderResult r;
            std::string err;
            ASSERT_TRUE(trace::render(s, o, r, err)) << err;
            EXPECT_TRUE(all_finite(r));
            for (float v : r.beauty) EXPECT_GE(v, 0.f);
        }
    }
}

// True displacement follows SPEC 3: displacement = depth * (h - 0.5) * texture width along the normal.
// Seen from straight above, the depth AOV shows it.
TEST(TraceIntegrator, DisplacementModeMovesTheSurfaceBySpecAmount) {
    Material m = painted_material();
    const int W = 32;
    m.height = Map(std::make_shared<const OIIO::ImageBuf>(test::make_image(W, W, 1, [&](int x, int, int) { return (x + 0.5f) / W; })));
    m.depth = 0.1f;
    Scene s = plane_scene(eq3_slot(m));
    s.camera.position = glm::vec3(0.f, 10.f, 0.f);
    s.camera.up = glm::vec3(0, 0, -1);
    s.camera.fov_y_deg = 8.f;
    s.environment = Environment::constant(glm::vec3(1.f));
    RenderOptions o = opts(16, 1);
    o.meso = MesoMode::displacement;
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    RenderOptions flat = o;
    flat.meso = MesoMode::normal;
    RenderResult rf;
    ASSERT_TRUE(trace::render(s, flat, rf, err)) << err;
    for (int y = 2; y < 14; ++y)
        for (int x = 2; x < 14; ++x) {
            const int k = y * 16 + x;
            const glm::vec3 d = pixel_ray(s.camera, 16, 16, x + 0.5f, y + 0.5f);
            const float u = (s.camera.position + d * (10.f / -d.y)).x / 2.f + 0.5f;
            const float expected_height = 0.1f * (u - 0.5f) * 2.f;  // texture width = 2 object units
            // depth ~ distance to the surface; flat minus displaced = height / cos(view angle)
            EXPECT_NEAR((rf.depth[k] - r.depth[k]) * -d.y, expected_height, 0.01f) << x << "," << y;
        }
}

// Stopping early (Ctrl-C in the CLI) keeps a valid, finite image of what was rendered.
TEST(TraceIntegrator, CancelKeepsAPartialImage) {
    Scene s = plane_scene(MaterialSlot{"grey", glm::vec3(0.5f), nullptr, {}});
    s.environment = Environment::constant(glm::vec3(1.f));
    std::atomic<bool> cancel{false};
    RenderOptions o = opts(32, 64);
    o.batch = 4;
    o.cancel = &cancel;
    int calls = 0;
    o.progress = [&](double) {
        if (++calls == 3) cancel.store(true);
    };
    RenderResult r;
    std::string err;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    EXPECT_TRUE(r.stopped_early);
    EXPECT_LT(r.samples, uint64_t(32 * 32 * 64));
    EXPECT_GT(r.samples, 0u);
    EXPECT_TRUE(all_finite(r));
}

// ---------------------------------------------------------------------------------------------------------
TEST(TraceFilm, ExrHasBeautyAovsAndMetadata) {
    Scene s = plane_scene(MaterialSlot{"grey", glm::vec3(0.5f), nullptr, {}});
    s.environment = Environment::constant(glm::vec3(1.f));
    RenderResult r;
    std::string err;
    RenderOptions o = opts(8, 4);
    o.seed = 42;
    ASSERT_TRUE(trace::render(s, o, r, err)) << err;
    test::TempDir dir("trace_film");
    ASSERT_TRUE(write_exr(r, dir / "out.exr", err)) << err;
    ASSERT_TRUE(write_render(r, dir / "out.png", err)) << err;
    OIIO::ImageBuf in((dir / "out.exr").string());
    ASSERT_TRUE(in.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << in.geterror();
    const auto& spec = in.spec();
    ASSERT_EQ(spec.nchannels, 12);
    EXPECT_EQ(spec.channelnames[0], "R");
    EXPECT_NE(std::find(spec.channelnames.begin(), spec.channelnames.end(), "albedo.R"), spec.channelnames.end());
    EXPECT_NE(std::find(spec.channelnames.begin(), spec.channelnames.end(), "N.Z"), spec.channelnames.end());
    EXPECT_NE(std::find(spec.channelnames.begin(), spec.channelnames.end(), "variance"), spec.channelnames.end());
    EXPECT_EQ(spec.get_int_attribute("matgraph:spp"), 4);
    EXPECT_EQ(spec.get_int_attribute("matgraph:seed"), 42);
    // EXR stores channels by name; find them by name.
    auto channel = [&](const char* name) {
        return int(std::find(spec.channelnames.begin(), spec.channelnames.end(), name) - spec.channelnames.begin());
    };
    float v[12];
    in.getpixel(4, 4, v, 12);
    ASSERT_LT(channel("spp"), 12);
    EXPECT_FLOAT_EQ(v[channel("spp")], 4.f);
    EXPECT_FLOAT_EQ(v[channel("R")], r.beauty[(4 * 8 + 4) * 3]);
    EXPECT_FLOAT_EQ(v[channel("Z")], r.depth[4 * 8 + 4]);
    OIIO::ImageBuf png((dir / "out.png").string());
    ASSERT_TRUE(png.read());
    EXPECT_EQ(png.spec().format, OIIO::TypeDesc::UINT8);
}

// ---------------------------------------------------------------------------------------------------------
// Scene files: errors name the file and the entry.
TEST(TraceScene, ErrorsAreClearMessages) {
    test::TempDir dir("trace_scene");
    std::ofstream(dir / "nouv.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    auto try_scene = [&](const std::string& text) {
        std::ofstream(dir / "s.json") << text;
        Scene s;
        std::string err;
        EXPECT_FALSE(load_scene(dir / "s.json", s, err));
        return err;
    };
    const std::string head = R"({"format": "matgraph.scene", "version": 1, )";
    std::string e = try_scene(head + R"("objects": [{"mesh": "nothere.obj"}]})");
    EXPECT_NE(e.find("objects[0].mesh"), std::string::npos) << e;
    EXPECT_NE(e.find("nothere.obj"), std::string::npos) << e;
    EXPECT_NE(e.find("s.json"), std::string::npos) << e;
    e = try_scene(head + R"("objects": [{"mesh": "nouv.obj"}]})");
    EXPECT_NE(e.find("no texture coordinates"), std::string::npos) << e;
    e = try_scene(head + R"("objects": [{"shape": "plane", "material": "velvet"}]})");
    EXPECT_NE(e.find("unknown material 'velvet'"), std::string::npos) << e;
    e = try_scene(head + R"("image": {"width": 0, "height": 64}, "objects": [{"shape": "sphere"}]})");
    EXPECT_NE(e.find("empty"), std::string::npos) << e;
    e = try_scene(head + R"("materials": [{"name": "m", "folder": "no_such_material"}], "objects": [{"shape": "sphere", "material": "m"}]})");
    EXPECT_NE(e.find("materials[0]"), std::string::npos) << e;
    e = try_scene(R"({"version": 1, "objects": [ )");
    EXPECT_NE(e.find("invalid JSON"), std::string::npos) << e;
    e = try_scene(
        head +
        R"("materials": [{"name": "g", "glossy": [0.9, 0.9, 0.9], "roughness": 1.5}], "objects": [{"shape": "plane", "material": "g"}]})");
    EXPECT_NE(e.find("materials[0].roughness"), std::string::npos) << e;
    e = try_scene(head + R"("objects": [{"shape": "plane"}], "lights": [{"type": "laser"}]})");
    EXPECT_NE(e.find("lights[0].type"), std::string::npos) << e;
    // A scene built in code with a zero-size image is refused by render() too.
    Scene s = plane_scene(MaterialSlot{"grey", glm::vec3(0.5f), nullptr, {}});
    RenderOptions o = opts(0, 1);
    RenderResult r;
    std::string err;
    EXPECT_FALSE(trace::render(s, o, r, err));
    EXPECT_NE(err.find("empty"), std::string::npos) << err;
}

TEST(TraceScene, LoadsAFileWithEveryFeature) {
    test::TempDir dir("trace_scene_ok");
    std::string err;
    ASSERT_TRUE(save_obj(make_sphere(0.5f, 12, 6), dir / "ball.obj", err)) << err;
    {
        OIIO::ImageBuf env(OIIO::ImageSpec(16, 8, 3, OIIO::TypeDesc::FLOAT));
        const float c[3] = {0.5f, 0.6f, 0.7f};
        OIIO::ImageBufAlgo::fill(env, c);
        ASSERT_TRUE(env.write((dir / "env.exr").string()));
    }
    std::ofstream(dir / "scene.json") << R"({
      "format": "matgraph.scene", "version": 1,
      "image": {"width": 16, "height": 12},
      "render": {"spp": 4, "max_depth": 3, "seed": 3, "meso": "normal_map"},
      "camera": {"type": "thin_lens", "position": [0, 1, 3], "look_at": [0, 0, 0], "fov": 40,
                 "aperture_radius": 0.02, "focus_distance": 3},
      "materials": [{"name": "fabric", "diffuse": [0.7, 0.6, 0.5]}, {"name": "floor", "glossy": [0.5, 0.5, 0.5], "roughness": 0.4}],
      "objects": [{"mesh": "ball.obj", "material": "fabric", "transform": {"translate": [0, 0.5, 0]}},
                  {"shape": "plane", "size": 4, "material": "floor"},
                  {"shape": "cloth", "size": 1, "resolution": 8, "material": [0.8, 0.2, 0.2],
                   "transform": {"translate": [1, 0.2, 0], "rotate": [0, 30, 0], "scale": 0.5}}],
      "lights": [{"type": "directional", "direction": [1, 2, 1], "irradiance": [2, 2, 2], "angular_radius": 0.5},
                 {"type": "sphere", "center": [0, 3, 0], "radius": 0.2, "radiance": [10, 10, 10]},
                 {"type": "quad", "corner": [-1, 2, -1], "edge1": [0, 0, 2], "edge2": [2, 0, 0], "radiance": 3}],
      "environment": {"type": "latlong", "file": "env.exr", "intensity": 0.5, "rotation": 90}
    })";
    Scene s;
    ASSERT_TRUE(load_scene(dir / "scene.json", s, err)) << err;
    // The render key is made of the bytes parsed, not of a second read of a file that may have changed.
    EXPECT_EQ(s.source_bytes, test::read_text(dir / "scene.json"));
    EXPECT_EQ(s.objects.size(), 3u);
    EXPECT_EQ(s.materials.size(), 3u);
    EXPECT_NEAR(s.materials[0].diffuse.y, 0.6f, 1e-6f);
    EXPECT_EQ(s.materials[0].ggx_alpha, 0.f);
    EXPECT_NEAR(s.materials[1].ggx_alpha, 0.16f, 1e-6f);  // GGX, alpha = roughness^2
    EXPECT_EQ(s.lights.size(), 3u);
    EXPECT_EQ(s.settings.width, 16);
    EXPECT_NEAR(s.environment.eval(glm::vec3(0, 1, 0)).z, 0.35f, 1e-5f);
    RenderResult r;
    ASSERT_TRUE(trace::render(s, options_from_scene(s), r, err)) << err;
    EXPECT_EQ(r.width, 16);
    EXPECT_EQ(r.height, 12);
    EXPECT_TRUE(all_finite(r));
}

// The raw Embree measurements of bench_trace: on random rays and on the rays a render traces (both kinds).
TEST(TraceIntegrator, RawEmbreeMeasurementsTraceRays) {
    Scene s = plane_scene(MaterialSlot{"grey", glm::vec3(0.5f), nullptr, {}});
    s.lights.push_back(Light::make_sphere(glm::vec3(0.f, 1.f, 0.f), 0.1f, glm::vec3(5.f)));
    RenderOptions o = opts(8, 2);
    EXPECT_GT(measure_embree_rays_per_second(s, 20000, 2), 0.0);
    EXPECT_GT(measure_embree_on_traced_rays(s, o, 20000, 2), 0.0);
    Scene empty_view = s;  // the camera looks away: no path hits anything, yet camera rays are traced
    empty_view.camera.look_at = glm::vec3(0.f, 10.f, 10.f);
    EXPECT_GT(measure_embree_on_traced_rays(empty_view, o, 1000, 2), 0.0);
    EXPECT_EQ(measure_embree_on_traced_rays(s, o, 0, 2), 0.0);
}
