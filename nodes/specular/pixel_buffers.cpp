#include "nodes/specular/pixel_buffers.h"

#include <cstdint>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace matgraph::nodes {

OIIO::ImageBuf new_float_image(int w, int h, int c) {
    OIIO::ImageBuf img(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT), OIIO::InitializePixels::No);
#ifdef __linux__
    // Only the 2 MiB-aligned interior can become huge pages; smaller buffers are not worth the call.
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    const uintptr_t begin = reinterpret_cast<uintptr_t>(img.localpixels());
    const uintptr_t end = begin + size_t(w) * h * c * sizeof(float);
    const uintptr_t a = (begin + kHuge - 1) & ~(kHuge - 1), b = end & ~(kHuge - 1);
    if (begin && b > a)
        madvise(reinterpret_cast<void*>(a), b - a, MADV_HUGEPAGE);  // advice only: errors ignored
#endif
    return img;
}

const float* contiguous_float_pixels(const OIIO::ImageBuf& img) {
    const OIIO::ImageSpec& s = img.spec();
    if (s.format != OIIO::TypeDesc::FLOAT || !img.localpixels() || s.x != 0 || s.y != 0 || s.z != 0 ||
        s.depth > 1)
        return nullptr;
    if (img.pixel_stride() != OIIO::stride_t(s.nchannels * sizeof(float)) ||
        img.scanline_stride() != OIIO::stride_t(s.width) * s.nchannels * OIIO::stride_t(sizeof(float)))
        return nullptr;
    return static_cast<const float*>(img.localpixels());
}

}  // namespace matgraph::nodes
