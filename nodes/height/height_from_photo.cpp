// matgraph — nodes/height/height_from_photo.cpp: the single-photo height estimators.
#include "nodes/height/height_from_photo.h"
#include "core/color.h"

#include <algorithm>
#include <cmath>

#include "nodes/common.h"

namespace matgraph::nodes {

namespace {

// Rec.709 luminance (first channel of grey images) and, for colour images, rg chromaticity.
bool read_photo(const OIIO::ImageBuf& image, const char* what, std::vector<float>& lum, std::vector<float>* chroma,
                int& w, int& h, std::string& error) {
    const auto& s = image.spec();
    if (!image.initialized() || s.width <= 0 || s.height <= 0)
        return error = std::string(what) + ": input 'image' is empty", false;
    if (s.nchannels < 1 || s.nchannels > 4)
        return error = std::string(what) + ": input 'image' has " + std::to_string(s.nchannels) +
                       " channels (expected 1..4)",
               false;
    w = s.width, h = s.height;
    const int nc = s.nchannels;
    const std::vector<float> px = read_pixels(image);
    const size_t n = size_t(w) * size_t(h);
    lum.resize(n);
    const bool colour = nc >= 3;
    if (chroma) chroma->assign(colour ? 2 * n : 0, 0.f);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &px[i * size_t(nc)];
        if (!std::isfinite(p[0]) || (colour && (!std::isfinite(p[1]) || !std::isfinite(p[2]))))
            return error = std::string(what) + ": input 'image' holds NaN/Inf values", false;
        lum[i] = colour ? matgraph::luminance(p[0], p[1], p[2]) : p[0];
        if (chroma && colour) {
            const float sum = std::max(p[0] + p[1] + p[2], 1e-4f);
            (*chroma)[2 * i] = p[0] / sum;
            (*chroma)[2 * i + 1] = p[1] / sum;
        }
    }
    return true;
}

float band_weight(const BandpassOptions& o, int k) {
    if (int(o.weights.size()) == o.bands) return o.weights[size_t(k)];
    return std::exp2(float(k) * o.slope);
}

bool check_bands(const BandpassOptions& o, const char* what, std::string& error) {
    if (o.bands < 1 || o.bands > 14) return error = std::string(what) + ": bands must be 1..14", false;
    if (!std::isfinite(o.slope) || !(o.log_offset >= 0.f))
        return error = std::string(what) + ": slope must be finite and log_offset >= 0", false;
    if (!o.weights.empty() && int(o.weights.size()) != o.bands)
        return error = std::string(what) + ": " + std::to_string(o.weights.size()) + " band weights for " +
                       std::to_string(o.bands) + " bands",
               false;
    for (float v : o.weights)
        if (!std::isfinite(v)) return error = std::string(what) + ": band weights must be finite", false;
    return true;
}

// Rescaled to 0..1 by its percentiles, clamped, optionally inverted, as a 1-channel image.
OIIO::ImageBuf finish(std::vector<float>& px, int w, int h, bool invert) {
    normalize_percentiles(px, 0.001, 0.999);
    for (float& v : px) {
        v = std::clamp(v, 0.f, 1.f);
        if (invert) v = 1.f - v;
    }
    OIIO::ImageBuf out = image_from_pixels(w, h, 1, px);
    out.specmod().channelnames = {"Y"};
    return out;
}

// The albedo part of log luminance that chromaticity explains, removed: a guided filter (He et al.) with the rg
// chromaticity as guide fits log L ~ a . chroma + b in each Gaussian window; a . (chroma - its local mean) is
// then an albedo change (shading keeps chromaticity) and is subtracted, the rest is kept.
void remove_chroma_explained(std::vector<float>& logl, const std::vector<float>& chroma, int w, int h,
                             const IntrinsicOptions& o, Border border) {
    const size_t n = logl.size();
    std::vector<float> m(n * 8);  // I_r, I_g, p, I_r p, I_g p, I_r I_r, I_r I_g, I_g I_g
    for (size_t i = 0; i < n; ++i) {
        const float r = chroma[2 * i], g = chroma[2 * i + 1], p = logl[i];
        float* q = &m[8 * i];
        q[0] = r, q[1] = g, q[2] = p, q[3] = r * p, q[4] = g * p, q[5] = r * r, q[6] = r * g, q[7] = g * g;
    }
    blur_pixels(m, w, h, 8, o.chroma_sigma, border);
    const float eps = o.chroma_tolerance * o.chroma_tolerance;
    std::vector<float> coef(n * 2);
    for (size_t i = 0; i < n; ++i) {
        const float* q = &m[8 * i];
        const float mr = q[0], mg = q[1], mp = q[2];
        const float crp = q[3] - mr * mp, cgp = q[4] - mg * mp;
        const float srr = q[5] - mr * mr + eps, srg = q[6] - mr * mg, sgg = q[7] - mg * mg + eps;
        const float det = srr * sgg - srg * srg;
        const float inv = det > 0.f ? 1.f / det : 0.f;
        coef[2 * i] = (sgg * crp - srg * cgp) * inv;
        coef[2 * i + 1] = (srr * cgp - srg * crp) * inv;
    }
    blur_pixels(coef, w, h, 2, o.chroma_sigma, border);
    for (size_t i = 0; i < n; ++i) {
        const float* q = &m[8 * i];
        logl[i] -= coef[2 * i] * (chroma[2 * i] - q[0]) + coef[2 * i + 1] * (chroma[2 * i + 1] - q[1]);
    }
}

}  // namespace

