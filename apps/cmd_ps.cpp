// matgraph ps LIGHTS.json -o NORMALS.exr [--albedo A.exr] [--height H.exr] [--integrator dct|fc] ...
// Photometric stereo from a lights file, optionally followed by normal integration.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <OpenImageIO/imagebuf.h>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "nodes/photometric/normal_integrate.h"
#include "render/image_file.h"
#include "nodes/photometric/photometric_stereo.h"

namespace matgraph::cli {
namespace {

const char* kUsage =
    "usage: matgraph ps LIGHTS.json -o NORMALS.exr [options]\n"
    "\n"
    "Lambertian photometric stereo from photos under known distant lights. LIGHTS.json:\n"
    "  {\"images\": [{\"file\": \"00.exr\", \"direction\": [x, y, z], \"intensity\": 1.0}, ...]}\n"
    "directions point from the surface toward the light (x right, y up the image, z toward the camera);\n"
    "files are relative to LIGHTS.json; colour-encoded photos (8/16-bit) are converted to linear.\n"
    "\n"
    "  -o, --normals FILE        unit normals (x, y, z) as linear float EXR (required)\n"
    "  --albedo FILE             albedo, linear float EXR\n"
    "  --valid FILE              1 where solved, 0 where flagged (dark or < 3 usable lights)\n"
    "  --residual FILE           RMS residual of the Lambertian fit\n"
    "  --height FILE             integrated height (texels; attribute matgraph:height_scale)\n"
    "  --integrator dct|fc       dct: Neumann boundaries, keeps tilts (default); fc: Frankot-Chellappa\n"
    "  --normalize-height        write the height as 0..1 (scale recorded) instead of texels\n"
    "  --shadow-threshold T      shadow rejection, fraction of the pixel's brightest sample (0.05)\n"
    "  --highlight-reject K      drop up to K brightest samples per pixel (1)\n"
    "  --max-condition C         largest accepted light condition number (50)\n";

bool parse_number(const std::string& flag, const std::string& text, double& out, std::string& error) {
    char* end = nullptr;
    out = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(out))
        return error = flag + ": not a number: '" + text + "'", false;
    return true;
}

// Float EXR through the one atomic image writer: a full disk leaves the previous file as it was.
bool write_exr(const OIIO::ImageBuf& img, const std::filesystem::path& file, std::string& error) {
    return render::write_image_file(file, img, OIIO::TypeDesc::FLOAT, error);
}

int run_ps(const std::vector<std::string>& args) {
    if (wants_help(args)) {
        std::cout << kUsage;
        return 0;
    }
    std::string lights_file, normals, albedo, height, valid, residual, integrator = "dct", error, v;
    bool normalize = false;
    nodes::PhotometricOptions opt;
    for (size_t i = 0; i < args.size(); ++i) {
        double num = 0;
        if (take_value(args, i, "-o", v, error) || take_value(args, i, "--normals", v, error)) {
            normals = v;
        } else if (take_value(args, i, "--albedo", v, error)) {
            albedo = v;
        } else if (take_value(args, i, "--height", v, error)) {
            height = v;
        } else if (take_value(args, i, "--valid", v, error)) {
            valid = v;
        } else if (take_value(args, i, "--residual", v, error)) {
            residual = v;
        } else if (take_value(args, i, "--integrator", v, error)) {
            integrator = v;
        } else if (args[i] == "--normalize-height") {
            normalize = true;
        } else if (take_value(args, i, "--shadow-threshold", v, error)) {
            if (error.empty() && parse_number("--shadow-threshold", v, num, error))
                opt.shadow_threshold = float(num);
        } else if (take_value(args, i, "--highlight-reject", v, error)) {
            if (error.empty() && parse_number("--highlight-reject", v, num, error))
                opt.highlight_reject = int(num);
        } else if (take_value(args, i, "--max-condition", v, error)) {
            if (error.empty() && parse_number("--max-condition", v, num, error))
                opt.max_condition = float(num);
        } else if (!args[i].empty() && args[i][0] == '-') {
            return fail("ps", "unknown option '" + args[i] + "' (see matgraph ps --help)", 2);
        } else if (lights_file.empty()) {
            lights_file = args[i];
        } else {
            return fail("ps", "unexpected argument '" + args[i] + "' (one lights file only)", 2);
        }
        if (!error.empty()) return fail("ps", error, 2);
    }
    if (lights_file.empty()) return fail("ps", "needs a lights file (see matgraph ps --help)", 2);
    if (normals.empty()) return fail("ps", "needs -o NORMALS.exr", 2);
    {
        std::vector<PlannedOutput> outs{{"-o", normals, PlannedOutput::Kind::image}};
        const std::pair<const char*, const std::string*> extra[] = {
            {"--albedo", &albedo}, {"--height", &height}, {"--valid", &valid}, {"--residual", &residual}};
        for (const auto& [flag, path] : extra)
            if (!path->empty()) outs.push_back({flag, *path, PlannedOutput::Kind::image});
        // Every output is linear float EXR; another extension would name a file that is not what it says.
        for (const PlannedOutput& o : outs)
            if (std::filesystem::path(o.path).extension() != ".exr")
                return fail("ps", o.flag + " '" + o.path + "': ps writes linear float EXR; use the .exr extension", 2);
        if (!check_outputs(outs, {lights_file}, error)) return fail("ps", error, 2);
    }
    nodes::Integrator method;
    if (!nodes::parse_integrator(integrator, method))
        return fail("ps", "--integrator: expected dct or fc, got '" + integrator + "'", 2);
    if (opt.shadow_threshold < 0.f || opt.shadow_threshold > 1.f)
        return fail("ps", "--shadow-threshold: must lie in [0, 1]", 2);
    if (opt.highlight_reject < 0) return fail("ps", "--highlight-reject: must be >= 0", 2);

    std::vector<nodes::PhotometricLight> lights;
    if (!nodes::read_lights_file(lights_file, lights, error)) return fail("ps", error);
    std::vector<OIIO::ImageBuf> photos(lights.size());
    std::vector<const OIIO::ImageBuf*> ptrs;
    for (size_t k = 0; k < lights.size(); ++k) {
        if (!nodes::load_linear_photo(lights[k].file, lights[k].colorspace, photos[k], error))
            return fail("ps", error);
        ptrs.push_back(&photos[k]);
    }
    nodes::PhotometricResult res;
    if (!nodes::photometric_stereo(ptrs, lights, opt, res, error)) return fail("ps", error);
    if (res.flagged)
        std::cerr << "matgraph ps: " << res.flagged << " pixel(s) flagged (" << res.dark
                  << " dark, the rest with fewer than 3 usable lights); see --valid\n";
    if (!write_exr(res.normal, normals, error)) return fail("ps", error);
    if (!albedo.empty() && !write_exr(res.albedo, albedo, error)) return fail("ps", error);
    if (!valid.empty() && !write_exr(res.valid, valid, error)) return fail("ps", error);
    if (!residual.empty() && !write_exr(res.residual, residual, error)) return fail("ps", error);
    if (!height.empty()) {
        nodes::IntegrateOptions iopt;
        iopt.method = method;
        iopt.normalize = normalize;
        nodes::IntegrateResult ir;
        if (!nodes::normal_integrate(res.normal, iopt, ir, error)) return fail("ps", error);
        if (!write_exr(ir.height, height, error)) return fail("ps", error);
        std::cout << "height scale " << ir.scale << " texels per unit, material depth " << ir.depth << "\n";
    }
    std::cout << "lights condition number " << res.condition << ", " << res.flagged << " flagged pixel(s)\n";
    return 0;
}

const SubcommandRegistrar reg(
    {"ps", "photometric stereo: normals, albedo and height from photos under known lights", kUsage, run_ps});

}  // namespace
}  // namespace matgraph::cli
