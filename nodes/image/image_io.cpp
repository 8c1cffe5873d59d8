#include "nodes/image/image_io.h"

#include "core/finite.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <OpenColorIO/OpenColorIO.h>
#include <OpenImageIO/imageio.h>
#include <tbb/parallel_for.h>

#include "render/image_file.h"
#include <limits>

namespace OCIO = OCIO_NAMESPACE;
namespace fs = std::filesystem;

namespace matgraph::nodes {

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// The sRGB curve as an OCIO transform, so that no config file is needed (OCIO 2.1 ships no built-in
// configs). Forward decodes: pow((x + 0.055) / 1.055, 2.4) with the linear toe below the breakpoint.
OCIO::ConstCPUProcessorRcPtr srgb_processor(bool to_linear) {
    static const auto make = [](bool decode) {
        auto t = OCIO::ExponentWithLinearTransform::Create();
        const double gamma[4] = {2.4, 2.4, 2.4, 1.0};
        const double offset[4] = {0.055, 0.055, 0.055, 0.0};
        t->setGamma(gamma);
        t->setOffset(offset);
        t->setNegativeStyle(OCIO::NEGATIVE_LINEAR);
        t->setDirection(decode ? OCIO::TRANSFORM_DIR_FORWARD : OCIO::TRANSFORM_DIR_INVERSE);
        auto config = OCIO::Config::CreateRaw();
        // The default CPU processor evaluates the curve exactly (no LUT), which the round-trip tests need.
        return config->getProcessor(t)->getOptimizedCPUProcessor(OCIO::OPTIMIZATION_NONE);
    };
    static const OCIO::ConstCPUProcessorRcPtr decode = make(true);
    static const OCIO::ConstCPUProcessorRcPtr encode = make(false);
    return to_linear ? decode : encode;
}

int alpha_channel(const OIIO::ImageSpec& spec) {
    if (spec.alpha_channel >= 0 && spec.alpha_channel < spec.nchannels) return spec.alpha_channel;
    if (spec.nchannels == 2 || spec.nchannels == 4) return spec.nchannels - 1;
    return -1;
}

// Applies a per-channel OCIO processor to every non-alpha value of the image: the values are packed as RGB
// triples, so any channel count works (the sRGB curve is the same on every channel).
bool apply_per_channel(OIIO::ImageBuf& image, const OCIO::ConstCPUProcessorRcPtr& proc, std::string& error) {
    const OIIO::ImageSpec& spec = image.spec();
    const int nc = spec.nchannels;
    const int alpha = alpha_channel(spec);
    std::vector<float> px(size_t(spec.width) * spec.height * nc);
    if (!image.get_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data())) {
        error = "cannot read pixels: " + image.geterror();
        return false;
    }
    std::vector<float> packed;
    packed.reserve(px.size() + 3);
    for (size_t i = 0; i < px.size(); ++i)
        if (int(i % nc) != alpha) packed.push_back(px[i]);
    const size_t n = packed.size();
    while (packed.size() % 3) packed.push_back(0.f);
    try {
        OCIO::PackedImageDesc desc(packed.data(), long(packed.size() / 3), 1, 3);
        proc->apply(desc);
    } catch (const OCIO::Exception& e) {
        error = std::string("OpenColorIO: ") + e.what();
        return false;
    }
    size_t k = 0;
    for (size_t i = 0; i < px.size() && k < n; ++i)
        if (int(i % nc) != alpha) px[i] = packed[k++];
    image.set_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return true;
}

// The decoded value of every code of an n-bit integer file, through the same OCIO processor. An 8- or 16-bit
// file holds at most 65536 distinct values per channel, so decoding them once and looking each pixel up is
// exact and avoids a pow() per value (the photo load was most of the creation flow's time).
const std::vector<float>& srgb_decode_lut(int bits) {
    auto make = [](int levels) {
        std::vector<float> ramp(size_t(levels) * 3);
        for (int i = 0; i < levels; ++i)
            for (int c = 0; c < 3; ++c) ramp[size_t(i) * 3 + c] = float(i) / float(levels - 1);
        OCIO::PackedImageDesc desc(ramp.data(), long(levels), 1, 3);
        srgb_processor(true)->apply(desc);
        std::vector<float> lut(levels);
        for (int i = 0; i < levels; ++i) lut[i] = ramp[size_t(i) * 3];
        return lut;
    };
    static const std::vector<float> lut8 = make(256);
    static const std::vector<float> lut16 = make(65536);
    return bits == 8 ? lut8 : lut16;
}

