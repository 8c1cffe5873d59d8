// matgraph — render/preview/pom.h
// Meso-geometry for the previews: plain normal mapping (the cheap mode) or parallax occlusion mapping with
// soft self-shadowing (Tatarchuk 2006), the number of layers adapting to the view angle.
//
// Geometry: in texture space t = uv * tiling (one unit = one texture width along u, one texture height along
// v) the surface is z = depth * h(t) (SPEC section 3, the same surface the Sobel normal describes). The
// polygon sits at the highest height of the map, h_max, and rays march down to h_min: a flat height map
// (h_max == h_min) is therefore exactly the normal-mapped image, and no layer is wasted above the relief.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "render/bilinear.h"
#include "render/meso.h"

namespace matgraph::render {

class ShadingMaterial;


/// Settings of the meso-geometry.
struct MesoOptions {
    MesoMode mode = MesoMode::pom;  ///< displacement is drawn as pom (the previews tessellate nothing)
    int min_layers = 8;    ///< layers at normal incidence
    int max_layers = 32;   ///< layers at grazing view (Tatarchuk: lerp(max, min, V.N))
    bool self_shadow = true;
    /// Soft shadow sharpness: occluder height above the light ray, in units of the relief's range, is
    /// multiplied by this (and faded with distance) before it darkens the point. Higher = harder shadows.
    float shadow_sharpness = 6.0f;
    /// Smallest |V.z| (and L.z) used for the parallax offset, so grazing rays stay bounded.
    float min_cos = 0.08f;
};

/// The height map as the previews' ray marcher needs it: a float copy with its range, in texture space.
struct HeightField {
    int width = 1, height = 1;
    std::vector<float> h{0.5f};
    float h_min = 0.5f, h_max = 0.5f;
    /// Each texel's bilinear footprint as four adjacent floats, wrapped: h(x, y), h(x+1, y), h(x, y+1),
    /// h(x+1, y+1) (W x H x 4). The batched ray marcher reads a footprint with one vector load. Built by
    /// make_height_field.
    std::vector<float> quads;
    float depth = 0.f;                 ///< material depth (height range in texture widths)
    glm::vec2 tiling{1.f, 1.f};
    /// True when there is relief to march (range > 0 and depth > 0).
    bool has_relief() const { return depth > 0.f && h_max - h_min > 1e-7f; }

    /// Bilinear, wrapped, at texture-space t (texel centres at (i+0.5)/W, v up, row 0 on top).
    float sample(glm::vec2 t) const {
        return sample_texel(fract(t.x) * float(width) - 0.5f, (1.0f - fract(t.y)) * float(height) - 0.5f);
    }
    /// Bilinear, wrapped, at texel coordinates: x = u * W - 0.5, y = (1 - v) * H - 0.5 (rows down), any
    /// finite value below 2^30. The ray marcher's inner loop steps these linearly, so it needs no fract, no
    /// modulo and no library floor per layer.
    float sample_texel(float x, float y) const {
        const FloorSplit sx = floor_split(x), sy = floor_split(y);
        int x0 = sx.index, y0 = sy.index;
        if (unsigned(x0) >= unsigned(width)) x0 = wrap_index(x0, width);
        if (unsigned(y0) >= unsigned(height)) y0 = wrap_index(y0, height);
        const int x1 = x0 + 1 == width ? 0 : x0 + 1, y1 = y0 + 1 == height ? 0 : y0 + 1;
        const float* r0 = &h[size_t(y0) * size_t(width)];
        const float* r1 = &h[size_t(y1) * size_t(width)];
        const float top = r0[x0] + (r0[x1] - r0[x0]) * sx.frac;
        const float bot = r1[x0] + (r1[x1] - r1[x0]) * sx.frac;
        return top + (bot - top) * sy.frac;
    }
};

/// Copies the material's height map (constant or image) into a HeightField. Cheap (one pass over the map).
HeightField make_height_field(const ShadingMaterial& sm);

/// make_height_field, remembered for the last two height maps (by image identity, depth and tiling): the
/// design sheet and the object preview of one frame share it, and frames that did not change the height
/// reuse it. Thread-safe.
std::shared_ptr<const HeightField> shared_height_field(const ShadingMaterial& sm);

/// Result of marching one view ray.
struct ParallaxHit {
    glm::vec2 t{0.f};      ///< texture-space point where the view ray meets the relief
    float depth_below = 0;  ///< how far below the polygon (h_max level), texture-width units
    int steps = 0;          ///< layers marched (for statistics)
};

/// Marches the view ray entering the polygon at texture-space `t` with tangent-space view direction `v_ts`
/// (unit, pointing to the viewer) through the relief. `layers` > 0 forces that layer count (benchmarks,
/// reference images); otherwise it adapts to the view angle between min_layers and max_layers.
ParallaxHit parallax_march(const HeightField& hf, glm::vec2 t, const glm::vec3& v_ts, const MesoOptions& o,
                           int layers = 0);

/// Soft self-shadow factor in [0,1] (1 = lit) at a hit, towards tangent-space light `l_ts`.
float parallax_shadow(const HeightField& hf, const ParallaxHit& hit, const glm::vec3& l_ts,
                      const MesoOptions& o, int layers = 0);

/// Layer count Tatarchuk's rule picks for a view cosine (|V.N|).
int adaptive_layers(const MesoOptions& o, float cos_view);

}  // namespace matgraph::render
