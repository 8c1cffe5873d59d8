// Synthetic materials shared by the preview and POM tests.
#pragma once

#include <cmath>
#include <memory>

#include "render/material.h"
#include "support/test_support.h"

namespace matgraph::test {

inline render::ImagePtr share(OIIO::ImageBuf&& b) { return std::make_shared<const OIIO::ImageBuf>(std::move(b)); }

/// A soft white-to-warm glossy lobe on a parabolic map (n x n).
inline render::Map glossy_lobe(int n, float sigma = 0.25f, float r = 1.f, float g = 0.9f, float b = 0.7f) {
    return render::Map(share(make_image(n, n, 3, [=](int x, int y, int c) {
        const float s = 2.f * (x + 0.5f) / n - 1.f, t = 1.f - 2.f * (y + 0.5f) / n;
        const float w = std::exp(-(s * s + t * t) / (2.f * sigma * sigma));
        return w * (c == 0 ? r : c == 1 ? g : b);
    })));
}

/// A textured material: rolling height, a diffuse gradient, mask/Fresnel patterns, one specular lobe.
inline render::Material textured_material(int n = 64, float depth = 0.03f) {
    render::Material m;
    m.height = render::Map(share(make_image(n, n, 1, [=](int x, int y, int) {
        return 0.5f + 0.25f * std::sin(6.2831853f * 2.f * x / n) * std::cos(6.2831853f * y / n);
    })));
    m.diffuse = render::Map(share(make_image(n, n, 3, [=](int x, int y, int c) {
        return 0.1f + 0.6f * float((x + 7 * c) % n) / n + 0.1f * float(y) / n;
    })));
    m.specular_mask = render::Map(share(make_image(n, n, 1, [=](int x, int y, int) { return 0.5f + 0.5f * ((x / 8 + y / 8) % 2); })));
    m.fresnel = render::Map(share(make_image(n, n, 1, [=](int x, int, int) { return 0.02f + 0.3f * float(x) / n; })));
    m.specular_maps.push_back(glossy_lobe(64));
    m.depth = depth;
    return m;
}

}  // namespace matgraph::test
