// matgraph — render/preview/display.cpp
#include "render/preview/display.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <vector>

#include <OpenColorIO/OpenColorIO.h>

#include "core/color.h"
#include "render/image_file.h"

namespace OCIO = OCIO_NAMESPACE;

namespace matgraph::render {

bool encode_for_display(const OIIO::ImageBuf& linear, OIIO::ImageBuf& out, const DisplayOptions& o,
                        std::string& how, std::string& error) {
    const OIIO::ImageSpec& s = linear.spec();
    if (s.width <= 0 || s.height <= 0 || s.nchannels < 1)
        return (error = "display encode: the image is empty"), false;
    const int nc = s.nchannels;
    std::vector<float> px(size_t(s.width) * s.height * nc);
    if (!linear.get_pixels(linear.roi(), OIIO::TypeDesc::FLOAT, px.data()))
        return (error = "display encode: cannot read pixels: " + linear.geterror()), false;
    for (float& v : px)
        if (!std::isfinite(v)) v = 0.f;
    bool done = false;
    if (o.use_ocio && nc >= 3 && std::getenv("OCIO")) {
        try {
            OCIO::ConstConfigRcPtr config = OCIO::Config::CreateFromEnv();
            const char* display = o.display.empty() ? config->getDefaultDisplay() : o.display.c_str();
            const char* view = o.view.empty() ? config->getDefaultView(display) : o.view.c_str();
            OCIO::ConstProcessorRcPtr proc =
                config->getProcessor(OCIO::ROLE_SCENE_LINEAR, display, view, OCIO::TRANSFORM_DIR_FORWARD);
            OCIO::ConstCPUProcessorRcPtr cpu = proc->getDefaultCPUProcessor();
            OCIO::PackedImageDesc desc(px.data(), s.width, s.height, nc);
            cpu->apply(desc);
            how = std::string("OCIO ") + display + "/" + view;
            done = true;
            for (float& v : px) v = std::isfinite(v) ? std::clamp(v, 0.f, 1.f) : 0.f;
        } catch (const OCIO::Exception& e) {
            // A broken config falls back to the sRGB curve rather than leaving the artist without a preview.
            how = std::string("sRGB curve (OCIO failed: ") + e.what() + ")";
        }
    }
    if (!done) {
        if (how.empty()) how = "sRGB curve (no OCIO config)";
        for (size_t i = 0; i < px.size(); ++i) {
            const int c = int(i % size_t(nc));
            // Alpha (4th channel) is coverage, not colour.
            px[i] = c == 3 ? std::clamp(px[i], 0.f, 1.f) : srgb_encode(px[i]);
        }
    }
    out.reset(OIIO::ImageSpec(s.width, s.height, nc, OIIO::TypeDesc::FLOAT));
    out.set_pixels(out.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return true;
}

bool write_preview_image(const OIIO::ImageBuf& linear, const std::filesystem::path& file, std::string& error,
                         const DisplayOptions& o) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    OIIO::ImageBuf img;
    if (ext == ".exr") {
        const OIIO::ImageSpec& s = linear.spec();
        std::vector<float> px(size_t(s.width) * s.height * s.nchannels);
        linear.get_pixels(linear.roi(), OIIO::TypeDesc::FLOAT, px.data());
        for (float& v : px)
            if (!std::isfinite(v)) v = 0.f;
        img.reset(OIIO::ImageSpec(s.width, s.height, s.nchannels, OIIO::TypeDesc::FLOAT));
        img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
        img.set_write_format(OIIO::TypeDesc::HALF);
    } else {
        std::string how;
        if (!encode_for_display(linear, img, o, how, error)) return (error = file.string() + ": " + error), false;
        img.specmod().attribute("Software", "matgraph preview");
        // A preview is looked at and made again, not archived: zlib level 3 writes a sheet in two thirds of
        // the time of the default 6 (80 against 120 ms) for 8 % more bytes.
        img.specmod().attribute("png:compressionLevel", 3);
        img.set_write_format(OIIO::TypeDesc::UINT8);
    }
    const OIIO::TypeDesc format = ext == ".exr" ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8;
    return write_image_file(file, img, format, error);
}

}  // namespace matgraph::render
