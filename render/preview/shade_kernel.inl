// matgraph — render/preview/shade_kernel.inl: shade_point on S::N points at a time, for one instruction set.
//
// Included once per instruction set by shade_batch.cpp, inside a namespace that defines the lane type `S`
// (AVX2: 8 lanes, AVX-512: 16) and under that set's target pragma, so one source gives every kernel. No
// includes and no include guard on purpose: the includer provides everything, MG_INLINE included (forced
// inlining: a call with vector arguments costs more than most of these helpers).
//
// The arithmetic is shade_point's (render/preview/sheet.cpp), parallax_march's and parallax_shadow's
// (pom.cpp) and Eq3Brdf::eval_cos's (brdf.cpp) with lanes in place of branches; a test holds the two paths
// together. Texels are read per lane with plain vector loads (a texel's channels are contiguous) and the
// lanes transposed into channel vectors: hardware gathers measured slower than the loads and shuffles they
// replace.

using V = S::V;
using VI = S::VI;
using M = S::M;
constexpr int N = S::N;

MG_INLINE V splat(float x) {
    return S::splat(x);
}
MG_INLINE V fract(V x) {
    return x - S::floor(x);
}
MG_INLINE V clamp01(V x) {
    return S::min(S::max(x, S::zero()), splat(1.f));
}
MG_INLINE V finite_or_zero(V x) {
    return S::zero_unless(S::lt(S::abs(x), splat(INFINITY)), x);
}

// A bilinear footprint of N points: element offsets (texel index * channels) and fractions.
struct Foot {
    VI i00, i10, i01, i11;
    V fx, fy;
};

// i in [-1, n] -> [0, n): rounding in x - W * floor(x / W) can leave an index one outside the grid.
MG_INLINE VI wrap_once(VI i, VI n) {
    i = S::iselect(S::igt(S::isplat(0), i), S::iadd(i, n), i);
    return S::iselect(S::igt(n, i), i, S::isub(i, n));
}

// Element offsets of the four texels (x0|x1, y0|y1) on a grid of row length w, `channels` floats per texel.
MG_INLINE void set_offsets(Foot& f, VI x0, VI x1, VI y0, VI y1, VI w, int channels) {
    const VI c = S::isplat(channels);
    const VI r0 = S::imul(y0, w), r1 = S::imul(y1, w);
    f.i00 = S::imul(S::iadd(r0, x0), c);
    f.i10 = S::imul(S::iadd(r0, x1), c);
    f.i01 = S::imul(S::iadd(r1, x0), c);
    f.i11 = S::imul(S::iadd(r1, x1), c);
}

// Wrapped footprint at texel coordinates x = u * W - 0.5, y = (1 - v) * H - 0.5, any (finite) range.
MG_INLINE Foot foot_wrap(V x, V y, int W, int H, int channels) {
    const V fw = splat(float(W)), fh = splat(float(H));
    x = x - fw * S::floor(x * splat(1.f / float(W)));
    y = y - fh * S::floor(y * splat(1.f / float(H)));
    const V x0f = S::floor(x), y0f = S::floor(y);
    Foot f;
    f.fx = x - x0f, f.fy = y - y0f;
    const VI w = S::isplat(W), h = S::isplat(H), zero = S::isplat(0), one = S::isplat(1);
    const VI x0 = wrap_once(S::cvtt(x0f), w), y0 = wrap_once(S::cvtt(y0f), h);
    VI x1 = S::iadd(x0, one), y1 = S::iadd(y0, one);
    x1 = S::iselect(S::ieq(x1, w), zero, x1);  // x0 + 1 == W wraps to 0
    y1 = S::iselect(S::ieq(y1, h), zero, y1);
    set_offsets(f, x0, x1, y0, y1, w, channels);
    return f;
}

