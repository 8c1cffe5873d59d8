#include "nodes/interchange/export_maps.h"
#include "core/color.h"

#include <algorithm>
#include <cmath>

#include "core/math.h"
#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "render/parabolic.h"
#include "render/shading.h"

namespace matgraph::nodes {
namespace {

float lum(const float* c) { return matgraph::luminance(c[0], c[1], c[2]); }

// Mean luminance of a parabolic map per profile inclination bin, and the per-channel sums for the colour.
struct RadialProfile {
    std::vector<double> theta, value, weight;
};

RadialProfile radial_profile(const std::vector<float>& px, int size) {
    RadialProfile p;
    for (int j = 0; j < size; ++j)
        for (int i = 0; i < size; ++i) {
            const double s = 2.0 * (i + 0.5) / size - 1.0, t = 1.0 - 2.0 * (j + 0.5) / size;
            const double r2 = s * s + t * t;
            if (r2 > 1.0) continue;
            p.theta.push_back(2.0 * std::atan(std::sqrt(r2)));
            p.value.push_back(lum(&px[(size_t(j) * size + i) * 3]));
            p.weight.push_back(4.0 / ((1.0 + r2) * (1.0 + r2)));  // solid angle per texel
        }
    return p;
}

double profile_lookup(const std::vector<double>& prof, double theta) {
    const int count = int(prof.size());
    const double t = std::sqrt(std::clamp(theta / (0.5 * kPiD), 0.0, 1.0)) * (count - 1);
    const int i = std::min(int(t), count - 2);
    return prof[i] + (prof[i + 1] - prof[i]) * (t - i);
}

// Residual of the best scaled GGX profile of `roughness` (computed with the isotropic-equivalent alpha).
double profile_residual(const RadialProfile& p, float roughness, double& scale) {
    const auto prof = fit_ggx_profile(roughness, 128);
    double sxy = 0.0, sxx = 0.0, syy = 0.0;
    for (size_t i = 0; i < p.theta.size(); ++i) {
        const double g = profile_lookup(prof, p.theta[i]);
        sxy += p.weight[i] * g * p.value[i];
        sxx += p.weight[i] * g * g;
        syy += p.weight[i] * p.value[i] * p.value[i];
    }
    scale = sxx > 0.0 ? sxy / sxx : 0.0;
    return syy - 2.0 * scale * sxy + scale * scale * sxx;
}

}  // namespace

std::vector<float> map_values(const render::Map& map, int w, int h, int channels) {
    const size_t n = size_t(w) * h;
    std::vector<float> out(n * channels);
    if (map.is_constant()) {
        for (size_t i = 0; i < n; ++i)
            for (int c = 0; c < channels; ++c)
                out[i * channels + c] = map.constant.empty() ? 0.f : map.constant[std::min<size_t>(c, map.constant.size() - 1)];
        return out;
    }
    const auto px = read_pixels(*map.image);
    const int nc = map.image->spec().nchannels;
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < channels; ++c) out[i * channels + c] = px[i * nc + std::min(c, nc - 1)];
    return out;
}

bool fit_specular_map(const OIIO::ImageBuf& map, LobeFit& out, std::string& error) {
    const int size = map.spec().width;
    if (size < 4 || map.spec().height != size || map.spec().nchannels != 3) {
        error = "fit_specular_map: needs a square RGB parabolic map of at least 4x4";
        return false;
    }
    const auto px = read_pixels(map);
    // Second moments over the disc (solid-angle weighted) give the anisotropy and its direction.
    double mss = 0, mtt = 0, mst = 0, total = 0;
    std::array<double, 3> csum{0, 0, 0};
    for (int j = 0; j < size; ++j)
        for (int i = 0; i < size; ++i) {
            const double s = 2.0 * (i + 0.5) / size - 1.0, t = 1.0 - 2.0 * (j + 0.5) / size, r2 = s * s + t * t;
            if (r2 > 1.0) continue;
            const float* c = &px[(size_t(j) * size + i) * 3];
            const double wv = std::max(0.f, lum(c)) * 4.0 / ((1.0 + r2) * (1.0 + r2));
            mss += wv * s * s;
            mtt += wv * t * t;
            mst += wv * s * t;
            total += wv;
            for (int k = 0; k < 3; ++k) csum[k] += std::max(0.f, c[k]);
        }
    if (!(total > 0.0)) {
        out = LobeFit{};
        out.color = {0.f, 0.f, 0.f};
        return true;
    }
    const double tr = mss + mtt, det = mss * mtt - mst * mst;
    const double disc = std::sqrt(std::max(tr * tr / 4.0 - det, 0.0));
    const double l1 = tr / 2.0 + disc, l2 = std::max(tr / 2.0 - disc, 1e-12);
    const double ratio = std::sqrt(l1 / l2);  // width ratio of the major over the minor axis
    const RadialProfile prof = radial_profile(px, size);
    // Golden-section search on roughness (the residual is unimodal in practice for lobe-like maps).
    double a = kMinFitRoughness, b = 1.0, scale = 0.0;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = profile_residual(prof, float(x1), scale), f2 = profile_residual(prof, float(x2), scale);
    for (int it = 0; it < 18; ++it) {
        if (f1 < f2) {
            b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a);
            f1 = profile_residual(prof, float(x1), scale);
        } else {
            a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a);
            f2 = profile_residual(prof, float(x2), scale);
        }
    }
    const float r_iso = float(0.5 * (a + b));
    profile_residual(prof, r_iso, scale);
    out = LobeFit{};
    if (ratio > 1.1) {
        // alpha_iso ~ sqrt(alpha_t alpha_b); KHR: alpha_b = alpha, alpha_t = mix(alpha, 1, s^2).
        const double ai = double(r_iso) * r_iso, ab = ai / std::sqrt(ratio), at = std::min(ai * std::sqrt(ratio), 1.0);
        out.lobe.roughness = float(std::sqrt(ab));
        out.lobe.anisotropy = float(std::sqrt(std::clamp((at - ab) / (1.0 - ab), 0.0, 1.0)));
        out.lobe.angle = float(0.5 * std::atan2(2.0 * mst, mss - mtt));
    } else {
        out.lobe.roughness = r_iso;
    }
    const double lsum = matgraph::luminance(float(csum[0]), float(csum[1]), float(csum[2]));
    for (int k = 0; k < 3; ++k) out.color[k] = lsum > 0.0 ? float(scale * csum[k] / lsum) : 0.f;
    return true;
}

