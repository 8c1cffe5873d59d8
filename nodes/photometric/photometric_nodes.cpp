// Graph adapters for nodes/photometric: photometric_stereo and normal_integrate.
#include <string>
#include <vector>

#include "nodes/common.h"
#include "nodes/photometric/normal_integrate.h"
#include "nodes/photometric/photometric_stereo.h"

namespace matgraph::nodes {
namespace {

bool run_photometric(NodeContext& ctx) {
    const auto lights_file = ctx.param_path("lights");
    if (lights_file.empty()) return ctx.fail("parameter 'lights': no lights file given");
    std::vector<PhotometricLight> lights;
    std::string error;
    if (!read_lights_file(lights_file, lights, error)) return ctx.fail("parameter 'lights': " + error);

    // Connected images replace the files of the lights file, in order; otherwise the node loads (and
    // linearises) the files itself.
    const auto& connected = ctx.input_list("images");
    std::vector<OIIO::ImageBuf> loaded;
    std::vector<const OIIO::ImageBuf*> images;
    if (!connected.empty()) {
        if (connected.size() != lights.size())
            return ctx.fail("input 'images': " + std::to_string(connected.size()) + " images but the lights file '" +
                            lights_file.string() + "' lists " + std::to_string(lights.size()));
        for (const auto& v : connected) images.push_back(&v.as<OIIO::ImageBuf>());
    } else {
        loaded.resize(lights.size());
        for (size_t k = 0; k < lights.size(); ++k) {
            if (ctx.cancelled()) return ctx.fail("cancelled");
            if (!load_linear_photo(lights[k].file, lights[k].colorspace, loaded[k], error))
                return ctx.fail("parameter 'lights': " + error);
        }
        for (const auto& img : loaded) images.push_back(&img);
    }
    PhotometricOptions opt;
    opt.shadow_threshold = float(ctx.param_float("shadow_threshold"));
    opt.dark_threshold = float(ctx.param_float("dark_threshold"));
    opt.highlight_reject = int(ctx.param_int("highlight_reject"));
    opt.max_condition = float(ctx.param_float("max_condition"));
    PhotometricResult res;
    if (!photometric_stereo(images, lights, opt, res, error)) return ctx.fail(error);
    ctx.set_output_image("normal", std::move(res.normal));
    ctx.set_output_image("albedo", std::move(res.albedo));
    ctx.set_output_image("residual", std::move(res.residual));
    ctx.set_output_image("valid", std::move(res.valid));
    ctx.set_output("condition", make_float(float(res.condition)));
    return true;
}

const NodeRegistrar reg_photometric([] {
    NodeDecl d("photometric_stereo", "photometric",
               "Normals and albedo from N >= 3 linear photos under known distant lights (Lambertian least "
               "squares with shadow and highlight rejection).");
    d.input_list("images", types::image,
                 "photos (linear), replacing the files of the lights file in order (absent: its files)");
    d.param_path(
         "lights", "",
         "lights JSON: {\"images\": [{\"file\", \"direction\": [x,y,z], \"intensity\"}]}; its files are "
         "loaded and converted to linear unless image inputs are connected")
        .param_float("shadow_threshold", 0.05, 0.0, 1.0,
                     "samples darker than this fraction of the pixel's brightest are shadows")
        .param_float("dark_threshold", 1e-3, 0.0, 1.0, "pixels whose brightest sample is darker are flagged")
        .param_int(
            "highlight_reject", 1, 0, 8,
            "drop up to this many brightest samples per pixel where >= 3 well-conditioned lights remain")
        .param_float("max_condition", 50.0, 1.0, 1e6, "largest accepted condition number of a light subset")
        .output("normal", types::image,
                "unit normals (x right, y up, z out), 3 channels; (0,0,1) where flagged")
        .output("albedo", types::image,
                "albedo, linear (RGB for colour photos, else 1 channel); 0 where flagged")
        .output("residual", types::image, "RMS residual of the Lambertian fit, 1 channel")
        .output("valid", types::image, "1 where solved, 0 where flagged (dark, or < 3 usable lights)")
        .output("condition", types::float_, "condition number of the whole light set")
        .set_kernel(run_photometric);
    return d;
}());

bool run_integrate(NodeContext& ctx) {
    ImagePtr normal = ctx.input_image("normal");
    if (!require_image(ctx, "normal", normal)) return false;
    IntegrateOptions opt;
    if (!parse_integrator(ctx.param_string("method"), opt.method))
        return ctx.fail("parameter 'method': unknown integrator '" + ctx.param_string("method") + "'");
    opt.min_nz = float(ctx.param_float("min_nz"));
    opt.normalize = ctx.param_bool("normalize");
    IntegrateResult res;
    std::string error;
    if (!normal_integrate(*normal, opt, res, error)) return ctx.fail(error);
    ctx.set_output_image("height", std::move(res.height));
    ctx.set_output_image("flags", std::move(res.flags));
    ctx.set_output("scale", make_float(res.scale));
    ctx.set_output("depth", make_float(res.depth));
    return true;
}

const NodeRegistrar reg_integrate([] {
    return NodeDecl(
               "normal_integrate", "photometric",
               "Height from a normal map: DCT Poisson solver (Neumann, keeps tilts) or Frankot-Chellappa "
               "(FFT, periodic).")
        .input("normal", types::image, "unit normals, 3 channels, in memory [-1,1] (SPEC frame)")
        .param_enum("method", "dct", {"dct", "fc"},
                    "dct: Neumann boundaries; fc: Frankot-Chellappa, periodic")
        .param_float("min_nz", 0.05, 0.001, 0.999, "normals with n.z below this are clamped and flagged")
        .param_bool("normalize", true, "height 0..1 for a material (else texels, minimum 0)")
        .output("height", types::image, "height, 1 channel; attribute matgraph:height_scale = scale")
        .output("flags", types::image, "1 where a steep or invalid normal was clamped")
        .output("scale", types::float_, "texels per unit of the height values")
        .output("depth", types::float_,
                "material depth (texture widths) reproducing the normals: scale / width")
        .set_kernel(run_integrate);
}());

}  // namespace
}  // namespace matgraph::nodes
