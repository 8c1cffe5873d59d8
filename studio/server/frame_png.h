// matgraph — studio/server/frame_png.h
// Preview frames to PNG bytes in memory, for the page: display-encoded (the sRGB curve, or the OCIO view
// of display.h when $OCIO is set), 8-bit, low zlib level
// (a frame lives for one look; encode time is latency the artist waits for).
#pragma once

#include <string>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::studio {

/// Encodes a linear RGB float preview into PNG bytes (`zlib_level` 0..9; 1 by default: see docs/studio.md
/// for the measured trade-off). False with a message on failure.
bool encode_frame_png(const OIIO::ImageBuf& linear, std::string& out, std::string& error, int zlib_level = 1);

}  // namespace matgraph::studio
