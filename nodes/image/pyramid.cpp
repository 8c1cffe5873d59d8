#include "nodes/image/pyramid.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace matgraph::nodes {

namespace {

constexpr int kReduceRadius = 4;
constexpr float kReduce[2 * kReduceRadius + 1] = {1.f / 256,  8.f / 256,  28.f / 256, 56.f / 256, 70.f / 256,
                                                  56.f / 256, 28.f / 256, 8.f / 256,  1.f / 256};

int border_index(int i, int n, Border border) {
    if (border == Border::clamp) return std::clamp(i, 0, n - 1);
    i %= n;
    return i < 0 ? i + n : i;
}

// The reduce kernel at the even samples of one row (n wide, padded into ext), into out (n/2 wide).
void reduce_row(const float* in, int n, float* out, Border border, std::vector<float>& ext) {
    const int r = kReduceRadius;
    ext.resize(size_t(n) + 2 * r);
    for (int i = -r; i < n + r; ++i) ext[size_t(i + r)] = in[border_index(i, n, border)];
    for (int i = 0; i < n / 2; ++i) {
        const float* e = ext.data() + 2 * i;
        float s = 0.f;
        for (int t = 0; t <= 2 * r; ++t) s += kReduce[t] * e[t];
        out[i] = s;
    }
}

// One coarse row (n/2 wide) expanded to n.
void expand_row(const float* in, int n, float* out, Border border) {
    const int m = n / 2;
    for (int i = 0; i < m; ++i) {
        const float l = in[border_index(i - 1, m, border)], c = in[i], r = in[border_index(i + 1, m, border)];
        out[2 * i] = (l + 6.f * c + r) * 0.125f;
        out[2 * i + 1] = (c + r) * 0.5f;
    }
}

}  // namespace

// Per output row: the 9 input rows summed down the columns into one full-width row, then that row reduced
// across; no intermediate plane (a fresh full-size buffer costs more in page faults than the filtering).
void pyramid_reduce(const std::vector<float>& in, int w, int h, std::vector<float>& out, Border border) {
    const int cw = w / 2, ch = h / 2;
    out.resize(size_t(cw) * ch);
    tbb::parallel_for(tbb::blocked_range<int>(0, ch), [&](const tbb::blocked_range<int>& rg) {
        std::vector<float> col(static_cast<size_t>(w)), ext;
        for (int y = rg.begin(); y < rg.end(); ++y) {
            for (int t = 0; t <= 2 * kReduceRadius; ++t) {
                const float* src = in.data() + size_t(border_index(2 * y + t - kReduceRadius, h, border)) * w;
                const float k = kReduce[t];
                if (t == 0)
                    for (int x = 0; x < w; ++x) col[size_t(x)] = k * src[x];
                else
                    for (int x = 0; x < w; ++x) col[size_t(x)] += k * src[x];
            }
            reduce_row(col.data(), w, out.data() + size_t(y) * cw, border, ext);
        }
    });
}

// Per coarse row i: its neighbours' rows expanded across (three short rows), then output rows 2i and 2i+1.
void pyramid_expand(const std::vector<float>& in, int w, int h, std::vector<float>& out, Border border) {
    const int cw = w / 2, ch = h / 2;
    out.resize(size_t(w) * h);
    tbb::parallel_for(tbb::blocked_range<int>(0, ch), [&](const tbb::blocked_range<int>& rg) {
        const size_t n = static_cast<size_t>(w);
        std::vector<float> l(n), c(n), r(n);
        for (int i = rg.begin(); i < rg.end(); ++i) {
            expand_row(in.data() + size_t(border_index(i - 1, ch, border)) * cw, w, l.data(), border);
            expand_row(in.data() + size_t(i) * cw, w, c.data(), border);
            expand_row(in.data() + size_t(border_index(i + 1, ch, border)) * cw, w, r.data(), border);
            float* even = out.data() + size_t(2 * i) * w;
            float* odd = even + w;
            for (int x = 0; x < w; ++x) {
                even[x] = (l[size_t(x)] + 6.f * c[size_t(x)] + r[size_t(x)]) * 0.125f;
                odd[x] = (c[size_t(x)] + r[size_t(x)]) * 0.5f;
            }
        }
    });
}

}  // namespace matgraph::nodes
