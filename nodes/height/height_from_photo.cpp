// matgraph — nodes/height/height_from_photo.cpp: the single-photo height estimators.
#include "nodes/height/height_from_photo.h"
#include "core/color.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "nodes/common.h"
#include "nodes/image/pyramid.h"

namespace matgraph::nodes {

namespace {

// Rec.709 luminance (first channel of grey images) and, for colour images and `chroma`, the rg chromaticity
// as two planes (r, g); read in place where the buffer allows (fresh full-size buffers cost page faults).
bool read_photo(const OIIO::ImageBuf& image, const char* what, std::vector<float>& lum,
                std::vector<float> (*chroma)[2], int& w, int& h, std::string& error) {
    const auto& s = image.spec();
    if (!image.initialized() || s.width <= 0 || s.height <= 0)
        return error = std::string(what) + ": input 'image' is empty", false;
    if (s.nchannels < 1 || s.nchannels > 4)
        return error = std::string(what) + ": input 'image' has " + std::to_string(s.nchannels) +
                       " channels (expected 1..4)",
               false;
    FloatView view;
    if (!view_pixels(image, view, error, (std::string(what) + ": input 'image'").c_str())) return false;
    w = s.width, h = s.height;
    const int nc = s.nchannels;
    const size_t n = size_t(w) * size_t(h);
    lum.resize(n);
    const bool colour = nc >= 3;
    if (chroma)
        for (auto& plane : *chroma) plane.resize(colour ? n : 0);
    for (size_t i = 0; i < n; ++i) {
        const float* p = view.data + i * size_t(nc);
        if (!std::isfinite(p[0]) || (colour && (!std::isfinite(p[1]) || !std::isfinite(p[2]))))
            return error = std::string(what) + ": input 'image' holds NaN/Inf values", false;
        lum[i] = colour ? matgraph::luminance(p[0], p[1], p[2]) : p[0];
        if (chroma && colour) {
            const float sum = std::max(p[0] + p[1] + p[2], 1e-4f);
            (*chroma)[0][i] = p[0] / sum;
            (*chroma)[1][i] = p[1] / sum;
        }
    }
    return true;
}

// f(i) for i in [0, n), spread over TBB: for element-wise loops only (each i independent: deterministic).
template <class F>
void for_each_index(size_t n, F&& f) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) f(i);
    });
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
// Unless `exact` (or the window is under sqrt(3) px, or the size is odd), the fit runs a pyramid level down,
// as He and Sun's fast guided filter: guide and signal reduced, the window means and coefficients computed
// at a quarter of the pixels, the coefficients (a and b, as there) expanded back. The window variances
// there count the reduce's and the expand's blurs, so the coefficients are smoothed by chroma_sigma in all.
void remove_chroma_explained(std::vector<float>& logl, const std::vector<float>& r, const std::vector<float>& g,
                             int w, int h, const IntrinsicOptions& o, Border border, bool exact) {
    const size_t n = logl.size();
    const double window = double(o.chroma_sigma) * o.chroma_sigma;
    const bool low =
        !exact && pyramid_can_reduce(w, h) && window >= kPyramidReduceVariance + kPyramidExpandVariance;
    std::vector<float> lr, lg, lp;
    int lw = w, lh = h;
    float mean_sigma = o.chroma_sigma, coef_sigma = o.chroma_sigma;
    if (low) {
        pyramid_reduce(r, w, h, lr, border);
        pyramid_reduce(g, w, h, lg, border);
        pyramid_reduce(logl, w, h, lp, border);
        lw = w / 2, lh = h / 2;
        mean_sigma = float(std::sqrt((window - kPyramidReduceVariance) / 4.0));
        coef_sigma = float(std::sqrt((window - kPyramidExpandVariance) / 4.0));
    } else {
        lr = r, lg = g, lp = logl;
    }
    const size_t m = lr.size();
    // I_r, I_g, p, I_r p, I_g p, I_r I_r, I_r I_g, I_g I_g, each a plane, blurred into window means.
    std::vector<std::vector<float>> q(8, std::vector<float>(m));
    for_each_index(m, [&](size_t i) {
        const float cr = lr[i], cg = lg[i], p = lp[i];
        q[0][i] = cr, q[1][i] = cg, q[2][i] = p, q[3][i] = cr * p, q[4][i] = cg * p;
        q[5][i] = cr * cr, q[6][i] = cr * cg, q[7][i] = cg * cg;
    });
    for (auto& plane : q) blur_pixels(plane, lw, lh, 1, mean_sigma, border);
    const float eps = o.chroma_tolerance * o.chroma_tolerance;
    std::vector<float> ar(m), ag(m);
    for_each_index(m, [&](size_t i) {
        const float mr = q[0][i], mg = q[1][i], mp = q[2][i];
        const float crp = q[3][i] - mr * mp, cgp = q[4][i] - mg * mp;
        const float srr = q[5][i] - mr * mr + eps, srg = q[6][i] - mr * mg, sgg = q[7][i] - mg * mg + eps;
        const float det = srr * sgg - srg * srg;
        const float inv = det > 0.f ? 1.f / det : 0.f;
        ar[i] = (sgg * crp - srg * cgp) * inv;
        ag[i] = (srr * cgp - srg * crp) * inv;
    });
    blur_pixels(ar, lw, lh, 1, coef_sigma, border);
    blur_pixels(ag, lw, lh, 1, coef_sigma, border);
    // Removed: a . (chroma - mean chroma) = a . chroma + c with c = -a . mean chroma, c formed where the
    // coefficients are (as the fast guided filter's b) so that only a_r, a_g and c go back up.
    std::vector<float>& c = q[2];
    for (size_t i = 0; i < m; ++i) c[i] = -(ar[i] * q[0][i] + ag[i] * q[1][i]);
    if (!low) {
        for (size_t i = 0; i < n; ++i) logl[i] -= ar[i] * r[i] + ag[i] * g[i] + c[i];
        return;
    }
    std::vector<float> up;
    pyramid_expand(ar, w, h, up, border);
    for_each_index(n, [&](size_t i) { logl[i] -= up[i] * r[i]; });
    pyramid_expand(ag, w, h, up, border);
    for_each_index(n, [&](size_t i) { logl[i] -= up[i] * g[i]; });
    pyramid_expand(c, w, h, up, border);
    for_each_index(n, [&](size_t i) { logl[i] -= up[i]; });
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

void bandpass_pixels_exact(std::vector<float>& px, int w, int h, const BandpassOptions& o) {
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

namespace {

// One blur of the Gaussian stack: g = G_{2^j} of the signal, held at pyramid level `level` (spacing 2^level).
// `var` is its blur in level pixels^2, so that expanding it back to full size (each expand adds
// kPyramidExpandVariance fine px^2) gives var 4^level + (4^level - 1) / 3 = 4^j full-size px^2.
struct Octave {
    std::vector<float> g;
    int w = 0, h = 0, level = 0;
    double var = 0;
};

// The expand chain's blur, in full-size px^2, from level `level` down to 0.
double expand_variance(int level) { return kPyramidExpandVariance * (std::exp2(2.0 * level) - 1.0) / 3.0; }

Octave next_octave(const Octave& a, int j, Border border) {
    Octave b;
    if (pyramid_can_reduce(a.w, a.h)) {
        // Every octave before went down a level too (sizes only shrink), so a.level == j - 1 and the
        // reduce's variance lands exactly on 4^j (see Octave).
        pyramid_reduce(a.g, a.w, a.h, b.g, border);
        b.w = a.w / 2, b.h = a.h / 2, b.level = a.level + 1;
        b.var = (a.var + kPyramidReduceVariance) / 4.0;
        return b;
    }
    // Too small or odd to halve: the rest of the octaves are exact blurs at this level.
    b = a;
    const double scale = std::exp2(2.0 * a.level);
    b.var = (std::exp2(2.0 * j) - expand_variance(a.level)) / scale;
    blur_pixels(b.g, b.w, b.h, 1, float(std::sqrt(b.var - a.var)), border);
    return b;
}

}  // namespace

void bandpass_pixels(std::vector<float>& px, int w, int h, const BandpassOptions& o) {
    if (o.exact) return bandpass_pixels_exact(px, w, h, o);
    if (o.log_offset > 0.f)
        for_each_index(px.size(), [&](size_t i) { px[i] = std::log(std::max(px[i], 0.f) + o.log_offset); });
    std::vector<Octave> g(size_t(o.bands));
    g[0].g = px, g[0].w = w, g[0].h = h, g[0].var = 1.0;
    blur_pixels(g[0].g, w, h, 1, 1.f, o.border);
    for (int j = 1; j < o.bands; ++j) g[size_t(j)] = next_octave(g[size_t(j - 1)], j, o.border);
    // Band k (k >= 1) is g[k-1] - g[k]; summed coarse to fine so that each level is expanded once:
    // r_(k-1) = w_k g[k-1] + expand(r_k - w_k g[k]).
    std::vector<float> r(g.back().g.size(), 0.f), up;
    for (int k = o.bands - 1; k >= 1; --k) {
        const Octave &fine = g[size_t(k - 1)], &coarse = g[size_t(k)];
        const float wk = band_weight(o, k);
        for_each_index(r.size(), [&](size_t i) { r[i] -= wk * coarse.g[i]; });
        if (coarse.level != fine.level) {
            pyramid_expand(r, fine.w, fine.h, up, o.border);
            r.swap(up);
        }
        for_each_index(r.size(), [&](size_t i) { r[i] += wk * fine.g[i]; });
    }
    const float w0 = band_weight(o, 0);
    for_each_index(px.size(), [&](size_t i) { px[i] = w0 * (px[i] - g[0].g[i]) + r[i]; });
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
    std::vector<float> lum, chroma[2];
    int w = 0, h = 0;
    if (!read_photo(image, "intrinsic_height", lum, &chroma, w, h, error)) return false;
    // Shading multiplies the albedo: in log luminance the two add.
    for_each_index(lum.size(),
                   [&](size_t i) { lum[i] = std::log(std::max(lum[i], 0.f) + in.log_offset); });
    if (!chroma[0].empty()) remove_chroma_explained(lum, chroma[0], chroma[1], w, h, in, bands.border, bands.exact);
    BandpassOptions o = bands;
    o.log_offset = 0.f;  // already in log
    bandpass_pixels(lum, w, h, o);
    height = finish(lum, w, h, invert);
    return true;
}

bool height_from_photo(const OIIO::ImageBuf& image, OIIO::ImageBuf& height, const PhotoHeightOptions& o,
                       std::string& error) {
    if (o.method == PhotoHeightMethod::grayscale) return grayscale_to_height(image, height, o.grayscale, error);
    if (!(o.blur >= 0.f) || !std::isfinite(o.blur) || !std::isfinite(o.brightness) || !(o.contrast >= -1.f) ||
        !std::isfinite(o.contrast))
        return error = "height_from_photo: blur must be >= 0, brightness finite and contrast >= -1", false;
    const bool ok = o.method == PhotoHeightMethod::bandpass
                        ? bandpass_height(image, height, o.bandpass, o.invert, error)
                        : intrinsic_height(image, height, o.intrinsic, o.bandpass, o.invert, error);
    if (!ok || (o.blur == 0.f && o.brightness == 0.f && o.contrast == 0.f)) return ok;
    std::vector<float> px = read_pixels(height);
    const int w = height.spec().width, h = height.spec().height;
    blur_pixels(px, w, h, 1, o.blur, o.bandpass.border);
    const float k = 1.f + o.contrast;
    for (float& v : px) v = std::clamp((v - 0.5f) * k + 0.5f + o.brightness, 0.f, 1.f);
    height = image_from_pixels(w, h, 1, px);
    height.specmod().channelnames = {"Y"};
    return true;
}

}  // namespace matgraph::nodes
