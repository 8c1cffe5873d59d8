// shade_points (the vectorised preview kernel) against shade_point (the scalar reference), with idiff-style
// thresholds: the two may differ by rounding, and a parallax ray that grazes a layer boundary may pick the
// neighbouring layer, so a few pixels may differ more; the bulk must agree tightly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <random>

#include "core/math.h"
#include "preview_test_util.h"
#include "render/preview/preview.h"

using namespace matgraph;
using namespace matgraph::render;

namespace {


std::shared_ptr<const ShadingMaterial> build(const Material& m) {
    std::string err;
    auto s = ShadingMaterial::build(m, err);
    EXPECT_TRUE(s) << err;
    return s;
}

// Three specular maps blended by a soft index, a rotation map that wraps through 2*pi, relief for POM.
Material three_lobe_material(int n = 64) {
    Material m = test::textured_material(n, 0.06f);
    m.specular_maps.clear();
    for (int k = 0; k < 3; ++k) m.specular_maps.push_back(test::glossy_lobe(32 + 16 * k, 0.15f + 0.1f * k));
    m.index = Map(test::share(test::make_image(n, n, 3, [=](int x, int y, int c) {
        const float a = 0.5f + 0.5f * std::sin(kTwoPi * x / n), b = 0.5f + 0.5f * std::cos(kTwoPi * y / n);
        const float w[3] = {a * b, (1 - a) * b, 1 - b};
        return w[c];
    })));
    m.rotation = Map(test::share(test::make_image(n, n, 1, [=](int x, int y, int) {
        return std::fmod(std::atan2(y - n / 2.f, x - n / 2.f) + kTwoPi, kTwoPi);  // jumps 2*pi -> 0
    })));
    m.tiling_u = 2.f;
    return m;
}

// Three lobes of one size (the kernel reads them interleaved), every other map constant but the height (so
// the surface is 1x1 and the normal 48x48: the kernel reads the two apart).
Material packed_lobes_material() {
    Material m;
    m.diffuse = Map(std::vector<float>{0.3f, 0.5f, 0.2f});
    m.specular_mask = Map(std::vector<float>{0.8f});
    m.fresnel = Map(std::vector<float>{0.1f});
    m.rotation = Map(std::vector<float>{0.7f});
    m.index = Map(std::vector<float>{0.5f, 0.3f, 0.2f});
    for (int k = 0; k < 3; ++k)
        m.specular_maps.push_back(test::glossy_lobe(40, 0.15f + 0.1f * k, 1.f - 0.3f * k));
    m.height = Map(test::share(test::make_image(48, 48, 1, [](int x, int y, int) {
        return 0.5f + 0.3f * std::sin(kTwoPi * 3.f * x / 48) * std::sin(kTwoPi * 2.f * y / 48);
    })));
    m.depth = 0.06f;
    m.tiling_u = 2.f;
    return m;
}

struct Agreement {
    double rms = 0, worst = 0, fraction_over = 0;
};

// Random entry points and directions, including grazing and below-horizon ones.
Agreement compare(const ShadingMaterial& sm, const PreviewOptions& o, int points, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.f, 1.f);
    auto direction = [&](float min_z) {
        const float z = min_z + (1.f - min_z) * u01(rng), phi = kTwoPi * u01(rng),
                    r = std::sqrt(std::max(0.f, 1 - z * z));
        return glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
    };
    const HeightField hf = make_height_field(sm);
    ShadeBatch b;
    b.resize(size_t(points));
    for (int i = 0; i < points; ++i)
        b.set(size_t(i), {3.f * u01(rng) - 1.f, 3.f * u01(rng) - 1.f}, direction(-0.1f), direction(-0.1f));
    std::vector<float> fast(size_t(points) * 3);
    shade_points(sm, hf, b, size_t(points), o, fast.data());
    Agreement a;
    int over = 0;
    for (int i = 0; i < points; ++i) {
        const glm::vec3 want = shade_point(sm, hf, {b.tx[i], b.ty[i]}, {b.vx[i], b.vy[i], b.vz[i]},
                                           {b.lx[i], b.ly[i], b.lz[i]}, o);
        for (int c = 0; c < 3; ++c) {
            const float got = fast[size_t(3 * i + c)];
            EXPECT_TRUE(std::isfinite(got)) << "point " << i;
            const double d = std::abs(double(got) - want[c]);
            a.rms += d * d;
            a.worst = std::max(a.worst, d);
            over += d > 1e-3 + 1e-3 * std::abs(want[c]);
        }
    }
    a.rms = std::sqrt(a.rms / (3.0 * points));
    a.fraction_over = double(over) / (3.0 * points);
    return a;
}

}  // namespace