bool tilted_specular_map(const OIIO::ImageBuf& map, const render::TiltLut& tilt, OIIO::ImageBuf& out,
                         std::string& error) {
    const int size = map.spec().width;
    if (size < 4 || map.spec().height != size || map.spec().nchannels != 3) {
        error = "tilted_specular_map: needs a square RGB parabolic map of at least 4x4";
        return false;
    }
    if (tilt.identity()) {
        out = to_float(map);
        return true;
    }
    const render::SpecularMapTable table(render::Map(std::make_shared<const OIIO::ImageBuf>(to_float(map))));
    std::vector<float> px(size_t(size) * size * 3, 0.f);
    for (int j = 0; j < size; ++j)
        for (int i = 0; i < size; ++i) {
            const glm::vec2 st(2.f * (i + 0.5f) / size - 1.f, 1.f - 2.f * (j + 0.5f) / size);
            if (glm::dot(st, st) > 1.f) continue;
            const glm::vec3 h = render::disc_to_direction(st);
            const float theta = std::acos(std::clamp(h.z, 0.f, 1.f)), phi = std::atan2(h.y, h.x);
            const float tt = tilt.apply(theta);
            const glm::vec3 ht(std::sin(tt) * std::cos(phi), std::sin(tt) * std::sin(phi), std::cos(tt));
            const glm::vec3 c = table.lookup(ht);
            for (int k = 0; k < 3; ++k) px[(size_t(j) * size + i) * 3 + k] = c[k];
        }
    out = image_from_pixels(size, size, 3, px);
    return true;
}

void split_metallic(const float* d, const float* f0, float& m, float* base, float* spec) {
    const float ld = lum(d), lf = lum(f0);
    m = 0.f;
    if (lf > 0.041f) {
        if (ld <= 0.f) {
            m = 1.f;
        } else {
            double lo = 0.0, hi = 1.0;
            for (int it = 0; it < 40; ++it) {
                const double mid = 0.5 * (lo + hi);
                const double g = 0.04 * (1.0 - mid) + ld * mid / (1.0 - mid) - lf;
                (g < 0.0 ? lo : hi) = mid;
            }
            m = float(0.5 * (lo + hi));
        }
    }
    for (int c = 0; c < 3; ++c) {
        if (m == 0.f) {
            base[c] = d[c];
            spec[c] = f0[c] / 0.04f;
        } else {
            base[c] = m > 0.5f ? (f0[c] - 0.04f * (1.f - m)) / m : d[c] / (1.f - m);
            spec[c] = 1.f;
        }
        base[c] = std::clamp(base[c], 0.f, 1.f);
    }
}

