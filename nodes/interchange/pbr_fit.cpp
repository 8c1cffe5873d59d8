#include "nodes/interchange/pbr_fit.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/math.h"
#include "nodes/common.h"
#include "render/brdf.h"
#include "render/shading.h"

namespace matgraph::nodes {
namespace {

using Vec = std::array<double, 3>;

double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Vec normalized(const Vec& a) {
    const double l = std::sqrt(dot(a, a));
    return {a[0] / l, a[1] / l, a[2] / l};
}

// The inclination of profile entry i (see fit_ggx_profile).
double profile_theta(int i, int count) {
    const double t = double(i) / (count - 1);
    return 0.5 * kPiD * t * t;
}

double profile_at(const std::vector<double>& prof, double theta) {
    const int count = int(prof.size());
    const double t = std::sqrt(std::clamp(theta / (0.5 * kPiD), 0.0, 1.0)) * (count - 1);
    const int i = std::min(int(t), count - 2);
    const double f = t - i;
    return prof[i] * (1.0 - f) + prof[i + 1] * f;
}

}  // namespace

double ggx_lobe_cos(const GgxLobe& lobe, const Vec& l, const Vec& v) {
    const double a = l[2], b = v[2];
    if (a <= 0.0 || b <= 0.0) return 0.0;
    const double alpha = std::max(double(lobe.roughness) * lobe.roughness, 1e-6);
    const double s2 = double(lobe.anisotropy) * lobe.anisotropy;
    const double at = alpha + (1.0 - alpha) * s2, ab = alpha;
    const double ct = std::cos(lobe.angle), st = std::sin(lobe.angle);
    // Components along the stretched direction t and across it.
    auto tb = [&](const Vec& d) { return std::array<double, 2>{d[0] * ct + d[1] * st, -d[0] * st + d[1] * ct}; };
    const Vec h = normalized({l[0] + v[0], l[1] + v[1], l[2] + v[2]});
    const auto ht = tb(h);
    const double q = ht[0] * ht[0] / (at * at) + ht[1] * ht[1] / (ab * ab) + h[2] * h[2];
    const double d = 1.0 / (kPiD * at * ab * q * q);
    auto lambda = [&](const Vec& w) {
        const auto wt = tb(w);
        const double z2 = std::max(w[2] * w[2], 1e-12);
        return 0.5 * (std::sqrt(1.0 + (at * at * wt[0] * wt[0] + ab * ab * wt[1] * wt[1]) / z2) - 1.0);
    };
    const double g2 = 1.0 / (1.0 + lambda(l) + lambda(v));
    return lobe.weight * d * g2 / (4.0 * b);
}

double ggx_specular_cos(double roughness, const Vec& l, const Vec& v) {
    GgxLobe lobe;
    lobe.roughness = float(roughness);
    return ggx_lobe_cos(lobe, l, v);
}

std::vector<double> fit_ggx_profile(float roughness, int count) {
    const double r = std::max<double>(roughness, kMinFitRoughness);
    std::vector<double> prof(std::max(count, 2));
    constexpr int kViews = 48;  // view directions per inclination: kViews x kViews over the hemisphere
    for (int i = 0; i < int(prof.size()); ++i) {
        const double th = profile_theta(i, int(prof.size()));
        const Vec h{std::sin(th), 0.0, std::cos(th)};
        double sxy = 0.0, sxx = 0.0;
        for (int iz = 0; iz < kViews; ++iz) {
            const double cz = (iz + 0.5) / kViews;  // uniform in cos: uniform solid angle
            const double sz = std::sqrt(1.0 - cz * cz);
            for (int ip = 0; ip < kViews; ++ip) {
                const double ph = 2.0 * kPiD * (ip + 0.5) / kViews;
                const Vec v{sz * std::cos(ph), sz * std::sin(ph), cz};
                const double vh = dot(v, h);
                if (vh <= 0.0) continue;
                const Vec l{2 * vh * h[0] - v[0], 2 * vh * h[1] - v[1], 2 * vh * h[2] - v[2]};
                if (l[2] <= 0.0) continue;
                const double a = l[2], b = v[2];
                const double x = a / (a + b - a * b);
                const double y = ggx_specular_cos(r, l, v);
                sxy += x * y;
                sxx += x * x;
            }
        }
        prof[i] = sxx > 0.0 ? sxy / sxx : 0.0;
    }
    // Past the last inclination with valid pairs, keep the profile continuous.
    for (size_t i = 1; i < prof.size(); ++i)
        if (prof[i] == 0.0) prof[i] = prof[i - 1];
    return prof;
}

bool ggx_specular_map(float roughness, const std::array<float, 3>& color, int size, OIIO::ImageBuf& out,
                      std::string& error) {
    if (size < 8 || size > 4096) {
        error = "ggx_specular_map: size must be in 8..4096, got " + std::to_string(size);
        return false;
    }
    if (!(roughness >= 0.f && roughness <= 1.f)) {
        error = "ggx_specular_map: roughness must be in [0, 1]";
        return false;
    }
    const auto prof = fit_ggx_profile(roughness);
    std::vector<float> px(size_t(size) * size * 3, 0.f);
    for (int j = 0; j < size; ++j) {
        for (int i = 0; i < size; ++i) {
            const double s = 2.0 * (i + 0.5) / size - 1.0, t = 1.0 - 2.0 * (j + 0.5) / size;
            const double rr = std::sqrt(s * s + t * t);
            // Rim texels keep the value at the rim: lookups clamp to the disc's edge.
            const double theta = 2.0 * std::atan(std::min(rr, 1.0));
            if (rr > 1.0 + 2.0 / size) continue;
            const float val = float(profile_at(prof, theta));
            for (int c = 0; c < 3; ++c) px[(size_t(j) * size + i) * 3 + c] = val * color[c];
        }
    }
    out = image_from_pixels(size, size, 3, px);
    return true;
}

bool eq3_vs_ggx_error(const std::vector<const OIIO::ImageBuf*>& maps, const std::vector<float>& weights,
                      float roughness, int n, FitError& out, std::string& error) {
    GgxLobe lobe;
    lobe.roughness = std::max(roughness, kMinFitRoughness);
    return eq3_vs_lobes_error(maps, weights, 0.f, {lobe}, n, false, out, error);
}

bool eq3_vs_lobes_error(const std::vector<const OIIO::ImageBuf*>& maps, const std::vector<float>& weights,
                        float rotation, const std::vector<GgxLobe>& lobes, int n, bool reference_is_eq3,
                        FitError& out, std::string& error, const render::TiltLut* tilt) {
    if (maps.empty() || maps.size() != weights.size() || maps.size() > size_t(render::kMaxLobesPerPoint)) {
        error = "eq3_vs_lobes_error: needs 1.." + std::to_string(render::kMaxLobesPerPoint) +
                " maps with one weight each";
        return false;
    }
    if (n < 2) {
        error = "eq3_vs_lobes_error: the direction grid needs n >= 2";
        return false;
    }
    std::vector<std::unique_ptr<render::SpecularMapTable>> tables;
    render::Eq3Brdf f;
    f.mask = 1.f;
    f.r0 = 1.f;  // F = 1: Fresnel is shared by both models (see pbr_fit.h)
    f.lobe_count = int(maps.size());
    f.set_rotation(rotation);
    f.tilt = tilt;
    for (size_t k = 0; k < maps.size(); ++k) {
        if (!maps[k] || maps[k]->spec().nchannels != 3) {
            error = "eq3_vs_lobes_error: specular map " + std::to_string(k) + " must be RGB";
            return false;
        }
        tables.push_back(std::make_unique<render::SpecularMapTable>(
            render::Map(std::make_shared<const OIIO::ImageBuf>(to_float(*maps[k])))));
        f.maps[k] = tables.back().get();
        f.weights[k] = weights[k];
    }
    const double max_theta = 85.0 * kPiD / 180.0, min_cos = std::cos(max_theta);
    auto dir = [&](int iz, int ip) {
        const double cz = 1.0 - (1.0 - min_cos) * (iz + 0.5) / n;
        const double sz = std::sqrt(1.0 - cz * cz), ph = 2.0 * kPiD * (ip + 0.5) / n;
        return Vec{sz * std::cos(ph), sz * std::sin(ph), cz};
    };
    double se = 0.0, sr = 0.0;
    size_t count = 0;
    for (int lz = 0; lz < n; ++lz)
        for (int lp = 0; lp < n; ++lp)
            for (int vz = 0; vz < n; ++vz)
                for (int vp = 0; vp < n; ++vp) {
                    const Vec l = dir(lz, lp), v = dir(vz, vp);
                    double ggx = 0.0;
                    for (const auto& lobe : lobes) ggx += ggx_lobe_cos(lobe, l, v);
                    const glm::vec3 got = f.specular_cos(glm::vec3(v[0], v[1], v[2]), glm::vec3(l[0], l[1], l[2]));
                    // Green: the channel closest to luminance (the shapes are compared, colour is carried apart).
                    const double eq3 = got.y;
                    se += (eq3 - ggx) * (eq3 - ggx);
                    sr += reference_is_eq3 ? eq3 * eq3 : ggx * ggx;
                    ++count;
                }
    out.rmse = std::sqrt(se / count);
    out.reference_rms = std::sqrt(sr / count);
    return true;
}

}  // namespace matgraph::nodes
