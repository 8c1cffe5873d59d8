#include "nodes/image/image_edit.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <map>

#include <OpenImageIO/imagebufalgo.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/color.h"
#include "core/curve.h"
#include "nodes/specular/rotation_ops.h"

namespace matgraph::nodes {

namespace {

struct Pixels {
    int w = 0, h = 0, c = 0;
    std::vector<float> v;
    float& at(int x, int y, int ch) { return v[(size_t(y) * w + x) * c + ch]; }
};

bool get(const OIIO::ImageBuf& img, Pixels& p, const char* what, std::string& error) {
    const auto& s = img.spec();
    if (!img.initialized() || s.width <= 0 || s.height <= 0 || s.nchannels <= 0) {
        error = std::string(what) + ": the image is empty";
        return false;
    }
    p.w = s.width;
    p.h = s.height;
    p.c = s.nchannels;
    p.v.resize(size_t(p.w) * p.h * p.c);
    if (!img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, p.v.data())) {
        error = std::string(what) + ": cannot read pixels: " + img.geterror();
        return false;
    }
    return true;
}

// Output keeps the input's channel names and alpha designation so later nodes still find alpha.
void put(const OIIO::ImageSpec& like, const Pixels& p, OIIO::ImageBuf& out) {
    OIIO::ImageSpec s(p.w, p.h, p.c, OIIO::TypeDesc::FLOAT);
    if (like.nchannels == p.c) {
        s.channelnames = like.channelnames;
        s.alpha_channel = like.alpha_channel;
    }
    OIIO::ImageBuf img(s);
    img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, p.v.data());
    out = std::move(img);
}

template <class F>
void for_each_colour(Pixels& p, int alpha, F&& f) {
    tbb::parallel_for(tbb::blocked_range<int>(0, p.h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y) {
            float* row = p.v.data() + size_t(y) * p.w * p.c;
            for (int i = 0; i < p.w * p.c; ++i)
                if (i % p.c != alpha) row[i] = f(row[i]);
        }
    });
}

inline int wrap_index(int i, int n) {
    i %= n;
    return i < 0 ? i + n : i;
}

// One line, padded by r on both sides per the border mode.
void pad_line(const float* in, int n, int r, Border border, float* ext) {
    std::copy(in, in + n, ext + r);
    for (int i = 1; i <= r; ++i) {
        ext[r - i] = in[border == Border::wrap ? wrap_index(-i, n) : 0];
        ext[r + n - 1 + i] = in[border == Border::wrap ? wrap_index(n - 1 + i, n) : n - 1];
    }
}

void gaussian_line(const float* in, float* out, int n, const std::vector<float>& k, Border border,
                   std::vector<float>& ext) {
    const int r = int(k.size() / 2);
    ext.resize(size_t(n) + 2 * r);
    pad_line(in, n, r, border, ext.data());
    // Tap-major: vectorises across the line, and each out[i] still sums k[j] e[i + j] in ascending j from
    // 0 (the same bits as one sum per sample).
    std::fill(out, out + n, 0.f);
    for (size_t j = 0; j < k.size(); ++j) {
        const float kj = k[j];
        const float* e = ext.data() + j;
        for (int i = 0; i < n; ++i) out[i] += kj * e[i];
    }
}

void box_line(const float* in, float* out, int n, int r, Border border, std::vector<float>& ext,
              std::vector<double>& prefix) {
    ext.resize(size_t(n) + 2 * r);
    pad_line(in, n, r, border, ext.data());
    prefix.resize(ext.size() + 1);
    prefix[0] = 0.0;
    for (size_t i = 0; i < ext.size(); ++i) prefix[i + 1] = prefix[i] + ext[i];
    const double inv = 1.0 / (2 * r + 1);
    for (int i = 0; i < n; ++i) out[i] = float((prefix[i + 2 * r + 1] - prefix[i]) * inv);
}