bool material_to_pbr(const render::Material& m, int error_grid, PbrExport& out, std::string& error) {
    const auto problems = m.validate();
    if (!problems.empty()) {
        error = "material_to_pbr: " + problems.front();
        return false;
    }
    int w = 1, h = 1;
    for (const auto* map : {&m.height, &m.diffuse, &m.specular_mask, &m.fresnel, &m.index, &m.rotation})
        if (map->image) {
            w = map->image->spec().width;
            h = map->image->spec().height;
        }
    out = PbrExport{};
    out.width = w;
    out.height = h;
    const size_t K = m.specular_maps.size(), n = size_t(w) * h;
    // Lobes: the import's exact levels (fitted with identity tilt), or fitted to the maps seen through the
    // tilt, which folds the curve into each lobe's width.
    const render::TiltLut tilt(m.tilt);
    const auto& prov = m.provenance;
    const bool from_prov =
        tilt.identity() && prov.contains("specular_fit") && prov["specular_fit"].contains("levels") &&
        prov["specular_fit"]["levels"].is_array() && prov["specular_fit"]["levels"].size() == K;
    for (size_t k = 0; k < K; ++k) {
        LobeFit lf;
        const auto& img = m.specular_maps[k].image;
        OIIO::ImageBuf constant_map;
        if (!img) {
            const auto& c = m.specular_maps[k].constant;
            constant_map = image_from_pixels(8, 8, 3, std::vector<float>(8 * 8 * 3, c.empty() ? 0.f : c[0]));
        }
        const OIIO::ImageBuf& sk = img ? *img : constant_map;
        if (from_prov) {
            const auto& lv = prov["specular_fit"]["levels"][k];
            lf.lobe.roughness = lv.value("roughness", 0.5f);
            if (lv.contains("color") && lv["color"].is_array() && lv["color"].size() == 3)
                for (int c = 0; c < 3; ++c) lf.color[c] = lv["color"][c].get<float>();
            lf.from_provenance = true;
        } else {
            OIIO::ImageBuf seen;  // only a tilt needs the map resampled; else it is fitted as it is
            if (!tilt.identity() && !tilted_specular_map(sk, tilt, seen, error)) return false;
            if (!fit_specular_map(tilt.identity() ? sk : seen, lf, error)) {
                error = "specular map " + std::to_string(k) + ": " + error;
                return false;
            }
        }
        GgxLobe lobe = lf.lobe;
        lobe.roughness = std::max(lobe.roughness, kMinFitRoughness);
        // The lobe's height is carried by its colour scale: compare shapes with the scale applied.
        lobe.weight = lf.color[1];
        if (!eq3_vs_lobes_error({&sk}, {1.f}, 0.f, {lobe}, error_grid, true, lf.error, error,
                                tilt.identity() ? nullptr : &tilt))
            return false;
        out.lobes.push_back(lf);
    }
    const auto diffuse = map_values(m.diffuse, w, h, 3), mask = map_values(m.specular_mask, w, h, 1),
               r0 = map_values(m.fresnel, w, h, 1), rot = map_values(m.rotation, w, h, 1);
    const auto index = K > 1 ? map_values(m.index, w, h, int(K)) : std::vector<float>(n, 1.f);
    out.base_color.resize(n * 3);
    out.specular_color.resize(n * 3);
    out.metallic.resize(n);
    out.roughness.resize(n);
    out.anisotropy.resize(n);
    out.anisotropy_angle.resize(n);
    out.texel_class.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const float* wk = &index[i * K];
        float wsum = 0.f, rough = 0.f, aniso = 0.f;
        std::array<float, 3> tint{0.f, 0.f, 0.f};
        size_t best = 0;
        for (size_t k = 0; k < K; ++k) {
            const float wv = std::max(wk[k], 0.f);
            wsum += wv;
            rough += wv * out.lobes[k].lobe.roughness;
            aniso += wv * out.lobes[k].lobe.anisotropy;
            for (int c = 0; c < 3; ++c) tint[c] += wv * out.lobes[k].color[c];
            if (wk[k] > wk[best]) best = k;
        }
        const float inv = wsum > 0.f ? 1.f / wsum : 0.f;
        out.roughness[i] = std::clamp(rough * inv, 0.f, 1.f);
        out.anisotropy[i] = std::clamp(aniso * inv, 0.f, 1.f);
        // Eq. 3 looks S up at phi + delta_phi: a lobe drawn at angle psi lights azimuth psi - delta_phi.
        out.anisotropy_angle[i] = out.lobes.empty() ? 0.f : out.lobes[best].lobe.angle - rot[i];
        out.texel_class[i] = int(best);
        out.anisotropic = out.anisotropic || out.anisotropy[i] > 0.01f;
        float f0[3];
        for (int c = 0; c < 3; ++c)
            f0[c] = std::clamp(r0[i] * mask[i] * m.specular_scale * tint[c], 0.f, 1.f);
        split_metallic(&diffuse[i * 3], f0, out.metallic[i], &out.base_color[i * 3], &out.specular_color[i * 3]);
        if (out.metallic[i] == 0.f)
            for (int c = 0; c < 3; ++c)
                out.needs_specular = out.needs_specular || std::abs(out.specular_color[i * 3 + c] - 1.f) > 0.05f;
    }
    if (m.height.image) {
        SobelOptions so;
        so.depth = m.depth;
        OIIO::ImageBuf nb;
        if (!sobel_normal(*m.height.image, nb, so, error)) return false;
        out.normal = read_pixels(nb);
    }
    return true;
}

}  // namespace matgraph::nodes
