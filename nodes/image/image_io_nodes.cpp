// Graph adapters of nodes/image/image_io.h: load_image and save_image.
#include "nodes/common.h"
#include "nodes/image/image_io.h"

namespace matgraph::nodes {
namespace {

const NodeRegistrar reg_load_image([] {
    return NodeDecl("load_image", "image", "Loads an image file as float pixels; colour is converted to linear.")
        .param_path("file", "", "image file (PNG, TIFF, EXR, JPEG, ...), relative to the graph file")
        .param_enum("kind", "color", {"color", "data"},
                    "color: painted colour, converted to scene-linear; data: raw values (height, masks, ...)")
        .param_string("colorspace", "auto",
                      "file encoding of colour images: auto (8/16-bit = sRGB, half/float = linear), srgb, "
                      "linear, or a colour space of the $OCIO config")
        .output("image", types::image, "float image, linear for colour")
        .set_kernel([](NodeContext& ctx) {
            LoadOptions opt;
            if (!parse_image_kind(ctx.param_string("kind"), opt.kind))
                return ctx.fail("parameter 'kind': expected color or data");
            opt.colorspace = ctx.param_string("colorspace");
            const auto file = ctx.param_path("file");
            if (file.empty()) return ctx.fail("parameter 'file': no file given");
            OIIO::ImageBuf img;
            std::string error;
            if (!load_image(file, img, opt, error)) return ctx.fail(error);
            ctx.set_output_image("image", std::move(img));
            return true;
        });
});

const NodeRegistrar reg_save_image([] {
    return NodeDecl("save_image", "image", "Writes an image file atomically; colour is sRGB-encoded in 8/16-bit.")
        .input("image", types::image, "image to write")
        .param_path("file", "", "output file; the extension picks the format (.png, .tif, .exr)")
        .param_enum("kind", "color", {"color", "data"},
                    "color: sRGB-encode when written as 8/16-bit integers; data: write values as they are")
        .param_enum("bits", "auto", {"auto", "8", "16", "half", "float"},
                    "bit depth; auto = 8 for PNG, 16 for TIFF, half for EXR")
        .output("file", types::string, "the path written")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr img = ctx.input_image("image");
            if (!require_image(ctx, "image", img)) return false;
            SaveOptions opt;
            if (!parse_image_kind(ctx.param_string("kind"), opt.kind))
                return ctx.fail("parameter 'kind': expected color or data");
            if (!parse_save_bits(ctx.param_string("bits"), opt.bits))
                return ctx.fail("parameter 'bits': expected auto, 8, 16, half or float");
            const auto file = ctx.param_path("file");
            if (file.empty()) return ctx.fail("parameter 'file': no file given");
            std::string error;
            if (!save_image(file, *img, opt, error)) return ctx.fail(error);
            ctx.set_output("file", make_string(file.string()));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