// Box radii of three passes whose total variance matches sigma^2 (Kovesi's construction).
std::vector<int> box_radii(float sigma) {
    const int n = 3;
    const double ideal = std::sqrt(12.0 * sigma * sigma / n + 1.0);
    int wl = int(std::floor(ideal));
    if (wl % 2 == 0) --wl;
    const int wu = wl + 2;
    const double m = std::round((12.0 * sigma * sigma - n * wl * wl - 4.0 * n * wl - 3.0 * n) / (-4.0 * wl - 4.0));
    std::vector<int> radii;
    for (int i = 0; i < n; ++i) radii.push_back(((i < m) ? wl : wu) / 2);
    return radii;
}

// The sampled Gaussian (radius 3 sigma, normalised) for sigma <= 8; larger ones are box passes.
constexpr float kMaxExactSigma = 8.f;
std::vector<float> gaussian_kernel(float sigma) {
    const int r = std::max(1, int(std::ceil(3.f * sigma)));
    std::vector<float> kernel(2 * r + 1);
    double sum = 0.0;
    for (int i = -r; i <= r; ++i) sum += kernel[i + r] = float(std::exp(-0.5 * i * i / (double(sigma) * sigma)));
    for (float& v : kernel) v = float(v / sum);
    return kernel;
}

// Blurs each row of a plane (w x h) in place.
void blur_rows(std::vector<float>& plane, int w, int h, float sigma, Border border) {
    if (w <= 1) return;
    std::vector<float> kernel;
    std::vector<int> radii;
    if (sigma <= kMaxExactSigma) kernel = gaussian_kernel(sigma);
    else radii = box_radii(sigma);
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rg) {
        std::vector<float> ext, tmp(w);
        std::vector<double> prefix;
        for (int y = rg.begin(); y < rg.end(); ++y) {
            float* row = plane.data() + size_t(y) * w;
            if (!kernel.empty()) {
                gaussian_line(row, tmp.data(), w, kernel, border, ext);
                std::copy(tmp.begin(), tmp.end(), row);
            } else {
                for (int r : radii) {
                    box_line(row, tmp.data(), w, r, border, ext, prefix);
                    std::copy(tmp.begin(), tmp.end(), row);
                }
            }
        }
    });
}

// The exact Gaussian down the columns, a whole output row at a time as a weighted sum of input rows: the
// same products summed in the same order as gaussian_line on a transposed plane (so the same bits), without
// the two transposes (which cost more than the filtering on power-of-two widths: their strided writes
// alias in the cache).
void gaussian_columns(std::vector<float>& plane, int w, int h, const std::vector<float>& k, Border border,
                      std::vector<float>& out) {
    const int r = int(k.size() / 2);
    out.resize(plane.size());
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rg) {
        for (int y = rg.begin(); y < rg.end(); ++y) {
            float* o = out.data() + size_t(y) * w;
            std::fill(o, o + w, 0.f);
            for (int j = 0; j <= 2 * r; ++j) {
                const int i = y - r + j;
                const int src = i >= 0 && i < h            ? i
                                : border == Border::wrap ? wrap_index(i, h)
                                                         : (i < 0 ? 0 : h - 1);
                const float* in = plane.data() + size_t(src) * w;
                const float kj = k[size_t(j)];
                for (int x = 0; x < w; ++x) o[x] += kj * in[x];
            }
        }
    });
    plane.swap(out);
}

// Tiled: a plain column-order write strides by a whole row per element and thrashes the cache (measured:
// blurring 1024^2 took ~10x longer than the filtering itself).
void transpose(const std::vector<float>& in, int w, int h, std::vector<float>& out) {
    out.resize(in.size());
    constexpr int T = 32;
    tbb::parallel_for(tbb::blocked_range<int>(0, (h + T - 1) / T), [&](const tbb::blocked_range<int>& r) {
        for (int by = r.begin(); by < r.end(); ++by) {
            const int y0 = by * T, y1 = std::min(h, y0 + T);
            for (int x0 = 0; x0 < w; x0 += T) {
                const int x1 = std::min(w, x0 + T);
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) out[size_t(x) * h + y] = in[size_t(y) * w + x];
            }
        }
    });
}

