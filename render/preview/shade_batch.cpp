// matgraph — render/preview/shade_batch.cpp: shade_point eight points at a time (AVX2 + FMA).
//
// The previews shade ~0.5 Mpixel per frame and the scalar path is bound by the latency of one point's chain
// (normalise, parallax march, footprint, gathers). Eight points per instruction hide that chain. This is the
// same arithmetic as shade_point (render/preview/sheet.cpp), parallax_march and parallax_shadow (pom.cpp) and
// Eq3Brdf::eval_cos (brdf.cpp) with lanes in place of branches; a test holds the two paths together.
// Compiled for AVX2 per function (target attribute) and chosen at run time, so the binary still runs on a CPU
// without AVX2, through the scalar path.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "render/preview/preview.h"
#include "render/tilt.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define MATGRAPH_HAVE_AVX2_KERNEL 1
#include <immintrin.h>
#endif

namespace matgraph::render {

void ShadeBatch::resize(size_t n) {
    for (auto* v : {&tx, &ty, &vx, &vy, &vz, &lx, &ly, &lz}) v->resize(n);
}

namespace {

std::atomic<bool> g_scalar_only{false};

void shade_scalar(const ShadingMaterial& sm, const HeightField& hf, const ShadeBatch& b, const PreviewOptions& o,
                  size_t first, size_t end, float* rgb) {
    for (size_t i = first; i < end; ++i) {
        const glm::vec3 c = shade_point(sm, hf, {b.tx[i], b.ty[i]}, {b.vx[i], b.vy[i], b.vz[i]},
                                        {b.lx[i], b.ly[i], b.lz[i]}, o);
        rgb[3 * i] = c.x, rgb[3 * i + 1] = c.y, rgb[3 * i + 2] = c.z;
    }
}

// The kernel's gathers use 32-bit element offsets.
bool fits_int32(const Texture& t) {
    return double(t.width) * double(t.height) * double(t.channels) < 2147483647.0;
}
bool fits_int32(const AlignedTexture& t) {
    return double(t.width()) * double(t.height()) * double(t.channels()) < 2147483647.0;
}

// The kernel reads whole 4-float vectors at a texel of a 3-channel texture.
bool padded(const Texture& t) {
    return t.pixels.size() >= size_t(t.width) * size_t(t.height) * size_t(t.channels) + 1;
}

}  // namespace

#if MATGRAPH_HAVE_AVX2_KERNEL

namespace {

#define MG_AVX2 __attribute__((target("avx2,fma")))

using V = __m256;
using VI = __m256i;

MG_AVX2 inline V splat(float x) { return _mm256_set1_ps(x); }
MG_AVX2 inline V vmax(V a, V b) { return _mm256_max_ps(a, b); }
MG_AVX2 inline V vmin(V a, V b) { return _mm256_min_ps(a, b); }
MG_AVX2 inline V clamp01(V x) { return vmin(vmax(x, splat(0.f)), splat(1.f)); }
MG_AVX2 inline V select(V mask, V yes, V no) { return _mm256_blendv_ps(no, yes, mask); }
MG_AVX2 inline V gt(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
MG_AVX2 inline V ge(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
MG_AVX2 inline V le(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
MG_AVX2 inline V vand(V a, V b) { return _mm256_and_ps(a, b); }
MG_AVX2 inline V vor(V a, V b) { return _mm256_or_ps(a, b); }
MG_AVX2 inline V vandnot(V a, V b) { return _mm256_andnot_ps(a, b); }  // ~a & b
MG_AVX2 inline bool any(V mask) { return _mm256_movemask_ps(mask) != 0; }
MG_AVX2 inline V fract(V x) { return x - _mm256_floor_ps(x); }
MG_AVX2 inline V load(const float* p) { return _mm256_loadu_ps(p); }
MG_AVX2 inline V finite_or_zero(V x) {
    // |x| < inf is false for NaN and +-inf.
    const V a = _mm256_andnot_ps(splat(-0.f), x);
    return _mm256_and_ps(x, _mm256_cmp_ps(a, splat(INFINITY), _CMP_LT_OQ));
}

// A bilinear footprint of eight points: element offsets (texel index * channels) and fractions.
struct Foot {
    VI i00, i10, i01, i11;
    V fx, fy;
};

// i in [-1, n] -> [0, n): rounding in x - W * floor(x / W) can leave an index one outside the grid.
MG_AVX2 inline VI wrap_once(VI i, VI n) {
    i = _mm256_add_epi32(i, _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), i), n));
    return _mm256_sub_epi32(i, _mm256_andnot_si256(_mm256_cmpgt_epi32(n, i), n));
}

// Element offsets of the four texels (x0|x1, y0|y1) on a grid of row length w, `channels` floats per texel.
MG_AVX2 inline void set_offsets(Foot& f, VI x0, VI x1, VI y0, VI y1, VI w, int channels) {
    const VI c = _mm256_set1_epi32(channels);
    const VI r0 = _mm256_mullo_epi32(y0, w), r1 = _mm256_mullo_epi32(y1, w);
    f.i00 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x0), c);
    f.i10 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x1), c);
    f.i01 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x0), c);
    f.i11 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x1), c);
}

