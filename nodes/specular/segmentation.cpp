#include "nodes/specular/segmentation.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/random.h"
#include "nodes/common.h"
#include "nodes/specular/pixel_buffers.h"

namespace matgraph::nodes {

namespace {

// Reductions are split into chunks of this many items whatever the thread count, and the chunk results are
// added in chunk order: that is what makes the result independent of scheduling.
constexpr size_t kChunk = 4096;
// Lloyd iterations stop when no centre moves farther than this (Delta E 76): far below a visible difference.
constexpr float kMinShift = 0.05f;

// Three cube roots per pixel dominate the Lab conversion; the bit-trick guess plus two Halley steps is
// exact to float precision and several times cheaper than std::cbrt.
inline float fast_cbrt(float x) {
    if (x <= 0.f) return 0.f;
    float y = std::bit_cast<float>(std::bit_cast<uint32_t>(x) / 3u + 709921077u);
    for (int i = 0; i < 2; ++i) {
        const float y3 = y * y * y;
        y = y * (y3 + 2.f * x) / (2.f * y3 + x);
    }
    return y;
}

inline float lab_f(float t) {
    constexpr float d = 6.f / 29.f;
    return t > d * d * d ? fast_cbrt(t) : t / (3.f * d * d) + 4.f / 29.f;
}

inline void rgb_to_lab(float r, float g, float b, float* lab) {
    // Rec.709 primaries, D65 white; XYZ normalised by the white point before f().
    const float x = std::max(0.f, (0.4124564f * r + 0.3575761f * g + 0.1804375f * b) / 0.95047f);
    const float y = std::max(0.f, 0.2126729f * r + 0.7151522f * g + 0.0721750f * b);
    const float z = std::max(0.f, (0.0193339f * r + 0.1191920f * g + 0.9503041f * b) / 1.08883f);
    const float fx = lab_f(x), fy = lab_f(y), fz = lab_f(z);
    lab[0] = 116.f * fy - 16.f;
    lab[1] = 500.f * (fx - fy);
    lab[2] = 200.f * (fy - fz);
}

inline float dist2(const float* a, const float* b) {
    const float d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return d0 * d0 + d1 * d1 + d2 * d2;
}

// SplitMix64 (core/random.h): fully specified, so results do not depend on the standard library's
// distributions.
using Rng = SplitMix64;

template <class F>
double chunked_sum(size_t n, F&& f) {
    const size_t nchunks = (n + kChunk - 1) / kChunk;
    std::vector<double> partial(nchunks, 0.0);
    tbb::parallel_for(size_t(0), nchunks, [&](size_t c) {
        const size_t lo = c * kChunk, hi = std::min(n, lo + kChunk);
        double s = 0.0;
        for (size_t i = lo; i < hi; ++i) s += f(i);
        partial[c] = s;
    });
    return std::accumulate(partial.begin(), partial.end(), 0.0);
}

struct KMeans {
    std::vector<float> centres;   // k x 3, Lab
    std::vector<uint8_t> assign;  // per sample
    double within = 0.0;          // sum of squared distances to the assigned centre
    int k = 0;
    int iterations = 0;
};

// Greedy k-means++ (several D^2-weighted candidates per step, keep the one that lowers the potential most):
// far less likely than plain k-means++ to put two seeds in one compact colour region.
std::vector<float> init_centres(const std::vector<float>& lab, size_t n, int k, uint64_t seed) {
    Rng rng{seed * 0x2545F4914F6CDD1Dull + uint64_t(k)};
    std::vector<float> centres;
    centres.reserve(size_t(k) * 3);
    const size_t first = std::min(n - 1, size_t(rng.uniform() * double(n)));
    centres.insert(centres.end(), &lab[first * 3], &lab[first * 3 + 3]);
    std::vector<float> d2(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) { d2[i] = dist2(&lab[i * 3], &centres[0]); });
    const int candidates = 2 + int(std::log(double(k)));
    std::vector<float> best_d2(n), trial_d2(n);
    for (int c = 1; c < k; ++c) {
        const double pot = chunked_sum(n, [&](size_t i) { return double(d2[i]); });
        double best_pot = -1.0;
        size_t best_idx = 0;
        for (int t = 0; t < candidates; ++t) {
            size_t idx = 0;
            if (pot > 0.0) {
                const double r = rng.uniform() * pot;
                double acc = 0.0;
                idx = n - 1;
                for (size_t i = 0; i < n; ++i) {
                    acc += d2[i];
                    if (acc > r) {
                        idx = i;
                        break;
                    }
                }
            } else {
                idx = std::min(n - 1, size_t(rng.uniform() * double(n)));
            }
            const float* cand = &lab[idx * 3];
            const double p = chunked_sum(n, [&](size_t i) {
                trial_d2[i] = std::min(d2[i], dist2(&lab[i * 3], cand));
                return double(trial_d2[i]);
            });
            if (best_pot < 0.0 || p < best_pot) {
                best_pot = p;
                best_idx = idx;
                best_d2.swap(trial_d2);
            }
        }
        centres.insert(centres.end(), &lab[best_idx * 3], &lab[best_idx * 3 + 3]);
        d2.swap(best_d2);
    }
    return centres;
}

inline int nearest(const float* p, const float* centres, int k, float* best_out = nullptr) {
    int best = 0;
    float bd = dist2(p, centres);
    for (int c = 1; c < k; ++c) {
        const float d = dist2(p, centres + 3 * c);
        if (d < bd) {
            bd = d;
            best = c;
        }
    }
    if (best_out) *best_out = bd;
    return best;
}

KMeans lloyd(const std::vector<float>& lab, size_t n, int k, const SegmentationOptions& o, uint64_t seed) {
    KMeans km;
    km.k = k;
    km.centres = init_centres(lab, n, k, seed);
    km.assign.assign(n, 255);
    const size_t nchunks = (n + kChunk - 1) / kChunk;
    struct Partial {
        double sum[kMaxSegments][3];
        double count[kMaxSegments];
        double sse;
        size_t changed;
    };
    std::vector<Partial> partial(nchunks);
    for (int it = 0; it < std::max(1, o.max_iterations); ++it) {
        tbb::parallel_for(size_t(0), nchunks, [&](size_t ch) {
            Partial& p = partial[ch];
            std::fill_n(&p.sum[0][0], kMaxSegments * 3, 0.0);
            std::fill_n(p.count, kMaxSegments, 0.0);
            p.sse = 0.0;
            p.changed = 0;
            const size_t lo = ch * kChunk, hi = std::min(n, lo + kChunk);
            for (size_t i = lo; i < hi; ++i) {
                float d;
                const int c = nearest(&lab[i * 3], km.centres.data(), k, &d);
                if (km.assign[i] != c) ++p.changed;
                km.assign[i] = uint8_t(c);
                p.sum[c][0] += lab[i * 3];
                p.sum[c][1] += lab[i * 3 + 1];
                p.sum[c][2] += lab[i * 3 + 2];
                p.count[c] += 1.0;
                p.sse += d;
            }
        });
        Partial total{};
        for (const Partial& p : partial) {
            for (int c = 0; c < k; ++c) {
                for (int j = 0; j < 3; ++j) total.sum[c][j] += p.sum[c][j];
                total.count[c] += p.count[c];
            }
            total.sse += p.sse;
            total.changed += p.changed;
        }
        km.within = total.sse;
        km.iterations = it + 1;
        if (total.changed == 0) break;
        float max_shift2 = 0.f;
        for (int c = 0; c < k; ++c) {
            if (total.count[c] > 0) {
                float moved[3];
                for (int j = 0; j < 3; ++j) moved[j] = float(total.sum[c][j] / total.count[c]);
                max_shift2 = std::max(max_shift2, dist2(moved, &km.centres[c * 3]));
                std::copy_n(moved, 3, &km.centres[c * 3]);
            } else {
                max_shift2 = std::numeric_limits<float>::infinity();
                // An empty class takes the sample farthest from its centre (lowest index on ties).
                size_t far = 0;
                float fd = -1.f;
                for (size_t i = 0; i < n; ++i) {
                    const float d = dist2(&lab[i * 3], &km.centres[km.assign[i] * 3]);
                    if (d > fd) {
                        fd = d;
                        far = i;
                    }
                }
                std::copy_n(&lab[far * 3], 3, &km.centres[c * 3]);
            }
        }
        // Natural images rarely reach zero changed samples: stop once no centre moves by kMinShift Delta E.
        if (max_shift2 < kMinShift * kMinShift) break;
    }
    // The SSE above belongs to the centres before the last update; recompute it for the final centres.
    km.within = chunked_sum(n, [&](size_t i) {
        float d;
        km.assign[i] = uint8_t(nearest(&lab[i * 3], km.centres.data(), k, &d));
        return double(d);
    });
    return km;
}

// Several seeded starts, keeping the lowest within-class sum (the first on ties): a photo without clear
// colour clusters has many local optima, and one start lands in a poor one now and then.
KMeans run_kmeans(const std::vector<float>& lab, size_t n, int k, const SegmentationOptions& o) {
    KMeans best = lloyd(lab, n, k, o, o.seed);
    for (int r = 1; r < o.restarts; ++r) {
        KMeans km = lloyd(lab, n, k, o, o.seed + 0x9E3779B97F4A7C15ull * uint64_t(r));
        if (km.within < best.within) best = std::move(km);
    }
    return best;
}

// Separable box filter with clamped borders over a w x h x k float image, in place.
void box_smooth(float* img, int w, int h, int k, int radius) {
    std::vector<float> tmp(size_t(w) * h * k);
    const float norm = 1.f / float(2 * radius + 1);
    tbb::parallel_for(0, h, [&](int y) {
        std::vector<double> acc(k);
        const float* row = &img[size_t(y) * w * k];
        float* out = &tmp[size_t(y) * w * k];
        for (int x = 0; x < w; ++x) {
            std::fill(acc.begin(), acc.end(), 0.0);
            for (int dx = -radius; dx <= radius; ++dx) {
                const int xx = std::clamp(x + dx, 0, w - 1);
                for (int c = 0; c < k; ++c) acc[c] += row[size_t(xx) * k + c];
            }
            for (int c = 0; c < k; ++c) out[size_t(x) * k + c] = float(acc[c]) * norm;
        }
    });
    tbb::parallel_for(0, h, [&](int y) {
        std::vector<double> acc(size_t(w) * k, 0.0);
        for (int dy = -radius; dy <= radius; ++dy) {
            const int yy = std::clamp(y + dy, 0, h - 1);
            const float* row = &tmp[size_t(yy) * w * k];
            for (size_t i = 0; i < size_t(w) * k; ++i) acc[i] += row[i];
        }
        float* out = &img[size_t(y) * w * k];
        for (size_t i = 0; i < size_t(w) * k; ++i) out[i] = float(acc[i]) * norm;
    });
}

}  // namespace

