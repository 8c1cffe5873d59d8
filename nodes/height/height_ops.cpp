#include "nodes/height/height_ops.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/color.h"
#include "core/finite.h"
#include "core/sobel.h"

namespace matgraph::nodes {

namespace {

OIIO::ImageBuf make_float_image(int w, int h, int c, const std::vector<float>& px,
                                std::vector<std::string> names = {}) {
    OIIO::ImageSpec s(w, h, c, OIIO::TypeDesc::FLOAT);
    if (!names.empty()) s.channelnames = std::move(names);
    OIIO::ImageBuf img(s, OIIO::InitializePixels::No);
    std::copy(px.begin(), px.end(), static_cast<float*>(img.localpixels()));
    return img;
}

template <bool Paper>
inline void store_normal(float nx, float ny, float* o) {
    if constexpr (Paper) {
        o[0] = nx;
        o[1] = ny;
        o[2] = 1.f - std::sqrt(nx * nx + ny * ny);
    } else {
        const float inv = 1.f / std::sqrt(nx * nx + ny * ny + 1.f);
        o[0] = nx * inv;
        o[1] = ny * inv;
        o[2] = inv;
    }
}

template <bool Paper>
void sobel_all(const float* hgt, int W, int H, const SobelOptions& o, float* out) {
    // Per-texel derivatives times W (or H): slopes per texture width; v runs up, against the rows.
    const float cx = -o.depth * float(W);
    const float cy = o.depth * float(H) * (o.convention == NormalConvention::directx ? -1.f : 1.f);
    const SobelBorder border = o.border == Border::wrap ? SobelBorder::wrap : SobelBorder::clamp;
    const int grain = std::max(1, 16384 / std::max(1, W));
    tbb::parallel_for(tbb::blocked_range<int>(0, H, grain), [&](const tbb::blocked_range<int>& r) {
        sobel_gradient_rows(hgt, W, H, 1, border, r.begin(), r.end(), [&](int x, int y, float dx, float dy) {
            store_normal<Paper>(cx * dx, cy * dy, out + (size_t(y) * W + x) * 3);
        });
    });
}

// dh/du and dh/dv (per texture width, v up) by the same Sobel stencil, for the convention detector.
void sobel_gradients(const float* hgt, int W, int H, Border border, std::vector<float>& gu,
                     std::vector<float>& gv) {
    gu.assign(size_t(W) * H, 0.f);
    gv.assign(size_t(W) * H, 0.f);
    sobel_gradient_rows(hgt, W, H, 1, border == Border::wrap ? SobelBorder::wrap : SobelBorder::clamp, 0, H,
                        [&](int x, int y, float dx, float dy) {
                            gu[size_t(y) * W + x] = float(W) * dx;
                            gv[size_t(y) * W + x] = -float(H) * dy;
                        });
}

}  // namespace

bool view_pixels(const OIIO::ImageBuf& img, FloatView& v, std::string& error, const char* what) {
    const auto& s = img.spec();
    if (!img.initialized() || s.width <= 0 || s.height <= 0 || s.nchannels <= 0) {
        error = std::string(what) + ": the image is empty";
        return false;
    }
    const size_t n = size_t(s.width) * s.height * s.nchannels;
    if (s.format == OIIO::TypeDesc::FLOAT && img.localpixels() && img.storage() == OIIO::ImageBuf::LOCALBUFFER &&
        img.pixel_stride() == OIIO::stride_t(sizeof(float) * s.nchannels) &&
        img.scanline_stride() == OIIO::stride_t(sizeof(float) * s.nchannels * s.width) && s.x == 0 && s.y == 0 &&
        s.depth == 1) {
        v.data = static_cast<const float*>(img.localpixels());
        return true;
    }
    v.storage.resize(n);
    if (!img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, v.storage.data())) {
        error = std::string(what) + ": cannot read pixels: " + img.geterror();
        return false;
    }
    v.data = v.storage.data();
    return true;
}

bool parse_normal_convention(const std::string& text, NormalConvention& out) {
    if (text == "opengl") out = NormalConvention::opengl;
    else if (text == "directx") out = NormalConvention::directx;
    else return false;
    return true;
}

bool parse_sobel_method(const std::string& text, SobelMethod& out) {
    if (text == "default" || text == "standard") out = SobelMethod::standard;
    else if (text == "paper") out = SobelMethod::paper;
    else return false;
    return true;
}

void sobel_normal_pixels(const float* height, int w, int h, const SobelOptions& o, std::vector<float>& out) {
    out.resize(size_t(w) * h * 3);
    if (o.method == SobelMethod::paper) sobel_all<true>(height, w, h, o, out.data());
    else sobel_all<false>(height, w, h, o, out.data());
}