// Wrapped footprint at texel coordinates x = u * W - 0.5, y = (1 - v) * H - 0.5, any (finite) range.
MG_AVX2 inline Foot foot_wrap(V x, V y, int W, int H, int channels) {
    const V fw = splat(float(W)), fh = splat(float(H));
    x = x - fw * _mm256_floor_ps(x * splat(1.f / float(W)));
    y = y - fh * _mm256_floor_ps(y * splat(1.f / float(H)));
    const V x0f = _mm256_floor_ps(x), y0f = _mm256_floor_ps(y);
    Foot f;
    f.fx = x - x0f, f.fy = y - y0f;
    const VI w = _mm256_set1_epi32(W), h = _mm256_set1_epi32(H);
    const VI x0 = wrap_once(_mm256_cvttps_epi32(x0f), w), y0 = wrap_once(_mm256_cvttps_epi32(y0f), h);
    const VI one = _mm256_set1_epi32(1);
    VI x1 = _mm256_add_epi32(x0, one), y1 = _mm256_add_epi32(y0, one);
    x1 = _mm256_andnot_si256(_mm256_cmpeq_epi32(x1, w), x1);  // x0 + 1 == W wraps to 0
    y1 = _mm256_andnot_si256(_mm256_cmpeq_epi32(y1, h), y1);
    set_offsets(f, x0, x1, y0, y1, w, channels);
    return f;
}

// Footprint clamped to the edge texels at (a, b) in [0, 1]^2 (the specular maps: no tiling).
MG_AVX2 inline Foot foot_clamp(V a, V b, int W, int H, int channels) {
    const V x = clamp01(a) * splat(float(W)) - splat(0.5f);
    const V y = (splat(1.f) - clamp01(b)) * splat(float(H)) - splat(0.5f);
    const V x0f = _mm256_floor_ps(x), y0f = _mm256_floor_ps(y);
    Foot f;
    f.fx = x - x0f, f.fy = y - y0f;
    const VI zero = _mm256_setzero_si256(), wm = _mm256_set1_epi32(W - 1), hm = _mm256_set1_epi32(H - 1);
    const VI xa = _mm256_cvttps_epi32(x0f), ya = _mm256_cvttps_epi32(y0f), one = _mm256_set1_epi32(1);
    const VI x0 = _mm256_min_epi32(_mm256_max_epi32(xa, zero), wm), x1 = _mm256_min_epi32(_mm256_max_epi32(_mm256_add_epi32(xa, one), zero), wm);
    const VI y0 = _mm256_min_epi32(_mm256_max_epi32(ya, zero), hm), y1 = _mm256_min_epi32(_mm256_max_epi32(_mm256_add_epi32(ya, one), zero), hm);
    set_offsets(f, x0, x1, y0, y1, _mm256_set1_epi32(W), channels);
    return f;
}

// Hardware gathers cost ~17 cycles each on the machines we measured (AMD Zen 4), more than the arithmetic they
// feed. So texels are read per lane with plain vector loads (a texel's channels are contiguous) and the
// eight lanes transposed into channel vectors.

