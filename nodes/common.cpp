#include "nodes/common.h"

#include <algorithm>
#include <cmath>

namespace matgraph::nodes {

namespace {
// The material type is a nodes/ concept: graph/ knows only its name.
struct MaterialTypeRegistrar {
    MaterialTypeRegistrar() {
        TypeRegistry::global().add({kMaterialType, "a complete material: the maps of SPEC section 2"});
    }
} material_type_registrar;
}  // namespace

Value make_material(render::Material m) { return Value::make<render::Material>(kMaterialType, std::move(m)); }

OIIO::ImageBuf to_float(const OIIO::ImageBuf& src) {
    OIIO::ImageBuf out;
    out.copy(src, OIIO::TypeDesc::FLOAT);
    return out;
}

bool require_image(NodeContext& ctx, const char* port, const ImagePtr& img, int channels) {
    if (!img) return ctx.fail(std::string("input '") + port + "': no image");
    const auto& spec = img->spec();
    if (spec.width <= 0 || spec.height <= 0)
        return ctx.fail(std::string("input '") + port + "': image is empty (0 x 0)");
    if (channels > 0 && spec.nchannels != channels)
        return ctx.fail(std::string("input '") + port + "': expected " + std::to_string(channels) +
                        " channel(s), got " + std::to_string(spec.nchannels));
    return true;
}

std::vector<float> read_pixels(const OIIO::ImageBuf& img) {
    const auto& spec = img.spec();
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return px;
}

OIIO::ImageBuf image_from_pixels(int w, int h, int c, const std::vector<float>& pixels) {
    // Not zero-filled first, and copied straight into the local buffer: at 1024^2 the zero fill and
    // set_pixels' iterator cost more than the filters that made the pixels.
    OIIO::ImageBuf img(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT), OIIO::InitializePixels::No);
    if (auto* dst = static_cast<float*>(img.localpixels());
        dst && pixels.size() == size_t(w) * size_t(h) * size_t(c))
        std::copy(pixels.begin(), pixels.end(), dst);
    else
        img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, pixels.data());
    return img;
}

bool all_finite(const OIIO::ImageBuf& img) { return render::count_non_finite(img) == 0; }

void ensure_registered() {}

}  // namespace matgraph::nodes
