// matgraph — render/bilinear.h
// The bilinear footprint every texture lookup of render/ shares (SPEC section 1: texel centres at
// u = (i + 0.5) / W, v = 1 - (j + 0.5) / H, row 0 on top). Header-only because it is the innermost loop of
// the previews and the path tracer: computing the footprint once lets several textures of one size be read
// with the same indices and weights.
#pragma once

#include <cmath>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace matgraph::render {

/// A coordinate or texel that is NaN or infinite becomes 0, so that one bad value cannot poison a lookup.
inline float finite_or_zero(float x) { return std::isfinite(x) ? x : 0.0f; }

/// floor(x) split into its integer and its fractional part, for finite |x| < 2^30.
struct FloorSplit {
    int index;
    float frac;  ///< x - index, in [0, 1)
};

#if defined(__SSE2__)
// Packed conversions on purpose: the scalar cvtsi2ss merges into its destination register, and compilers reuse
// one register across loop iterations, which chains every lookup of a loop onto the previous one (a false
// dependency that made each height sample ~40 cycles). std::floor is a library call without SSE4.1.
inline FloorSplit floor_split(float x) {
    const __m128 v = _mm_set_ss(x);
    const __m128i t = _mm_cvttps_epi32(v);
    const __m128 f = _mm_cvtepi32_ps(t);
    const __m128 above = _mm_cmplt_ss(v, f);  // truncation rounded a negative x up: all ones, else 0
    const __m128 fl = _mm_sub_ss(f, _mm_and_ps(above, _mm_set_ss(1.0f)));
    return {_mm_cvtsi128_si32(t) + _mm_cvtsi128_si32(_mm_castps_si128(above)), _mm_cvtss_f32(_mm_sub_ss(v, fl))};
}
#else
inline FloorSplit floor_split(float x) {
    const float f = std::floor(x);
    return {int(f), x - f};
}
#endif

/// floor(x) as an int, for finite |x| < 2^30.
inline int floor_to_int(float x) { return floor_split(x).index; }

/// x - floor(x): the fractional part in [0, 1) (1 only by rounding for tiny negative x). 0 for non-finite
/// or huge x (|x| >= 2^30, where a float has no fractional part left).
inline float fract(float x) {
    if (!(std::fabs(x) < 1073741824.0f)) return 0.0f;
    return floor_split(x).frac;
}

/// i mod n in [0, n) for any int i (n > 0): the wrap of tiling textures.
inline int wrap_index(int i, int n) {
    const int r = i % n;
    return r < 0 ? r + n : r;
}

/// The four texels (as texel indices y * W + x, not multiplied by the channel count) and weights of one
/// bilinear lookup.
struct Footprint {
    size_t i00 = 0, i10 = 0, i01 = 0, i11 = 0;
    float w00 = 1.f, w10 = 0.f, w01 = 0.f, w11 = 0.f;
};

/// Footprint of (u, v) on a W x H grid, wrapped (tiling) or clamped to the edge texels. `u`, `v` must be
/// finite. A 1 x 1 grid gives texel 0 with weight 1.
template <bool Wrap>
inline Footprint bilinear_footprint(int W, int H, float u, float v) {
    Footprint f;
    if (W == 1 && H == 1) return f;
    if constexpr (Wrap) {
        u = fract(u);
        v = fract(v);
    } else {
        u = u < 0.f ? 0.f : (u > 1.f ? 1.f : u);
        v = v < 0.f ? 0.f : (v > 1.f ? 1.f : v);
    }
    const float x = u * float(W) - 0.5f;
    const float y = (1.0f - v) * float(H) - 0.5f;
    const FloorSplit sx = floor_split(x), sy = floor_split(y);
    int xa = sx.index, ya = sy.index;
    const float fx = sx.frac, fy = sy.frac;
    int xb = xa + 1, yb = ya + 1;  // xa in [-1, W], ya in [-1, H]
    if constexpr (Wrap) {
        xa = xa < 0 ? xa + W : (xa >= W ? xa - W : xa);
        xb = xb < 0 ? xb + W : (xb >= W ? xb - W : xb);
        ya = ya < 0 ? ya + H : (ya >= H ? ya - H : ya);
        yb = yb < 0 ? yb + H : (yb >= H ? yb - H : yb);
    } else {
        xa = xa < 0 ? 0 : (xa > W - 1 ? W - 1 : xa);
        xb = xb < 0 ? 0 : (xb > W - 1 ? W - 1 : xb);
        ya = ya < 0 ? 0 : (ya > H - 1 ? H - 1 : ya);
        yb = yb < 0 ? 0 : (yb > H - 1 ? H - 1 : yb);
    }
    f.i00 = size_t(ya) * size_t(W) + size_t(xa);
    f.i10 = size_t(ya) * size_t(W) + size_t(xb);
    f.i01 = size_t(yb) * size_t(W) + size_t(xa);
    f.i11 = size_t(yb) * size_t(W) + size_t(xb);
    f.w00 = (1.f - fx) * (1.f - fy);
    f.w10 = fx * (1.f - fy);
    f.w01 = (1.f - fx) * fy;
    f.w11 = fx * fy;
    return f;
}

/// Blends C interleaved channels of `pixels` over a footprint (C known at compile time, so it unrolls).
template <int C>
inline void bilinear_gather(const float* pixels, const Footprint& f, float* out) {
    const float* p00 = pixels + f.i00 * C;
    const float* p10 = pixels + f.i10 * C;
    const float* p01 = pixels + f.i01 * C;
    const float* p11 = pixels + f.i11 * C;
    for (int k = 0; k < C; ++k) out[k] = f.w00 * p00[k] + f.w10 * p10[k] + f.w01 * p01[k] + f.w11 * p11[k];
}

/// The same for a channel count known only at run time.
inline void bilinear_gather(const float* pixels, int channels, const Footprint& f, float* out) {
    const size_t c = size_t(channels);
    const float* p00 = pixels + f.i00 * c;
    const float* p10 = pixels + f.i10 * c;
    const float* p01 = pixels + f.i01 * c;
    const float* p11 = pixels + f.i11 * c;
    for (size_t k = 0; k < c; ++k) out[k] = f.w00 * p00[k] + f.w10 * p10[k] + f.w01 * p01[k] + f.w11 * p11[k];
}

}  // namespace matgraph::render
