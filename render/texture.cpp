// matgraph — render/texture.cpp: float textures from maps and their bilinear lookups.
#include <algorithm>
#include <cmath>

#include "render/bilinear.h"
#include "render/shading.h"

namespace matgraph::render {

namespace {

template <bool Wrap>
inline void bilinear(const Texture& t, float u, float v, float* out) {
    const Footprint f = bilinear_footprint<Wrap>(t.width, t.height, finite_or_zero(u), finite_or_zero(v));
    bilinear_gather(t.pixels.data(), t.channels, f, out);
}

}  // namespace

void Texture::sample_wrap(float u, float v, float* out) const { bilinear<true>(*this, u, v, out); }

void Texture::sample_clamp(float u, float v, float* out) const { bilinear<false>(*this, u, v, out); }

Texture texture_from_map(const Map& map) {
    Texture t;
    if (map.image) {
        const auto& spec = map.image->spec();
        t.width = spec.width;
        t.height = spec.height;
        t.channels = spec.nchannels;
        t.pixels.resize(size_t(t.width) * t.height * t.channels);
        map.image->get_pixels(map.image->roi(), OIIO::TypeDesc::FLOAT, t.pixels.data());
    } else {
        t.width = t.height = 1;
        t.channels = std::max(1, int(map.constant.size()));
        t.pixels.assign(size_t(t.channels), 0.0f);
        std::copy(map.constant.begin(), map.constant.end(), t.pixels.begin());
    }
    for (float& p : t.pixels) p = finite_or_zero(p);
    return t;
}
}  // namespace matgraph::render
