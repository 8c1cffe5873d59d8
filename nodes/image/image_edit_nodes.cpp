// Graph adapters of nodes/image/image_edit.h.
#include "nodes/common.h"
#include "nodes/image/image_edit.h"

namespace matgraph::nodes {
namespace {

// Runs a one-image edit: checks the input, calls `op`, sets output "image".
template <class Op>
bool run_edit(NodeContext& ctx, Op&& op) {
    ImagePtr img = ctx.input_image("image");
    if (!require_image(ctx, "image", img)) return false;
    OIIO::ImageBuf out;
    std::string error;
    if (!op(*img, out, error)) return ctx.fail(error);
    ctx.set_output_image("image", std::move(out));
    return true;
}

struct BrightnessContrastParams {
    float brightness, contrast;
};

const NodeRegistrar reg_brightness_contrast([] {
    using P = BrightnessContrastParams;
    return NodeDecl("brightness_contrast", "image",
                    "(v - 0.5) * (1 + contrast) + 0.5 + brightness on colour channels.")
        .input("image", types::image, "image")
        .param_float(&P::brightness, "brightness", 0.0, -1.0, 1.0, "added after the contrast")
        .param_float(&P::contrast, "contrast", 0.0, -1.0, 10.0, "slope around 0.5 is 1 + contrast")
        .output("image", types::image, "edited image")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return brightness_contrast(in, out, p.brightness, p.contrast, e);
            });
        });
});

const NodeRegistrar reg_levels([] {
    using P = LevelsOptions;
    return NodeDecl("levels", "image", "Levels: input black/white points, gamma, output range.")
        .input("image", types::image, "image")
        .param_float(&P::in_black, "in_black", 0.0, -10.0, 10.0, "input value mapped to out_black")
        .param_float(&P::in_white, "in_white", 1.0, -10.0, 10.0, "input value mapped to out_white")
        .param_float(&P::gamma, "gamma", 1.0, 0.01, 10.0, "mid-tone gamma (> 1 brightens)")
        .param_float(&P::out_black, "out_black", 0.0, -10.0, 10.0, "output value of in_black")
        .param_float(&P::out_white, "out_white", 1.0, -10.0, 10.0, "output value of in_white")
        .output("image", types::image, "edited image")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return levels(in, out, o, e);
            });
        });
});

struct CurvesParams {
    Curve curve;
};

const NodeRegistrar reg_curves([] {
    using P = CurvesParams;
    return NodeDecl("curves", "image",
                    "Curves tool: a monotone cubic (or linear) curve on each colour channel.")
        .input("image", types::image, "image")
        .param_curve(&P::curve, "curve", Curve{}, "control points in [0,1] x [0,1]")
        .output("image", types::image, "edited image")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return curves(in, out, p.curve, e);
            });
        });
});

const NodeRegistrar reg_blur([] {
    using P = BlurOptions;
    return NodeDecl("blur", "image", "Gaussian blur; rotation maps blur through (cos, sin) of their angle.")
        .input("image", types::image, "image")
        .param_float(&P::sigma, "sigma", 1.0, 0.0, 1000.0, "Gaussian standard deviation in pixels")
        .param_enum(&P::border, "border", Border::wrap, kBorderNames,
                    "wrap for tileable textures, clamp repeats the edge")
        .param_enum(&P::mode, "mode", FilterMode::color, kFilterModeNames,
                    "rotation: the image is a hue-encoded rotation map")
        .output("image", types::image, "blurred image")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return blur(in, out, o, e);
            });
        });
});

struct SharpenParams {
    float sigma, amount;
    Border border;
};

const NodeRegistrar reg_sharpen([] {
    using P = SharpenParams;
    return NodeDecl("sharpen", "image", "Unsharp mask: image + amount * (image - blur(image)).")
        .input("image", types::image, "image")
        .param_float(&P::sigma, "sigma", 1.0, 0.0, 100.0, "blur radius (Gaussian sigma, pixels)")
        .param_float(&P::amount, "amount", 1.0, 0.0, 10.0, "strength")
        .param_enum(&P::border, "border", Border::wrap, kBorderNames, "border handling of the blur")
        .output("image", types::image, "sharpened image")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return sharpen(in, out, p.sigma, p.amount, p.border, e);
            });
        });
});

const NodeRegistrar reg_invert([] {
    return NodeDecl("invert", "image", "1 - value on colour channels (alpha kept).")
        .input("image", types::image, "image")
        .output("image", types::image, "inverted image")
        .set_kernel([](NodeContext& ctx) {
            return run_edit(ctx, [](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return invert(in, out, e);
            });
        });
});

