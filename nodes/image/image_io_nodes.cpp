// Graph adapters of nodes/image/image_io.h: load_image and save_image.
#include "nodes/common.h"
#include "nodes/image/image_io.h"

namespace matgraph::nodes {
namespace {

struct LoadParams : LoadOptions {
    std::filesystem::path file;
};

const NodeRegistrar reg_load_image([] {
    using P = LoadParams;
    return NodeDecl("load_image", "image",
                    "Loads an image file as float pixels; colour is converted to linear.")
        .param_path<P>(&P::file, "file", "",
                       "image file (PNG, TIFF, EXR, JPEG, ...), relative to the graph file")
        .param_enum<P>(
            &P::kind, "kind", ImageKind::color, kImageKindNames,
            "color: painted colour, converted to scene-linear; data: raw values (height, masks, ...)")
        .param_string<P>(&P::colorspace, "colorspace", "auto",
                         "file encoding of colour images: auto (8/16-bit = sRGB, half/float = linear), srgb, "
                         "linear, or a colour space of the $OCIO config")
        .output("image", types::image, "float image, linear for colour")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            if (p.file.empty()) return ctx.fail("parameter 'file': no file given");
            OIIO::ImageBuf img;
            std::string error;
            if (!load_image(p.file, img, p, error)) return ctx.fail(error);
            ctx.set_output_image("image", std::move(img));
            return true;
        });
});

struct SaveParams : SaveOptions {
    std::filesystem::path file;
};

const NodeRegistrar reg_save_image([] {
    using P = SaveParams;
    return NodeDecl("save_image", "image",
                    "Writes an image file atomically; colour is sRGB-encoded in 8/16-bit.")
        .input("image", types::image, "image to write")
        .param_path<P>(&P::file, "file", "", "output file; the extension picks the format (.png, .tif, .exr)")
        .param_enum<P>(&P::kind, "kind", ImageKind::color, kImageKindNames,
                       "color: sRGB-encode when written as 8/16-bit integers; data: write values as they are")
        .param_enum<P>(&P::bits, "bits", SaveBits::automatic, kSaveBitsNames,
                       "bit depth; auto = 8 for PNG, 16 for TIFF, half for EXR")
        .output("file", types::string, "the path written")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            ImagePtr img = ctx.input_image("image");
            if (!require_image(ctx, "image", img)) return false;
            if (p.file.empty()) return ctx.fail("parameter 'file': no file given");
            std::string error;
            if (!save_image(p.file, *img, p, error)) return ctx.fail(error);
            ctx.set_output("file", make_string(p.file.string()));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