float clamp01(float v) { return std::min(1.f, std::max(0.f, v)); }

void rgb_to_hsv(float r, float g, float b, float& h, float& s, float& v) {
    const float mx = std::max({r, g, b}), mn = std::min({r, g, b});
    const float d = mx - mn;
    v = mx;
    s = mx > 0.f ? d / mx : 0.f;
    if (d <= 0.f) {
        h = 0.f;
        return;
    }
    if (mx == r) h = (g - b) / d;
    else if (mx == g) h = 2.f + (b - r) / d;
    else h = 4.f + (r - g) / d;
    h /= 6.f;
    if (h < 0.f) h += 1.f;
}

void hsv_to_rgb(float h, float s, float v, float& r, float& g, float& b) {
    h = (h - std::floor(h)) * 6.f;
    const int i = std::min(5, int(h));
    const float f = h - i;
    const float p = v * (1.f - s), q = v * (1.f - s * f), t = v * (1.f - s * (1.f - f));
    switch (i) {
        case 0: r = v, g = t, b = p; break;
        case 1: r = q, g = v, b = p; break;
        case 2: r = p, g = v, b = t; break;
        case 3: r = p, g = q, b = v; break;
        case 4: r = t, g = p, b = v; break;
        default: r = v, g = p, b = q; break;
    }
}

// Integer hash -> [0, 1): deterministic lattice values for hsv_noise.
float lattice(int x, int y, uint32_t seed, uint32_t channel) {
    uint32_t h = uint32_t(x) * 0x8da6b343u ^ uint32_t(y) * 0xd8163841u ^ seed * 0xcb1ab31fu ^
                 (channel + 1u) * 0x165667b1u;
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return float(h >> 8) * (1.f / 16777216.f);
}

float value_noise(float x, float y, uint32_t seed, uint32_t channel) {
    const float fx = std::floor(x), fy = std::floor(y);
    const int ix = int(fx), iy = int(fy);
    float tx = x - fx, ty = y - fy;
    tx = tx * tx * (3.f - 2.f * tx);
    ty = ty * ty * (3.f - 2.f * ty);
    const float a = lattice(ix, iy, seed, channel), b = lattice(ix + 1, iy, seed, channel);
    const float c = lattice(ix, iy + 1, seed, channel), d = lattice(ix + 1, iy + 1, seed, channel);
    return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

bool to_cossin(const OIIO::ImageBuf& in, OIIO::ImageBuf& cs, const char* what, std::string& error) {
    if (in.spec().nchannels < 3) {
        error = std::string(what) + ": mode rotation needs a hue-encoded RGB image, got " +
                std::to_string(in.spec().nchannels) + " channel(s)";
        return false;
    }
    OIIO::ImageBuf rgb = in;
    if (in.spec().nchannels > 3) rgb = OIIO::ImageBufAlgo::channels(in, 3, {0, 1, 2});
    cs = rotation_hue_to_cossin(rgb);
    if (!cs.initialized() || cs.spec().nchannels != 2) {
        error = std::string(what) + ": rotation_hue_to_cossin did not give a 2-channel image";
        return false;
    }
    return true;
}

}  // namespace

bool parse_border(const std::string& text, Border& out) {
    if (text == "wrap") out = Border::wrap;
    else if (text == "clamp") out = Border::clamp;
    else return false;
    return true;
}

bool parse_filter_mode(const std::string& text, FilterMode& out) {
    if (text == "color" || text == "colour") out = FilterMode::color;
    else if (text == "rotation") out = FilterMode::rotation;
    else return false;
    return true;
}

int alpha_channel_of(const OIIO::ImageSpec& spec) {
    if (spec.alpha_channel >= 0 && spec.alpha_channel < spec.nchannels) return spec.alpha_channel;
    if (spec.nchannels == 2 || spec.nchannels == 4) return spec.nchannels - 1;
    return -1;
}

