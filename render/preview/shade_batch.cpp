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
    const VI c = _mm256_set1_epi32(channels);
    const VI r0 = _mm256_mullo_epi32(y0, w), r1 = _mm256_mullo_epi32(y1, w);
    f.i00 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x0), c);
    f.i10 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x1), c);
    f.i01 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x0), c);
    f.i11 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x1), c);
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
    const VI w = _mm256_set1_epi32(W), c = _mm256_set1_epi32(channels);
    const VI r0 = _mm256_mullo_epi32(y0, w), r1 = _mm256_mullo_epi32(y1, w);
    f.i00 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x0), c);
    f.i10 = _mm256_mullo_epi32(_mm256_add_epi32(r0, x1), c);
    f.i01 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x0), c);
    f.i11 = _mm256_mullo_epi32(_mm256_add_epi32(r1, x1), c);
    return f;
}

// Channel `k` of a texture through a footprint.
MG_AVX2 inline V gather(const float* base, const Foot& f, int k) {
    const float* p = base + k;
    const V a = _mm256_i32gather_ps(p, f.i00, 4), b = _mm256_i32gather_ps(p, f.i10, 4);
    const V c = _mm256_i32gather_ps(p, f.i01, 4), d = _mm256_i32gather_ps(p, f.i11, 4);
    const V top = a + (b - a) * f.fx, bot = c + (d - c) * f.fx;
    return top + (bot - top) * f.fy;
}

// The height field's texel-coordinate lookup (HeightField::sample_texel).
MG_AVX2 inline V height_at(const HeightField& hf, V x, V y) {
    return gather(hf.h.data(), foot_wrap(x, y, hf.width, hf.height, 1), 0);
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
    int lobes;
    const Texture* spec[kMaxLobesPerPoint];
    bool spec_same_size;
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
    V depth_below = zero;
    if (pom) {
        const float W = float(hf.width), H = float(hf.height), r = hf.h_max - hf.h_min;
        const V hmax = splat(hf.h_max), vr = splat(r);
        V px = fract(tx) * splat(W) - splat(0.5f), py = (one - fract(ty)) * splat(H) - splat(0.5f);
        V e_prev = hmax - height_at(hf, px, py);
        V active = vand(lit, gt(e_prev, zero));
        const V vz = vmax(v.z, splat(meso.min_cos));
        const V sx = -v.x / vz * splat(hf.depth * r), sy = -v.y / vz * splat(hf.depth * r);
        const V n = layers_for(meso, v.z, o.forced_layers), inv_n = one / n;
        const V stx = sx * splat(W) * inv_n, sty = -sy * splat(H) * inv_n;
        V f_prev = zero, fh = zero;
        for (int i = 1; any(active); ++i) {
            px = px + stx, py = py + sty;
            const V fi = splat(float(i));
            const V f = fi * inv_n;
            const V e = hmax - height_at(hf, px, py) - vr * f;
            const V hit = vand(active, vor(le(e, zero), ge(fi, n)));
            const V denom = e_prev - e;
            const V a = select(gt(denom, splat(1e-12f)), clamp01(e_prev / denom), one);
            fh = select(hit, f_prev + (f - f_prev) * a, fh);
            active = vandnot(hit, active);
            e_prev = e, f_prev = f;
        }
        tx = tx + sx * fh, ty = ty + sy * fh;
        depth_below = splat(hf.depth * r) * fh;
    }

    // ---- surface_at(hit) : footprint shared by the surface and (same size) the normal
    const Texture& st = *k.surface;
    const Foot fs = foot_wrap(fract(tx) * splat(float(st.width)) - splat(0.5f),
                              (one - fract(ty)) * splat(float(st.height)) - splat(0.5f), st.width, st.height,
                              kSurfaceChannels);
    const float* sp = st.pixels.data();
    const Vec3 diffuse{vmax(gather(sp, fs, 0), zero), vmax(gather(sp, fs, 1), zero), vmax(gather(sp, fs, 2), zero)};
    const V mask = vmax(gather(sp, fs, 3), zero);
    const V r0 = clamp01(gather(sp, fs, 4));
    V rc = gather(sp, fs, 5), rs = gather(sp, fs, 6);
    {
        const V l2 = rc * rc + rs * rs, ok = gt(l2, splat(1e-12f));
        const V inv = one / _mm256_sqrt_ps(select(ok, l2, one));
        rc = select(ok, rc * inv, one), rs = select(ok, rs * inv, zero);
    }
    V w[kMaxLobesPerPoint];
    for (int j = 0; j < k.lobes; ++j) w[j] = vmax(gather(sp, fs, 7 + j), zero);

    Vec3 wo = v, wi = l;
    if (meso.mode != MesoMode::flat) {
        const Texture& nt = *k.normal;
        // Element offsets differ by channel count, so the normal gets its own footprint (same fractions).
        const Foot fnn = foot_wrap(fract(tx) * splat(float(nt.width)) - splat(0.5f),
                                   (one - fract(ty)) * splat(float(nt.height)) - splat(0.5f), nt.width, nt.height, 3);
        const float* np = nt.pixels.data();
        Vec3 n{gather(np, fnn, 0), gather(np, fnn, 1), gather(np, fnn, 2)};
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
        Vec3 sum{zero, zero, zero};
        Foot fsp = foot_clamp(ua, ub, k.spec[0]->width, k.spec[0]->height, 3);
        for (int j = 0; j < k.lobes; ++j) {
            const Texture& m = *k.spec[j];
            if (j > 0 && !k.spec_same_size) fsp = foot_clamp(ua, ub, m.width, m.height, 3);
            const float* mp = m.pixels.data();
            sum.x = sum.x + w[j] * vmax(gather(mp, fsp, 0), zero);
            sum.y = sum.y + w[j] * vmax(gather(mp, fsp, 1), zero);
            sum.z = sum.z + w[j] * vmax(gather(mp, fsp, 2), zero);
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
            for (int i = 1; any(active); ++i) {
                px = px + stx, py = py + sty;
                const V fi = splat(float(i)), f = fi * inv_n;
                const V rest = vmax(one - f, zero);  // >= 0 also when a fused multiply-add leaves f above 1
                const V surface = hmax - height_at(hf, px, py);
                occlusion = select(active, vmax(occlusion, (below * rest - surface) * rest), occlusion);
                active = vandnot(vor(ge(occlusion * sharp, one), ge(fi, n)), active);
            }
            factor = factor * (one - clamp01(occlusion * sharp));
        }
    }
    c = {finite_or_zero(c.x * factor), finite_or_zero(c.y * factor), finite_or_zero(c.z * factor)};
    float out[24];
    _mm256_storeu_ps(tmp, c.x);
    _mm256_storeu_ps(tmp + 8, c.y);
    _mm256_storeu_ps(tmp + 16, c.z);
    for (int j = 0; j < count; ++j) out[3 * j] = tmp[j], out[3 * j + 1] = tmp[8 + j], out[3 * j + 2] = tmp[16 + j];
    std::copy(out, out + 3 * count, rgb + 3 * i0);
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
    if (!fits_int32(sm.surface_texture()) || !fits_int32(sm.normal_texture())) return false;
    for (const auto& t : spec)
        if (!fits_int32(t->texture())) return false;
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
    if (shade_points_vectorised(sm) && double(hf.width) * hf.height < 2147483647.0) {
        Kernel k{&sm, &hf, &o, &sm.surface_texture(), &sm.normal_texture(), 0, {}, true};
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