// Columns of an 8 x 8 block: rows[l] = eight channels of lane l -> cols[c] = channel c of every lane.
MG_AVX2 inline void transpose8(const V rows[8], V cols[8]) {
    const V t0 = _mm256_unpacklo_ps(rows[0], rows[1]), t1 = _mm256_unpackhi_ps(rows[0], rows[1]);
    const V t2 = _mm256_unpacklo_ps(rows[2], rows[3]), t3 = _mm256_unpackhi_ps(rows[2], rows[3]);
    const V t4 = _mm256_unpacklo_ps(rows[4], rows[5]), t5 = _mm256_unpackhi_ps(rows[4], rows[5]);
    const V t6 = _mm256_unpacklo_ps(rows[6], rows[7]), t7 = _mm256_unpackhi_ps(rows[6], rows[7]);
    const V u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
    const V u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
    const V u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
    const V u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
    cols[0] = _mm256_permute2f128_ps(u0, u4, 0x20), cols[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
    cols[2] = _mm256_permute2f128_ps(u2, u6, 0x20), cols[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
    cols[4] = _mm256_permute2f128_ps(u0, u4, 0x31), cols[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
    cols[6] = _mm256_permute2f128_ps(u2, u6, 0x31), cols[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Columns of an 8 x 4 block: rows[l] = four channels of lane l -> cols[c] = channel c of every lane.
MG_AVX2 inline void transpose4(const __m128 rows[8], V cols[4]) {
    V r[4];
    for (int l = 0; l < 4; ++l) r[l] = _mm256_set_m128(rows[l + 4], rows[l]);
    const V t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    const V t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    cols[0] = _mm256_shuffle_ps(t0, t2, 0x44), cols[1] = _mm256_shuffle_ps(t0, t2, 0xEE);
    cols[2] = _mm256_shuffle_ps(t1, t3, 0x44), cols[3] = _mm256_shuffle_ps(t1, t3, 0xEE);
}

// A footprint spilled to scalars, one entry per lane.
struct LaneFoot {
    alignas(32) int i00[8], i10[8], i01[8], i11[8];
    alignas(32) float w00[8], w10[8], w01[8], w11[8];
};

MG_AVX2 inline void spill(const Foot& f, LaneFoot& out) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.i00), f.i00);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.i10), f.i10);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.i01), f.i01);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.i11), f.i11);
    const V one = splat(1.f), gx = one - f.fx, gy = one - f.fy;
    _mm256_store_ps(out.w00, gx * gy);
    _mm256_store_ps(out.w10, f.fx * gy);
    _mm256_store_ps(out.w01, gx * f.fy);
    _mm256_store_ps(out.w11, f.fx * f.fy);
}

// Bilinear blend of 4 contiguous channels of lane l (element offsets in the footprint).
MG_AVX2 inline __m128 blend4(const float* base, const LaneFoot& f, int l) {
    __m128 v = _mm_mul_ps(_mm_set1_ps(f.w00[l]), _mm_loadu_ps(base + f.i00[l]));
    v = _mm_fmadd_ps(_mm_set1_ps(f.w10[l]), _mm_loadu_ps(base + f.i10[l]), v);
    v = _mm_fmadd_ps(_mm_set1_ps(f.w01[l]), _mm_loadu_ps(base + f.i01[l]), v);
    return _mm_fmadd_ps(_mm_set1_ps(f.w11[l]), _mm_loadu_ps(base + f.i11[l]), v);
}

// The same for 8 contiguous channels.
MG_AVX2 inline V blend8(const float* base, const LaneFoot& f, int l) {
    V v = splat(f.w00[l]) * _mm256_loadu_ps(base + f.i00[l]);
    v = _mm256_fmadd_ps(splat(f.w10[l]), _mm256_loadu_ps(base + f.i10[l]), v);
    v = _mm256_fmadd_ps(splat(f.w01[l]), _mm256_loadu_ps(base + f.i01[l]), v);
    return _mm256_fmadd_ps(splat(f.w11[l]), _mm256_loadu_ps(base + f.i11[l]), v);
}

// The height field for the ray marchers (HeightField::sample_texel), read from its padded copy: a footprint
// is two adjacent pairs (x0, x0 + 1) on rows y0 and y0 + 1, with no wrap between them.
struct HeightGrid {
    const float* p;
    V w, hgt, inv_w, inv_h, w_last, h_last, stride;
    int row;  // padded row length
    bool exact;  // (W + 1) * (H + 1) < 2^24: texel indices are exact in float
};

MG_AVX2 inline HeightGrid height_grid(const HeightField& hf) {
    const int W = hf.width, H = hf.height;
    return {hf.padded.data(), splat(float(W)), splat(float(H)), splat(1.f / float(W)), splat(1.f / float(H)),
            splat(float(W - 1)), splat(float(H - 1)), splat(float(W + 1)), W + 1,
            double(W + 1) * double(H + 1) < 16777216.0 && hf.padded.size() >= size_t(W + 1) * size_t(H + 1)};
}

MG_AVX2 inline __m128 load_pair(const float* p) {
    double d;
    std::memcpy(&d, p, sizeof d);  // one 64-bit load; memcpy keeps it free of alignment assumptions
    return _mm_castpd_ps(_mm_set_sd(d));
}

