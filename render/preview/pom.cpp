// matgraph — render/preview/pom.cpp: parallax occlusion mapping and its soft self-shadow (Tatarchuk 2006).
#include "render/preview/pom.h"

#include "render/shading.h"

namespace matgraph::render {

bool parse_meso_mode(const std::string& text, MesoMode& out) {
    if (text == "flat") out = MesoMode::flat;
    else if (text == "normal") out = MesoMode::normal;
    else if (text == "pom") out = MesoMode::pom;
    else return false;
    return true;
}

const char* meso_mode_name(MesoMode m) {
    switch (m) {
        case MesoMode::flat: return "flat";
        case MesoMode::normal: return "normal";
        case MesoMode::pom: return "pom";
    }
    return "?";
}

HeightField make_height_field(const ShadingMaterial& sm) {
    const Material& m = sm.material();
    HeightField hf;
    hf.depth = std::max(m.depth, 0.f);
    hf.tiling = {m.tiling_u, m.tiling_v};
    if (m.height.is_constant()) {
        hf.width = hf.height = 1;
        hf.h.assign(1, m.height.constant.empty() ? 0.5f : m.height.constant[0]);
    } else {
        const OIIO::ImageSpec& spec = m.height.image->spec();
        hf.width = spec.width;
        hf.height = spec.height;
        hf.h.resize(size_t(spec.width) * spec.height);
        // Channel 0 only: a height map has one channel (validated by the material).
        m.height.image->get_pixels(OIIO::ROI(spec.x, spec.x + spec.width, spec.y, spec.y + spec.height, 0, 1, 0,
                                             1),
                                   OIIO::TypeDesc::FLOAT, hf.h.data());
    }
    hf.h_min = hf.h_max = hf.h[0];
    for (float v : hf.h) {
        hf.h_min = std::min(hf.h_min, v);
        hf.h_max = std::max(hf.h_max, v);
    }
    return hf;
}

int adaptive_layers(const MesoOptions& o, float cos_view) {
    const float c = std::clamp(std::abs(cos_view), 0.f, 1.f);
    const int lo = std::max(1, o.min_layers), hi = std::max(lo, o.max_layers);
    return int(std::lround(float(hi) + (float(lo) - float(hi)) * c));
}

ParallaxHit parallax_march(const HeightField& hf, glm::vec2 t, const glm::vec3& v_ts, const MesoOptions& o,
                           int layers) {
    ParallaxHit hit;
    hit.t = t;
    if (o.mode != MesoMode::pom || !hf.has_relief()) return hit;
    const float range = hf.depth * (hf.h_max - hf.h_min);  // deepest possible descent
    // Surface depth below the polygon at t; the ray is below the surface once its depth exceeds this.
    auto surface_depth = [&](glm::vec2 p) { return hf.depth * (hf.h_max - hf.sample(p)); };
    float e_prev = surface_depth(t);  // surface depth minus ray depth at the entry (ray depth 0)
    if (e_prev <= 0.f) return hit;    // entered on the highest point: no parallax
    const float vz = std::max(v_ts.z, o.min_cos);
    const glm::vec2 shift = -glm::vec2(v_ts.x, v_ts.y) / vz * range;  // texture-space move over the full range
    const int n = layers > 0 ? layers : adaptive_layers(o, v_ts.z);
    const float inv_n = 1.0f / float(n);
    glm::vec2 t_prev = t;
    float d_prev = 0.f;
    for (int i = 1; i <= n; ++i) {
        const float f = float(i) * inv_n;
        const glm::vec2 ti = t + shift * f;
        const float di = range * f;
        const float e = surface_depth(ti) - di;
        if (e <= 0.f || i == n) {
            // Secant between the last layer above the surface and the first below it.
            const float denom = e_prev - e;
            const float a = denom > 1e-12f ? std::clamp(e_prev / denom, 0.f, 1.f) : 1.f;
            hit.t = t_prev + (ti - t_prev) * a;
            hit.depth_below = d_prev + (di - d_prev) * a;
            hit.steps = i;
            return hit;
        }
        e_prev = e;
        t_prev = ti;
        d_prev = di;
    }
    return hit;
}

float parallax_shadow(const HeightField& hf, const ParallaxHit& hit, const glm::vec3& l_ts, const MesoOptions& o,
                      int layers) {
    if (o.mode != MesoMode::pom || !o.self_shadow || !hf.has_relief()) return 1.f;
    if (l_ts.z <= 0.f || hit.depth_below <= 0.f) return 1.f;  // nothing is higher than the top of the relief
    const float range = hf.depth * (hf.h_max - hf.h_min);
    const float lz = std::max(l_ts.z, o.min_cos);
    // Rising from the hit to the polygon: the ray climbs depth_below while moving this far in texture space.
    const glm::vec2 shift = glm::vec2(l_ts.x, l_ts.y) / lz * hit.depth_below;
    const int n = std::max(2, (layers > 0 ? layers : adaptive_layers(o, l_ts.z)) / 2);
    const float inv_n = 1.0f / float(n);
    float occlusion = 0.f;
    for (int i = 1; i <= n; ++i) {
        const float f = float(i) * inv_n;
        const float ray_depth = hit.depth_below * (1.f - f);
        const float surface = hf.depth * (hf.h_max - hf.sample(hit.t + shift * f));
        // Occluders near the point cast darker shadows than far ones (penumbra widens with distance).
        const float above = (ray_depth - surface) / range * (1.f - f);
        occlusion = std::max(occlusion, above);
    }
    return 1.f - std::clamp(occlusion * o.shadow_sharpness, 0.f, 1.f);
}

}  // namespace matgraph::render
