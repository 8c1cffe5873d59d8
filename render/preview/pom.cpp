// matgraph — render/preview/pom.cpp: parallax occlusion mapping and its soft self-shadow (Tatarchuk 2006).
#include "render/preview/pom.h"

#include <mutex>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render/shading.h"

namespace matgraph::render {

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
    const size_t W = size_t(hf.width), H = size_t(hf.height);
    hf.quads.resize(W * H * 4);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, H, 16), [&](const tbb::blocked_range<size_t>& rows) {
        for (size_t y = rows.begin(); y < rows.end(); ++y) {
            const float* r0 = &hf.h[y * W];
            const float* r1 = &hf.h[(y + 1 == H ? 0 : y + 1) * W];
            float* dst = &hf.quads[y * W * 4];
            for (size_t x = 0; x < W; ++x, dst += 4) {
                const size_t x1 = x + 1 == W ? 0 : x + 1;
                dst[0] = r0[x], dst[1] = r0[x1], dst[2] = r1[x], dst[3] = r1[x1];
            }
        }
    });
    hf.h_min = hf.h_max = hf.h[0];
    for (float v : hf.h) {
        hf.h_min = std::min(hf.h_min, v);
        hf.h_max = std::max(hf.h_max, v);
    }
    return hf;
}

std::shared_ptr<const HeightField> shared_height_field(const ShadingMaterial& sm) {
    struct Entry {
        bool used = false;
        std::weak_ptr<const OIIO::ImageBuf> image;  // expired once the image is gone: never a false match
        std::vector<float> constant;
        float depth = 0.f;
        glm::vec2 tiling{1.f};
        std::shared_ptr<const HeightField> field;
    };
    static std::mutex mutex;
    static Entry entries[2];
    static int next = 0;
    const Material& m = sm.material();
    const glm::vec2 tiling(m.tiling_u, m.tiling_v);
    std::lock_guard<std::mutex> lock(mutex);
    for (const Entry& e : entries) {
        if (!e.used || e.depth != m.depth || e.tiling != tiling) continue;
        if (m.height.image ? e.image.lock() == m.height.image : (e.image.expired() && e.constant == m.height.constant))
            return e.field;
    }
    Entry& e = entries[next];
    next = 1 - next;
    e.used = true;
    e.image = m.height.image;
    e.constant = m.height.constant;
    e.depth = m.depth;
    e.tiling = tiling;
    e.field = std::make_shared<const HeightField>(make_height_field(sm));
    return e.field;
}

int adaptive_layers(const MesoOptions& o, float cos_view) {
    const float c = std::clamp(std::abs(cos_view), 0.f, 1.f);
    const int lo = std::max(1, o.min_layers), hi = std::max(lo, o.max_layers);
    return int(std::lround(float(hi) + (float(lo) - float(hi)) * c));
}

// A ray's texture-space start and its move over the full relief range, in the height field's texel
// coordinates (see HeightField::sample_texel), so that layer i is at start + delta * i / n.
struct TexelRay {
    glm::vec2 start, delta;
};

inline TexelRay texel_ray(const HeightField& hf, glm::vec2 t, glm::vec2 shift) {
    const float W = float(hf.width), H = float(hf.height);
    return {{fract(t.x) * W - 0.5f, (1.0f - fract(t.y)) * H - 0.5f}, {shift.x * W, -shift.y * H}};
}

ParallaxHit parallax_march(const HeightField& hf, glm::vec2 t, const glm::vec3& v_ts, const MesoOptions& o,
                           int layers) {
    ParallaxHit hit;
    hit.t = t;
    if (!moves_surface(o.mode) || !hf.has_relief()) return hit;
    // Work in height units (texture-width units / depth): surface below the polygon = h_max - h(p), ray
    // below the polygon = r * i / n. The ray is below the surface once the second exceeds the first.
    const float r = hf.h_max - hf.h_min;
    const float vz = std::max(v_ts.z, o.min_cos);
    const glm::vec2 shift = -glm::vec2(v_ts.x, v_ts.y) / vz * (hf.depth * r);  // texture-space move over the range
    const TexelRay tr = texel_ray(hf, t, shift);
    float e_prev = hf.h_max - hf.sample_texel(tr.start.x, tr.start.y);
    if (e_prev <= 0.f) return hit;  // entered on the highest point: no parallax
    const int n = layers > 0 ? layers : adaptive_layers(o, v_ts.z);
    const float inv_n = 1.0f / float(n);
    const glm::vec2 step = tr.delta * inv_n;
    glm::vec2 p = tr.start;
    float f_prev = 0.f;
    for (int i = 1; i <= n; ++i) {
        p += step;
        const float f = float(i) * inv_n;
        const float e = (hf.h_max - hf.sample_texel(p.x, p.y)) - r * f;
        if (e <= 0.f || i == n) {
            // Secant between the last layer above the surface and the first below it.
            const float denom = e_prev - e;
            const float a = denom > 1e-12f ? std::clamp(e_prev / denom, 0.f, 1.f) : 1.f;
            const float fh = f_prev + (f - f_prev) * a;
            hit.t = t + shift * fh;
            hit.depth_below = hf.depth * r * fh;
            hit.steps = i;
            return hit;
        }
        e_prev = e;
        f_prev = f;
    }
    return hit;
}

float parallax_shadow(const HeightField& hf, const ParallaxHit& hit, const glm::vec3& l_ts, const MesoOptions& o,
                      int layers) {
    if (!moves_surface(o.mode) || !o.self_shadow || !hf.has_relief()) return 1.f;
    if (l_ts.z <= 0.f || hit.depth_below <= 0.f) return 1.f;  // nothing is higher than the top of the relief
    const float r = hf.h_max - hf.h_min;
    const float lz = std::max(l_ts.z, o.min_cos);
    // Rising from the hit to the polygon: the ray climbs depth_below while moving this far in texture space.
    const glm::vec2 shift = glm::vec2(l_ts.x, l_ts.y) / lz * hit.depth_below;
    const int n = std::max(2, (layers > 0 ? layers : adaptive_layers(o, l_ts.z)) / 2);
    const float inv_n = 1.0f / float(n);
    const TexelRay tr = texel_ray(hf, hit.t, shift);
    const glm::vec2 step = tr.delta * inv_n;
    // In height units: the ray's depth below the polygon and the occluder's height above the ray.
    const float below = hit.depth_below / hf.depth;
    const float scale = o.shadow_sharpness / r;
    glm::vec2 p = tr.start;
    float occlusion = 0.f;
    for (int i = 1; i <= n; ++i) {
        p += step;
        const float f = float(i) * inv_n;
        const float surface = hf.h_max - hf.sample_texel(p.x, p.y);
        // Occluders near the point cast darker shadows than far ones (penumbra widens with distance).
        const float rest = std::max(1.f - f, 0.f);  // f may round above 1 (fused multiply-add)
        const float above = (below * rest - surface) * rest;
        occlusion = std::max(occlusion, above);
        if (occlusion * scale >= 1.f) return 0.f;  // fully shadowed: further layers cannot change it
    }
    return 1.f - std::clamp(occlusion * scale, 0.f, 1.f);
}

}  // namespace matgraph::render
