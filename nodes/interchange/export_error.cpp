// export_fit_errors (export_maps.h): what glTF and MaterialX lose against Eq. 3, per texel class.
#include <algorithm>
#include <cmath>

#include "nodes/common.h"
#include "nodes/interchange/export_maps.h"
#include "render/brdf.h"

namespace matgraph::nodes {

bool export_fit_errors(const render::Material& m, const PbrExport& p, int n, std::vector<ClassFitError>& out,
                       std::string& error) {
    out.clear();
    const size_t K = m.specular_maps.size(), texels = p.texel_class.size();
    if (K == 0 || p.lobes.size() != K || texels == 0) {
        error = "export_fit_errors: the export maps do not belong to this material";
        return false;
    }
    const auto index = K > 1 ? map_values(m.index, p.width, p.height, int(K)) : std::vector<float>(texels, 1.f);
    std::vector<OIIO::ImageBuf> constant_maps(K);
    const render::TiltLut lut(m.tilt);
    const render::TiltLut* tilt = lut.identity() ? nullptr : &lut;
    for (size_t k = 0; k < K; ++k) {
        std::vector<double> wsum(K, 0.0);
        size_t count = 0;
        for (size_t i = 0; i < texels; ++i) {
            if (p.texel_class[i] != int(k)) continue;
            ++count;
            for (size_t j = 0; j < K; ++j) wsum[j] += index[i * K + j];
        }
        if (count == 0) continue;
        // The heaviest maps of the class (Eq. 3 shades with at most kMaxLobesPerPoint of them).
        std::vector<size_t> order(K);
        for (size_t j = 0; j < K; ++j) order[j] = j;
        std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return wsum[a] > wsum[b]; });
        order.resize(std::min<size_t>(K, render::kMaxLobesPerPoint));
        std::vector<const OIIO::ImageBuf*> maps;
        std::vector<float> weights;
        GgxLobe blend;
        blend.roughness = blend.anisotropy = blend.weight = 0.f;
        std::vector<GgxLobe> lossless;
        double total = 0.0;
        for (size_t j : order) total += wsum[j];
        for (size_t j : order) {
            const float wj = total > 0.0 ? float(wsum[j] / total) : 0.f;
            if (wj <= 0.f) continue;
            const auto& img = m.specular_maps[j].image;
            if (!img) {
                const float c = m.specular_maps[j].constant.empty() ? 0.f : m.specular_maps[j].constant[0];
                constant_maps[j] = image_from_pixels(8, 8, 3, std::vector<float>(8 * 8 * 3, c));
            }
            maps.push_back(img ? img.get() : &constant_maps[j]);
            weights.push_back(wj);
            const auto& lf = p.lobes[j];
            blend.roughness += wj * lf.lobe.roughness;
            blend.anisotropy += wj * lf.lobe.anisotropy;
            blend.weight += wj * lf.color[1];
            GgxLobe l = lf.lobe;
            l.roughness = std::max(l.roughness, kMinFitRoughness);
            l.weight = wj * lf.color[1];
            lossless.push_back(l);
        }
        blend.angle = p.lobes[order[0]].lobe.angle;
        blend.roughness = std::max(blend.roughness, kMinFitRoughness);
        GgxLobe core = blend;
        core.anisotropy = 0.f;
        ClassFitError ce;
        ce.map = int(k);
        ce.share = double(count) / texels;
        FitError e;
        if (!eq3_vs_lobes_error(maps, weights, 0.f, {core}, n, true, e, error, tilt)) return false;
        ce.gltf_core = e.relative();
        if (!eq3_vs_lobes_error(maps, weights, 0.f, {blend}, n, true, e, error, tilt)) return false;
        ce.gltf_khr = e.relative();
        if (!eq3_vs_lobes_error(maps, weights, 0.f, lossless, n, true, e, error, tilt)) return false;
        ce.mtlx_lossless = e.relative();
        out.push_back(ce);
    }
    return true;
}

}  // namespace matgraph::nodes