const NodeRegistrar reg_hsv_noise([] {
    using P = HsvNoiseOptions;
    return NodeDecl("hsv_noise", "image", "Deterministic seeded value noise on hue, saturation and value.")
        .input("image", types::image, "RGB or RGBA image")
        .param_float(&P::hue, "hue", 0.0, 0.0, 1.0, "hue amplitude in turns")
        .param_float(&P::saturation, "saturation", 0.0, 0.0, 1.0, "saturation amplitude")
        .param_float(&P::value, "value", 0.0, 0.0, 1.0, "value amplitude")
        .param_float(&P::size, "size", 1.0, 1.0, 4096.0, "noise cell size in pixels")
        .param_int(&P::seed, "seed", 0, 0, 2147483647, "random seed")
        .output("image", types::image, "noisy image")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return hsv_noise(in, out, o, e);
            });
        });
});

const NodeRegistrar reg_resize([] {
    using P = ResizeOptions;
    return NodeDecl("resize", "image",
                    "Filtered resize; rotation maps resize through (cos, sin) of their angle.")
        .input("image", types::image, "image")
        .param_int(&P::width, "width", 0, 0, 65536,
                   "target width (0 = keep aspect from height, or use scale)")
        .param_int(&P::height, "height", 0, 0, 65536,
                   "target height (0 = keep aspect from width, or use scale)")
        .param_float(&P::scale, "scale", 1.0, 0.001, 64.0, "scale factor when width and height are 0")
        .param_string(&P::filter, "filter", "",
                      "OIIO filter name (empty = lanczos3 down / blackman-harris up)")
        .param_enum(&P::mode, "mode", FilterMode::color, kFilterModeNames,
                    "rotation: the image is a hue-encoded rotation map")
        .output("image", types::image, "resized image")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return resize(in, out, o, e);
            });
        });
});

struct MixParams {
    float factor;
};

const NodeRegistrar reg_mix([] {
    using P = MixParams;
    return NodeDecl("mix", "image", "a * (1 - t) + b * t with t = factor * mask.")
        .input("a", types::image, "first image")
        .input("b", types::image, "second image, same size and channels")
        .input("mask", types::image, "optional per-pixel weight of b (1 channel or as many as a)", true)
        .param_float(&P::factor, "factor", 0.5, 0.0, 1.0, "weight of b (times the mask)")
        .output("image", types::image, "mixed image")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            ImagePtr a = ctx.input_image("a"), b = ctx.input_image("b"), m = ctx.input_image("mask");
            if (!require_image(ctx, "a", a) || !require_image(ctx, "b", b)) return false;
            if (ctx.has_input("mask") && !require_image(ctx, "mask", m)) return false;
            OIIO::ImageBuf out;
            std::string e;
            if (!mix(*a, *b, m.get(), p.factor, out, e)) return ctx.fail(e);
            ctx.set_output_image("image", std::move(out));
            return true;
        });
});

const NodeRegistrar reg_over([] {
    return NodeDecl("over", "image", "Alpha composite fg over bg (unassociated alpha).")
        .input("fg", types::image, "foreground with alpha (2 or 4 channels)")
        .input("bg", types::image, "background, same size and colour channels")
        .output("image", types::image, "composite")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr f = ctx.input_image("fg"), b = ctx.input_image("bg");
            if (!require_image(ctx, "fg", f) || !require_image(ctx, "bg", b)) return false;
            OIIO::ImageBuf out;
            std::string e;
            if (!over(*f, *b, out, e)) return ctx.fail(e);
            ctx.set_output_image("image", std::move(out));
            return true;
        });
});

struct ChannelPickParams {
    std::string channels;
};

const NodeRegistrar reg_channel_pick([] {
    using P = ChannelPickParams;
    return NodeDecl("channel_pick", "image",
                    "New image from a list of channels (names, indices or =constants).")
        .input("image", types::image, "image")
        .param_string(&P::channels, "channels", "r,g,b",
                      "comma-separated: channel names (r, g, b, a), indices, or =value")
        .output("image", types::image, "image of the listed channels")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            return run_edit(ctx, [&](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return channel_pick(in, p.channels, out, e);
            });
        });
});

const NodeRegistrar reg_luminance([] {
    return NodeDecl("luminance", "image", "Rec.709 luminance of linear RGB (1 channel).")
        .input("image", types::image, "linear RGB(A) or grey image")
        .output("image", types::image, "1-channel luminance")
        .set_kernel([](NodeContext& ctx) {
            return run_edit(ctx, [](const OIIO::ImageBuf& in, OIIO::ImageBuf& out, std::string& e) {
                return luminance(in, out, e);
            });
        });
});

}  // namespace
}  // namespace matgraph::nodes
