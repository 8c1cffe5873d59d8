// matgraph — nodes/specular/pixel_buffers.h
// Allocation helpers for the specular family's full-resolution passes.
#pragma once

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// A w x h x c float ImageBuf whose pixels are left uninitialised (the caller writes every one) and, on
/// Linux, advised to use transparent huge pages. Why: on the 2-core VMs this project runs on, a page fault
/// per 4 KiB of fresh output memory cost more than the arithmetic of a 1024^2 pass.
OIIO::ImageBuf new_float_image(int w, int h, int c);

/// The contiguous float pixels of `img` (row-major, channels interleaved), or nullptr when the buffer is not
/// a local, float, origin-0 buffer (then read it with read_pixels).
const float* contiguous_float_pixels(const OIIO::ImageBuf& img);
inline float* contiguous_float_pixels(OIIO::ImageBuf& img) {
    return const_cast<float*>(contiguous_float_pixels(static_cast<const OIIO::ImageBuf&>(img)));
}

}  // namespace matgraph::nodes