bool sobel_normal(const OIIO::ImageBuf& height, OIIO::ImageBuf& normal, const SobelOptions& o,
                  std::string& error) {
    FloatView v;
    if (!view_pixels(height, v, error, "sobel_normal: input 'height'")) return false;
    const auto& s = height.spec();
    if (s.nchannels != 1) {
        error = "sobel_normal: input 'height' must have 1 channel, got " + std::to_string(s.nchannels) +
                " (pick one with channel_pick or luminance)";
        return false;
    }
    if (!std::isfinite(o.depth)) {
        error = "sobel_normal: parameter 'depth' must be finite";
        return false;
    }
    const size_t n = size_t(s.width) * s.height;
    if (size_t bad = matgraph::count_non_finite(v.data, n)) {
        error = "sobel_normal: input 'height' holds " + std::to_string(bad) + " NaN/Inf value(s)";
        return false;
    }
    OIIO::ImageSpec os(s.width, s.height, 3, OIIO::TypeDesc::FLOAT);
    os.channelnames = {"X", "Y", "Z"};
    OIIO::ImageBuf img(os, OIIO::InitializePixels::No);
    float* out = static_cast<float*>(img.localpixels());
    if (o.method == SobelMethod::paper) sobel_all<true>(v.data, s.width, s.height, o, out);
    else sobel_all<false>(v.data, s.width, s.height, o, out);
    normal = std::move(img);
    return true;
}

bool normal_encode(const OIIO::ImageBuf& normal, OIIO::ImageBuf& encoded, std::string& error) {
    FloatView v;
    if (!view_pixels(normal, v, error, "normal_encode: input 'normal'")) return false;
    const auto& s = normal.spec();
    if (s.nchannels != 3) {
        error = "normal_encode: input 'normal' must have 3 channels, got " + std::to_string(s.nchannels);
        return false;
    }
    std::vector<float> px(size_t(s.width) * s.height * 3);
    for (size_t i = 0; i < px.size(); ++i) {
        const float e = v.data[i] * 0.5f + 0.5f;
        px[i] = std::isfinite(e) ? std::min(1.f, std::max(0.f, e)) : 0.5f;
    }
    encoded = make_float_image(s.width, s.height, 3, px, {"R", "G", "B"});
    return true;
}

bool normal_decode(const OIIO::ImageBuf& enc, OIIO::ImageBuf& normal, NormalConvention convention,
                   std::string& error) {
    FloatView v;
    if (!view_pixels(enc, v, error, "normal_decode: input 'image'")) return false;
    const auto& s = enc.spec();
    if (s.nchannels < 3) {
        error = "normal_decode: input 'image' needs 3 channels (RGB), got " + std::to_string(s.nchannels);
        return false;
    }
    const size_t n = size_t(s.width) * s.height;
    std::vector<float> px(n * 3);
    const float fy = convention == NormalConvention::directx ? -1.f : 1.f;
    for (size_t i = 0; i < n; ++i) {
        const float* p = v.data + i * s.nchannels;
        float x = 2.f * p[0] - 1.f, y = fy * (2.f * p[1] - 1.f), z = 2.f * p[2] - 1.f;
        const float len = std::sqrt(x * x + y * y + z * z);
        if (!(len > 1e-6f) || !std::isfinite(len)) x = 0.f, y = 0.f, z = 1.f;
        else x /= len, y /= len, z /= len;
        px[3 * i] = x, px[3 * i + 1] = y, px[3 * i + 2] = z;
    }
    normal = make_float_image(s.width, s.height, 3, px, {"X", "Y", "Z"});
    return true;
}

bool normal_to_height_gradients(const OIIO::ImageBuf& normal, float depth, OIIO::ImageBuf& gradients,
                                std::string& error) {
    if (!(std::abs(depth) > 0.f) || !std::isfinite(depth)) {
        error = "normal_to_height_gradients: depth must be finite and non-zero";
        return false;
    }
    FloatView v;
    if (!view_pixels(normal, v, error, "normal_to_height_gradients: input 'normal'")) return false;
    const auto& s = normal.spec();
    if (s.nchannels != 3) {
        error = "normal_to_height_gradients: input 'normal' must have 3 channels, got " +
                std::to_string(s.nchannels);
        return false;
    }
    const size_t n = size_t(s.width) * s.height;
    std::vector<float> px(n * 2);
    for (size_t i = 0; i < n; ++i) {
        const float* p = v.data + 3 * i;
        const float z = std::max(1e-3f, p[2]);
        px[2 * i] = std::isfinite(p[0]) ? -p[0] / (depth * z) : 0.f;
        px[2 * i + 1] = std::isfinite(p[1]) ? -p[1] / (depth * z) : 0.f;
    }
    gradients = make_float_image(s.width, s.height, 2, px, {"dhdu", "dhdv"});
    return true;
}

double pearson_correlation(const std::vector<float>& a, const std::vector<float>& b) {
    const size_t n = std::min(a.size(), b.size());
    if (n == 0) return 0.0;
    double ma = 0, mb = 0;
    for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
    ma /= double(n);
    mb /= double(n);
    double sab = 0, saa = 0, sbb = 0;
    for (size_t i = 0; i < n; ++i) {
        const double da = a[i] - ma, db = b[i] - mb;
        sab += da * db, saa += da * da, sbb += db * db;
    }
    if (saa <= 0 || sbb <= 0) return 0.0;
    return sab / std::sqrt(saa * sbb);
}

