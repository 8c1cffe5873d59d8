#include "nodes/interchange/pbr_import.h"
#include "core/color.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>

#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "nodes/photometric/normal_integrate.h"

namespace matgraph::nodes {
namespace {

using render::Map;

Map image_map(int w, int h, int c, const std::vector<float>& px) {
    return Map(std::make_shared<const OIIO::ImageBuf>(image_from_pixels(w, h, c, px)));
}

float lum(const float* c) { return matgraph::luminance(c[0], c[1], c[2]); }

// Per-texel values of an optional map with `channels` channels, or `fallback` everywhere when absent.
bool channel_values(const OIIO::ImageBuf& img, const char* name, int channels, int w, int h, float fallback,
                    std::vector<float>& out, std::string& error) {
    const size_t n = size_t(w) * h;
    if (!img.initialized()) {
        out.assign(n * channels, fallback);
        return true;
    }
    if (img.spec().width != w || img.spec().height != h) {
        error = std::string("pbr_to_material: map '") + name + "' is " + std::to_string(img.spec().width) + "x" +
                std::to_string(img.spec().height) + ", the set is " + std::to_string(w) + "x" + std::to_string(h);
        return false;
    }
    const int nc = img.spec().nchannels;
    if (nc < channels) {
        error = std::string("pbr_to_material: map '") + name + "' needs " + std::to_string(channels) +
                " channels, got " + std::to_string(nc);
        return false;
    }
    if (!all_finite(img)) {
        error = std::string("pbr_to_material: map '") + name + "' holds NaN/Inf values";
        return false;
    }
    const auto px = read_pixels(img);
    out.resize(n * channels);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < channels; ++c) out[i * channels + c] = px[i * nc + c];
    return true;
}

// Least-squares depth that makes the Sobel normal of `height` match `normal` (both OpenGL frame).
float fit_depth(const OIIO::ImageBuf& height, const OIIO::ImageBuf& normal) {
    SobelOptions o;
    o.depth = 1.f;
    OIIO::ImageBuf n1;
    std::string e;
    if (!sobel_normal(height, n1, o, e)) return -1.f;
    const auto a = read_pixels(n1), b = read_pixels(normal);
    double sgg = 0.0, sgp = 0.0;
    for (size_t i = 0; i + 2 < a.size(); i += 3) {
        if (b[i + 2] < 0.05f) continue;
        const double gu = -a[i] / a[i + 2], gv = -a[i + 1] / a[i + 2];
        const double pu = -b[i] / b[i + 2], pv = -b[i + 1] / b[i + 2];
        sgg += gu * gu + gv * gv;
        sgp += gu * pu + gv * pv;
    }
    return sgg > 0.0 ? float(std::max(sgp / sgg, 0.0)) : -1.f;
}

bool build_height(const PbrMaps& maps, const PbrImportOptions& opt, int w, int h, render::Material& out,
                  PbrImportReport& rep, std::string& error) {
    rep.depth = opt.depth >= 0.f ? opt.depth : 0.02f;
    rep.depth_source = opt.depth >= 0.f ? "option" : "default";
    if (maps.height.initialized()) {
        std::vector<float> hv;
        if (!channel_values(maps.height, "height", 1, w, h, 0.5f, hv, error)) return false;
        const auto [lo, hi] = std::minmax_element(hv.begin(), hv.end());
        const float l = *lo, range = *hi - *lo;
        for (auto& v : hv) v = range > 0.f ? (v - l) / range : 0.5f;
        out.height = image_map(w, h, 1, hv);
        rep.height_source = "file";
        if (opt.depth < 0.f && maps.normal.initialized()) {
            const float d = fit_depth(*out.height.image, maps.normal);
            if (d >= 0.f) {
                rep.depth = d;
                rep.depth_source = "fitted to normal";
            }
        }
    } else if (maps.normal.initialized()) {
        IntegrateOptions io;
        io.normalize = true;
        IntegrateResult res;
        if (!normal_integrate(maps.normal, io, res, error)) return false;
        out.height = Map(std::make_shared<const OIIO::ImageBuf>(std::move(res.height)));
        rep.height_source = "normal_integrate";
        if (opt.depth < 0.f) {
            rep.depth = res.depth;
            rep.depth_source = "normal_integrate";
        }
    }
    out.depth = rep.depth;
    return true;
}

}  // namespace

