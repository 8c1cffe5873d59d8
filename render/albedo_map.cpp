// matgraph — render/albedo_map.cpp: the directional-albedo diagnostic of a compiled material.
#include <algorithm>

#include <tbb/parallel_for.h>

#include "render/brdf.h"
#include "render/shading.h"

namespace matgraph::render {

Texture albedo_map(const ShadingMaterial& s, const glm::vec3& wo_tangent, int width, int height, int samples) {
    Texture out;
    out.width = std::max(width, 1), out.height = std::max(height, 1), out.channels = 1;
    out.pixels.assign(size_t(out.width) * out.height, 0.0f);
    tbb::parallel_for(0, out.height, [&](int y) {
        for (int x = 0; x < out.width; ++x) {
            // The cell centre in one tile of the texture (tiling undone).
            const glm::vec2 uv((x + 0.5f) / out.width / s.material().tiling_u,
                               (1.0f - (y + 0.5f) / out.height) / s.material().tiling_v);
            const glm::vec3 n = s.normal_at(uv);
            // Shading frame of the perturbed normal: T' = normalize(T - (T.N')N'), B' = N' x T'.
            const glm::vec3 t = glm::normalize(glm::vec3(1, 0, 0) - n.x * n);
            const glm::vec3 b = glm::cross(n, t);
            const glm::vec3 wo(glm::dot(wo_tangent, t), glm::dot(wo_tangent, b), glm::dot(wo_tangent, n));
            const glm::vec3 a = directional_albedo(s.brdf_at(uv), wo, samples);
            out.pixels[size_t(y) * out.width + x] = std::max({a.x, a.y, a.z});
        }
    });
    return out;
}

}  // namespace matgraph::render