// Reads an 8/16-bit file straight into a float ImageBuf through the decode LUT (alpha stays linear).
template <class Code>
bool load_integer_srgb(OIIO::ImageInput& in, const OIIO::ImageSpec& spec, OIIO::ImageBuf& out) {
    const size_t n = size_t(spec.width) * spec.height * spec.nchannels;
    std::vector<Code> codes(n);
    if (!in.read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc(OIIO::BaseTypeFromC<Code>::value), codes.data()))
        return false;
    const std::vector<float>& lut = srgb_decode_lut(sizeof(Code) == 1 ? 8 : 16);
    const float to_unit = 1.0f / float(std::numeric_limits<Code>::max());
    const int nc = spec.nchannels, alpha = alpha_channel(spec);
    float* dst = static_cast<float*>(out.localpixels());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, size_t(spec.height)), [&](const tbb::blocked_range<size_t>& rows) {
        for (size_t y = rows.begin(); y != rows.end(); ++y) {
            const size_t base = y * size_t(spec.width) * nc;
            for (size_t i = 0; i < size_t(spec.width) * nc; ++i) {
                const Code c = codes[base + i];
                dst[base + i] = int(i % nc) == alpha ? float(c) * to_unit : lut[c];
            }
        }
    });
    return true;
}

// A colour space of the $OCIO config -> its scene_linear role (RGB or RGBA images only).
bool apply_config_colorspace(OIIO::ImageBuf& image, const std::string& colorspace, std::string& error) {
    const OIIO::ImageSpec& spec = image.spec();
    if (spec.nchannels != 3 && spec.nchannels != 4) {
        error = "colour space '" + colorspace + "' needs an RGB or RGBA image, got " +
                std::to_string(spec.nchannels) + " channel(s)";
        return false;
    }
    try {
        OCIO::ConstConfigRcPtr config = OCIO::Config::CreateFromEnv();
        OCIO::ConstProcessorRcPtr proc = config->getProcessor(colorspace.c_str(), OCIO::ROLE_SCENE_LINEAR);
        std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
        image.get_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data());
        OCIO::PackedImageDesc desc(px.data(), spec.width, spec.height, spec.nchannels);
        proc->getDefaultCPUProcessor()->apply(desc);
        image.set_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data());
    } catch (const OCIO::Exception& e) {
        error = "colour space '" + colorspace + "': " + e.what() +
                (std::getenv("OCIO") ? "" : " (no $OCIO config is set; use auto, srgb or linear)");
        return false;
    }
    return true;
}

}  // namespace

bool parse_image_kind(const std::string& text, ImageKind& out) {
    if (text == "color" || text == "colour") out = ImageKind::color;
    else if (text == "data") out = ImageKind::data;
    else return false;
    return true;
}

bool parse_save_bits(const std::string& text, SaveBits& out) {
    if (text == "auto") out = SaveBits::automatic;
    else if (text == "8") out = SaveBits::u8;
    else if (text == "16") out = SaveBits::u16;
    else if (text == "half") out = SaveBits::half;
    else if (text == "float" || text == "32") out = SaveBits::f32;
    else return false;
    return true;
}

bool convert_srgb(OIIO::ImageBuf& image, bool to_linear, std::string& error) {
    try {
        return apply_per_channel(image, srgb_processor(to_linear), error);
    } catch (const OCIO::Exception& e) {
        error = std::string("OpenColorIO: ") + e.what();
        return false;
    }
}

namespace {
bool load_as_stored(const fs::path& file, OIIO::ImageBuf& out, const LoadOptions& options, std::string& error);
}

bool load_image(const fs::path& file, OIIO::ImageBuf& out, const LoadOptions& options, std::string& error) {
    if (!load_as_stored(file, out, options, error)) return false;
    // A grey photo is colour with R = G = B: every colour consumer (levels, segmentation, material_assemble)
    // takes RGB(A), so a 1- or 2-channel colour file is widened here, once.
    if (options.kind == ImageKind::color && out.spec().nchannels <= 2) out = grey_to_rgb(out);
    return true;
}

