// matgraph — core/sobel.h
// The 3x3 Sobel gradient of a height field (SPEC section 3), one copy for the whole project: the
// sobel_normal node, the preview's runtime normal and the normal-convention detector all derive from it.
// Header-only so that each caller's per-texel work inlines into the stencil loop (it runs on every height
// edit in the preview).
#pragma once

#include <cstddef>

namespace matgraph {

/// What lies beyond the edge of the field: the opposite edge (a tiling texture) or the edge texel repeated.
enum class SobelBorder { wrap, clamp };

/// The neighbours of index i of n along one axis and the distance between them in texels: 2 inside, 1 at a
/// clamped edge (a one-sided difference), 0 when the axis is a single texel (no slope can be measured).
struct SobelTaps {
    int minus, plus;
    float span;
};

inline SobelTaps sobel_taps(int i, int n, SobelBorder border) {
    if (n == 1) return {0, 0, 0.f};
    if (border == SobelBorder::wrap) return {i == 0 ? n - 1 : i - 1, i == n - 1 ? 0 : i + 1, 2.f};
    const int m = i > 0 ? i - 1 : 0, p = i < n - 1 ? i + 1 : n - 1;
    return {m, p, float(p - m)};
}

/// Calls store(x, y, dx, dy) for every texel of rows [y_begin, y_end) of a w x h field (row-major, row 0 on
/// top, one value every `stride` floats: a channel of a multi-channel texture). dx and dy are the Sobel
/// estimates of the derivative per texel along +x (columns) and +y (rows, downwards): the sums with
/// weights 1, 2, 1 divided by 4 times the taps' span, 0 along a one-texel axis. Callers turn them into
/// normals or per-texture-width slopes; rows may be split between threads freely.
template <class Store>
void sobel_gradient_rows(const float* field, int w, int h, std::size_t stride, SobelBorder border, int y_begin,
                         int y_end, Store&& store) {
    if (w <= 0 || h <= 0) return;
    const std::size_t row = std::size_t(w) * stride;
    for (int y = y_begin; y < y_end; ++y) {
        const SobelTaps ty = sobel_taps(y, h, border);
        const float* up = field + std::size_t(ty.minus) * row;
        const float* md = field + std::size_t(y) * row;
        const float* dn = field + std::size_t(ty.plus) * row;
        const float ky = ty.span > 0.f ? 1.f / (4.f * ty.span) : 0.f;
        auto emit = [&](int x, int xm, int xp, float kx) {
            const std::size_t l = std::size_t(xm) * stride, c = std::size_t(x) * stride, r = std::size_t(xp) * stride;
            const float gx = (up[r] - up[l]) + 2.f * (md[r] - md[l]) + (dn[r] - dn[l]);
            const float gy = (dn[l] + 2.f * dn[c] + dn[r]) - (up[l] + 2.f * up[c] + up[r]);
            store(x, y, gx * kx, gy * ky);
        };
        // Interior columns have both neighbours at distance 1: no border logic in the hot loop.
        for (int x = 1; x < w - 1; ++x) emit(x, x - 1, x + 1, 0.125f);
        for (int x : {0, w - 1}) {
            const SobelTaps tx = sobel_taps(x, w, border);
            emit(x, tx.minus, tx.plus, tx.span > 0.f ? 1.f / (4.f * tx.span) : 0.f);
            if (w == 1) break;
        }
    }
}

}  // namespace matgraph