// Footprint clamped to the edge texels at (a, b) in [0, 1]^2 (the specular maps: no tiling).
MG_INLINE Foot foot_clamp(V a, V b, int W, int H, int channels) {
    const V x = clamp01(a) * splat(float(W)) - splat(0.5f);
    const V y = (splat(1.f) - clamp01(b)) * splat(float(H)) - splat(0.5f);
    const V x0f = S::floor(x), y0f = S::floor(y);
    Foot f;
    f.fx = x - x0f, f.fy = y - y0f;
    const VI zero = S::isplat(0), wm = S::isplat(W - 1), hm = S::isplat(H - 1), one = S::isplat(1);
    const VI xa = S::cvtt(x0f), ya = S::cvtt(y0f);
    const VI x0 = S::imin(S::imax(xa, zero), wm), x1 = S::imin(S::imax(S::iadd(xa, one), zero), wm);
    const VI y0 = S::imin(S::imax(ya, zero), hm), y1 = S::imin(S::imax(S::iadd(ya, one), zero), hm);
    set_offsets(f, x0, x1, y0, y1, S::isplat(W), channels);
    return f;
}

using LaneFoot = LaneFootprint<N>;

MG_INLINE void spill(const Foot& f, LaneFoot& out) {
    S::istore(out.i00, f.i00), S::istore(out.i10, f.i10), S::istore(out.i01, f.i01),
        S::istore(out.i11, f.i11);
    const V one = splat(1.f), gx = one - f.fx, gy = one - f.fy;
    S::store(out.w00, gx * gy), S::store(out.w10, f.fx * gy), S::store(out.w01, gx * f.fy);
    S::store(out.w11, f.fx * f.fy);
}

// Bilinear blend of 4 contiguous channels of lane l (element offsets in the footprint).
MG_INLINE __m128 blend4(const float* base, const LaneFoot& f, int l) {
    __m128 v = _mm_mul_ps(_mm_set1_ps(f.w00[l]), _mm_loadu_ps(base + f.i00[l]));
    v = _mm_fmadd_ps(_mm_set1_ps(f.w10[l]), _mm_loadu_ps(base + f.i10[l]), v);
    v = _mm_fmadd_ps(_mm_set1_ps(f.w01[l]), _mm_loadu_ps(base + f.i01[l]), v);
    return _mm_fmadd_ps(_mm_set1_ps(f.w11[l]), _mm_loadu_ps(base + f.i11[l]), v);
}

// The same for 8 contiguous channels.
MG_INLINE __m256 blend8(const float* base, const LaneFoot& f, int l) {
    __m256 v = _mm256_mul_ps(_mm256_set1_ps(f.w00[l]), _mm256_loadu_ps(base + f.i00[l]));
    v = _mm256_fmadd_ps(_mm256_set1_ps(f.w10[l]), _mm256_loadu_ps(base + f.i10[l]), v);
    v = _mm256_fmadd_ps(_mm256_set1_ps(f.w01[l]), _mm256_loadu_ps(base + f.i01[l]), v);
    return _mm256_fmadd_ps(_mm256_set1_ps(f.w11[l]), _mm256_loadu_ps(base + f.i11[l]), v);
}

// Channels [0, 8 * groups + 4 * tail) of every lane at footprint lf, as channel vectors.
template <int Groups8, bool Tail4>
MG_INLINE void read_channels(const float* base, const LaneFoot& lf, V* cols) {
    for (int g = 0; g < Groups8; ++g) {
        __m256 rows[N];
        for (int l = 0; l < N; ++l) rows[l] = blend8(base + 8 * g, lf, l);
        S::transpose8(rows, cols + 8 * g);
    }
    if constexpr (Tail4) {
        __m128 rows[N];
        for (int l = 0; l < N; ++l) rows[l] = blend4(base + 8 * Groups8, lf, l);
        S::transpose4(rows, cols + 8 * Groups8);
    }
}

// Sixteen channels of every lane: through the lane type's own sixteen-wide rows where it has them.
template <class T = S>
MG_INLINE void read_channels16(const float* base, const LaneFoot& lf, V* cols) {
    if constexpr (T::kRows16)
        T::read16(base, lf, cols);
    else
        read_channels<2, false>(base, lf, cols);
}

// The height field for the ray marchers (HeightField::sample_texel), read from its footprint quads: one
// 4-float load per lane and a transpose give the four corners of every lane.
struct HeightGrid {
    const float* quads;
    V w, hgt, inv_w, inv_h, w_last, h_last;
};