bool brightness_contrast(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, float brightness, float contrast,
                         std::string& error) {
    Pixels p;
    if (!get(in, p, "brightness_contrast", error)) return false;
    if (!std::isfinite(brightness) || !std::isfinite(contrast) || contrast < -1.f) {
        error = "brightness_contrast: brightness must be finite and contrast >= -1";
        return false;
    }
    const float k = 1.f + contrast;
    for_each_colour(p, alpha_channel_of(in.spec()), [&](float v) { return (v - 0.5f) * k + 0.5f + brightness; });
    put(in.spec(), p, out);
    return true;
}

bool levels(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const LevelsOptions& o, std::string& error) {
    if (!(o.in_white != o.in_black) || !(o.gamma > 0.f) || !std::isfinite(o.gamma)) {
        error = "levels: in_white must differ from in_black and gamma must be > 0";
        return false;
    }
    Pixels p;
    if (!get(in, p, "levels", error)) return false;
    const float inv_range = 1.f / (o.in_white - o.in_black);
    const float inv_gamma = 1.f / o.gamma;
    for_each_colour(p, alpha_channel_of(in.spec()), [&](float v) {
        float t = clamp01((v - o.in_black) * inv_range);
        if (o.gamma != 1.f) t = std::pow(t, inv_gamma);
        return o.out_black + t * (o.out_white - o.out_black);
    });
    put(in.spec(), p, out);
    return true;
}

namespace {
MonotoneCurve monotone_curve(const Curve& curve) {
    std::vector<std::pair<float, float>> points;
    points.reserve(curve.points.size());
    for (const auto& p : curve.points) points.emplace_back(p.x, p.y);
    return MonotoneCurve(points, curve.interpolation == "linear");
}
}  // namespace

float eval_curve(const Curve& curve, float x) { return monotone_curve(curve)(x); }

bool curves(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const Curve& curve, std::string& error) {
    if (curve.points.empty()) {
        error = "curves: the curve has no control points";
        return false;
    }
    if (curve.interpolation != "monotone" && curve.interpolation != "linear") {
        error = "curves: unknown interpolation '" + curve.interpolation + "' (monotone or linear)";
        return false;
    }
    Pixels p;
    if (!get(in, p, "curves", error)) return false;
    constexpr int N = 4096;
    std::vector<float> lut(N + 1);
    const MonotoneCurve f = monotone_curve(curve);
    for (int i = 0; i <= N; ++i) lut[i] = f(float(i) / N);
    for_each_colour(p, alpha_channel_of(in.spec()), [&](float v) {
        const float x = clamp01(v) * N;
        const int i = std::min(N - 1, int(x));
        const float f = x - i;
        return lut[i] + f * (lut[i + 1] - lut[i]);
    });
    put(in.spec(), p, out);
    return true;
}

void blur_pixels(std::vector<float>& px, int w, int h, int nc, float sigma, Border border) {
    if (!(sigma > 0.f) || w <= 0 || h <= 0 || nc <= 0) return;
    std::vector<float> tr;
    auto blur_plane = [&](std::vector<float>& plane) {
        blur_rows(plane, w, h, sigma, border);
        if (h <= 1) return;
        if (sigma <= kMaxExactSigma) {
            gaussian_columns(plane, w, h, gaussian_kernel(sigma), border, tr);
        } else {
            transpose(plane, w, h, tr);
            blur_rows(tr, h, w, sigma, border);
            transpose(tr, h, w, plane);
        }
    };
    if (nc == 1) return blur_plane(px);  // the common height/mask case: in place, one scratch buffer
    std::vector<float> plane(size_t(w) * h);
    for (int c = 0; c < nc; ++c) {
        for (size_t i = 0; i < plane.size(); ++i) plane[i] = px[i * nc + c];
        blur_plane(plane);
        for (size_t i = 0; i < plane.size(); ++i) px[i * nc + c] = plane[i];
    }
}

