#include "nodes/photometric/normal_integrate.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "nodes/common.h"
#include "nodes/photometric/fft.h"

namespace matgraph::nodes {

using fft::cplx;

bool parse_integrator(const std::string& name, Integrator& out) {
    if (name == "dct") return out = Integrator::dct, true;
    if (name == "fc" || name == "frankot-chellappa") return out = Integrator::fc, true;
    return false;
}

size_t gradients_from_normals(const OIIO::ImageBuf& normal, float min_nz, std::vector<double>& p,
                              std::vector<double>& q, std::vector<unsigned char>& flags) {
    const auto& spec = normal.spec();
    const size_t w = size_t(spec.width), h = size_t(spec.height), nc = size_t(spec.nchannels);
    const std::vector<float> px = read_pixels(normal);
    p.assign(w * h, 0.0);
    q.assign(w * h, 0.0);
    flags.assign(w * h, 0);
    const double nz_min = std::clamp(double(min_nz), 1e-4, 1.0);
    const double g_max = std::sqrt(1.0 - nz_min * nz_min) / nz_min;
    size_t clamped = 0;
    for (size_t i = 0; i < w * h; ++i) {
        const double nx = px[i * nc], ny = px[i * nc + 1], nz = px[i * nc + 2];
        if (!std::isfinite(nx) || !std::isfinite(ny) || !std::isfinite(nz)) {
            flags[i] = 1, ++clamped;
            continue;
        }
        const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
        if (len > 0.0 && nz / len >= nz_min) {
            p[i] = -nx / nz;
            q[i] = -ny / nz;
            continue;
        }
        // Steep, horizontal or back-facing: keep the azimuth, limit the slope.
        flags[i] = 1, ++clamped;
        const double lxy = std::hypot(nx, ny);
        if (lxy > 0.0) {
            p[i] = -nx / lxy * g_max;
            q[i] = -ny / lxy * g_max;
        }
    }
    return clamped;
}

namespace {

// Least squares on the grid graph: every pair of horizontal / vertical neighbours wants the difference
// given by the trapezoidal average of their gradients. The normal equations are the 5-point Laplacian with
// Neumann boundaries, which the 2-D DCT-II diagonalises; consistent data (planes included) come back exactly.
void solve_dct(const std::vector<double>& p, const std::vector<double>& q, size_t w, size_t h,
               std::vector<double>& z) {
    std::vector<double> f(w * h, 0.0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, h, 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t j = r.begin(); j < r.end(); ++j) {
            for (size_t i = 0; i < w; ++i) {
                const size_t k = j * w + i;
                double v = 0.0;
                if (i + 1 < w) v += 0.5 * (p[k] + p[k + 1]);
                if (i > 0) v -= 0.5 * (p[k - 1] + p[k]);
                // Rows run down the image while q is per texel upwards.
                if (j + 1 < h) v -= 0.5 * (q[k] + q[k + w]);
                if (j > 0) v += 0.5 * (q[k - w] + q[k]);
                f[k] = v;
            }
        }
    });
    fft::dct2_rows(f.data(), h, w, false);
    std::vector<double> t(w * h);
    fft::transpose(f.data(), t.data(), h, w);  // t: w rows (x frequency) of h columns
    fft::dct2_rows(t.data(), w, h, false);
    std::vector<double> lx(w), ly(h);
    for (size_t k = 0; k < w; ++k) lx[k] = 2.0 * std::cos(std::numbers::pi * double(k) / double(w)) - 2.0;
    for (size_t k = 0; k < h; ++k) ly[k] = 2.0 * std::cos(std::numbers::pi * double(k) / double(h)) - 2.0;
    for (size_t kx = 0; kx < w; ++kx)
        for (size_t ky = 0; ky < h; ++ky) {
            const double d = lx[kx] + ly[ky];
            t[kx * h + ky] = (kx == 0 && ky == 0) ? 0.0 : t[kx * h + ky] / d;
        }
    fft::dct2_rows(t.data(), w, h, true);
    fft::transpose(t.data(), f.data(), w, h);
    fft::dct2_rows(f.data(), h, w, true);
    z.swap(f);
}