MG_INLINE HeightGrid height_grid(const HeightField& hf) {
    const int W = hf.width, H = hf.height;
    return {hf.quads.data(),       splat(float(W)),     splat(float(H)),    splat(1.f / float(W)),
            splat(1.f / float(H)), splat(float(W - 1)), splat(float(H - 1))};
}

// Bilinear height at texel origin (x0, y0) in [0, W-1] x [0, H-1] with fractions (fx, fy).
MG_INLINE V height_quads(const HeightGrid& g, V x0, V y0, V fx, V fy) {
    alignas(64) int id[N];
    S::istore(id, S::ishl2(S::cvtt(y0 * g.w + x0)));
    __m128 rows[N];
    for (int l = 0; l < N; ++l) rows[l] = _mm_loadu_ps(g.quads + id[l]);
    V c[4];
    S::transpose4(rows, c);
    const V top = c[0] + (c[1] - c[0]) * fx, bot = c[2] + (c[3] - c[2]) * fx;
    return top + (bot - top) * fy;
}

// Where every lane's footprint lies inside the grid (no wrap): the common case of a march.
MG_INLINE V height_inside(const HeightGrid& g, V x, V y) {
    const V x0 = S::floor(x), y0 = S::floor(y);
    return height_quads(g, x0, y0, x - x0, y - y0);
}

// True when a march from (x, y) in steps of (sx, sy) keeps every lane inside [0, W) x [0, H) for as long as
// the loop runs, so height_inside may replace height_at for the whole march. Every lane keeps stepping until
// the last one is done, so the bound is the largest layer count `n` over the lanes (ASan found a lane with
// fewer layers walking off the grid). The path is a segment: its ends bound it.
MG_INLINE bool march_inside(const HeightGrid& g, V x, V y, V sx, V sy, V n) {
    const V steps = splat(S::hmax(n));
    const V ex = x + sx * steps, ey = y + sy * steps;
    const V lo = S::min(S::min(x, ex), S::min(y, ey));
    const M ok = S::m_and(S::lt(S::max(x, ex), g.w), S::lt(S::max(y, ey), g.hgt));
    return S::all(S::m_and(ok, S::ge(lo, S::zero())));
}

// Any texel coordinates: wrapped first.
MG_INLINE V height_at(const HeightGrid& g, V x, V y) {
    x = x - g.w * S::floor(x * g.inv_w);
    y = y - g.hgt * S::floor(y * g.inv_h);
    // Rounding can leave x at -0 or W: clamp the texel, the fraction then stays within [0, 1].
    const V zero = S::zero();
    const V x0 = S::min(S::max(S::floor(x), zero), g.w_last),
            y0 = S::min(S::max(S::floor(y), zero), g.h_last);
    return height_quads(g, x0, y0, x - x0, y - y0);
}

// Tatarchuk's layer count (adaptive_layers) per lane, as floats.
MG_INLINE V layers_for(const MesoOptions& o, V cos_view, int forced) {
    if (forced > 0) return splat(float(forced));
    const int lo = std::max(1, o.min_layers), hi = std::max(lo, o.max_layers);
    const V c = clamp01(S::abs(cos_view));
    const V x = splat(float(hi)) + (splat(float(lo)) - splat(float(hi))) * c;
    return S::floor(x + splat(0.5f));  // lround of a positive value
}

