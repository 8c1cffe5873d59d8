// matgraph — render/preview/shade_batch.cpp: shade_point many points at a time (AVX-512 or AVX2 + FMA).
//
// The previews shade ~0.5 Mpixel per frame and the scalar path is bound by the latency of one point's chain
// (normalise, parallax march, footprint, texel reads). Lanes hide that chain: sixteen points per instruction
// with AVX-512, eight with AVX2. One kernel source (shade_kernel.inl) is compiled once per instruction set,
// each under its own target pragma, against a lane type defined here; the CPU is checked at run time, so the
// binary still runs on a CPU without either set, through the scalar path.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>

#include "render/preview/preview.h"
#include "render/tilt.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define MATGRAPH_HAVE_X86_KERNELS 1
#include <immintrin.h>
#endif

namespace matgraph::render {

void ShadeBatch::resize(size_t n) {
    for (auto* v : {&tx, &ty, &vx, &vy, &vz, &lx, &ly, &lz}) v->resize(n);
}

namespace {

std::atomic<ShadeKernel> g_forced{ShadeKernel::automatic};

void shade_scalar(const ShadingMaterial& sm, const HeightField& hf, const ShadeBatch& b,
                  const PreviewOptions& o, size_t first, size_t end, float* rgb) {
    for (size_t i = first; i < end; ++i) {
        const glm::vec3 c = shade_point(sm, hf, {b.tx[i], b.ty[i]}, {b.vx[i], b.vy[i], b.vz[i]},
                                        {b.lx[i], b.ly[i], b.lz[i]}, o);
        rgb[3 * i] = c.x, rgb[3 * i + 1] = c.y, rgb[3 * i + 2] = c.z;
    }
}

// The kernel's texel offsets are 32-bit.
bool fits_int32(double width, double height, double channels) {
    return width * height * channels < 2147483647.0;
}
bool fits_int32(const Texture& t) {
    return fits_int32(t.width, t.height, t.channels);
}
bool fits_int32(const AlignedTexture& t) {
    return fits_int32(t.width(), t.height(), t.channels());
}

// The kernel reads whole 4-float vectors at a texel of a 3-channel texture.
bool padded(const Texture& t) {
    return t.pixels.size() >= size_t(t.width) * size_t(t.height) * size_t(t.channels) + 1;
}

// Everything one frame's kernel calls need, gathered once per batch.
struct KernelInputs {
    const ShadingMaterial* sm;
    const HeightField* hf;
    const PreviewOptions* o;
    const Texture* surface;
    const Texture* normal;
    const AlignedTexture* surface_normal;  // surface + normal interleaved, or null: read the two apart
    int lobes;
    const Texture* spec[kMaxLobesPerPoint];
    bool spec_same_size;
    const AlignedTexture* spec_pack;  // every specular map interleaved, or null: read them one by one
};

// A bilinear footprint of N lanes spilled to scalars, one entry per lane: texel element offsets and weights.
template <int N>
struct LaneFootprint {
    alignas(64) int i00[N], i10[N], i01[N], i11[N];
    alignas(64) float w00[N], w10[N], w01[N], w11[N];
};

}  // namespace

#if MATGRAPH_HAVE_X86_KERNELS

// Target regions: GCC takes a pragma; Clang applies an attribute to every function in the region.
#if defined(__clang__)
#define MG_TARGET_BEGIN_AVX2 \
    _Pragma("clang attribute push(__attribute__((target(\"avx2,fma\"))), apply_to = function)")
// clang-format off (_Pragma takes one string literal: no line break inside it)
#define MG_TARGET_BEGIN_AVX512 _Pragma("clang attribute push(__attribute__((target(\"avx2,fma,avx512f,avx512vl,avx512dq,avx512bw\"))), apply_to = function)")
// clang-format on
#define MG_TARGET_END _Pragma("clang attribute pop")
#define MG_TARGET_END_AVX512 MG_TARGET_END
#else
#define MG_TARGET_BEGIN_AVX2 _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,fma\")")
// GCC 12's AVX-512 intrinsics start from deliberately undefined vectors, which -Wuninitialized reports.
#define MG_TARGET_BEGIN_AVX512                                                                         \
    _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,fma,avx512f,avx512vl,avx512dq,avx512bw\")") \
        _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"")           \
            _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"")
