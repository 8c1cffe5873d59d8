// matgraph — nodes/common.h
// What the node families share: the "material" port type and small image helpers for kernels.
#pragma once

#include <string>

#include <OpenImageIO/imagebuf.h>

#include "graph/node.h"
#include "graph/registry.h"
#include "graph/value.h"
#include "render/material.h"

namespace matgraph::nodes {

/// Port type name of a render::Material value (registered by nodes/material).
inline constexpr const char* kMaterialType = "material";

/// Wraps a material as a port value.
Value make_material(render::Material m);

/// A float copy of `src` (OIIO converts any pixel type); the node kernels work on float pixels.
OIIO::ImageBuf to_float(const OIIO::ImageBuf& src);

/// Checks an image input: non-null, non-empty, and `channels` channels (0 = any). On failure returns false
/// with ctx.fail("input 'port': ...").
bool require_image(NodeContext& ctx, const char* port, const ImagePtr& img, int channels = 0);

/// Reads every pixel as float into a vector (row-major, channels interleaved).
std::vector<float> read_pixels(const OIIO::ImageBuf& img);
/// A float ImageBuf w x h x c from interleaved pixels.
OIIO::ImageBuf image_from_pixels(int w, int h, int c, const std::vector<float>& pixels);

/// True when every pixel value is finite.
bool all_finite(const OIIO::ImageBuf& img);

/// Forces the nodes library (and so its static registrars) to be loaded; call once from executables.
void ensure_registered();

}  // namespace matgraph::nodes
