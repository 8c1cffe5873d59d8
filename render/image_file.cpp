// matgraph — render/image_file.cpp: OIIO encodes into memory, the one atomic writer stores the bytes.
#include "render/image_file.h"

#include <algorithm>
#include <system_error>
#include <vector>

#include <OpenImageIO/filesystem.h>

#include "core/atomic_file.h"
#include "core/limits.h"

namespace matgraph::render {

namespace fs = std::filesystem;

namespace {
std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// Runs the encoder on `target` (the real name when encoding into memory, the temporary otherwise).
bool encode(OIIO::ImageOutput& out, const std::string& target, OIIO::ImageSpec spec, OIIO::TypeDesc pixel_type,
            const void* pixels, OIIO::Filesystem::IOProxy* proxy, std::string& error) {
    if (proxy) {
        void* p = proxy;
        spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &p);
    }
    bool ok = out.open(target, spec) && out.write_image(pixel_type, pixels);
    ok = out.close() && ok;
    if (!ok) error = out.geterror();
    return ok;
}
}  // namespace

bool check_image_spec(const fs::path& file, const OIIO::ImageSpec& spec, std::string& error) {
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(file, ec);
    const int bytes = std::max<int>(1, int(spec.format.size()));
    // Tiled files and deep files declare their full size too; depth slices multiply the pixel count.
    const std::int64_t height = std::int64_t(spec.height) * std::max(1, spec.depth);
    return core::check_image_header(spec.width, height, spec.nchannels, bytes, ec ? 0 : size, quoted(file), error);
}

bool check_image_file(const fs::path& file, std::string& error) {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) {
        error = "cannot read " + quoted(file) + " as an image: " + OIIO::geterror();
        return false;
    }
    const bool ok = check_image_spec(file, in->spec(), error);
    in->close();
    return ok;
}

bool image_extension_writable(const fs::path& file) {
    auto out = OIIO::ImageOutput::create(file.string());
    OIIO::geterror();  // clear the message of a failed create
    return bool(out);
}

bool write_image_file(const fs::path& file, const OIIO::ImageSpec& spec, OIIO::TypeDesc pixel_type,
                      const void* pixels, std::string& error) {
    auto out = OIIO::ImageOutput::create(file.string());
    if (!out) {
        OIIO::geterror();
        error = "cannot write " + quoted(file) + ": no image format for the extension '" +
                file.extension().string() + "'";
        return false;
    }
    std::string why;
    // OIIO 2.4's TIFF writer accepts an I/O proxy but writes a file libtiff cannot read back ("missing
    // required ImageLength"): TIFF takes the path route below.
    if (out->supports("ioproxy") && std::string(out->format_name()) != "tiff") {
        std::vector<unsigned char> bytes;
        OIIO::Filesystem::IOVecOutput proxy(bytes);
        if (!encode(*out, file.string(), spec, pixel_type, pixels, &proxy, why))
            return (error = "cannot write " + quoted(file) + ": " + why), false;
        const std::string_view view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
        return core::write_file_atomic(file, view, error);
    }
    // A format whose writer only takes a path: it writes the temporary sibling itself.
    return core::write_file_atomic_via(
        file, [&](const fs::path& tmp, std::string& e) { return encode(*out, tmp.string(), spec, pixel_type, pixels, nullptr, e); },
        error);
}

bool write_image_file(const fs::path& file, const OIIO::ImageBuf& image, OIIO::TypeDesc file_format,
                      std::string& error) {
    const OIIO::ImageSpec& s = image.spec();
    std::vector<float> px(size_t(s.width) * s.height * s.nchannels);
    if (!image.get_pixels(image.roi(), OIIO::TypeDesc::FLOAT, px.data()))
        return (error = "cannot write " + quoted(file) + ": " + image.geterror()), false;
    OIIO::ImageSpec spec = s;
    spec.set_format(file_format);
    return write_image_file(file, spec, OIIO::TypeDesc::FLOAT, px.data(), error);
}

}  // namespace matgraph::render
