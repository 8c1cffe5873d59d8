// Graph adapters of nodes/height/height_ops.h.
#include "nodes/common.h"
#include "nodes/height/height_ops.h"

namespace matgraph::nodes {
namespace {

const NodeRegistrar reg_grayscale_to_height([] {
    using P = GrayToHeightOptions;
    return NodeDecl("grayscale_to_height", "height",
                    "Height (1 channel, 0..1) from an image's luminance (SPEC 7 step 2).")
        .input("image", types::image, "linear colour or grey image (e.g. the photo)")
        .param_float(&P::brightness, "brightness", 0.0, -1.0, 1.0, "added after the contrast")
        .param_float(&P::contrast, "contrast", 0.0, -1.0, 10.0, "slope around 0.5 is 1 + contrast")
        .param_float(&P::blur_sigma, "blur", 0.0, 0.0, 100.0, "Gaussian blur sigma in pixels (0 = none)")
        .param_bool(&P::highpass, "highpass", false, "remove uneven lighting: subtract a wide blur, renormalise to 0..1")
        .param_float(&P::highpass_sigma, "highpass_sigma", 32.0, 0.5, 4096.0, "sigma in pixels of the subtracted blur")
        .param_bool(&P::invert, "invert", false, "dark = high")
        .param_enum(&P::border, "border", Border::wrap, kBorderNames, "border handling of the blurs")
        .output("height", types::image, "height map, 1 channel, 0..1")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            ImagePtr img = ctx.input_image("image");
            if (!require_image(ctx, "image", img)) return false;
            OIIO::ImageBuf out;
            std::string e;
            if (!grayscale_to_height(*img, out, o, e)) return ctx.fail(e);
            ctx.set_output_image("height", std::move(out));
            return true;
        });
});

struct SobelParams : SobelOptions {
    bool encode = false;
};

const NodeRegistrar reg_sobel_normal([] {
    using P = SobelParams;
    return NodeDecl("sobel_normal", "height", "Normal map from height by 3x3 Sobel (SPEC 3).")
        .input("height", types::image, "height map, 1 channel, 0..1")
        .param_float<P>(&P::depth, "depth", 0.02, 0.0, 10.0, "height range in texture widths")
        .param_enum<P>(&P::border, "border", Border::wrap, kBorderNames,
                       "wrap (tileable) or clamp with one-sided differences")
        .param_enum<P>(&P::convention, "convention", NormalConvention::opengl, kNormalConventionNames,
                       "directx negates n.y (green down)")
        .param_enum<P>(&P::method, "method", SobelMethod::standard, kSobelMethodNames,
                       "default: normalize(-depth dh/du, -depth dh/dv, 1); paper: (dx, dy, 1 - sqrt(dx^2+dy^2))")
        .param_bool<P>(&P::encode, "encode", false, "write n * 0.5 + 0.5 (for saving as a file) instead of unit vectors")
        .output("normal", types::image, "normals, 3 channels: [-1,1] in memory, or 0..1 when encoded")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            ImagePtr img = ctx.input_image("height");
            if (!require_image(ctx, "height", img, 1)) return false;
            OIIO::ImageBuf n;
            std::string e;
            if (!sobel_normal(*img, n, o, e)) return ctx.fail(e);
            if (o.encode) {
                OIIO::ImageBuf enc;
                if (!normal_encode(n, enc, e)) return ctx.fail(e);
                n = std::move(enc);
            }
            ctx.set_output_image("normal", std::move(n));
            return true;
        });
});

const NodeRegistrar reg_normal_encode([] {
    return NodeDecl("normal_encode", "height", "Normal map file encoding n * 0.5 + 0.5 (save it as data).")
        .input("normal", types::image, "unit normals, 3 channels, [-1,1]")
        .output("image", types::image, "encoded normals, 0..1")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr img = ctx.input_image("normal");
            if (!require_image(ctx, "normal", img, 3)) return false;
            OIIO::ImageBuf out;
            std::string e;
            if (!normal_encode(*img, out, e)) return ctx.fail(e);
            ctx.set_output_image("image", std::move(out));
            return true;
        });
});

struct DecodeParams {
    NormalConvention convention;
};

const NodeRegistrar reg_normal_decode([] {
    using P = DecodeParams;
    return NodeDecl("normal_decode", "height", "Normal map file (0..1, loaded as data) to unit vectors, OpenGL frame.")
        .input("image", types::image, "encoded normal map, 3+ channels")
        .param_enum(&P::convention, "convention", NormalConvention::opengl, kNormalConventionNames,
                    "Y convention of the file")
        .output("normal", types::image, "unit normals, 3 channels, [-1,1], +Y = +v")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            ImagePtr img = ctx.input_image("image");
            if (!require_image(ctx, "image", img)) return false;
            OIIO::ImageBuf out;
            std::string e;
            if (!normal_decode(*img, out, p.convention, e)) return ctx.fail(e);
            ctx.set_output_image("normal", std::move(out));
            return true;
        });
});

const NodeRegistrar reg_normal_convention_detect([] {
    return NodeDecl("normal_convention_detect", "height",
                    "Tells a normal map's Y convention (opengl/directx) from its height map.")
        .input("normal", types::image, "normal map, encoded (0..1) or decoded, 3+ channels")
        .input("height", types::image, "its height map, 1 channel, same size")
        .output("convention", types::string, "opengl or directx")
        .output("correlation", types::float_, "corr(n.y, -dh/dv): near +1 opengl, near -1 directx")
        .output("confident", types::bool_, "whether both correlations are strong enough to trust")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr n = ctx.input_image("normal"), h = ctx.input_image("height");
            if (!require_image(ctx, "normal", n) || !require_image(ctx, "height", h, 1)) return false;
            ConventionGuess g;
            std::string e;
            if (!normal_convention_detect(*n, *h, g, e)) return ctx.fail(e);
            ctx.set_output("convention",
                           make_string(g.convention == NormalConvention::opengl ? "opengl" : "directx"));
            ctx.set_output("correlation", make_float(float(g.correlation_y)));
            ctx.set_output("confident", make_bool(g.confident));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
