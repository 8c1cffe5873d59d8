// Graph adapter of nodes/height/height_from_photo.h.
#include "nodes/common.h"
#include "nodes/height/height_from_photo.h"

namespace matgraph::nodes {
namespace {

const NodeRegistrar reg_height_from_photo([] {
    return NodeDecl("height_from_photo", "height",
                    "Height (1 channel, 0..1) from one photo: the paper's grayscale or estimators that try harder "
                    "(docs/beyond.md).")
        .input("image", types::image, "linear colour or grey image (e.g. the photo)")
        .param_enum("method", "bandpass", {"grayscale", "bandpass", "intrinsic"},
                    "grayscale: the paper's (grayscale_to_height); bandpass: weighted octave bands of luminance "
                    "(on a Gaussian pyramid); "
                    "intrinsic: albedo explained by chromaticity removed, then the bands")
        .param_int("bands", 7, 1, 14, "bandpass/intrinsic: octave bands (coarsest blur 2^(bands-1) px)")
        .param_float("slope", -0.25, -4.0, 4.0, "bandpass/intrinsic: band k weighs 2^(k slope) (> 0: coarse)")
        .param_float("log_offset", 0.05, 0.0, 10.0, "bandpass: log(L + offset) before the bands (0 = linear)")
        .param_float("chroma_tolerance", 0.1, 1e-4, 1.0, "intrinsic: guided-filter regularisation (rg units)")
        .param_float("chroma_sigma", 3.0, 0.5, 256.0,
                     "intrinsic: window of the luminance-chroma fit, pixels (from 1.73 fitted at half size)")
        .param_bool("invert", false, "dark = high")
        .param_float("brightness", 0.0, -1.0, 1.0, "added after the contrast (every method)")
        .param_float("contrast", 0.0, -1.0, 10.0, "slope around 0.5 is 1 + contrast (every method)")
        .param_float("blur", 0.0, 0.0, 100.0, "Gaussian blur sigma in pixels (every method; before the contrast)")
        .param_bool("highpass", false, "grayscale: subtract a wide blur, renormalise to 0..1")
        .param_float("highpass_sigma", 32.0, 0.5, 4096.0, "grayscale: sigma of the subtracted blur")
        .param_enum("border", "wrap", {"wrap", "clamp"}, "border handling of the blurs")
        .output("height", types::image, "height map, 1 channel, 0..1")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr img = ctx.input_image("image");
            if (!require_image(ctx, "image", img)) return false;
            PhotoHeightOptions o;
            if (!parse_photo_height_method(ctx.param_string("method"), o.method))
                return ctx.fail("parameter 'method': expected grayscale, bandpass or intrinsic");
            Border border;
            if (!parse_border(ctx.param_string("border"), border))
                return ctx.fail("parameter 'border': expected wrap or clamp");
            o.bandpass.bands = int(ctx.param_int("bands"));
            o.bandpass.slope = float(ctx.param_float("slope"));
            o.bandpass.log_offset = float(ctx.param_float("log_offset"));
            o.bandpass.border = border;
            o.intrinsic.chroma_tolerance = float(ctx.param_float("chroma_tolerance"));
            o.intrinsic.chroma_sigma = float(ctx.param_float("chroma_sigma"));
            o.invert = ctx.param_bool("invert");
            o.blur = float(ctx.param_float("blur"));
            o.brightness = float(ctx.param_float("brightness"));
            o.contrast = float(ctx.param_float("contrast"));
            o.grayscale.brightness = float(ctx.param_float("brightness"));
            o.grayscale.contrast = float(ctx.param_float("contrast"));
            o.grayscale.blur_sigma = float(ctx.param_float("blur"));
            o.grayscale.highpass = ctx.param_bool("highpass");
            o.grayscale.highpass_sigma = float(ctx.param_float("highpass_sigma"));
            o.grayscale.invert = o.invert;
            o.grayscale.border = border;
            OIIO::ImageBuf out;
            std::string e;
            if (!height_from_photo(*img, out, o, e)) return ctx.fail(e);
            ctx.set_output_image("height", std::move(out));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