// (h[i], h[i + 1]) of every lane at element offset `off` -> the two as lane vectors.
MG_AVX2 inline void pairs(const float* p, const int* id, int off, V& first, V& second) {
    __m128 lo_a, lo_b, hi_a, hi_b;
    {
        const __m128 q01 = _mm_castpd_ps(_mm_unpacklo_pd(_mm_castps_pd(load_pair(p + id[0] + off)), _mm_castps_pd(load_pair(p + id[1] + off))));
        const __m128 q23 = _mm_castpd_ps(_mm_unpacklo_pd(_mm_castps_pd(load_pair(p + id[2] + off)), _mm_castps_pd(load_pair(p + id[3] + off))));
        lo_a = _mm_shuffle_ps(q01, q23, _MM_SHUFFLE(2, 0, 2, 0));
        lo_b = _mm_shuffle_ps(q01, q23, _MM_SHUFFLE(3, 1, 3, 1));
    }
    {
        const __m128 q45 = _mm_castpd_ps(_mm_unpacklo_pd(_mm_castps_pd(load_pair(p + id[4] + off)), _mm_castps_pd(load_pair(p + id[5] + off))));
        const __m128 q67 = _mm_castpd_ps(_mm_unpacklo_pd(_mm_castps_pd(load_pair(p + id[6] + off)), _mm_castps_pd(load_pair(p + id[7] + off))));
        hi_a = _mm_shuffle_ps(q45, q67, _MM_SHUFFLE(2, 0, 2, 0));
        hi_b = _mm_shuffle_ps(q45, q67, _MM_SHUFFLE(3, 1, 3, 1));
    }
    first = _mm256_set_m128(hi_a, lo_a);
    second = _mm256_set_m128(hi_b, lo_b);
}

// Bilinear height at texel origin (x0, y0) in [0, W-1] x [0, H-1] with fractions (fx, fy).
MG_AVX2 inline V height_pairs(const HeightGrid& g, V x0, V y0, V fx, V fy) {
    alignas(32) int id[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(id), _mm256_cvttps_epi32(y0 * g.stride + x0));
    V a, b, c, d;
    pairs(g.p, id, 0, a, b);
    pairs(g.p, id, g.row, c, d);
    const V top = a + (b - a) * fx, bot = c + (d - c) * fx;
    return top + (bot - top) * fy;
}

// Where every lane's footprint lies inside the grid (no wrap): the common case of a march.
MG_AVX2 inline V height_inside(const HeightGrid& g, V x, V y) {
    const V x0 = _mm256_floor_ps(x), y0 = _mm256_floor_ps(y);
    return height_pairs(g, x0, y0, x - x0, y - y0);
}