bool normal_convention_detect(const OIIO::ImageBuf& normal, const OIIO::ImageBuf& height, ConventionGuess& out,
                              std::string& error) {
    FloatView nv, hv;
    if (!view_pixels(normal, nv, error, "normal_convention_detect: input 'normal'")) return false;
    if (!view_pixels(height, hv, error, "normal_convention_detect: input 'height'")) return false;
    const auto& ns = normal.spec();
    const auto& hs = height.spec();
    if (ns.nchannels < 3) {
        error = "normal_convention_detect: input 'normal' needs 3 channels, got " + std::to_string(ns.nchannels);
        return false;
    }
    if (hs.nchannels != 1) {
        error = "normal_convention_detect: input 'height' must have 1 channel, got " + std::to_string(hs.nchannels);
        return false;
    }
    if (ns.width != hs.width || ns.height != hs.height) {
        error = "normal_convention_detect: inputs 'normal' and 'height' differ in size";
        return false;
    }
    std::vector<float> gu, gv;
    sobel_gradients(hv.data, hs.width, hs.height, Border::wrap, gu, gv);
    const size_t n = gu.size();
    std::vector<float> nx(n), ny(n);
    for (size_t i = 0; i < n; ++i) {
        nx[i] = nv.data[i * ns.nchannels];
        ny[i] = nv.data[i * ns.nchannels + 1];
        gu[i] = -gu[i];
        gv[i] = -gv[i];
    }
    out.correlation_x = pearson_correlation(nx, gu);
    out.correlation_y = pearson_correlation(ny, gv);
    out.convention = out.correlation_y >= 0 ? NormalConvention::opengl : NormalConvention::directx;
    out.confident = std::abs(out.correlation_y) >= 0.2 && out.correlation_x >= 0.2;
    return true;
}

void normalize_percentiles(std::vector<float>& px, double low_q, double high_q) {
    if (px.empty()) return;
    float mn = std::numeric_limits<float>::max(), mx = std::numeric_limits<float>::lowest();
    for (float v : px) {
        mn = std::min(mn, v);
        mx = std::max(mx, v);
    }
    // Percentiles from a fine histogram (1/65536 of the range): no sorted copy needed.
    constexpr int kBins = 65536;
    float lo = mn, hi = mx;
    if (mx > mn) {
        std::vector<uint32_t> hist(kBins, 0);
        const double scale = kBins / (double(mx) - mn);
        for (float v : px) hist[std::min(kBins - 1, int((v - mn) * scale))]++;
        const double n = double(px.size());
        auto percentile = [&](double q) {
            const double target = q * (n - 1);
            double cum = 0;
            for (int b = 0; b < kBins; ++b) {
                cum += hist[b];
                if (cum > target) return float(mn + (b + 0.5) / scale);
            }
            return mx;
        };
        lo = percentile(low_q);
        hi = percentile(high_q);
    }
    const float range = hi - lo;
    for (float& v : px) v = range > 1e-12f ? (v - lo) / range : 0.5f;
}

bool grayscale_to_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const GrayToHeightOptions& o,
                         std::string& error) {
    if (!std::isfinite(o.brightness) || !std::isfinite(o.contrast) || o.contrast < -1.f) {
        error = "grayscale_to_height: brightness must be finite and contrast >= -1";
        return false;
    }
    if (!(o.blur_sigma >= 0.f) || (o.highpass && !(o.highpass_sigma > 0.f))) {
        error = "grayscale_to_height: blur_sigma must be >= 0 and highpass_sigma > 0";
        return false;
    }
    // Luminance straight from the input's pixels: on this path every fresh full-size buffer costs time.
    FloatView in;
    if (!view_pixels(image, in, error, "grayscale_to_height: input 'image'")) return false;
    const auto& spec = image.spec();
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    std::vector<float> px(size_t(w) * h);
    for (size_t i = 0; i < px.size(); ++i) {
        const float* p = in.data + i * nc;
        px[i] = matgraph::luminance(p, nc);
    }
    if (size_t bad = matgraph::count_non_finite(px.data(), px.size())) {
        error = "grayscale_to_height: input 'image' holds " + std::to_string(bad) + " NaN/Inf value(s)";
        return false;
    }
    if (o.highpass) {
        std::vector<float> low = px;
        blur_pixels(low, w, h, 1, o.highpass_sigma, o.border);
        for (size_t i = 0; i < px.size(); ++i) px[i] -= low[i];
        normalize_percentiles(px, 0.001, 0.999);
    }
    if (o.blur_sigma > 0.f) blur_pixels(px, w, h, 1, o.blur_sigma, o.border);
    const float k = 1.f + o.contrast;
    for (float& v : px) {
        v = std::min(1.f, std::max(0.f, (v - 0.5f) * k + 0.5f + o.brightness));
        if (o.invert) v = 1.f - v;
    }
    height = make_float_image(w, h, 1, px, {"Y"});
    return true;
}

}  // namespace matgraph::nodes