bool parse_photo_height_method(const std::string& text, PhotoHeightMethod& out) {
    for (auto m : {PhotoHeightMethod::grayscale, PhotoHeightMethod::bandpass, PhotoHeightMethod::intrinsic})
        if (text == photo_height_method_name(m)) return out = m, true;
    return false;
}

const char* photo_height_method_name(PhotoHeightMethod m) {
    switch (m) {
        case PhotoHeightMethod::grayscale: return "grayscale";
        case PhotoHeightMethod::bandpass: return "bandpass";
        case PhotoHeightMethod::intrinsic: return "intrinsic";
    }
    return "?";
}

void bandpass_pixels(std::vector<float>& px, int w, int h, const BandpassOptions& o) {
    if (o.log_offset > 0.f)
        for (float& v : px) v = std::log(std::max(v, 0.f) + o.log_offset);
    // Octaves by successive blurs: blurring sigma_a by sqrt(sigma_b^2 - sigma_a^2) gives sigma_b.
    std::vector<float> prev = px, next;
    std::fill(px.begin(), px.end(), 0.f);
    float sigma = 0.f;
    for (int k = 0; k < o.bands; ++k) {
        const float target = std::exp2(float(k));
        next = prev;
        blur_pixels(next, w, h, 1, std::sqrt(target * target - sigma * sigma), o.border);
        const float wk = band_weight(o, k);
        for (size_t i = 0; i < px.size(); ++i) px[i] += wk * (prev[i] - next[i]);
        prev.swap(next);
        sigma = target;
    }
}

bool bandpass_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const BandpassOptions& options,
                     bool invert, std::string& error) {
    if (!check_bands(options, "bandpass_height", error)) return false;
    std::vector<float> lum;
    int w = 0, h = 0;
    if (!read_photo(image, "bandpass_height", lum, nullptr, w, h, error)) return false;
    bandpass_pixels(lum, w, h, options);
    height = finish(lum, w, h, invert);
    return true;
}

bool intrinsic_height(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const IntrinsicOptions& in,
                      const BandpassOptions& bands, bool invert, std::string& error) {
    if (!check_bands(bands, "intrinsic_height", error)) return false;
    if (!(in.chroma_tolerance > 0.f) || !(in.chroma_sigma > 0.f) || !(in.log_offset > 0.f) ||
        !std::isfinite(in.chroma_tolerance + in.chroma_sigma + in.log_offset))
        return error = "intrinsic_height: chroma_tolerance, chroma_sigma and log_offset must be > 0", false;
    std::vector<float> lum, chroma;
    int w = 0, h = 0;
    if (!read_photo(image, "intrinsic_height", lum, &chroma, w, h, error)) return false;
    // Shading multiplies the albedo: in log luminance the two add.
    for (float& v : lum) v = std::log(std::max(v, 0.f) + in.log_offset);
    if (!chroma.empty()) remove_chroma_explained(lum, chroma, w, h, in, bands.border);
    BandpassOptions o = bands;
    o.log_offset = 0.f;  // already in log
    bandpass_pixels(lum, w, h, o);
    height = finish(lum, w, h, invert);
    return true;
}

bool height_from_photo(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const PhotoHeightOptions& o,
                       std::string& error) {
    switch (o.method) {
        case PhotoHeightMethod::grayscale: return grayscale_to_height(image, height, o.grayscale, error);
        case PhotoHeightMethod::bandpass: return bandpass_height(image, height, o.bandpass, o.invert, error);
        case PhotoHeightMethod::intrinsic:
            return intrinsic_height(image, height, o.intrinsic, o.bandpass, o.invert, error);
    }
    return error = "height_from_photo: unknown method", false;
}

}  // namespace matgraph::nodes