bool blur(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const BlurOptions& o, std::string& error) {
    if (!(o.sigma >= 0.f) || !std::isfinite(o.sigma)) {
        error = "blur: sigma must be >= 0";
        return false;
    }
    if (o.mode == FilterMode::rotation) {
        if (!in.initialized() || in.spec().width <= 0) {
            error = "blur: the image is empty";
            return false;
        }
        OIIO::ImageBuf cs;
        if (!to_cossin(in, cs, "blur", error)) return false;
        Pixels p;
        if (!get(cs, p, "blur", error)) return false;
        blur_pixels(p.v, p.w, p.h, p.c, o.sigma, o.border);
        OIIO::ImageBuf blurred;
        put(cs.spec(), p, blurred);
        out = rotation_cossin_to_hue(blurred);
        return true;
    }
    Pixels p;
    if (!get(in, p, "blur", error)) return false;
    blur_pixels(p.v, p.w, p.h, p.c, o.sigma, o.border);
    put(in.spec(), p, out);
    return true;
}

bool sharpen(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, float sigma, float amount, Border border,
             std::string& error) {
    if (!(sigma >= 0.f) || !std::isfinite(amount)) {
        error = "sharpen: sigma must be >= 0 and amount finite";
        return false;
    }
    Pixels p;
    if (!get(in, p, "sharpen", error)) return false;
    std::vector<float> low = p.v;
    blur_pixels(low, p.w, p.h, p.c, sigma, border);
    const int alpha = alpha_channel_of(in.spec());
    for (size_t i = 0; i < p.v.size(); ++i)
        if (int(i % p.c) != alpha) p.v[i] += amount * (p.v[i] - low[i]);
    put(in.spec(), p, out);
    return true;
}

bool invert(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& error) {
    Pixels p;
    if (!get(in, p, "invert", error)) return false;
    for_each_colour(p, alpha_channel_of(in.spec()), [](float v) { return 1.f - v; });
    put(in.spec(), p, out);
    return true;
}

bool hsv_noise(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const HsvNoiseOptions& o, std::string& error) {
    Pixels p;
    if (!get(in, p, "hsv_noise", error)) return false;
    if (p.c != 3 && p.c != 4) {
        error = "hsv_noise: needs an RGB or RGBA image, got " + std::to_string(p.c) + " channel(s)";
        return false;
    }
    if (!(o.size >= 1.f)) {
        error = "hsv_noise: size must be >= 1 pixel";
        return false;
    }
    const float inv = 1.f / o.size;
    tbb::parallel_for(tbb::blocked_range<int>(0, p.h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y)
            for (int x = 0; x < p.w; ++x) {
                float* px = &p.at(x, y, 0);
                float hh, s, v;
                rgb_to_hsv(px[0], px[1], px[2], hh, s, v);
                const float fx = (x + 0.5f) * inv, fy = (y + 0.5f) * inv;
                hh += o.hue * (2.f * value_noise(fx, fy, o.seed, 0) - 1.f);
                s = clamp01(s + o.saturation * (2.f * value_noise(fx, fy, o.seed, 1) - 1.f));
                v = std::max(0.f, v + o.value * (2.f * value_noise(fx, fy, o.seed, 2) - 1.f));
                hsv_to_rgb(hh, s, v, px[0], px[1], px[2]);
            }
    });
    put(in.spec(), p, out);
    return true;
}