OIIO::ImageBuf grey_to_rgb(const OIIO::ImageBuf& grey) {
    const OIIO::ImageSpec& s = grey.spec();
    if (s.nchannels != 1 && s.nchannels != 2) return grey;
    const int nc = s.nchannels == 1 ? 3 : 4;
    std::vector<float> in(size_t(s.width) * s.height * s.nchannels), px(size_t(s.width) * s.height * nc);
    grey.get_pixels(grey.roi(), OIIO::TypeDesc::FLOAT, in.data());
    for (size_t i = 0; i < size_t(s.width) * s.height; ++i) {
        for (int c = 0; c < 3; ++c) px[i * nc + c] = in[i * s.nchannels];
        if (nc == 4) px[i * nc + 3] = in[i * s.nchannels + 1];
    }
    OIIO::ImageSpec spec(s.width, s.height, nc, OIIO::TypeDesc::FLOAT);
    spec.extra_attribs = s.extra_attribs;
    if (nc == 4) spec.alpha_channel = 3;
    OIIO::ImageBuf out(spec);
    out.set_pixels(out.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return out;
}

namespace {
bool load_as_stored(const fs::path& file, OIIO::ImageBuf& out, const LoadOptions& options, std::string& error) {
    std::error_code ec;
    if (file.empty()) {
        error = "load_image: no file given";
        return false;
    }
    if (!fs::exists(file, ec)) {
        error = "load_image: file " + quoted(file) + " does not exist";
        return false;
    }
    if (fs::is_directory(file, ec)) {
        error = "load_image: " + quoted(file) + " is a folder, not an image file";
        return false;
    }
    const auto bytes = fs::file_size(file, ec);
    if (!ec && bytes == 0) {
        error = "load_image: file " + quoted(file) + " is empty (0 bytes)";
        return false;
    }

    // Keep stored values as they are: OIIO would otherwise premultiply PNG/TIFF colour by alpha, which
    // changes data maps and breaks the colour decode (the curve applies to unassociated values).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(file.string(), &config);
    if (!in) {
        error = "load_image: cannot read " + quoted(file) + " as an image: " + OIIO::geterror();
        return false;
    }
    const OIIO::ImageSpec spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
        error = "load_image: " + quoted(file) + " has no pixels (" + std::to_string(spec.width) + " x " +
                std::to_string(spec.height) + " x " + std::to_string(spec.nchannels) + ")";
        return false;
    }
    // The header is believed only within the pixel budget, before anything is allocated.
    if (!render::check_image_spec(file, spec, error)) {
        error = "load_image: " + error;
        return false;
    }
    {
        // Fast path: an sRGB colour file of 8/16-bit codes (the common case: a photo or a painted map).
        const std::string cs0 = lower(options.colorspace);
        const auto base = OIIO::TypeDesc::BASETYPE(spec.format.basetype);
        const bool integer = base == OIIO::TypeDesc::UINT8 || base == OIIO::TypeDesc::UINT16;
        if (options.kind == ImageKind::color && integer && (cs0.empty() || cs0 == "auto" || cs0 == "srgb")) {
            OIIO::ImageSpec fspec(spec.width, spec.height, spec.nchannels, OIIO::TypeDesc::FLOAT);
            fspec.channelnames = spec.channelnames;
            fspec.alpha_channel = spec.alpha_channel;
            fspec.attribute("matgraph:source_format", spec.format.c_str());
            out.reset(fspec);
            const bool ok = base == OIIO::TypeDesc::UINT8 ? load_integer_srgb<uint8_t>(*in, spec, out)
                                                           : load_integer_srgb<uint16_t>(*in, spec, out);
            if (!ok) {
                error = "load_image: " + quoted(file) + " is corrupt or truncated: " + in->geterror();
                out.clear();
                return false;
            }
            in->close();
            return true;
        }
    }
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data())) {
        error = "load_image: " + quoted(file) + " is corrupt or truncated: " + in->geterror();
        return false;
    }
    in->close();
    if (size_t bad = matgraph::count_non_finite(px.data(), px.size())) {
        error = "load_image: " + quoted(file) + " holds " + std::to_string(bad) + " NaN/Inf value(s)";
        return false;
    }

    OIIO::ImageSpec fspec(spec.width, spec.height, spec.nchannels, OIIO::TypeDesc::FLOAT);
    fspec.channelnames = spec.channelnames;
    fspec.alpha_channel = spec.alpha_channel;
    fspec.attribute("matgraph:source_format", spec.format.c_str());
    out.reset(fspec);
    out.set_pixels(out.roi(), OIIO::TypeDesc::FLOAT, px.data());

    if (options.kind == ImageKind::data) return true;
    std::string cs = lower(options.colorspace);
    if (cs.empty() || cs == "auto") {
        const auto base = OIIO::TypeDesc::BASETYPE(spec.format.basetype);
        const bool is_float =
            base == OIIO::TypeDesc::HALF || base == OIIO::TypeDesc::FLOAT || base == OIIO::TypeDesc::DOUBLE;
        cs = is_float ? "linear" : "srgb";
    }
    std::string why;
    if (cs == "linear" || cs == "raw" || cs == "scene_linear") return true;
    if (cs == "srgb") {
        if (!convert_srgb(out, true, why)) {
            error = "load_image: " + quoted(file) + ": " + why;
            return false;
        }
        return true;
    }
    if (!apply_config_colorspace(out, options.colorspace, why)) {
        error = "load_image: " + quoted(file) + ": " + why;
        return false;
    }
    return true;
}

}  // namespace

