// matgraph — render/shading_pack.h (internal to render/): the interleaved textures ShadingMaterial builds
// for its lookups and for the batched preview kernels.
#pragma once

#include <memory>
#include <vector>

#include "render/shading.h"

namespace matgraph::render::pack {

/// Interleaves the Eq. 3 inputs of every texel into kSurfaceChannels (see shading.h); the index weights
/// only when `pack_weights` (at most kMaxLobesPerPoint specular maps).
std::shared_ptr<const Texture> pack_surface(const Material& m, bool pack_weights);

/// The surface (kSurfaceChannels) and normal (3) texel by texel; null when their sizes differ.
std::shared_ptr<const AlignedTexture> pack_surface_normal(const Texture& surface, const Texture& normal);

/// Every specular table's RGB texel by texel; null when there are none, too many, or their sizes differ.
std::shared_ptr<const AlignedTexture> pack_specular(const std::vector<std::shared_ptr<const SpecularMapTable>>& spec);

}  // namespace matgraph::render::pack
