// matgraph — render/trace/film.h
// Writing a render: EXR with beauty, AOVs and metadata; PNG for display (exact sRGB curve).
#pragma once

#include <filesystem>
#include <string>

#include <OpenImageIO/imagebuf.h>

#include "render/trace/integrator.h"

namespace matgraph::render::trace {

/// Writes a multi-channel float EXR: R G B, albedo.R/G/B, N.X/Y/Z, Z, spp, variance; metadata
/// matgraph:spp (max), matgraph:seconds, matgraph:seed, matgraph:samples, matgraph:rays, matgraph:strategy.
bool write_exr(const RenderResult& r, const std::filesystem::path& file, std::string& error);
/// With r.sums filled (a part of a split render: RenderOptions::keep_sums) the EXR also holds the fixed-point
/// sums as kSumQuantities * kFixedPieces channels named by sum_channel_name, and matgraph:part = 1. Every EXR
/// records its placement (data window at r.x, r.y in a full_width x full_height display window) and
/// matgraph:sample_first, matgraph:sample_count, matgraph:spp_total, matgraph:render_key.
/// Writes the beauty through the exact sRGB transfer curve (clamped to [0,1]) as 8-bit PNG (or any
/// 8-bit format OIIO writes by extension).
bool write_display(const RenderResult& r, const std::filesystem::path& file, std::string& error);
/// The EXR channel holding 24-bit piece `piece` of the sum of `quantity` (SumQuantity), e.g. "sum0.R".
std::string sum_channel_name(int quantity, int piece);
/// Writes by extension: .exr -> write_exr, else write_display.
bool write_render(const RenderResult& r, const std::filesystem::path& file, std::string& error);
/// The beauty as a float RGB ImageBuf (for the render node).
OIIO::ImageBuf beauty_image(const RenderResult& r);

}  // namespace matgraph::render::trace
