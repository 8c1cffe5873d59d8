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
/// Writes the beauty through the exact sRGB transfer curve (clamped to [0,1]) as 8-bit PNG (or any
/// 8-bit format OIIO writes by extension).
bool write_display(const RenderResult& r, const std::filesystem::path& file, std::string& error);
/// Writes by extension: .exr -> write_exr, else write_display.
bool write_render(const RenderResult& r, const std::filesystem::path& file, std::string& error);
/// The beauty as a float RGB ImageBuf (for the render node).
OIIO::ImageBuf beauty_image(const RenderResult& r);

}  // namespace matgraph::render::trace