// Caps shade_points at one kernel for a scope.
struct KernelScope {
    explicit KernelScope(ShadeKernel k) { set_shade_points_kernel(k); }
    ~KernelScope() { set_shade_points_kernel(ShadeKernel::automatic); }
};

// The agreement tests run once per vectorised kernel; on a CPU without the instruction set the test says so
// (skipped) instead of passing without having compared anything.
class ShadeBatchKernel : public ::testing::TestWithParam<ShadeKernel> {
  protected:
    void SetUp() override {
        if (!shade_kernel_available(GetParam()))
            GTEST_SKIP() << "skipped: no " << (GetParam() == ShadeKernel::avx512 ? "AVX-512" : "AVX2");
        scope_.emplace(GetParam());
    }
    std::optional<KernelScope> scope_;
};

INSTANTIATE_TEST_SUITE_P(Kernels, ShadeBatchKernel, ::testing::Values(ShadeKernel::avx2, ShadeKernel::avx512),
                         [](const ::testing::TestParamInfo<ShadeKernel>& i) {
                             return std::string(shade_kernel_name(i.param));
                         });

TEST(ShadeBatch, VectorisedKernelIsChosenWhereTheCpuHasIt) {
    auto sm = build(three_lobe_material());
    ASSERT_TRUE(sm);
#if defined(__x86_64__)
    EXPECT_EQ(shade_kernel_available(ShadeKernel::avx2),
              __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
    if (shade_kernel_available(ShadeKernel::avx512)) {
        EXPECT_EQ(shade_points_kernel(*sm), ShadeKernel::avx512);  // the widest by default
        KernelScope cap(ShadeKernel::avx2);
        EXPECT_EQ(shade_points_kernel(*sm), ShadeKernel::avx2);
    } else if (shade_kernel_available(ShadeKernel::avx2)) {
        EXPECT_EQ(shade_points_kernel(*sm), ShadeKernel::avx2);
    }
    {
        KernelScope cap(ShadeKernel::scalar);
        EXPECT_EQ(shade_points_kernel(*sm), ShadeKernel::scalar);
    }
#endif
    // What the kernel does not model falls back to the scalar path.
    Material tilted = three_lobe_material();
    tilted.tilt.points = {{0.f, 0.f}, {0.5f, 0.7f}, {1.f, 1.f}};
    EXPECT_FALSE(shade_points_vectorised(*build(tilted)));
    Material many = three_lobe_material();
    many.specular_maps.resize(5, test::glossy_lobe(16));
    many.index =
        Map(test::share(test::make_image(64, 64, 5, [](int, int, int c) { return 0.2f + 0.0f * c; })));
    EXPECT_FALSE(shade_points_vectorised(*build(many)));
}

TEST_P(ShadeBatchKernel, AgreesWithShadePointInEveryMesoMode) {
    for (bool packed_lobes : {false, true}) {
        SCOPED_TRACE(packed_lobes ? "lobes interleaved, surface and normal apart"
                                  : "lobes apart, surface and normal interleaved");
        auto sm = build(packed_lobes ? packed_lobes_material() : three_lobe_material());
        ASSERT_TRUE(sm);
        // Both ways of reading the textures are exercised.
        EXPECT_EQ(sm->specular_pack_texture() != nullptr, packed_lobes);
        EXPECT_EQ(sm->surface_normal_texture() != nullptr, !packed_lobes);
        for (MesoMode mode : {MesoMode::flat, MesoMode::normal, MesoMode::pom}) {
            for (bool shadow : {false, true}) {
                PreviewOptions o;
                o.meso.mode = mode;
                o.meso.self_shadow = shadow;
                const Agreement a = compare(*sm, o, 4003, 7u + unsigned(mode) * 2u + shadow);
                SCOPED_TRACE(std::string(meso_mode_name(mode)) + (shadow ? " + shadow" : ""));
                EXPECT_LT(a.rms, 2e-4);
                EXPECT_LT(a.fraction_over, 0.005);
                if (mode != MesoMode::pom) {
                    EXPECT_LT(a.worst, 1e-3);  // no layer choices without parallax
                }
            }
        }
    }
}

TEST(ShadeBatch, KernelTexturesInterleaveTheirSourcesAndFollowRebuilds) {
    Material m = three_lobe_material();
    for (int k = 0; k < 3; ++k)
        m.specular_maps[size_t(k)] = test::glossy_lobe(40, 0.15f + 0.1f * k, 1.f - 0.3f * k);
    auto sm = build(m);
    ASSERT_TRUE(sm);
    const AlignedTexture* sn = sm->surface_normal_texture();
    const AlignedTexture* sp = sm->specular_pack_texture();
    ASSERT_TRUE(sn && sp);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(sn->data()) % 64, 0u);  // one cache line per texel
    ASSERT_EQ(sn->channels(), kSurfaceNormalChannels);
    const Texture& st = sm->surface_texture();
    const Texture& nt = sm->normal_texture();
    for (int y : {0, 17, 63})
        for (int x : {0, 31, 63}) {
            for (int c = 0; c < kSurfaceChannels; ++c) EXPECT_EQ(sn->texel(x, y)[c], st.texel(x, y)[c]);
            for (int c = 0; c < 3; ++c) EXPECT_EQ(sn->texel(x, y)[kSurfaceChannels + c], nt.texel(x, y)[c]);
            EXPECT_EQ(sn->texel(x, y)[kSurfaceNormalChannels - 1], 0.f);
        }
    const auto& tables = sm->specular_tables();
    for (int y : {0, 20, 39})
        for (int x : {0, 13, 39})
            for (int c = 0; c < kSpecularPackChannels; ++c) {
                const size_t k = size_t(c / 3);
                EXPECT_EQ(sp->texel(x, y)[c],
                          k < tables.size() ? tables[k]->texture().texel(x, y)[c % 3] : 0.f);
            }
    // A new height: a new surface + normal texture (the normal changed), the same specular pack.
    Material edited = m;
    edited.height = Map(
        test::share(test::make_image(64, 64, 1, [](int x, int, int) { return 0.2f + 0.01f * float(x); })));
    std::string err;
    auto next = ShadingMaterial::rebuild(sm.get(), edited, err);
    ASSERT_TRUE(next) << err;
    EXPECT_EQ(next->specular_pack_texture(), sp);
    ASSERT_TRUE(next->surface_normal_texture());
    EXPECT_NE(next->surface_normal_texture()->texel(5, 5)[kSurfaceChannels],
              sn->texel(5, 5)[kSurfaceChannels]);
    // Lobes of different sizes, or a height of another size, are read apart.
    EXPECT_FALSE(build(three_lobe_material())->specular_pack_texture());
    EXPECT_FALSE(build(packed_lobes_material())->surface_normal_texture());
}