bool resize(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, const ResizeOptions& o, std::string& error) {
    const auto& s = in.spec();
    if (!in.initialized() || s.width <= 0 || s.height <= 0) {
        error = "resize: the image is empty";
        return false;
    }
    int w = o.width, h = o.height;
    if (w < 0 || h < 0) {
        error = "resize: width and height must be >= 0";
        return false;
    }
    if (w == 0 && h == 0) {
        if (!(o.scale > 0.f) || !std::isfinite(o.scale)) {
            error = "resize: scale must be > 0";
            return false;
        }
        w = std::max(1, int(std::lround(s.width * double(o.scale))));
        h = std::max(1, int(std::lround(s.height * double(o.scale))));
    } else if (w == 0) {
        w = std::max(1, int(std::lround(double(s.width) * h / s.height)));
    } else if (h == 0) {
        h = std::max(1, int(std::lround(double(s.height) * w / s.width)));
    }
    if (double(w) * h > 1 << 28) {
        error = "resize: target " + std::to_string(w) + " x " + std::to_string(h) + " is too large";
        return false;
    }
    OIIO::ImageBuf src;
    if (o.mode == FilterMode::rotation) {
        if (!to_cossin(in, src, "resize", error)) return false;
    } else {
        src.copy(in, OIIO::TypeDesc::FLOAT);
    }
    OIIO::ImageSpec ds(w, h, src.spec().nchannels, OIIO::TypeDesc::FLOAT);
    ds.channelnames = src.spec().channelnames;
    ds.alpha_channel = src.spec().alpha_channel;
    OIIO::ImageBuf dst(ds);
    if (!OIIO::ImageBufAlgo::resize(dst, src, o.filter, 0.f, dst.roi())) {
        error = "resize: " + dst.geterror();
        return false;
    }
    if (o.mode == FilterMode::rotation) out = rotation_cossin_to_hue(dst);
    else out = std::move(dst);
    return true;
}

bool mix(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b, const OIIO::ImageBuf* mask, float factor,
         OIIO::ImageBuf& out, std::string& error) {
    Pixels pa, pb, pm;
    if (!get(a, pa, "mix: input 'a'", error) || !get(b, pb, "mix: input 'b'", error)) return false;
    if (pa.w != pb.w || pa.h != pb.h || pa.c != pb.c) {
        error = "mix: inputs 'a' (" + std::to_string(pa.w) + "x" + std::to_string(pa.h) + "x" +
                std::to_string(pa.c) + ") and 'b' (" + std::to_string(pb.w) + "x" + std::to_string(pb.h) + "x" +
                std::to_string(pb.c) + ") differ in size or channels";
        return false;
    }
    if (mask) {
        if (!get(*mask, pm, "mix: input 'mask'", error)) return false;
        if (pm.w != pa.w || pm.h != pa.h || (pm.c != 1 && pm.c != pa.c)) {
            error = "mix: input 'mask' must match 'a' in size and have 1 or " + std::to_string(pa.c) +
                    " channel(s)";
            return false;
        }
    }
    for (size_t i = 0; i < pa.v.size(); ++i) {
        float t = factor;
        if (mask) t *= pm.c == 1 ? pm.v[i / pa.c] : pm.v[i];
        pa.v[i] = pa.v[i] * (1.f - t) + pb.v[i] * t;
    }
    put(a.spec(), pa, out);
    return true;
}

bool over(const OIIO::ImageBuf& fg, const OIIO::ImageBuf& bg, OIIO::ImageBuf& out, std::string& error) {
    Pixels f, b;
    if (!get(fg, f, "over: input 'fg'", error) || !get(bg, b, "over: input 'bg'", error)) return false;
    const int fa = alpha_channel_of(fg.spec());
    const int ba = alpha_channel_of(bg.spec());
    if (fa < 0) {
        error = "over: input 'fg' has no alpha channel (needs 2 or 4 channels)";
        return false;
    }
    const int fcol = f.c - 1, bcol = b.c - (ba >= 0 ? 1 : 0);
    if (f.w != b.w || f.h != b.h || fcol != bcol) {
        error = "over: inputs 'fg' and 'bg' differ in size or colour channels";
        return false;
    }
    const size_t n = size_t(f.w) * f.h;
    for (size_t i = 0; i < n; ++i) {
        const float af = clamp01(f.v[i * f.c + fa]);
        const float ab = ba >= 0 ? clamp01(b.v[i * b.c + ba]) : 1.f;
        const float ao = af + ab * (1.f - af);
        int kf = 0, kb = 0;
        for (int k = 0; k < fcol; ++k, ++kf, ++kb) {
            if (kf == fa) ++kf;
            if (kb == ba) ++kb;
            const float cf = f.v[i * f.c + kf], cb = b.v[i * b.c + kb];
            b.v[i * b.c + kb] = ao > 0.f ? (cf * af + cb * ab * (1.f - af)) / ao : 0.f;
        }
        if (ba >= 0) b.v[i * b.c + ba] = ao;
    }
    put(bg.spec(), b, out);
    return true;
}