std::vector<float> roughness_levels(const std::vector<float>& roughness, int max_levels) {
    if (roughness.empty()) return {0.5f};
    std::vector<float> s = roughness;
    std::sort(s.begin(), s.end());
    if (s.back() - s.front() < 1.f / 255.f || max_levels <= 1)
        return {float(std::accumulate(s.begin(), s.end(), 0.0) / s.size())};
    std::vector<float> out;
    for (int k = 0; k < max_levels; ++k) {
        const float q = s[size_t(double(k) / (max_levels - 1) * (s.size() - 1))];
        if (out.empty() || q - out.back() >= 0.02f) out.push_back(q);
    }
    if (out.back() != s.back()) {
        if (s.back() - out.back() < 0.02f && out.size() > 1) out.back() = s.back();
        else out.push_back(s.back());
    }
    return out;
}

void hat_weights(float r, const std::vector<float>& levels, float* w) {
    const size_t k = levels.size();
    std::fill(w, w + k, 0.f);
    if (k == 1 || r <= levels.front()) {
        w[0] = 1.f;
        return;
    }
    if (r >= levels.back()) {
        w[k - 1] = 1.f;
        return;
    }
    size_t j = 0;
    while (j + 2 < k && r > levels[j + 1]) ++j;
    const float t = (r - levels[j]) / (levels[j + 1] - levels[j]);
    w[j] = 1.f - t;
    w[j + 1] = t;
}

