// matgraph — nodes/material/material_nodes.h
// Assembling a render::Material from images (SPEC section 2), splitting it back into images, and the
// default specular colour map. Free functions usable without a graph; the nodes in material_nodes.cpp
// (material_assemble, save_material, load_material, material_split) adapt them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "graph/value.h"
#include "render/material.h"

namespace matgraph::nodes {

/// Specular colour map outputs of the material_split node (specular_0 .. specular_7).
inline constexpr int kAssembleSpecularPorts = 8;

/// What material_assemble takes. Null images fall back to the constants below.
struct AssembleInputs {
    ImagePtr diffuse;        ///< required: linear RGB (an alpha channel is dropped)
    ImagePtr height;         ///< 1 channel, 0..1
    ImagePtr specular_mask;  ///< 1 channel
    ImagePtr fresnel;        ///< 1 channel, r0
    ImagePtr index;          ///< K channels, K = number of specular maps (needed when K > 1)
    ImagePtr rotation;       ///< 1 channel radians, or 3-channel hue RGB (decoded, SPEC 6)
    std::vector<ImagePtr> specular;  ///< S_k, 3 channels each; empty = default_specular_map()
    std::optional<Curve> tilt;       ///< absent = identity
    float depth = 0.02f, specular_scale = 1.0f, tiling_u = 1.0f, tiling_v = 1.0f;
    float mask_constant = 1.0f, fresnel_constant = 0.04f, height_constant = 0.5f;
    /// Port names used in error messages, in the order of the fields above (diffuse .. rotation).
    std::vector<std::string> specular_ports;  ///< name of each specular entry (default "specular[k]")
};

/// Builds and validates a material. On failure returns false with a message naming the port: mismatched
/// sizes, wrong channel counts, NaN/Inf pixels (an error, not repaired), index K != number of specular maps.
bool assemble_material(const AssembleInputs& in, render::Material& out, std::string& error);

/// The SPEC 2 default specular colour map: one soft white gaussian dot at the disc centre (normal
/// direction), size x size, sigma 0.12 in disc units (about 14 degrees of half-vector inclination).
OIIO::ImageBuf default_specular_map(int size = 64);

/// One map of a material as an image: a constant is expanded to `width` x `height` (1x1 when either is 0).
OIIO::ImageBuf map_to_image(const render::Map& m, int width, int height);
/// Width and height shared by the material's spatial images (0, 0 when all of them are constants).
std::pair<int, int> material_size(const render::Material& m);

}  // namespace matgraph::nodes