struct Vec3 {
    V x, y, z;
};
MG_INLINE V dot(const Vec3& a, const Vec3& b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// N consecutive values of `src` from i0 (a short tail repeats its last point).
MG_INLINE V lanes(const std::vector<float>& src, size_t i0, int count) {
    if (count == N) return S::load(src.data() + i0);
    alignas(64) float scratch[N];
    for (int j = 0; j < N; ++j) scratch[j] = src[i0 + size_t(std::min(j, count - 1))];
    return S::load(scratch);
}

// N points: shade_point with lanes.
MG_INLINE void shade_lanes(const KernelInputs& k, const ShadeBatch& b, size_t i0, float* rgb, int count) {
    const HeightField& hf = *k.hf;
    const PreviewOptions& o = *k.o;
    const MesoOptions& meso = o.meso;
    V tx = lanes(b.tx, i0, count), ty = lanes(b.ty, i0, count);
    const Vec3 v{lanes(b.vx, i0, count), lanes(b.vy, i0, count), lanes(b.vz, i0, count)};
    const Vec3 l{lanes(b.lx, i0, count), lanes(b.ly, i0, count), lanes(b.lz, i0, count)};
    const V zero = S::zero(), one = splat(1.f);
    const M lit =
        S::m_and(S::gt(l.z, zero), S::gt(v.z, zero));  // a light below the geometric surface lights nothing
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
        M active = S::m_and(lit, S::gt(e_prev, zero));
        const V vz = S::max(v.z, splat(meso.min_cos));
        const V sx = -v.x / vz * splat(hf.depth * r), sy = -v.y / vz * splat(hf.depth * r);
        const V n = layers_for(meso, v.z, o.forced_layers), inv_n = one / n;
        const V stx = sx * splat(W) * inv_n, sty = -sy * splat(H) * inv_n;
        // Each lane keeps the two layers around its crossing; the secant is solved once after the loop.
        V e_at = zero, e_before = one, f_at = zero;
        const M started = active;
        const bool inside = march_inside(grid, px, py, stx, sty, n);
        for (int i = 1; S::any(active); ++i) {
            px = px + stx, py = py + sty;
            const V fi = splat(float(i));
            const V f = fi * inv_n;
            const V e = hmax - (inside ? height_inside(grid, px, py) : height_at(grid, px, py)) - vr * f;
            const M hit = S::m_and(active, S::m_or(S::le(e, zero), S::ge(fi, n)));
            e_at = S::select(hit, e, e_at), e_before = S::select(hit, e_prev, e_before),
            f_at = S::select(hit, f, f_at);
            active = S::m_andnot(hit, active);
            e_prev = e;
        }
        const V f_prev = f_at - inv_n;  // the layer before the crossing
        const V denom = e_before - e_at;
        const V a = S::select(S::gt(denom, splat(1e-12f)), clamp01(e_before / denom), one);
        const V fh = S::zero_unless(started, f_prev + (f_at - f_prev) * a);
        tx = tx + sx * fh, ty = ty + sy * fh;
        depth_below = splat(hf.depth * r) * fh;
    }

    // ---- surface_at(hit): one footprint for the surface and, when interleaved with it, the normal
    V ch[kSurfaceNormalChannels];
    if (const AlignedTexture* sn = k.surface_normal) {
        LaneFoot lf;
        spill(foot_wrap(fract(tx) * splat(float(sn->width())) - splat(0.5f),
                        (one - fract(ty)) * splat(float(sn->height())) - splat(0.5f), sn->width(),
                        sn->height(), kSurfaceNormalChannels),
              lf);
        read_channels16(sn->data(), lf, ch);
    } else {
        const Texture& st = *k.surface;
        LaneFoot lf;
        spill(foot_wrap(fract(tx) * splat(float(st.width)) - splat(0.5f),
                        (one - fract(ty)) * splat(float(st.height)) - splat(0.5f), st.width, st.height,
                        kSurfaceChannels),
              lf);
        read_channels<1, true>(st.pixels.data(), lf, ch);
    }
    const Vec3 diffuse{S::max(ch[0], zero), S::max(ch[1], zero), S::max(ch[2], zero)};
    const V mask = S::max(ch[3], zero);
    const V r0 = clamp01(ch[4]);
    V rc = ch[5], rs = ch[6];
    {
        const V l2 = rc * rc + rs * rs;
        const M ok = S::gt(l2, splat(1e-12f));
        const V inv = one / S::sqrt(S::select(ok, l2, one));
        rc = S::select(ok, rc * inv, one), rs = S::zero_unless(ok, rs * inv);
    }
    V w[kMaxLobesPerPoint];
    for (int j = 0; j < k.lobes; ++j) w[j] = S::max(ch[7 + j], zero);

    Vec3 wo = v, wi = l;
    if (meso.mode != MesoMode::flat) {
        Vec3 n{ch[kSurfaceChannels], ch[kSurfaceChannels + 1], ch[kSurfaceChannels + 2]};
        if (!k.surface_normal) {
            const Texture& nt = *k.normal;
            LaneFoot lf;
            spill(
                foot_wrap(fract(tx) * splat(float(nt.width)) - splat(0.5f),
                          (one - fract(ty)) * splat(float(nt.height)) - splat(0.5f), nt.width, nt.height, 3),
                lf);
            V nc[4];
            read_channels<0, true>(nt.pixels.data(), lf, nc);  // the texture is padded for 4-float loads
            n = {nc[0], nc[1], nc[2]};
        }
        const V l2 = dot(n, n);
        const M ok = S::m_and(S::gt(l2, splat(1e-12f)), S::gt(n.z, zero));
        const V inv = one / S::sqrt(S::select(ok, l2, one));
        n = {S::zero_unless(ok, n.x * inv), S::zero_unless(ok, n.y * inv), S::select(ok, n.z * inv, one)};
        // T' = normalize(T - (T.N')N'), B' = N' x T'
        Vec3 t{one - n.x * n.x, zero - n.x * n.y, zero - n.x * n.z};
        const V tinv = one / S::sqrt(dot(t, t));
        t = {t.x * tinv, t.y * tinv, t.z * tinv};
        const Vec3 bt{n.y * t.z - n.z * t.y, n.z * t.x - n.x * t.z, n.x * t.y - n.y * t.x};
        wo = {dot(v, t), dot(v, bt), dot(v, n)};
        wi = {dot(l, t), dot(l, bt), dot(l, n)};
    }

    // ---- Eq3Brdf::eval_cos(wo, wi)
    const M wi_up = S::gt(wi.z, zero);
    const V diff_w = S::zero_unless(wi_up, S::min(wi.z, one) * splat(0.318309886f));
    Vec3 c{diffuse.x * diff_w, diffuse.y * diff_w, diffuse.z * diff_w};
    const V amp = splat(std::max(k.sm->material().specular_scale, 0.f)) * mask;
    M spec_ok = S::m_and(S::m_and(wi_up, S::gt(wo.z, zero)), S::gt(amp, zero));
    if (S::any(spec_ok) && k.lobes > 0) {
        const V a = S::min(wi.z, one), bb = S::min(wo.z, one);
        Vec3 h{wi.x + wo.x, wi.y + wo.y, wi.z + wo.z};
        const V hl2 = dot(h, h);
        spec_ok = S::m_and(spec_ok, S::gt(hl2, splat(1e-30f)));
        const V hinv = one / S::sqrt(S::select(spec_ok, hl2, one));
        h = {h.x * hinv, h.y * hinv, h.z * hinv};
        // Rotation about N (identity tilt): H_RT.
        const V hx = h.x * rc - h.y * rs, hy = h.y * rc + h.x * rs;
        // Parabolic mapping, clamped to the disc.
        const V q = one / (one + S::max(h.z, zero));
        V s = hx * q, t = hy * q;
        const V r2 = s * s + t * t;
        const M out = S::gt(r2, one);
        const V rinv = one / S::sqrt(S::select(out, r2, one));
        s = S::select(out, s * rinv, s), t = S::select(out, t * rinv, t);
        const V ua = (s + one) * splat(0.5f), ub = (t + one) * splat(0.5f);
        // sum_k w_k max(S_k, 0)
        Vec3 sum;
        if (const AlignedTexture* pk = k.spec_pack) {
            // Every map at one footprint, then weighted as lanes.
            LaneFoot lf;
            spill(foot_clamp(ua, ub, pk->width(), pk->height(), kSpecularPackChannels), lf);
            V sc[16];  // kSpecularPackChannels used; the rest is the next texel (or padding)
            static_assert(kSpecularPackChannels <= 16);
            if constexpr (S::kRows16)
                read_channels16(pk->data(), lf, sc);
            else
                read_channels<1, true>(pk->data(), lf, sc);
            sum = {w[0] * S::max(sc[0], zero), w[0] * S::max(sc[1], zero), w[0] * S::max(sc[2], zero)};
            for (int j = 1; j < k.lobes; ++j) {
                sum.x = S::fmadd(w[j], S::max(sc[3 * j], zero), sum.x);
                sum.y = S::fmadd(w[j], S::max(sc[3 * j + 1], zero), sum.y);
                sum.z = S::fmadd(w[j], S::max(sc[3 * j + 2], zero), sum.z);
            }
        } else {
            // Map by map, accumulated per lane on whole texels, then transposed.
            alignas(64) float wl[kMaxLobesPerPoint][N];
            for (int j = 0; j < k.lobes; ++j) S::store(wl[j], w[j]);
            __m128 acc[N];
            for (int i = 0; i < N; ++i) acc[i] = _mm_setzero_ps();
            LaneFoot lf;
            for (int j = 0; j < k.lobes; ++j) {
                const Texture& m = *k.spec[j];
                if (j == 0 || !k.spec_same_size) spill(foot_clamp(ua, ub, m.width, m.height, 3), lf);
                const float* mp = m.pixels.data();  // padded for 4-float loads
                for (int i = 0; i < N; ++i)
                    acc[i] = _mm_fmadd_ps(_mm_set1_ps(wl[j][i]),
                                          _mm_max_ps(blend4(mp, lf, i), _mm_setzero_ps()), acc[i]);
            }
            V sc[4];
            S::transpose4(acc, sc);
            sum = {sc[0], sc[1], sc[2]};
        }
        const V m1 = one - clamp01(dot(wi, h)), m2 = m1 * m1;
        const V F = r0 + (one - r0) * m2 * m2 * m1;
        const V g = a / (a + bb - a * bb);
        const V scale = S::zero_unless(spec_ok, amp * F * g);
        c = {c.x + finite_or_zero(sum.x * scale), c.y + finite_or_zero(sum.y * scale),
             c.z + finite_or_zero(sum.z * scale)};
    }
    V factor = S::zero_unless(lit, splat(o.light_intensity));

    // ---- parallax_shadow
    if (pom && meso.self_shadow) {
        const float W = float(hf.width), H = float(hf.height), r = hf.h_max - hf.h_min;
        M active = S::m_and(S::m_and(lit, S::gt(l.z, zero)), S::gt(depth_below, zero));
        if (S::any(active)) {
            const V lz = S::max(l.z, splat(meso.min_cos));
            const V sx = l.x / lz * depth_below, sy = l.y / lz * depth_below;
            const V n = S::max(splat(2.f), S::floor(layers_for(meso, l.z, o.forced_layers) * splat(0.5f)));
            const V inv_n = one / n;
            V px = fract(tx) * splat(W) - splat(0.5f), py = (one - fract(ty)) * splat(H) - splat(0.5f);
            const V stx = sx * splat(W) * inv_n, sty = -sy * splat(H) * inv_n;
            const V below = depth_below * splat(1.f / hf.depth), hmax = splat(hf.h_max);
            const V sharp = splat(meso.shadow_sharpness / r);
            V occlusion = zero;
            const bool inside = march_inside(grid, px, py, stx, sty, n);
            for (int i = 1; S::any(active); ++i) {
                px = px + stx, py = py + sty;
                const V fi = splat(float(i)), f = fi * inv_n;
                const V rest = S::max(one - f, zero);  // >= 0 also when a fused multiply-add leaves f above 1
                const V surface = hmax - (inside ? height_inside(grid, px, py) : height_at(grid, px, py));
                occlusion = S::select(active, S::max(occlusion, (below * rest - surface) * rest), occlusion);
                active = S::m_andnot(S::m_or(S::ge(occlusion * sharp, one), S::ge(fi, n)), active);
            }
            factor = factor * (one - clamp01(occlusion * sharp));
        }
    }
    c = {finite_or_zero(c.x * factor), finite_or_zero(c.y * factor), finite_or_zero(c.z * factor)};
    alignas(64) float out[3][N];
    S::store(out[0], c.x), S::store(out[1], c.y), S::store(out[2], c.z);
    float* dst = rgb + 3 * i0;
    for (int j = 0; j < count; ++j)
        dst[3 * j] = out[0][j], dst[3 * j + 1] = out[1][j], dst[3 * j + 2] = out[2][j];
}

// Every point of the batch, N at a time.
inline void shade_all(const KernelInputs& k, const ShadeBatch& b, size_t n, float* rgb) {
    for (size_t i = 0; i < n; i += size_t(N))
        shade_lanes(k, b, i, rgb, int(std::min<size_t>(size_t(N), n - i)));
}
