// matgraph — render/sobel_normal.cpp: the runtime normal of SPEC section 3 from the core Sobel gradient.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/sobel.h"
#include "render/shading.h"

namespace matgraph::render {

Texture sobel_normal_texture(const Texture& h, float depth) {
    Texture n;
    n.width = h.width;
    n.height = h.height;
    n.channels = 3;
    n.pixels.assign(size_t(n.width) * n.height * 3, 0.0f);
    const int W = h.width, H = h.height;
    // Per-texel derivatives to per-texture-width slopes; rows grow downwards while v grows upwards.
    const float su = -depth * float(W), sv = depth * float(H);
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& rows) {
        sobel_gradient_rows(h.pixels.data(), W, H, size_t(h.channels), SobelBorder::wrap, rows.begin(), rows.end(),
                            [&](int x, int y, float dx, float dy) {
                                const glm::vec3 v = glm::normalize(glm::vec3(su * dx, sv * dy, 1.0f));
                                float* o = &n.pixels[(size_t(y) * W + x) * 3];
                                o[0] = v.x, o[1] = v.y, o[2] = v.z;
                            });
    });
    return n;
}

}  // namespace matgraph::render