#define MG_TARGET_END_AVX512 _Pragma("GCC diagnostic pop") _Pragma("GCC pop_options")
#define MG_TARGET_END _Pragma("GCC pop_options")
#endif

#define MG_INLINE inline __attribute__((always_inline))

MG_TARGET_BEGIN_AVX2
namespace {
namespace avx2 {

// Rows of eight lanes -> channel vectors; also the halves of the AVX-512 transposes.
// rows[l] = eight channels of lane l -> cols[c] = channel c of every lane.
inline void transpose8x8(const __m256* rows, __m256* cols) {
    const __m256 t0 = _mm256_unpacklo_ps(rows[0], rows[1]), t1 = _mm256_unpackhi_ps(rows[0], rows[1]);
    const __m256 t2 = _mm256_unpacklo_ps(rows[2], rows[3]), t3 = _mm256_unpackhi_ps(rows[2], rows[3]);
    const __m256 t4 = _mm256_unpacklo_ps(rows[4], rows[5]), t5 = _mm256_unpackhi_ps(rows[4], rows[5]);
    const __m256 t6 = _mm256_unpacklo_ps(rows[6], rows[7]), t7 = _mm256_unpackhi_ps(rows[6], rows[7]);
    const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
    const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
    const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
    const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
    cols[0] = _mm256_permute2f128_ps(u0, u4, 0x20), cols[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
    cols[2] = _mm256_permute2f128_ps(u2, u6, 0x20), cols[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
    cols[4] = _mm256_permute2f128_ps(u0, u4, 0x31), cols[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
    cols[6] = _mm256_permute2f128_ps(u2, u6, 0x31), cols[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// rows[l] = four channels of lane l (eight lanes) -> cols[c] = channel c of every lane.
inline void transpose8x4(const __m128* rows, __m256* cols) {
    __m256 r[4];
    for (int l = 0; l < 4; ++l) r[l] = _mm256_set_m128(rows[l + 4], rows[l]);
    const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    cols[0] = _mm256_shuffle_ps(t0, t2, 0x44), cols[1] = _mm256_shuffle_ps(t0, t2, 0xEE);
    cols[2] = _mm256_shuffle_ps(t1, t3, 0x44), cols[3] = _mm256_shuffle_ps(t1, t3, 0xEE);
}

// Eight lanes; masks are all-ones lanes.
struct S {
    static constexpr int N = 8;
    static constexpr bool kRows16 = false;  // sixteen channels are two eight-wide rows
    using V = __m256;
    using VI = __m256i;
    using M = __m256;
    static V zero() { return _mm256_setzero_ps(); }
    static V splat(float x) { return _mm256_set1_ps(x); }
    static V load(const float* p) { return _mm256_loadu_ps(p); }
    static void store(float* p, V v) { _mm256_storeu_ps(p, v); }
    static V floor(V x) { return _mm256_floor_ps(x); }
    static V sqrt(V x) { return _mm256_sqrt_ps(x); }
    static V fmadd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
    static V min(V a, V b) { return _mm256_min_ps(a, b); }
    static V max(V a, V b) { return _mm256_max_ps(a, b); }
    static V abs(V x) { return _mm256_andnot_ps(_mm256_set1_ps(-0.f), x); }
    static float hmax(V v) {
        v = max(v, _mm256_permute2f128_ps(v, v, 0x01));
        v = max(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
        return _mm256_cvtss_f32(max(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1))));
    }
    static M gt(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    static M ge(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    static M le(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
    static M lt(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    static M m_and(M a, M b) { return _mm256_and_ps(a, b); }
    static M m_or(M a, M b) { return _mm256_or_ps(a, b); }
    static M m_andnot(M a, M b) { return _mm256_andnot_ps(a, b); }  // ~a & b
    static bool any(M m) { return _mm256_movemask_ps(m) != 0; }
    static bool all(M m) { return _mm256_movemask_ps(m) == 0xff; }
    static V select(M m, V yes, V no) { return _mm256_blendv_ps(no, yes, m); }
    static V zero_unless(M m, V v) { return _mm256_and_ps(m, v); }
    static VI cvtt(V x) { return _mm256_cvttps_epi32(x); }
    static VI isplat(int x) { return _mm256_set1_epi32(x); }
    static VI iadd(VI a, VI b) { return _mm256_add_epi32(a, b); }
    static VI isub(VI a, VI b) { return _mm256_sub_epi32(a, b); }
    static VI imul(VI a, VI b) { return _mm256_mullo_epi32(a, b); }
    static VI ishl2(VI a) { return _mm256_slli_epi32(a, 2); }
    static VI imin(VI a, VI b) { return _mm256_min_epi32(a, b); }
    static VI imax(VI a, VI b) { return _mm256_max_epi32(a, b); }
    static VI igt(VI a, VI b) { return _mm256_cmpgt_epi32(a, b); }
    static VI ieq(VI a, VI b) { return _mm256_cmpeq_epi32(a, b); }
    static VI iselect(VI m, VI yes, VI no) { return _mm256_blendv_epi8(no, yes, m); }
    static void istore(int* p, VI v) { _mm256_store_si256(reinterpret_cast<__m256i*>(p), v); }
    static void transpose8(const __m256* rows, V* cols) { transpose8x8(rows, cols); }
    static void transpose4(const __m128* rows, V* cols) { transpose8x4(rows, cols); }
};

#include "render/preview/shade_kernel.inl"

}  // namespace avx2
}  // namespace
MG_TARGET_END

MG_TARGET_BEGIN_AVX512
namespace {
namespace avx512 {

inline __m512 join(__m256 lo, __m256 hi) {
    return _mm512_insertf32x8(_mm512_castps256_ps512(lo), hi, 1);
}

// rows[l] = sixteen channels of lane l -> cols[c] = channel c of every lane. Within 128-bit blocks as the
// eight-lane transpose, then the blocks of four rows' results transposed as 4 x 4 blocks.
MG_INLINE void transpose16x16(const __m512* rows, __m512* cols) {
    __m512 t[16], u[16];
    for (int i = 0; i < 8; ++i) {
        t[2 * i] = _mm512_unpacklo_ps(rows[2 * i], rows[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(rows[2 * i], rows[2 * i + 1]);
    }
    for (int i = 0; i < 4; ++i) {
        u[4 * i] = _mm512_shuffle_ps(t[4 * i], t[4 * i + 2], 0x44);
        u[4 * i + 1] = _mm512_shuffle_ps(t[4 * i], t[4 * i + 2], 0xEE);
        u[4 * i + 2] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0x44);
        u[4 * i + 3] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0xEE);
    }
    // u[4i + j], block b = lanes 4i..4i+3 of channel 4b + j.
    for (int j = 0; j < 4; ++j) {
        const __m512 v0 = _mm512_shuffle_f32x4(u[j], u[4 + j], 0x88),
                     v1 = _mm512_shuffle_f32x4(u[j], u[4 + j], 0xDD);
        const __m512 v2 = _mm512_shuffle_f32x4(u[8 + j], u[12 + j], 0x88),
                     v3 = _mm512_shuffle_f32x4(u[8 + j], u[12 + j], 0xDD);
        cols[j] = _mm512_shuffle_f32x4(v0, v2, 0x88);
        cols[8 + j] = _mm512_shuffle_f32x4(v0, v2, 0xDD);
        cols[4 + j] = _mm512_shuffle_f32x4(v1, v3, 0x88);
        cols[12 + j] = _mm512_shuffle_f32x4(v1, v3, 0xDD);
    }
}

// Bilinear blend of 16 contiguous channels of lane l.
MG_INLINE __m512 blend16(const float* base, const LaneFootprint<16>& f, int l) {
    __m512 v = _mm512_mul_ps(_mm512_set1_ps(f.w00[l]), _mm512_loadu_ps(base + f.i00[l]));
    v = _mm512_fmadd_ps(_mm512_set1_ps(f.w10[l]), _mm512_loadu_ps(base + f.i10[l]), v);
    v = _mm512_fmadd_ps(_mm512_set1_ps(f.w01[l]), _mm512_loadu_ps(base + f.i01[l]), v);
    return _mm512_fmadd_ps(_mm512_set1_ps(f.w11[l]), _mm512_loadu_ps(base + f.i11[l]), v);
}

// Sixteen lanes; masks are bit masks.
struct S {
    static constexpr int N = 16;
    static constexpr bool kRows16 = true;
    // Sixteen channels per lane in one vector (the texture holds 16 floats past any texel it is read at).
    MG_INLINE static void read16(const float* base, const LaneFootprint<16>& lf, __m512* cols) {
        __m512 rows[16];
        for (int l = 0; l < 16; ++l) rows[l] = blend16(base, lf, l);
        transpose16x16(rows, cols);
    }
    using V = __m512;
    using VI = __m512i;
    using M = __mmask16;
    static V zero() { return _mm512_setzero_ps(); }
    static V splat(float x) { return _mm512_set1_ps(x); }
    static V load(const float* p) { return _mm512_loadu_ps(p); }
    static void store(float* p, V v) { _mm512_storeu_ps(p, v); }
    static V floor(V x) { return _mm512_roundscale_ps(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
    static V sqrt(V x) { return _mm512_sqrt_ps(x); }
    static V fmadd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
    static V min(V a, V b) { return _mm512_min_ps(a, b); }
    static V max(V a, V b) { return _mm512_max_ps(a, b); }
    static V abs(V x) { return _mm512_abs_ps(x); }
    static float hmax(V v) { return _mm512_reduce_max_ps(v); }
    static M gt(V a, V b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    static M ge(V a, V b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    static M le(V a, V b) { return _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ); }
    static M lt(V a, V b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    static M m_and(M a, M b) { return M(a & b); }
    static M m_or(M a, M b) { return M(a | b); }
    static M m_andnot(M a, M b) { return M(~a & b); }
    static bool any(M m) { return m != 0; }
    static bool all(M m) { return m == 0xffff; }
    static V select(M m, V yes, V no) { return _mm512_mask_blend_ps(m, no, yes); }
    static V zero_unless(M m, V v) { return _mm512_maskz_mov_ps(m, v); }
    static VI cvtt(V x) { return _mm512_cvttps_epi32(x); }
    static VI isplat(int x) { return _mm512_set1_epi32(x); }
    static VI iadd(VI a, VI b) { return _mm512_add_epi32(a, b); }
    static VI isub(VI a, VI b) { return _mm512_sub_epi32(a, b); }
    static VI imul(VI a, VI b) { return _mm512_mullo_epi32(a, b); }
    static VI ishl2(VI a) { return _mm512_slli_epi32(a, 2); }
    static VI imin(VI a, VI b) { return _mm512_min_epi32(a, b); }
    static VI imax(VI a, VI b) { return _mm512_max_epi32(a, b); }
    static M igt(VI a, VI b) { return _mm512_cmpgt_epi32_mask(a, b); }
    static M ieq(VI a, VI b) { return _mm512_cmpeq_epi32_mask(a, b); }
    static VI iselect(M m, VI yes, VI no) { return _mm512_mask_blend_epi32(m, no, yes); }
    static void istore(int* p, VI v) { _mm512_store_si512(p, v); }
    // The lane halves go through the eight-lane transposes and are joined.
    static void transpose8(const __m256* rows, V* cols) {
        __m256 lo[8], hi[8];
        avx2::transpose8x8(rows, lo);
        avx2::transpose8x8(rows + 8, hi);
        for (int c = 0; c < 8; ++c) cols[c] = join(lo[c], hi[c]);
    }
    static void transpose4(const __m128* rows, V* cols) {
        __m256 lo[4], hi[4];
        avx2::transpose8x4(rows, lo);
        avx2::transpose8x4(rows + 8, hi);
        for (int c = 0; c < 4; ++c) cols[c] = join(lo[c], hi[c]);
    }
};

#include "render/preview/shade_kernel.inl"

}  // namespace avx512
}  // namespace
MG_TARGET_END_AVX512

namespace {
bool cpu_has_avx2() {
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return has;
}
bool cpu_has_avx512() {
    static const bool has = cpu_has_avx2() && __builtin_cpu_supports("avx512f") &&
                            __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
                            __builtin_cpu_supports("avx512bw");
    return has;
}
}  // namespace

#endif  // MATGRAPH_HAVE_X86_KERNELS

const char* shade_kernel_name(ShadeKernel k) {
    switch (k) {
        case ShadeKernel::automatic:
            return "automatic";
        case ShadeKernel::scalar:
            return "scalar";
        case ShadeKernel::avx2:
            return "avx2";
        case ShadeKernel::avx512:
            return "avx512";
    }
    return "?";
}

bool shade_kernel_available(ShadeKernel k) {
    switch (k) {
        case ShadeKernel::automatic:
        case ShadeKernel::scalar:
            return true;
#if MATGRAPH_HAVE_X86_KERNELS
        case ShadeKernel::avx2:
            return cpu_has_avx2();
        case ShadeKernel::avx512:
            return cpu_has_avx512();
#else
        default:
            return false;
#endif
    }
    return false;
}

ShadeKernel shade_points_kernel(const ShadingMaterial& sm) {
    const ShadeKernel forced = g_forced.load(std::memory_order_relaxed);
    if (forced == ShadeKernel::scalar) return ShadeKernel::scalar;
    const auto& spec = sm.specular_tables();
    if (!sm.surface_has_weights() || spec.empty() || spec.size() > size_t(kMaxLobesPerPoint))
        return ShadeKernel::scalar;
    if (sm.tilt() && !sm.tilt()->identity()) return ShadeKernel::scalar;
    if (!fits_int32(sm.surface_texture()) || !fits_int32(sm.normal_texture()) || !padded(sm.normal_texture()))
        return ShadeKernel::scalar;
    for (const auto& t : spec)
        if (!fits_int32(t->texture()) || !padded(t->texture())) return ShadeKernel::scalar;
    if (forced != ShadeKernel::avx2 && shade_kernel_available(ShadeKernel::avx512))
        return ShadeKernel::avx512;
    if (shade_kernel_available(ShadeKernel::avx2)) return ShadeKernel::avx2;
    return ShadeKernel::scalar;
}

bool shade_points_vectorised(const ShadingMaterial& sm) {
    return shade_points_kernel(sm) != ShadeKernel::scalar;
}

void set_shade_points_kernel(ShadeKernel k) {
    g_forced.store(k);
}

void set_shade_points_scalar(bool scalar_only) {
    set_shade_points_kernel(scalar_only ? ShadeKernel::scalar : ShadeKernel::automatic);
}

void shade_points(const ShadingMaterial& sm, const HeightField& hf, const ShadeBatch& b, size_t count,
                  const PreviewOptions& o, float* rgb) {
    const size_t n = std::min(count, b.size());
    const ShadeKernel kernel = shade_points_kernel(sm);
    const bool marches = moves_surface(o.meso.mode) && hf.has_relief();
    // The march indexes quads as float texel numbers (exact below 2^24) times four in 32 bits.
    const bool height_ok = !marches || (double(hf.width) * double(hf.height) < 16777216.0 &&
                                        hf.quads.size() == size_t(hf.width) * size_t(hf.height) * 4);
    if (kernel == ShadeKernel::scalar || !height_ok) return shade_scalar(sm, hf, b, o, 0, n, rgb);
    KernelInputs k{
        &sm, &hf, &o,   &sm.surface_texture(),     &sm.normal_texture(), sm.surface_normal_texture(),
        0,   {},  true, sm.specular_pack_texture()};
    if (k.surface_normal && !fits_int32(*k.surface_normal)) k.surface_normal = nullptr;
    if (k.spec_pack && !fits_int32(*k.spec_pack)) k.spec_pack = nullptr;
    const auto& spec = sm.specular_tables();
    k.lobes = int(spec.size());
    for (int j = 0; j < k.lobes; ++j) {
        k.spec[j] = &spec[size_t(j)]->texture();
        k.spec_same_size &= k.spec[j]->width == k.spec[0]->width && k.spec[j]->height == k.spec[0]->height;
    }
#if MATGRAPH_HAVE_X86_KERNELS
    if (kernel == ShadeKernel::avx512) return avx512::shade_all(k, b, n, rgb);
    return avx2::shade_all(k, b, n, rgb);
#else
    shade_scalar(sm, hf, b, o, 0, n, rgb);
#endif
}

}  // namespace matgraph::render