// The largest lane, in every lane.
MG_AVX2 inline V lane_max(V v) {
    v = vmax(v, _mm256_permute2f128_ps(v, v, 0x01));
    v = vmax(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
    return vmax(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
}

// True when a march from (x, y) in steps of (sx, sy) keeps every lane inside [0, W) x [0, H) for as long as
// the loop runs, so height_inside may replace height_at for the whole march. Every lane keeps stepping until
// the last one is done, so the bound is the largest layer count `n` over the lanes (ASan found a lane with
// fewer layers walking off the grid). The path is a segment: its ends bound it.
MG_AVX2 inline bool march_inside(const HeightGrid& g, V x, V y, V sx, V sy, V n) {
    const V steps = lane_max(n);
    const V ex = x + sx * steps, ey = y + sy * steps, zero = _mm256_setzero_ps();
    const V lo = vmin(vmin(x, ex), vmin(y, ey));
    const V ok = vand(_mm256_cmp_ps(vmax(x, ex), g.w, _CMP_LT_OQ), _mm256_cmp_ps(vmax(y, ey), g.hgt, _CMP_LT_OQ));
    return _mm256_movemask_ps(vand(ok, _mm256_cmp_ps(lo, zero, _CMP_GE_OQ))) == 0xff;
}

// Any texel coordinates: wrapped first.
MG_AVX2 inline V height_at(const HeightGrid& g, V x, V y) {
    x = x - g.w * _mm256_floor_ps(x * g.inv_w);
    y = y - g.hgt * _mm256_floor_ps(y * g.inv_h);
    // Rounding can leave x at -0 or W: clamp the texel, the fraction then stays within [0, 1].
    const V zero = _mm256_setzero_ps();
    const V x0 = vmin(vmax(_mm256_floor_ps(x), zero), g.w_last), y0 = vmin(vmax(_mm256_floor_ps(y), zero), g.h_last);
    return height_pairs(g, x0, y0, x - x0, y - y0);
}

// Tatarchuk's layer count (adaptive_layers) per lane, as floats.
MG_AVX2 inline V layers_for(const MesoOptions& o, V cos_view, int forced) {
    if (forced > 0) return splat(float(forced));
    const int lo = std::max(1, o.min_layers), hi = std::max(lo, o.max_layers);
    const V c = clamp01(_mm256_andnot_ps(splat(-0.f), cos_view));
    const V x = splat(float(hi)) + (splat(float(lo)) - splat(float(hi))) * c;
    return _mm256_floor_ps(x + splat(0.5f));  // lround of a positive value
}

struct Vec3 {
    V x, y, z;
};
MG_AVX2 inline V dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Everything one frame's kernel calls need, gathered once per batch.
struct Kernel {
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

// Eight consecutive values of `src` from i0 (a short tail repeats its last point).
MG_AVX2 inline V lanes(const std::vector<float>& src, size_t i0, int count, float* scratch) {
    if (count == 8) return load(src.data() + i0);
    for (int j = 0; j < 8; ++j) scratch[j] = src[i0 + size_t(std::min(j, count - 1))];
    return load(scratch);
}

// Eight points: shade_point with lanes.
MG_AVX2 void shade8(const Kernel& k, const ShadeBatch& b, size_t i0, float* rgb, int count) {
    const HeightField& hf = *k.hf;
    const PreviewOptions& o = *k.o;
    const MesoOptions& meso = o.meso;
    float tmp[24];
    V tx = lanes(b.tx, i0, count, tmp), ty = lanes(b.ty, i0, count, tmp);
    const Vec3 v{lanes(b.vx, i0, count, tmp), lanes(b.vy, i0, count, tmp), lanes(b.vz, i0, count, tmp)};
    const Vec3 l{lanes(b.lx, i0, count, tmp), lanes(b.ly, i0, count, tmp), lanes(b.lz, i0, count, tmp)};
    const V zero = splat(0.f), one = splat(1.f);
    const V lit = vand(gt(l.z, zero), gt(v.z, zero));  // a light below the geometric surface lights nothing
    tx = finite_or_zero(tx), ty = finite_or_zero(ty);

    // ---- parallax_march
    const bool pom = meso.mode == MesoMode::pom && hf.has_relief();
    const HeightGrid grid = height_grid(hf);
    V depth_below = zero;
    if (pom) {
        const float W = float(hf.width), H = float(hf.height), r = hf.h_max - hf.h_min;
        const V hmax = splat(hf.h_max), vr = splat(r);
        V px = fract(tx) * splat(W) - splat(0.5f), py = (one - fract(ty)) * splat(H) - splat(0.5f);
        V e_prev = hmax - height_at(grid, px, py);
        V active = vand(lit, gt(e_prev, zero));
        const V vz = vmax(v.z, splat(meso.min_cos));
        const V sx = -v.x / vz * splat(hf.depth * r), sy = -v.y / vz * splat(hf.depth * r);
        const V n = layers_for(meso, v.z, o.forced_layers), inv_n = one / n;
        const V stx = sx * splat(W) * inv_n, sty = -sy * splat(H) * inv_n;
        // Each lane keeps the two layers around its crossing; the secant is solved once after the loop.
        V e_at = zero, e_before = one, f_at = zero;
        const V started = active;
        const bool inside = march_inside(grid, px, py, stx, sty, n);
        for (int i = 1; any(active); ++i) {
            px = px + stx, py = py + sty;
            const V fi = splat(float(i));
            const V f = fi * inv_n;
            const V e = hmax - (inside ? height_inside(grid, px, py) : height_at(grid, px, py)) - vr * f;
            const V hit = vand(active, vor(le(e, zero), ge(fi, n)));
            e_at = select(hit, e, e_at), e_before = select(hit, e_prev, e_before), f_at = select(hit, f, f_at);
            active = vandnot(hit, active);
            e_prev = e;
        }
        const V f_prev = f_at - inv_n;  // the layer before the crossing
        const V denom = e_before - e_at;
        const V a = select(gt(denom, splat(1e-12f)), clamp01(e_before / denom), one);
        const V fh = vand(started, f_prev + (f_at - f_prev) * a);
        tx = tx + sx * fh, ty = ty + sy * fh;
        depth_below = splat(hf.depth * r) * fh;
    }

    // ---- surface_at(hit): one footprint for the surface and, when interleaved with it, the normal
    V ch[kSurfaceNormalChannels];
    if (const AlignedTexture* sn = k.surface_normal) {
        const Foot fs = foot_wrap(fract(tx) * splat(float(sn->width())) - splat(0.5f),
                                  (one - fract(ty)) * splat(float(sn->height())) - splat(0.5f), sn->width(),
                                  sn->height(), kSurfaceNormalChannels);
        const float* sp = sn->data();
        LaneFoot lf;
        spill(fs, lf);
        V lo[8], hi[8];
        for (int j = 0; j < 8; ++j) lo[j] = blend8(sp, lf, j), hi[j] = blend8(sp + 8, lf, j);
        transpose8(lo, ch);
        transpose8(hi, ch + 8);
    } else {
        const Texture& st = *k.surface;
        const Foot fs = foot_wrap(fract(tx) * splat(float(st.width)) - splat(0.5f),
                                  (one - fract(ty)) * splat(float(st.height)) - splat(0.5f), st.width, st.height,
                                  kSurfaceChannels);
        const float* sp = st.pixels.data();
        LaneFoot lf;
        spill(fs, lf);
        V rows[8];
        __m128 tail[8];
        for (int j = 0; j < 8; ++j) rows[j] = blend8(sp, lf, j), tail[j] = blend4(sp + 8, lf, j);
        transpose8(rows, ch);
        transpose4(tail, ch + 8);
    }
    const Vec3 diffuse{vmax(ch[0], zero), vmax(ch[1], zero), vmax(ch[2], zero)};
    const V mask = vmax(ch[3], zero);
    const V r0 = clamp01(ch[4]);
    V rc = ch[5], rs = ch[6];
    {
        const V l2 = rc * rc + rs * rs, ok = gt(l2, splat(1e-12f));
        const V inv = one / _mm256_sqrt_ps(select(ok, l2, one));
        rc = select(ok, rc * inv, one), rs = select(ok, rs * inv, zero);
    }
    V w[kMaxLobesPerPoint];
    for (int j = 0; j < k.lobes; ++j) w[j] = vmax(ch[7 + j], zero);

    Vec3 wo = v, wi = l;
    if (meso.mode != MesoMode::flat) {
        Vec3 n{ch[kSurfaceChannels], ch[kSurfaceChannels + 1], ch[kSurfaceChannels + 2]};
        if (!k.surface_normal) {
            const Texture& nt = *k.normal;
            const Foot fnn = foot_wrap(fract(tx) * splat(float(nt.width)) - splat(0.5f),
                                       (one - fract(ty)) * splat(float(nt.height)) - splat(0.5f), nt.width,
                                       nt.height, 3);
            const float* np = nt.pixels.data();
            V nc[4];
            LaneFoot lf;
            spill(fnn, lf);
            __m128 rows[8];
            for (int j = 0; j < 8; ++j) rows[j] = blend4(np, lf, j);  // the texture is padded for this
            transpose4(rows, nc);
            n = {nc[0], nc[1], nc[2]};
        }
        const V l2 = dot(n, n), ok = vand(gt(l2, splat(1e-12f)), gt(n.z, zero));
        const V inv = one / _mm256_sqrt_ps(select(ok, l2, one));
        n = {select(ok, n.x * inv, zero), select(ok, n.y * inv, zero), select(ok, n.z * inv, one)};
        // T' = normalize(T - (T.N')N'), B' = N' x T'
        Vec3 t{one - n.x * n.x, zero - n.x * n.y, zero - n.x * n.z};
        const V tinv = one / _mm256_sqrt_ps(dot(t, t));
        t = {t.x * tinv, t.y * tinv, t.z * tinv};
        const Vec3 bt{n.y * t.z - n.z * t.y, n.z * t.x - n.x * t.z, n.x * t.y - n.y * t.x};
        wo = {dot(v, t), dot(v, bt), dot(v, n)};
        wi = {dot(l, t), dot(l, bt), dot(l, n)};
    }

    // ---- Eq3Brdf::eval_cos(wo, wi)
    const V wi_up = gt(wi.z, zero);
    const V diff_w = vand(wi_up, vmin(wi.z, one) * splat(0.318309886f));
    Vec3 c{diffuse.x * diff_w, diffuse.y * diff_w, diffuse.z * diff_w};
    const V amp = splat(std::max(k.sm->material().specular_scale, 0.f)) * mask;
    V spec_ok = vand(vand(wi_up, gt(wo.z, zero)), gt(amp, zero));
    if (any(spec_ok) && k.lobes > 0) {
        const V a = vmin(wi.z, one), bb = vmin(wo.z, one);
        Vec3 h{wi.x + wo.x, wi.y + wo.y, wi.z + wo.z};
        const V hl2 = dot(h, h);
        spec_ok = vand(spec_ok, gt(hl2, splat(1e-30f)));
        const V hinv = one / _mm256_sqrt_ps(select(spec_ok, hl2, one));
        h = {h.x * hinv, h.y * hinv, h.z * hinv};
        // Rotation about N (identity tilt): H_RT.
        const V hx = h.x * rc - h.y * rs, hy = h.y * rc + h.x * rs;
        // Parabolic mapping, clamped to the disc.
        const V q = one / (one + vmax(h.z, zero));
        V s = hx * q, t = hy * q;
        const V r2 = s * s + t * t, out = gt(r2, one);
        const V rinv = one / _mm256_sqrt_ps(select(out, r2, one));
        s = select(out, s * rinv, s), t = select(out, t * rinv, t);
        const V ua = (s + one) * splat(0.5f), ub = (t + one) * splat(0.5f);
        // sum_k w_k max(S_k, 0)
        Vec3 sum;
        if (const AlignedTexture* pk = k.spec_pack) {
            // Every map at one footprint: whole packed texels per lane, transposed, then weighted as lanes.
            LaneFoot lf;
            spill(foot_clamp(ua, ub, pk->width(), pk->height(), kSpecularPackChannels), lf);
            const float* pp = pk->data();
            V rows[8];
            __m128 tail[8];
            for (int l = 0; l < 8; ++l) rows[l] = blend8(pp, lf, l), tail[l] = blend4(pp + 8, lf, l);
            V sc[kSpecularPackChannels];
            transpose8(rows, sc);
            transpose4(tail, sc + 8);
            sum = {w[0] * vmax(sc[0], zero), w[0] * vmax(sc[1], zero), w[0] * vmax(sc[2], zero)};
            for (int j = 1; j < k.lobes; ++j) {
                sum.x = _mm256_fmadd_ps(w[j], vmax(sc[3 * j], zero), sum.x);
                sum.y = _mm256_fmadd_ps(w[j], vmax(sc[3 * j + 1], zero), sum.y);
                sum.z = _mm256_fmadd_ps(w[j], vmax(sc[3 * j + 2], zero), sum.z);
            }
        } else {
            // Map by map, accumulated per lane on whole texels, then transposed.
            alignas(32) float wl[kMaxLobesPerPoint][8];
            for (int j = 0; j < k.lobes; ++j) _mm256_store_ps(wl[j], w[j]);
            __m128 acc[8];
            for (int l = 0; l < 8; ++l) acc[l] = _mm_setzero_ps();
            LaneFoot lf;
            for (int j = 0; j < k.lobes; ++j) {
                const Texture& m = *k.spec[j];
                if (j == 0 || !k.spec_same_size) spill(foot_clamp(ua, ub, m.width, m.height, 3), lf);
                const float* mp = m.pixels.data();  // padded for 4-float loads
                for (int l = 0; l < 8; ++l)
                    acc[l] = _mm_fmadd_ps(_mm_set1_ps(wl[j][l]), _mm_max_ps(blend4(mp, lf, l), _mm_setzero_ps()), acc[l]);
            }
            V sc[4];
            transpose4(acc, sc);
            sum = {sc[0], sc[1], sc[2]};
        }
        const V m1 = one - clamp01(dot(wi, h)), m2 = m1 * m1;
        const V F = r0 + (one - r0) * m2 * m2 * m1;
        const V g = a / (a + bb - a * bb);
        const V scale = vand(spec_ok, amp * F * g);
        c = {c.x + finite_or_zero(sum.x * scale), c.y + finite_or_zero(sum.y * scale),
             c.z + finite_or_zero(sum.z * scale)};
    }
    V factor = vand(lit, splat(o.light_intensity));

    // ---- parallax_shadow
    if (pom && meso.self_shadow) {
        const float W = float(hf.width), H = float(hf.height), r = hf.h_max - hf.h_min;
        V active = vand(vand(lit, gt(l.z, zero)), gt(depth_below, zero));
        if (any(active)) {
            const V lz = vmax(l.z, splat(meso.min_cos));
            const V sx = l.x / lz * depth_below, sy = l.y / lz * depth_below;
            const V n = vmax(splat(2.f), _mm256_floor_ps(layers_for(meso, l.z, o.forced_layers) * splat(0.5f)));
            const V inv_n = one / n;
            V px = fract(tx) * splat(W) - splat(0.5f), py = (one - fract(ty)) * splat(H) - splat(0.5f);
            const V stx = sx * splat(W) * inv_n, sty = -sy * splat(H) * inv_n;
            const V below = depth_below * splat(1.f / hf.depth), hmax = splat(hf.h_max);
            const V sharp = splat(meso.shadow_sharpness / r);
            V occlusion = zero;
            const bool inside = march_inside(grid, px, py, stx, sty, n);
            for (int i = 1; any(active); ++i) {
                px = px + stx, py = py + sty;
                const V fi = splat(float(i)), f = fi * inv_n;
                const V rest = vmax(one - f, zero);  // >= 0 also when a fused multiply-add leaves f above 1
                const V surface = hmax - (inside ? height_inside(grid, px, py) : height_at(grid, px, py));
                occlusion = select(active, vmax(occlusion, (below * rest - surface) * rest), occlusion);
                active = vandnot(vor(ge(occlusion * sharp, one), ge(fi, n)), active);
            }
            factor = factor * (one - clamp01(occlusion * sharp));
        }
    }
    c = {finite_or_zero(c.x * factor), finite_or_zero(c.y * factor), finite_or_zero(c.z * factor)};
    _mm256_storeu_ps(tmp, c.x);
    _mm256_storeu_ps(tmp + 8, c.y);
    _mm256_storeu_ps(tmp + 16, c.z);
    float* dst = rgb + 3 * i0;
    for (int j = 0; j < count; ++j) dst[3 * j] = tmp[j], dst[3 * j + 1] = tmp[8 + j], dst[3 * j + 2] = tmp[16 + j];
}

bool cpu_has_avx2() {
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return has;
}

}  // namespace

#endif  // MATGRAPH_HAVE_AVX2_KERNEL

bool shade_points_vectorised(const ShadingMaterial& sm) {
#if MATGRAPH_HAVE_AVX2_KERNEL
    if (g_scalar_only.load(std::memory_order_relaxed) || !cpu_has_avx2()) return false;
    const auto& spec = sm.specular_tables();
    if (!sm.surface_has_weights() || spec.empty() || spec.size() > size_t(kMaxLobesPerPoint)) return false;
    if (sm.tilt() && !sm.tilt()->identity()) return false;
    if (!fits_int32(sm.surface_texture()) || !fits_int32(sm.normal_texture()) || !padded(sm.normal_texture()))
        return false;
    for (const auto& t : spec)
        if (!fits_int32(t->texture()) || !padded(t->texture())) return false;
    return true;
#else
    (void)sm;
    return false;
#endif
}

void set_shade_points_scalar(bool scalar_only) { g_scalar_only.store(scalar_only); }

void shade_points(const ShadingMaterial& sm, const HeightField& hf, const ShadeBatch& b, size_t count,
                  const PreviewOptions& o, float* rgb) {
    const size_t n = std::min(count, b.size());
#if MATGRAPH_HAVE_AVX2_KERNEL
    const bool marches = o.meso.mode == MesoMode::pom && hf.has_relief();
    const bool height_ok = !marches || (double(hf.width + 1) * double(hf.height + 1) < 16777216.0 &&
                                        hf.padded.size() >= size_t(hf.width + 1) * size_t(hf.height + 1) + 1);
    if (height_ok && shade_points_vectorised(sm)) {
        Kernel k{&sm, &hf, &o, &sm.surface_texture(), &sm.normal_texture(), sm.surface_normal_texture(), 0, {}, true,
                 sm.specular_pack_texture()};
        if (k.surface_normal && !fits_int32(*k.surface_normal)) k.surface_normal = nullptr;
        if (k.spec_pack && !fits_int32(*k.spec_pack)) k.spec_pack = nullptr;
        const auto& spec = sm.specular_tables();
        k.lobes = int(spec.size());
        for (int j = 0; j < k.lobes; ++j) {
            k.spec[j] = &spec[size_t(j)]->texture();
            k.spec_same_size &= k.spec[j]->width == k.spec[0]->width && k.spec[j]->height == k.spec[0]->height;
        }
        for (size_t i = 0; i < n; i += 8) shade8(k, b, i, rgb, int(std::min<size_t>(8, n - i)));
        return;
    }
#endif
    shade_scalar(sm, hf, b, o, 0, n, rgb);
}

}  // namespace matgraph::render