TEST_P(ShadeBatchKernel, AgreesOnConstantMapsAndOneLobeWithoutIndex) {
    Material m;  // every map a constant, one specular map, no index map
    m.specular_maps.push_back(test::glossy_lobe(16));
    m.rotation = Map(std::vector<float>{1.0f});
    auto sm = build(m);
    ASSERT_TRUE(sm);
    const Agreement a = compare(*sm, PreviewOptions{}, 1001, 3u);
    EXPECT_LT(a.worst, 1e-4);
}

TEST_P(ShadeBatchKernel, ForcedLayersAndTheScalarSwitchGiveTheSameImage) {
    auto sm = build(three_lobe_material());
    ASSERT_TRUE(sm);
    PreviewOptions o;
    o.forced_layers = 48;
    SheetViewport vp;
    vp.view = glm::normalize(glm::vec3(0.5f, 0.2f, 0.6f));
    vp.light = glm::normalize(glm::vec3(-0.6f, 0.1f, 0.4f));
    OIIO::ImageBuf slow;
    std::string err;
    {
        KernelScope scalar(ShadeKernel::scalar);
        ASSERT_TRUE(render_patch(*sm, vp, 61, o, slow, err)) << err;
    }
    set_shade_points_kernel(GetParam());
    {
        OIIO::ImageBuf fast;
        ASSERT_TRUE(render_patch(*sm, vp, 61, o, fast, err)) << err;  // 61: rows end in a partial group
        EXPECT_LT(test::max_abs_diff(fast, slow), 0.05f);
        // idiff-style: nearly every pixel within 1e-3.
        int over = 0;
        for (int y = 0; y < 61; ++y)
            for (int x = 0; x < 61; ++x) {
                float pa[3], pb[3];
                fast.getpixel(x, y, pa, 3);
                slow.getpixel(x, y, pb, 3);
                for (int c = 0; c < 3; ++c) over += std::abs(pa[c] - pb[c]) > 1e-3f;
            }
        EXPECT_LT(over, 61 * 61 * 3 / 200);
    }
}
