// matgraph — studio/server/frame_png.cpp
#include "core/color.h"
#include "studio/server/frame_png.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tbb/parallel_for.h>

#include "render/material.h"
#include "render/preview/display.h"

namespace matgraph::studio {

namespace {

// The sRGB curve to 8 bits through a table: exact codes except where the curve's slope puts two table
// steps in one code (off by at most one code near black). A pow() per value took most of the encode.
constexpr int kLutSize = 1 << 14;
const std::array<unsigned char, kLutSize + 1>& srgb8_lut() {
    static const auto lut = [] {
        std::array<unsigned char, kLutSize + 1> t{};
        for (int i = 0; i <= kLutSize; ++i)
            t[size_t(i)] = (unsigned char)std::lround(matgraph::srgb_encode(float(i) / kLutSize) * 255.f);
        return t;
    }();
    return lut;
}

// Linear float RGB(A) -> display 8-bit: the table when no OCIO config is set, else the OCIO view.
bool to_display8(const OIIO::ImageBuf& linear, std::vector<unsigned char>& out, std::string& error) {
    const OIIO::ImageSpec& s = linear.spec();
    const size_t n = size_t(s.width) * s.height * s.nchannels;
    out.resize(n);
    if (std::getenv("OCIO")) {
        OIIO::ImageBuf shown;
        std::string how;
        if (!render::encode_for_display(linear, shown, {}, how, error)) return false;
        return shown.get_pixels(shown.roi(), OIIO::TypeDesc::UINT8, out.data());
    }
    std::vector<float> px;
    const float* src = static_cast<const float*>(linear.localpixels());
    if (!src || linear.spec().format != OIIO::TypeDesc::FLOAT) {
        px.resize(n);
        linear.get_pixels(linear.roi(), OIIO::TypeDesc::FLOAT, px.data());
        src = px.data();
    }
    const auto& lut = srgb8_lut();
    const int nc = s.nchannels;
    const int colour = std::min(nc, 3);  // a fourth channel is alpha: coverage, not a colour
    const size_t pixels = size_t(s.width) * s.height;
    // By pixel, channels inside: an index modulo the channel count per value cost more than the table.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels, 1 << 13), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t p = r.begin(); p < r.end(); ++p) {
            const float* in = src + p * size_t(nc);
            unsigned char* o = out.data() + p * size_t(nc);
            for (int c = 0; c < nc; ++c) {
                float v = in[c];
                v = std::isfinite(v) ? std::clamp(v, 0.f, 1.f) : 0.f;
                o[c] = c < colour ? lut[size_t(v * kLutSize + 0.5f)] : (unsigned char)(v * 255.f + 0.5f);
            }
        }
    });
    return true;
}

}  // namespace

bool encode_frame_png(const OIIO::ImageBuf& linear, std::string& out, std::string& error, int zlib_level) {
    const OIIO::ImageSpec& s = linear.spec();
    if (s.width <= 0 || s.height <= 0) return (error = "PNG encode: the frame is empty"), false;
    std::vector<unsigned char> px;
    if (!to_display8(linear, px, error)) return false;
    OIIO::ImageSpec spec(s.width, s.height, s.nchannels, OIIO::TypeDesc::UINT8);
    spec.attribute("png:compressionLevel", std::clamp(zlib_level, 0, 9));
    // Stored (level 0) frames skip the row filters too: they only help compression, and libpng's default for
    // 8-bit RGB tries all five on every row (PNG_NO_FILTERS means "choose"), which cost more than the rest of
    // the encode. 8 is PNG_FILTER_NONE.
    if (zlib_level <= 0) spec.attribute("png:filter", 8);
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    auto png = OIIO::ImageOutput::create("png");
    if (!png || !png->set_ioproxy(&proxy) || !png->open("frame.png", spec) ||
        !png->write_image(OIIO::TypeDesc::UINT8, px.data()) || !png->close())
        return (error = "PNG encode failed: " + (png ? png->geterror() : OIIO::geterror())), false;
    out.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return true;
}

}  // namespace matgraph::studio
