// matgraph — render/shading_pack.cpp: packing a material's maps into interleaved textures.
#include "render/shading_pack.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render/bilinear.h"

namespace matgraph::render::pack {

namespace {

glm::ivec2 map_size(const Map& m) {
    if (!m.image) return {1, 1};
    return {m.image->spec().width, m.image->spec().height};
}


}  // namespace

// Interleaves the Eq. 3 inputs of every texel. The spatial maps share one size or are constants (validated),
// so the surface takes the size of the first image among them.
std::shared_ptr<const Texture> pack_surface(const Material& m, bool pack_weights) {
    glm::ivec2 size(1, 1);
    for (const Map* map : {&m.diffuse, &m.specular_mask, &m.fresnel, &m.rotation, &m.index})
        if (map->image) {
            size = map_size(*map);
            break;
        }
    auto t = std::make_shared<Texture>();
    t->width = size.x, t->height = size.y, t->channels = kSurfaceChannels;
    const size_t texels = size_t(size.x) * size_t(size.y);
    t->pixels.assign(texels * kSurfaceChannels, 0.0f);
    float* out = t->pixels.data();
    // Writes channels [first, first + count) of every surface texel from a map (a constant fills them all).
    auto scatter = [&](const Map& map, int first, int count, auto&& transform) {
        const Texture src = texture_from_map(map);
        const bool constant = src.width == 1 && src.height == 1;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, texels, 4096), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                const float* p = &src.pixels[(constant ? 0 : i) * size_t(src.channels)];
                transform(p, src.channels, out + i * kSurfaceChannels + first, count);
            }
        });
    };
    auto copy = [](const float* p, int channels, float* o, int count) {
        for (int k = 0; k < count; ++k) o[k] = p[std::min(k, channels - 1)];
    };
    scatter(m.diffuse, 0, 3, copy);
    scatter(m.specular_mask, 3, 1, copy);
    scatter(m.fresnel, 4, 1, copy);
    // The rotation as (cos, sin): interpolates correctly across the 2*pi wrap.
    scatter(m.rotation, 5, 2, [](const float* p, int, float* o, int) {
        o[0] = std::cos(p[0]);
        o[1] = std::sin(p[0]);
    });
    if (pack_weights) {
        if (m.index.channels() > 0)
            scatter(m.index, 7, kMaxLobesPerPoint, [](const float* p, int channels, float* o, int count) {
                for (int k = 0; k < count; ++k) o[k] = k < channels ? p[k] : 0.0f;
            });
        else
            for (size_t i = 0; i < texels; ++i) out[i * kSurfaceChannels + 7] = 1.0f;  // K = 1, no index map
    }
    return t;
}

// surface (kSurfaceChannels) and normal (3) texel by texel; null when their sizes differ.
std::shared_ptr<const AlignedTexture> pack_surface_normal(const Texture& surface, const Texture& normal) {
    if (surface.width != normal.width || surface.height != normal.height || surface.channels != kSurfaceChannels ||
        normal.channels != 3)
        return nullptr;
    auto t = std::make_shared<AlignedTexture>(surface.width, surface.height, kSurfaceNormalChannels);
    const size_t texels = size_t(surface.width) * size_t(surface.height);
    float* out = t->data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, texels, 4096), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            float* o = out + i * kSurfaceNormalChannels;
            std::copy_n(&surface.pixels[i * kSurfaceChannels], kSurfaceChannels, o);
            std::copy_n(&normal.pixels[i * 3], 3, o + kSurfaceChannels);
            o[kSurfaceNormalChannels - 1] = 0.0f;
        }
    });
    return t;
}

// Every specular table's RGB texel by texel; null when there are none, too many, or their sizes differ.
std::shared_ptr<const AlignedTexture> pack_specular(const std::vector<std::shared_ptr<const SpecularMapTable>>& spec) {
    if (spec.empty() || spec.size() > size_t(kMaxLobesPerPoint)) return nullptr;
    const Texture& first = spec[0]->texture();
    for (const auto& t : spec)
        if (t->texture().width != first.width || t->texture().height != first.height || t->texture().channels != 3)
            return nullptr;
    auto t = std::make_shared<AlignedTexture>(first.width, first.height, kSpecularPackChannels);
    const size_t texels = size_t(first.width) * size_t(first.height);
    float* out = t->data();
    std::fill(out, out + texels * kSpecularPackChannels, 0.0f);  // the maps beyond K
    for (size_t k = 0; k < spec.size(); ++k) {
        const float* src = spec[k]->texture().pixels.data();
        for (size_t i = 0; i < texels; ++i) std::copy_n(src + i * 3, 3, out + i * kSpecularPackChannels + 3 * k);
    }
    return t;
}


}  // namespace matgraph::render::pack
