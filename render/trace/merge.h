// matgraph — render/trace/merge.h
// Putting a split render back together. A render may be split by pixels (tiles) and by sample indices
// (ranges); every part keeps its fixed-point sample sums (film_sums.h), so adding the parts' sums and
// resolving them once gives exactly the whole render's pixels, bit for bit, whatever the split.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "render/trace/integrator.h"

namespace matgraph::render::trace {

/// The key of a render: a hash of the scene file's bytes, of what replaced its first material (`material_id`:
/// the folder as given, or a digest of an in-memory material; "" for none) and of the settings that decide
/// pixels (size, spp, depth, seed, strategy, meso, displacement, adaptive sampling). Parts merge only when
/// their keys are equal; tiles and sample ranges are not part of it.
std::string render_key(const std::string& scene_bytes, const std::string& material_id,
                       const RenderOptions& o);

/// One part of a split render as read back from its EXR (written by write_exr with sums).
struct RenderPart {
    std::filesystem::path file;
    RenderResult result;  ///< placement, sample range, render key and sums filled
};

/// Reads a part EXR: its placement (data window inside the display window), sample range, spp_total,
/// render key, statistics and sums. False with `error` naming `file` when it is not an image, has no sums
/// (rendered without --tile/--samples), stopped early, or a pixel holds other than its header's sample count.
bool read_render_part(const std::filesystem::path& file, RenderPart& part, std::string& error);

/// Merges parts into the full render: each pixel's sums are added over the parts that cover it and resolved
/// with resolve_film. Every pixel of the full image must receive each sample index 0 .. spp_total-1 from
/// exactly one part. False with `error` naming the offending part's file when the parts disagree on the full
/// size, spp_total, render key, seed or strategy, when two parts overlap (same pixel, same sample index), or
/// when a pixel misses samples (a part is missing). `out` gets the full image (no sums kept) with the
/// statistics (seconds, samples, rays) summed over the parts.
bool merge_render_parts(const std::vector<RenderPart>& parts, RenderResult& out, std::string& error);

}  // namespace matgraph::render::trace