std::array<float, 3> linear_rgb_to_lab(float r, float g, float b) {
    std::array<float, 3> lab;
    rgb_to_lab(r, g, b, lab.data());
    return lab;
}

bool segmentation_to_index(const OIIO::ImageBuf& diffuse, const SegmentationOptions& o,
                           SegmentationResult& out, std::string& error) {
    const OIIO::ImageSpec& spec = diffuse.spec();
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    if (w <= 0 || h <= 0 || nc <= 0) return error = "segmentation: diffuse image is empty", false;
    if (!o.auto_k && (o.k < 1 || o.k > kMaxSegments))
        return error = "segmentation: parameter 'k' must be in 1..8, got " + std::to_string(o.k), false;
    if (o.auto_k && (o.max_k < 1 || o.max_k > kMaxSegments))
        return error = "segmentation: parameter 'max_k' must be in 1..8, got " + std::to_string(o.max_k),
               false;
    if (!(o.explained >= 0.f && o.explained <= 1.f))
        return error = "segmentation: parameter 'explained' must be in [0,1]", false;
    if (!(o.feather >= 0.f) || !std::isfinite(o.feather))
        return error = "segmentation: parameter 'feather' must be >= 0", false;
    if (o.max_samples < 1) return error = "segmentation: parameter 'max_samples' must be >= 1", false;
    if (o.restarts < 1 || o.restarts > 32)
        return error = "segmentation: parameter 'restarts' must be in 1..32", false;
    if (o.smooth_radius < 0) return error = "segmentation: parameter 'smooth_radius' must be >= 0", false;

    // Read the input in place when possible: at 1024^2 a copy costs as much as the k-means iterations.
    std::vector<float> copy;
    const float* px = contiguous_float_pixels(diffuse);
    if (!px) {
        copy = read_pixels(diffuse);
        px = copy.data();
    }
    const size_t npx = size_t(w) * h;
    auto pixel_lab = [&](size_t i, float* lab) {
        const float* p = &px[i * nc];
        if (nc >= 3)
            rgb_to_lab(p[0], p[1], p[2], lab);
        else
            rgb_to_lab(p[0], p[0], p[0], lab);
    };
    {
        std::vector<uint8_t> bad_row(size_t(h), 0);
        tbb::parallel_for(0, h, [&](int y) {
            const float* row = &px[size_t(y) * w * nc];
            bool bad = false;
            for (size_t i = 0; i < size_t(w) * nc; ++i) bad |= !std::isfinite(row[i]);
            bad_row[y] = bad;
        });
        for (int y = 0; y < h; ++y)
            if (bad_row[y])
                return error = "segmentation: diffuse image has a NaN/Inf pixel in row " + std::to_string(y),
                       false;
    }

    // Deterministic stratified subsample: one jittered pixel per stratum of the raster order. Only the
    // samples are kept in Lab; the assignment pass converts each pixel again, which is cheaper than storing
    // them all.
    const size_t ns = std::min(npx, size_t(o.max_samples));
    std::vector<size_t> sample_idx(ns);
    if (ns < npx) {
        Rng rng{o.seed ^ 0xA0761D6478BD642Full};
        for (size_t i = 0; i < ns; ++i) {
            const double pos = (double(i) + rng.uniform()) * double(npx) / double(ns);
            sample_idx[i] = std::min(npx - 1, size_t(pos));
        }
    } else {
        std::iota(sample_idx.begin(), sample_idx.end(), size_t(0));
    }
    std::vector<float> sl(ns * 3);
    tbb::parallel_for(size_t(0), ns, [&](size_t i) { pixel_lab(sample_idx[i], &sl[i * 3]); });

    double mean[3] = {0, 0, 0};
    for (int j = 0; j < 3; ++j)
        mean[j] = chunked_sum(ns, [&](size_t i) { return double(sl[i * 3 + j]); }) / ns;
    const double total = chunked_sum(ns, [&](size_t i) {
        double s = 0;
        for (int j = 0; j < 3; ++j) s += (sl[i * 3 + j] - mean[j]) * (sl[i * 3 + j] - mean[j]);
        return s;
    });
    auto explained_of = [&](const KMeans& km) { return total > 0 ? float(1.0 - km.within / total) : 1.f; };

    KMeans km;
    out.explained_by_k.clear();
    if (o.auto_k) {
        for (int k = 1; k <= o.max_k; ++k) {
            km = run_kmeans(sl, ns, k, o);
            out.explained_by_k.push_back(explained_of(km));
            if (out.explained_by_k.back() >= o.explained) break;
        }
    } else {
        km = run_kmeans(sl, ns, o.k, o);
    }
    const int k = km.k;
    out.k = k;
    out.iterations = km.iterations;
    out.explained = explained_of(km);

    // Order classes by L* (darkest first); ties keep the k-means order.
    std::vector<int> order(k);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return km.centres[a * 3] < km.centres[b * 3]; });
    std::vector<float> centres(size_t(k) * 3);
    out.centres_lab.assign(k, {});
    for (int c = 0; c < k; ++c) {
        std::copy_n(&km.centres[order[c] * 3], 3, &centres[c * 3]);
        out.centres_lab[c] = {centres[c * 3], centres[c * 3 + 1], centres[c * 3 + 2]};
    }

    // Assign every pixel, writing straight into the output buffers.
    OIIO::ImageBuf index_img = new_float_image(w, h, k);
    OIIO::ImageBuf label_img = new_float_image(w, h, 1);
    float* weights = contiguous_float_pixels(index_img);
    float* labels = contiguous_float_pixels(label_img);
    const float inv_feather = o.feather > 0.f ? 1.f / o.feather : 0.f;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, npx, kChunk), [&](const tbb::blocked_range<size_t>& r) {
        float d[kMaxSegments];
        float p[3];
        for (size_t i = r.begin(); i != r.end(); ++i) {
            pixel_lab(i, p);
            int best = 0;
            for (int c = 0; c < k; ++c) {
                d[c] = dist2(p, &centres[c * 3]);
                if (d[c] < d[best]) best = c;
            }
            labels[i] = float(best);
            float* wi = &weights[i * k];
            if (inv_feather == 0.f) {
                for (int c = 0; c < k; ++c) wi[c] = c == best ? 1.f : 0.f;
            } else {
                // Softmax of -distance/feather, shifted by the nearest distance so that exp() never
                // underflows to an all-zero row.
                const float dmin = std::sqrt(d[best]);
                float sum = 0.f;
                for (int c = 0; c < k; ++c) {
                    wi[c] = std::exp(-(std::sqrt(d[c]) - dmin) * inv_feather);
                    sum += wi[c];
                }
                const float inv = 1.f / sum;
                for (int c = 0; c < k; ++c) wi[c] *= inv;
            }
        }
    });
    if (o.smooth_radius > 0 && k > 1) {
        box_smooth(weights, w, h, k, o.smooth_radius);
        tbb::parallel_for(size_t(0), npx, [&](size_t i) {
            float* wi = &weights[i * k];
            float s = 0.f;
            for (int c = 0; c < k; ++c) s += wi[c];
            for (int c = 0; c < k; ++c) wi[c] /= s;
        });
    }

    // Palette: mean linear colour of each class over the samples, summed in sample order for determinism.
    std::vector<double> psum(size_t(k) * 3, 0.0), pcount(k, 0.0);
    for (size_t si = 0; si < ns; ++si) {
        const size_t i = sample_idx[si];
        const int c = int(labels[i]);
        const float* q = &px[i * nc];
        psum[c * 3] += q[0];
        psum[c * 3 + 1] += nc >= 3 ? q[1] : q[0];
        psum[c * 3 + 2] += nc >= 3 ? q[2] : q[0];
        pcount[c] += 1.0;
    }
    std::vector<float> palette(size_t(k) * 3, 0.f);
    for (int c = 0; c < k; ++c)
        for (int j = 0; j < 3; ++j)
            palette[c * 3 + j] = pcount[c] > 0 ? float(psum[c * 3 + j] / pcount[c]) : 0.f;

    out.index = std::move(index_img);
    out.labels = std::move(label_img);
    out.palette = image_from_pixels(k, 1, 3, palette);
    return true;
}

}  // namespace matgraph::nodes