bool channel_pick(const OIIO::ImageBuf& in, const std::string& channels, OIIO::ImageBuf& out,
                  std::string& error) {
    const auto& s = in.spec();
    if (!in.initialized() || s.width <= 0 || s.height <= 0) {
        error = "channel_pick: the image is empty";
        return false;
    }
    std::vector<int> order;
    std::vector<float> values;
    std::vector<std::string> names;
    size_t start = 0;
    while (start <= channels.size()) {
        size_t end = channels.find(',', start);
        if (end == std::string::npos) end = channels.size();
        std::string tok = channels.substr(start, end - start);
        tok.erase(0, tok.find_first_not_of(" \t"));
        tok.erase(tok.find_last_not_of(" \t") + 1);
        start = end + 1;
        if (tok.empty()) {
            error = "channel_pick: parameter 'channels': empty entry in '" + channels + "'";
            return false;
        }
        std::string low = tok;
        for (char& c : low) c = char(std::tolower(static_cast<unsigned char>(c)));
        int idx = -1;
        float value = 0.f;
        if (low[0] == '=') {
            char* endp = nullptr;
            value = std::strtof(low.c_str() + 1, &endp);
            if (!endp || *endp || low.size() == 1) {
                error = "channel_pick: parameter 'channels': '" + tok + "' is not a constant like =0.5";
                return false;
            }
        } else if (std::all_of(low.begin(), low.end(), [](char c) { return std::isdigit(uint8_t(c)); })) {
            idx = std::atoi(low.c_str());
        } else {
            for (int c = 0; c < s.nchannels; ++c) {
                std::string nm = c < int(s.channelnames.size()) ? s.channelnames[c] : "";
                for (char& ch : nm) ch = char(std::tolower(static_cast<unsigned char>(ch)));
                if (nm == low) idx = c;
            }
            if (idx < 0) {
                static const std::map<std::string, int> letters{{"r", 0}, {"g", 1}, {"b", 2}, {"a", 3},
                                                                 {"x", 0}, {"y", 1}, {"z", 2}};
                auto it = letters.find(low);
                if (low == "a") idx = alpha_channel_of(s);
                else if (it != letters.end()) idx = it->second;
                if (idx < 0 || idx >= s.nchannels) {
                    error = "channel_pick: parameter 'channels': the image has no channel '" + tok + "'";
                    return false;
                }
            }
        }
        if (low[0] != '=' && (idx < 0 || idx >= s.nchannels)) {
            error = "channel_pick: parameter 'channels': channel " + tok + " out of range (image has " +
                    std::to_string(s.nchannels) + ")";
            return false;
        }
        order.push_back(idx);
        values.push_back(value);
        names.push_back(idx >= 0 && idx < int(s.channelnames.size()) ? s.channelnames[idx] : tok);
    }
    OIIO::ImageBuf src;
    src.copy(in, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf dst;
    if (!OIIO::ImageBufAlgo::channels(dst, src, int(order.size()), order, values, names)) {
        error = "channel_pick: " + dst.geterror();
        return false;
    }
    out = std::move(dst);
    return true;
}

bool luminance(const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& error) {
    Pixels p;
    if (!get(in, p, "luminance", error)) return false;
    Pixels o;
    o.w = p.w, o.h = p.h, o.c = 1;
    o.v.resize(size_t(p.w) * p.h);
    for (size_t i = 0; i < o.v.size(); ++i) o.v[i] = matgraph::luminance(p.v.data() + i * p.c, p.c);
    OIIO::ImageSpec s(o.w, o.h, 1, OIIO::TypeDesc::FLOAT);
    s.channelnames = {"Y"};
    OIIO::ImageBuf img(s);
    img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, o.v.data());
    out = std::move(img);
    return true;
}

}  // namespace matgraph::nodes
