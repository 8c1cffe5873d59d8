#include "nodes/interchange/normal_convention.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "nodes/common.h"

namespace matgraph::nodes {
namespace {

bool check_normal_input(const OIIO::ImageBuf& img, const char* fn, std::string& error) {
    if (!img.initialized() || img.spec().width <= 0 || img.spec().height <= 0) {
        error = std::string(fn) + ": input 'normal' is empty";
        return false;
    }
    if (img.spec().nchannels < 3) {
        error = std::string(fn) + ": input 'normal' needs 3 channels, got " + std::to_string(img.spec().nchannels);
        return false;
    }
    if (!all_finite(img)) {
        error = std::string(fn) + ": input 'normal' holds NaN/Inf values";
        return false;
    }
    return true;
}

double median_of(std::vector<double> v) {
    if (v.empty()) return 0.0;
    auto mid = v.begin() + v.size() / 2;
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// The alpha that makes the texel a unit vector once divided out (see unpremultiply_normal).
double solve_alpha(double r, double g, double b) {
    const double e2 = r * r + g * g + b * b, s = r + g + b;
    if (e2 < 1e-12) return 0.0;
    const double disc = s * s - 2.0 * e2;
    // Quantisation can push the discriminant slightly negative; the double root is the closest fit then.
    const double inv = (s + std::sqrt(std::max(disc, 0.0))) / (2.0 * e2);
    return std::clamp(1.0 / inv, 1e-3, 1.0);
}

}  // namespace

bool detect_premultiplied_normal(const OIIO::ImageBuf& encoded, PremultipliedInfo& out, std::string& error) {
    if (!check_normal_input(encoded, "detect_premultiplied_normal", error)) return false;
    const int nc = encoded.spec().nchannels;
    const auto px = read_pixels(encoded);
    const size_t n = px.size() / nc;
    std::vector<double> len(n), alpha(n);
    size_t low = 0;
    for (size_t i = 0; i < n; ++i) {
        const float* p = &px[i * nc];
        const double x = 2.0 * p[0] - 1.0, y = 2.0 * p[1] - 1.0, z = 2.0 * p[2] - 1.0;
        len[i] = std::sqrt(x * x + y * y + z * z);
        if (len[i] < 0.9) ++low;
        alpha[i] = solve_alpha(p[0], p[1], p[2]);
    }
    out.median_length = median_of(std::move(len));
    out.median_alpha = median_of(std::move(alpha));
    out.low_fraction = double(low) / double(n);
    out.premultiplied = out.low_fraction > 0.25;
    return true;
}

bool unpremultiply_normal(const OIIO::ImageBuf& encoded, OIIO::ImageBuf& unpremultiplied, OIIO::ImageBuf& alpha,
                          std::string& error) {
    if (!check_normal_input(encoded, "unpremultiply_normal", error)) return false;
    const int w = encoded.spec().width, h = encoded.spec().height, nc = encoded.spec().nchannels;
    const auto px = read_pixels(encoded);
    const size_t n = size_t(w) * h;
    std::vector<float> rgb(n * 3), a(n);
    for (size_t i = 0; i < n; ++i) {
        const float* p = &px[i * nc];
        const double al = solve_alpha(p[0], p[1], p[2]);
        a[i] = float(al);
        for (int c = 0; c < 3; ++c)
            rgb[i * 3 + c] = al < 0.02 ? (c == 2 ? 1.f : 0.5f) : float(std::clamp(p[c] / al, 0.0, 1.0));
    }
    unpremultiplied = image_from_pixels(w, h, 3, rgb);
    alpha = image_from_pixels(w, h, 1, a);
    return true;
}

bool curl_normal_convention(const OIIO::ImageBuf& normal, const OIIO::ImageBuf* weight, double min_confidence,
                            CurlConvention& out, std::string& error) {
    if (!check_normal_input(normal, "curl_normal_convention", error)) return false;
    const int w = normal.spec().width, h = normal.spec().height, nc = normal.spec().nchannels;
    if (w < 3 || h < 3) {
        error = "curl_normal_convention: input 'normal' must be at least 3x3";
        return false;
    }
    std::vector<float> wt;
    if (weight) {
        if (weight->spec().width != w || weight->spec().height != h || weight->spec().nchannels != 1) {
            error = "curl_normal_convention: input 'weight' must be 1 channel of the normal map's size";
            return false;
        }
        wt = read_pixels(*weight);
    }
    const auto px = read_pixels(normal);
    // Encoded maps (all values >= 0) are decoded; decoded ones are used as they are.
    const bool encoded = *std::min_element(px.begin(), px.end()) >= 0.f;
    const size_t n = size_t(w) * h;
    std::vector<double> p(n), q(n);
    std::vector<unsigned char> ok(n);
    for (size_t i = 0; i < n; ++i) {
        double v[3];
        for (int c = 0; c < 3; ++c) v[c] = encoded ? 2.0 * px[i * nc + c] - 1.0 : px[i * nc + c];
        const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        ok[i] = len > 1e-6 && v[2] / len >= 0.05;
        const double nz = ok[i] ? v[2] : 1.0;
        p[i] = -v[0] / nz;
        q[i] = -v[1] / nz;
    }
    double sab = 0.0, saa_bb = 0.0, e_gl = 0.0, e_dx = 0.0;
    size_t used = 0;
    for (int y = 1; y + 1 < h; ++y) {
        for (int x = 1; x + 1 < w; ++x) {
            const size_t i = size_t(y) * w + x, up = i - w, down = i + w;
            if (!(ok[i] && ok[up] && ok[down] && ok[i - 1] && ok[i + 1])) continue;
            const double k = wt.empty() ? 1.0 : wt[i];
            const double a = 0.5 * (p[up] - p[down]);     // dp/dv: v grows up the image
            const double b = 0.5 * (q[i + 1] - q[i - 1]);  // dq/du
            sab += k * a * b;
            saa_bb += k * (a * a + b * b);
            e_gl += k * (a - b) * (a - b);
            e_dx += k * (a + b) * (a + b);
            ++used;
        }
    }
    out.texels = used;
    out.energy_opengl = e_gl;
    out.energy_directx = e_dx;
    out.score = saa_bb > 0.0 ? 2.0 * sab / saa_bb : 0.0;
    out.decided = std::abs(out.score) >= min_confidence && used > 0;
    out.convention = out.score >= 0.0 ? NormalConvention::opengl : NormalConvention::directx;
    return true;
}

bool detect_normal_convention(const OIIO::ImageBuf& encoded, const OIIO::ImageBuf* height,
                              const DetectConventionOptions& options, NormalConventionReport& out,
                              std::string& error) {
    if (options.premultiplied != "auto" && options.premultiplied != "yes" && options.premultiplied != "no") {
        error = "detect_normal_convention: option 'premultiplied' must be auto, yes or no";
        return false;
    }
    if (!(options.min_curl_confidence >= 0.0 && options.min_curl_confidence <= 1.0)) {
        error = "detect_normal_convention: option 'min_curl_confidence' must be in [0, 1]";
        return false;
    }
    if (!detect_premultiplied_normal(encoded, out.premultiplied, error)) return false;
    const int w = encoded.spec().width, h = encoded.spec().height;
    if (height && (height->spec().width != w || height->spec().height != h)) {
        error = "detect_normal_convention: inputs 'normal' and 'height' differ in size";
        return false;
    }
    out.undone = options.premultiplied == "yes" || (options.premultiplied == "auto" && out.premultiplied.premultiplied);
    OIIO::ImageBuf plain;
    if (out.undone) {
        if (!unpremultiply_normal(encoded, plain, out.alpha, error)) return false;
    } else {
        plain = to_float(encoded);
        out.alpha = image_from_pixels(w, h, 1, std::vector<float>(size_t(w) * h, 1.f));
    }
    if (!curl_normal_convention(plain, out.undone ? &out.alpha : nullptr, options.min_curl_confidence, out.curl,
                                error))
        return false;
    out.has_height = height != nullptr;
    if (height && !normal_convention_detect(plain, *height, out.height, error)) return false;

    const bool curl_ok = out.curl.decided, height_ok = out.has_height && out.height.confident;
    const auto name = [](NormalConvention c) { return c == NormalConvention::opengl ? "opengl" : "directx"; };
    out.convention = "unknown";
    out.confidence = 0.0;
    out.method = "none";
    if (curl_ok && height_ok && out.curl.convention != out.height.convention) {
        out.note = "curl and height disagree";
    } else if (curl_ok || height_ok) {
        const double cc = curl_ok ? std::abs(out.curl.score) : 0.0;
        const double hc = height_ok ? std::abs(out.height.correlation_y) : 0.0;
        out.convention = name(curl_ok ? out.curl.convention : out.height.convention);
        out.confidence = std::max(cc, hc);
        out.method = curl_ok && height_ok ? "curl+height" : (curl_ok ? "curl" : "height");
    } else {
        out.note = out.has_height ? "curl score and height correlation both too weak"
                                  : "curl score too weak (no mixed derivative, or not a height field's normals)";
    }
    const NormalConvention read_as =
        out.convention == "directx" ? NormalConvention::directx : NormalConvention::opengl;
    return normal_decode(plain, out.normal, read_as, error);
}

}  // namespace matgraph::nodes