bool save_image(const fs::path& file, const OIIO::ImageBuf& image, const SaveOptions& options,
                std::string& error) {
    if (file.empty()) {
        error = "save_image: no file given";
        return false;
    }
    const OIIO::ImageSpec& spec = image.spec();
    if (!image.initialized() || spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
        error = "save_image: " + quoted(file) + ": the image is empty";
        return false;
    }
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    if (!image.get_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data())) {
        error = "save_image: " + quoted(file) + ": cannot read pixels: " + image.geterror();
        return false;
    }
    if (size_t bad = matgraph::count_non_finite(px.data(), px.size())) {
        error = "save_image: " + quoted(file) + ": the image holds " + std::to_string(bad) +
                " NaN/Inf value(s); refusing to write it";
        return false;
    }

    const std::string ext = lower(file.extension().string());
    const bool is_png = ext == ".png";
    const bool is_exr = ext == ".exr";
    const bool is_tiff = ext == ".tif" || ext == ".tiff";
    SaveBits bits = options.bits;
    if (bits == SaveBits::automatic) bits = is_exr ? SaveBits::half : (is_tiff ? SaveBits::u16 : SaveBits::u8);
    if (is_png && (bits == SaveBits::half || bits == SaveBits::f32)) {
        error = "save_image: " + quoted(file) + ": PNG stores 8 or 16-bit integers only, not half/float";
        return false;
    }
    if (is_exr && (bits == SaveBits::u8 || bits == SaveBits::u16)) {
        error = "save_image: " + quoted(file) + ": EXR stores half or float, not 8/16-bit integers";
        return false;
    }
    OIIO::TypeDesc format = OIIO::TypeDesc::UINT8;
    switch (bits) {
        case SaveBits::u16: format = OIIO::TypeDesc::UINT16; break;
        case SaveBits::half: format = OIIO::TypeDesc::HALF; break;
        case SaveBits::f32: format = OIIO::TypeDesc::FLOAT; break;
        default: break;
    }
    const bool integer = bits == SaveBits::u8 || bits == SaveBits::u16;
    // A signed data image (a normal map, rotations, height offsets) cannot be stored in 0..1 integers
    // without an encoding the reader must know; clipping it at 0 would silently lose every negative value.
    if (integer && options.kind == ImageKind::data) {
        const float lowest = *std::min_element(px.begin(), px.end());
        if (lowest < 0.f) {
            error = "save_image: " + quoted(file) + ": the data image holds negative values (lowest " +
                    std::to_string(lowest) + ") that an 8/16-bit file cannot store; write .exr (half/float), "
                    "or encode it into 0..1 first (e.g. n*0.5+0.5 for a normal map)";
            return false;
        }
    }

    OIIO::ImageSpec fspec(spec.width, spec.height, spec.nchannels, OIIO::TypeDesc::FLOAT);
    fspec.channelnames = spec.channelnames;
    fspec.alpha_channel = spec.alpha_channel;
    OIIO::ImageBuf buf(fspec);
    buf.set_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, px.data());
    std::string why;
    if (options.kind == ImageKind::color && integer && !convert_srgb(buf, false, why)) {
        error = "save_image: " + quoted(file) + ": " + why;
        return false;
    }

    OIIO::ImageSpec ospec(spec.width, spec.height, spec.nchannels, format);
    ospec.channelnames = spec.channelnames;
    ospec.alpha_channel = spec.alpha_channel;
    if (integer && options.kind == ImageKind::color) ospec.attribute("oiio:ColorSpace", "sRGB");
    else ospec.attribute("oiio:ColorSpace", options.kind == ImageKind::color ? "Linear" : "Raw");
    // Stored values are unassociated; tell the writers not to divide by alpha.
    ospec.attribute("oiio:UnassociatedAlpha", 1);
    if (is_exr) ospec.attribute("compression", "zip");
    std::vector<float> fpx(px.size());
    buf.get_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, fpx.data());
    if (integer)  // quantisation clamps anyway; doing it here keeps rounding identical across writers
        for (float& v : fpx) v = std::min(1.f, std::max(0.f, v));
    // Encoded in memory, then written through the one atomic writer: a failed write leaves the old file.
    if (!render::write_image_file(file, ospec, OIIO::TypeDesc::FLOAT, fpx.data(), error)) {
        error = "save_image: " + error;
        return false;
    }
    return true;
}

}  // namespace matgraph::nodes