bool pbr_to_material(const PbrMaps& maps, const PbrImportOptions& opt, render::Material& out,
                     PbrImportReport& rep, std::string& error) {
    if (opt.max_levels < 1 || opt.max_levels > 8 || opt.lobe_size < 8 || opt.error_grid < 2) {
        error = "pbr_to_material: max_levels must be 1..8, lobe_size >= 8, error_grid >= 2";
        return false;
    }
    int w = 0, h = 0;
    for (const auto* img : {&maps.albedo, &maps.normal, &maps.height, &maps.roughness, &maps.metallic,
                            &maps.specular}) {
        if (img->initialized() && w == 0) {
            w = img->spec().width;
            h = img->spec().height;
        }
    }
    if (w == 0) {
        error = "pbr_to_material: no map given";
        return false;
    }
    out = render::Material{};
    rep = PbrImportReport{};
    std::vector<float> albedo, rough, metal, spec;
    if (!channel_values(maps.albedo, "albedo", 3, w, h, 0.5f, albedo, error) ||
        !channel_values(maps.roughness, "roughness", 1, w, h, 0.5f, rough, error) ||
        !channel_values(maps.metallic, "metallic", 1, w, h, 0.f, metal, error) ||
        !channel_values(maps.specular, "specular", 1, w, h, 0.5f, spec, error))
        return false;
    if (maps.normal.initialized() &&
        (maps.normal.spec().width != w || maps.normal.spec().height != h || maps.normal.spec().nchannels != 3)) {
        error = "pbr_to_material: map 'normal' must be 3 channels of the set's size";
        return false;
    }
    const size_t n = size_t(w) * h;
    std::vector<float> diffuse(n * 3), f0(n * 3), r0(n);
    for (size_t i = 0; i < n; ++i) {
        rough[i] = std::clamp(rough[i], 0.f, 1.f);
        const float m = std::clamp(metal[i], 0.f, 1.f), dielectric = 0.08f * std::clamp(spec[i], 0.f, 1.f);
        for (int c = 0; c < 3; ++c) {
            const float a = std::max(albedo[i * 3 + c], 0.f);
            diffuse[i * 3 + c] = a * (1.f - m);
            f0[i * 3 + c] = dielectric * (1.f - m) + a * m;
        }
        r0[i] = std::clamp(lum(&f0[i * 3]), 0.f, 1.f);
    }
    out.diffuse = maps.albedo.initialized() || maps.metallic.initialized() ? image_map(w, h, 3, diffuse)
                                                                             : Map(std::vector<float>{0.5f, 0.5f, 0.5f});
    const bool r0_const = std::all_of(r0.begin(), r0.end(), [&](float v) { return std::abs(v - r0[0]) < 1e-6f; });
    out.fresnel = r0_const ? Map(std::vector<float>{r0[0]}) : image_map(w, h, 1, r0);
    out.specular_mask = Map(std::vector<float>{1.f});

    // Roughness levels, their classes, hat weights.
    const auto levels = roughness_levels(rough, opt.max_levels);
    const size_t K = levels.size();
    std::vector<float> index(n * K);
    std::vector<double> tint(K * 3, 0.0), rsum(K, 0.0);
    std::vector<size_t> members(K, 0);
    for (size_t i = 0; i < n; ++i) {
        hat_weights(rough[i], levels, &index[i * K]);
        size_t best = 0;
        for (size_t k = 1; k < K; ++k)
            if (std::abs(levels[k] - rough[i]) < std::abs(levels[best] - rough[i])) best = k;
        ++members[best];
        rsum[best] += rough[i];
        const float l = std::max(lum(&f0[i * 3]), 1e-6f);
        for (int c = 0; c < 3; ++c) tint[best * 3 + c] += f0[i * 3 + c] / l;
    }
    if (K > 1) out.index = image_map(w, h, int(K), index);
    std::vector<OIIO::ImageBuf> lobes(K);
    for (size_t k = 0; k < K; ++k) {
        RoughnessLevel lv;
        lv.roughness = levels[k];
        lv.share = double(members[k]) / n;
        lv.class_mean_roughness = members[k] ? float(rsum[k] / members[k]) : levels[k];
        for (int c = 0; c < 3; ++c)
            lv.color[c] = members[k] ? std::clamp(float(tint[k * 3 + c] / members[k]), 0.f, 4.f) : 1.f;
        if (!ggx_specular_map(levels[k], lv.color, opt.lobe_size, lobes[k], error)) return false;
        out.specular_maps.push_back(Map(std::make_shared<const OIIO::ImageBuf>(lobes[k])));
        rep.levels.push_back(lv);
    }
    // Fit errors on white copies of the lobes (the tint is not part of the GGX shape).
    std::vector<OIIO::ImageBuf> white(K);
    std::vector<const OIIO::ImageBuf*> ptrs(K);
    for (size_t k = 0; k < K; ++k) {
        if (!ggx_specular_map(levels[k], {1.f, 1.f, 1.f}, opt.lobe_size, white[k], error)) return false;
        ptrs[k] = &white[k];
    }
    for (size_t k = 0; k < K; ++k) {
        auto& lv = rep.levels[k];
        if (!eq3_vs_ggx_error({ptrs[k]}, {1.f}, lv.roughness, opt.error_grid, lv.at_level, error)) return false;
        std::vector<float> wk(K);
        hat_weights(lv.class_mean_roughness, levels, wk.data());
        std::vector<const OIIO::ImageBuf*> used;
        std::vector<float> uw;
        for (size_t j = 0; j < K; ++j)
            if (wk[j] > 0.f) {
                used.push_back(ptrs[j]);
                uw.push_back(wk[j]);
            }
        if (!eq3_vs_ggx_error(used, uw, lv.class_mean_roughness, opt.error_grid, lv.in_class, error)) return false;
    }
    if (!build_height(maps, opt, w, h, out, rep, error)) return false;
    const auto problems = out.validate();
    if (!problems.empty()) {
        error = "pbr_to_material: " + problems.front();
        return false;
    }
    return true;
}

}  // namespace matgraph::nodes