// Frankot–Chellappa: project the gradient field onto the integrable periodic fields with spectral
// derivatives. p and (-q) travel as the real and imaginary parts of one complex field.
void solve_fc(const std::vector<double>& p, const std::vector<double>& q, size_t w, size_t h,
              std::vector<double>& z) {
    std::vector<cplx> c(w * h), t(w * h);
    for (size_t k = 0; k < w * h; ++k) c[k] = cplx(p[k], -q[k]);
    fft::fft_rows(c.data(), h, w, false);
    fft::transpose(c.data(), t.data(), h, w);
    fft::fft_rows(t.data(), w, h, false);
    auto omega = [](size_t k, size_t n) {
        // The Nyquist frequency is its own mirror image: a real field cannot carry its derivative.
        if (2 * k == n) return 0.0;
        const double s = (2 * k < n) ? double(k) : double(k) - double(n);
        return 2.0 * std::numbers::pi * s / double(n);
    };
    // c is free once transposed into t: it receives the height spectrum (one 16 MB buffer less at 1024^2).
    std::vector<cplx>& zh = c;
    tbb::parallel_for(size_t(0), w, [&](size_t kx) {
        const double wx = omega(kx, w);
        const size_t mx = (w - kx) % w;
        for (size_t ky = 0; ky < h; ++ky) {
            const double wy = omega(ky, h);
            const double d = wx * wx + wy * wy;
            if (d == 0.0) {
                zh[kx * h + ky] = 0.0;
                continue;
            }
            const cplx ck = t[kx * h + ky], cm = std::conj(t[mx * h + (h - ky) % h]);
            const cplx P = 0.5 * (ck + cm), R = cplx(0.0, -0.5) * (ck - cm);
            zh[kx * h + ky] = cplx(0.0, -1.0) * (wx * P + wy * R) / d;
        }
    });
    fft::fft_rows(zh.data(), w, h, true);
    fft::transpose(zh.data(), t.data(), w, h);
    fft::fft_rows(t.data(), h, w, true);
    z.resize(w * h);
    for (size_t k = 0; k < w * h; ++k) z[k] = t[k].real();
}

}  // namespace

bool integrate_gradients(const std::vector<double>& p, const std::vector<double>& q, int w, int h,
                         Integrator method, std::vector<double>& z, std::string& error) {
    if (w <= 0 || h <= 0) return error = "normal_integrate: empty gradient field", false;
    const size_t n = size_t(w) * size_t(h);
    if (p.size() != n || q.size() != n)
        return error = "normal_integrate: gradient arrays do not match the " + std::to_string(w) + " x " +
                       std::to_string(h) + " grid",
               false;
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(p[i]) || !std::isfinite(q[i]))
            return error = "normal_integrate: gradient at pixel " + std::to_string(i) + " is not finite",
                   false;
    if (method == Integrator::dct)
        solve_dct(p, q, size_t(w), size_t(h), z);
    else
        solve_fc(p, q, size_t(w), size_t(h), z);
    double mean = 0.0;
    for (double v : z) mean += v;
    mean /= double(n);
    for (double& v : z) v -= mean;
    return true;
}

bool normal_integrate(const OIIO::ImageBuf& normal, const IntegrateOptions& options, IntegrateResult& out,
                      std::string& error) {
    const auto& spec = normal.spec();
    if (spec.width <= 0 || spec.height <= 0)
        return error = "normal_integrate: input 'normal' is empty", false;
    if (spec.nchannels < 3)
        return error = "normal_integrate: input 'normal' needs 3 channels (x, y, z), got " +
                       std::to_string(spec.nchannels),
               false;
    if (!(options.min_nz > 0.f && options.min_nz < 1.f))
        return error = "normal_integrate: parameter 'min_nz' must lie in (0, 1)", false;
    const int w = spec.width, h = spec.height;
    std::vector<double> p, q, z;
    std::vector<unsigned char> flags;
    out.clamped = gradients_from_normals(normal, options.min_nz, p, q, flags);
    if (!integrate_gradients(p, q, w, h, options.method, z, error)) return false;

    const auto [lo_it, hi_it] = std::minmax_element(z.begin(), z.end());
    const double lo = *lo_it, range = *hi_it - *lo_it;
    std::vector<float> hp(z.size()), fp(z.size());
    if (options.normalize) {
        // A flat field has no range: it becomes mid-grey with scale 0 (depth 0 reproduces its normals).
        out.scale = float(range);
        for (size_t i = 0; i < z.size(); ++i) hp[i] = range > 0.0 ? float((z[i] - lo) / range) : 0.5f;
    } else {
        out.scale = 1.f;
        for (size_t i = 0; i < z.size(); ++i) hp[i] = float(z[i] - lo);
    }
    for (size_t i = 0; i < z.size(); ++i) fp[i] = float(flags[i]);
    out.depth = out.scale / float(w);
    out.height = image_from_pixels(w, h, 1, hp);
    out.height.specmod().channelnames = {"Y"};
    out.height.specmod().attribute("matgraph:height_scale", out.scale);
    out.height.specmod().attribute("matgraph:height_units", "texels");
    out.height.specmod().attribute("matgraph:depth", out.depth);
    out.height.specmod().attribute("oiio:ColorSpace", "Raw");
    out.flags = image_from_pixels(w, h, 1, fp);
    return true;
}

}  // namespace matgraph::nodes
