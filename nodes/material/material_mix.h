// matgraph — nodes/material/material_mix.h
// In-between materials: two materials and a weight (a constant or a mask image) give a third, ordinary
// material. The node material_mix (material_mix_node.cpp) adapts it.
#pragma once

#include <string>

#include <OpenImageIO/imagebuf.h>

#include "graph/value.h"
#include "render/material.h"

namespace matgraph::nodes {

/// Options of mix_materials.
struct MixOptions {
    /// Weight of material b: 0 = all a, 1 = all b. With a mask, the mask's value is multiplied by it.
    float weight = 0.5f;
    /// Optional 1-channel weight image, the size of the materials' maps (null = the constant `weight`).
    ImagePtr mask;
    /// Height-aware transition (like height-blended terrain layers): where the weight is in between, the
    /// material whose surface is higher wins, over a band `transition` wide (in 0..1 height units).
    bool height_aware = false;
    float transition = 0.1f;
};

/// Mixes two materials texel by texel, t being the weight of b (after the height-aware remap):
/// - diffuse, specular mask and Fresnel r0: a (1 - t) + b t, in linear light (the maps are linear in memory);
///   the specular scales are folded into the mask (out scale = the larger of the two);
/// - height: the surface itself is blended, z = (1 - t) h_a depth_a + t h_b depth_b (texture widths); the
///   result's depth is the blended depth for a uniform weight, else the larger depth, and h = z / depth;
/// - rotation: (cos, sin) blended and renormalised (350 and 10 degrees give 0, not 180), in [0, 2 pi);
/// - specular colour maps: with a uniform weight and equal counts and sizes, blended pairwise in the
///   parabolic domain and the index maps blended; otherwise (a mask, or different counts) the maps of a then
///   those of b, and an index map whose channels are (1 - t) w_a and t w_b, so each texel keeps its lobes'
///   weights (at most render::kMaxSpecularMaps maps);
/// - tilt curves: blended at 33 points (piecewise linear), with the mean weight when it varies;
/// - tiling must agree. Constant maps mixed by a uniform weight stay constants.
/// A weight that is 0 (1) everywhere returns a (b) itself: exactly the input, images shared.
/// Fails (naming the map) on an invalid input material, maps of different sizes, a mask of the wrong size or
/// channel count or with NaN/Inf, a weight outside [0, 1], different tiling, or too many specular maps.
bool mix_materials(const render::Material& a, const render::Material& b, const MixOptions& options,
                   render::Material& out, std::string& error);

}  // namespace matgraph::nodes
