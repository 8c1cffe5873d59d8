// matgraph preview MATERIAL -o SHEET.png [--object OBJECT.png] [--light az,el] [--watch] ...
#include <cstdio>
#include <iostream>
#include <sstream>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "core/watch.h"
#include "render/material.h"
#include "render/preview/display.h"
#include "render/preview/preview.h"
#include "render/shading.h"

namespace matgraph::cli {
namespace {

constexpr const char* kUsage =
    "usage: matgraph preview MATERIAL -o SHEET.png [--object OBJECT.png] [--light AZ,EL]\n"
    "                        [--shape sphere|plane] [--size N] [--meso flat|normal|pom] [--layers MIN,MAX]\n"
    "                        [--no-shadow] [--layout LAYOUT.json] [--intensity X] [--display D] [--view V]\n"
    "                        [--watch [--max-renders N] [--timeout SECONDS] [--poll-ms MS]]\n\n"
    "Renders the specular design sheet (nine viewports under their own light/view pairs, then each specular\n"
    "colour map with a red dot at every viewport's half vector) of the material folder MATERIAL and, with\n"
    "--object, the object preview (a sphere by default, 512x512, one directional light: azimuth 0 = from\n"
    "the camera, 90 = from the right; elevation 90 = from above; default -35,35).\n"
    "Meso-geometry: parallax occlusion mapping with soft self-shadowing (pom, the default), normal mapping\n"
    "(normal, the cheap mode) or none (flat). PNG/JPEG/TIFF go through the OCIO display view ($OCIO; the\n"
    "sRGB curve without a config); EXR is written linear.\n"
    "--watch re-renders whenever a file of the material folder changes (inotify), printing one\n"
    "'rendered N' line per render; it stops after --max-renders renders (the first included) or --timeout\n"
    "seconds, whichever comes first (default: never).\n";

bool parse_pair(const std::string& text, float& a, float& b) {
    std::istringstream in(text);
    char comma = 0;
    return bool(in >> a >> comma >> b) && comma == ',' && (in >> std::ws).eof();
}

bool parse_int(const std::string& text, int& out) {
    try {
        size_t pos = 0;
        out = std::stoi(text, &pos);
        return pos == text.size();
    } catch (...) {
        return false;
    }
}

bool parse_float(const std::string& text, float& out) {
    try {
        size_t pos = 0;
        out = std::stof(text, &pos);
        return pos == text.size() && std::isfinite(out);
    } catch (...) {
        return false;
    }
}

bool inside(const std::filesystem::path& file, const std::filesystem::path& dir) {
    std::error_code ec;
    const auto f = std::filesystem::weakly_canonical(std::filesystem::absolute(file), ec);
    const auto d = std::filesystem::weakly_canonical(std::filesystem::absolute(dir), ec);
    const auto rel = f.lexically_relative(d);
    return !rel.empty() && *rel.begin() != "..";
}

int preview_cmd(const std::vector<std::string>& args) {
    const char* cmd = "preview";
    std::string material_dir, sheet_file, object_file, layout_file, error;
    render::PreviewOptions shading;
    render::ObjectPreviewOptions object;
    render::DisplayOptions display;
    bool watch = false;
    WatchOptions wopt;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        const std::string& a = args[i];
        if (take_value(args, i, "-o", v, error)) {
            sheet_file = v;
        } else if (take_value(args, i, "--object", v, error)) {
            object_file = v;
        } else if (take_value(args, i, "--light", v, error)) {
            if (error.empty() && !parse_pair(v, object.light_azimuth_deg, object.light_elevation_deg))
                return fail(cmd, "--light: expected AZ,EL in degrees, got '" + v + "'", 2);
        } else if (take_value(args, i, "--shape", v, error)) {
            if (error.empty() && !render::parse_preview_shape(v, object.shape))
                return fail(cmd, "--shape: expected sphere or plane, got '" + v + "'", 2);
            if (object.shape == render::PreviewShape::mesh)
                return fail(cmd, "--shape: mesh previews are available from the library, not the command line", 2);
        } else if (take_value(args, i, "--size", v, error)) {
            if (error.empty() && (!parse_int(v, object.size) || object.size < 16 || object.size > 8192))
                return fail(cmd, "--size: expected an integer in [16, 8192], got '" + v + "'", 2);
        } else if (take_value(args, i, "--meso", v, error)) {
            if (error.empty() && !render::parse_meso_mode(v, shading.meso.mode))
                return fail(cmd, "--meso: expected flat, normal or pom, got '" + v + "'", 2);
        } else if (take_value(args, i, "--layers", v, error)) {
            float lo = 0, hi = 0;
            if (error.empty() && (!parse_pair(v, lo, hi) || lo < 1 || hi < lo || hi > 1024))
                return fail(cmd, "--layers: expected MIN,MAX with 1 <= MIN <= MAX <= 1024, got '" + v + "'", 2);
            shading.meso.min_layers = int(lo);
            shading.meso.max_layers = int(hi);
        } else if (a == "--no-shadow") {
            shading.meso.self_shadow = false;
        } else if (take_value(args, i, "--layout", v, error)) {
            layout_file = v;
        } else if (take_value(args, i, "--intensity", v, error)) {
            if (error.empty() && (!parse_float(v, shading.light_intensity) || shading.light_intensity < 0))
                return fail(cmd, "--intensity: expected a non-negative number, got '" + v + "'", 2);
        } else if (take_value(args, i, "--display", v, error)) {
            display.display = v;
        } else if (take_value(args, i, "--view", v, error)) {
            display.view = v;
        } else if (a == "--watch") {
            watch = true;
        } else if (take_value(args, i, "--max-renders", v, error)) {
            if (error.empty() && (!parse_int(v, wopt.max_renders) || wopt.max_renders < 1))
                return fail(cmd, "--max-renders: expected a positive integer, got '" + v + "'", 2);
        } else if (take_value(args, i, "--timeout", v, error)) {
            float t = 0;
            if (error.empty() && (!parse_float(v, t) || t <= 0))
                return fail(cmd, "--timeout: expected a positive number of seconds, got '" + v + "'", 2);
            wopt.timeout_s = t;
        } else if (take_value(args, i, "--poll-ms", v, error)) {
            if (error.empty() && (!parse_int(v, wopt.poll_ms) || wopt.poll_ms < 1 || wopt.poll_ms > 60000))
                return fail(cmd, "--poll-ms: expected an integer in [1, 60000], got '" + v + "'", 2);
        } else if (!a.empty() && a[0] == '-') {
            return fail(cmd, "unknown option '" + a + "' (see matgraph preview --help)", 2);
        } else if (material_dir.empty()) {
            material_dir = a;
        } else {
            return fail(cmd, "unexpected argument '" + a + "'", 2);
        }
        if (!error.empty()) return fail(cmd, error, 2);
    }
    if (material_dir.empty()) return fail(cmd, "needs a material folder (see matgraph preview --help)", 2);
    if (sheet_file.empty() && object_file.empty()) return fail(cmd, "needs -o SHEET.png and/or --object FILE", 2);
    {
        std::vector<PlannedOutput> outs;
        if (!sheet_file.empty()) outs.push_back({"-o", sheet_file, PlannedOutput::Kind::image});
        if (!object_file.empty()) outs.push_back({"--object", object_file, PlannedOutput::Kind::image});
        if (!check_outputs(outs, {material_dir, layout_file}, error)) return fail(cmd, error, 2);
    }
    if (watch && ((!sheet_file.empty() && inside(sheet_file, material_dir)) ||
                  (!object_file.empty() && inside(object_file, material_dir))))
        return fail(cmd, "--watch: write the previews outside the material folder, or every render triggers another",
                    2);
    render::SheetLayout layout = render::default_sheet_layout();
    if (!layout_file.empty() && !render::read_sheet_layout(layout_file, layout, error)) return fail(cmd, error, 2);
    object.shading = shading;

    // One render: load, compile, draw, write. Errors are printed; the watch loop keeps going after them.
    OIIO::ImageBuf sheet_img, object_img;
    std::shared_ptr<const render::ShadingMaterial> previous;  // reused parts across watch renders
    auto render_once = [&](int index) {
        std::string err;
        render::Material m;
        if (!render::load_material(material_dir, m, err)) {
            fail(cmd, err);
            return false;
        }
        auto sm = render::ShadingMaterial::rebuild(previous.get(), m, err);
        if (!sm) {
            fail(cmd, material_dir + ": " + err);
            return false;
        }
        previous = sm;
        if (!sheet_file.empty() &&
            (!render::render_design_sheet(*sm, layout, sheet_img, err, shading) ||
             !render::write_preview_image(sheet_img, sheet_file, err, display))) {
            fail(cmd, err);
            return false;
        }
        if (!object_file.empty() && (!render::render_object_preview(*sm, object, object_img, err) ||
                                     !render::write_preview_image(object_img, object_file, err, display))) {
            fail(cmd, err);
            return false;
        }
        std::cout << "rendered " << index + 1 << ":";
        if (!sheet_file.empty()) std::cout << " " << sheet_file;
        if (!object_file.empty()) std::cout << " " << object_file;
        std::cout << std::endl;  // flushed: a watching tool reads it line by line
        return true;
    };
    if (!watch) return render_once(0) ? 0 : 1;
    const WatchResult res = watch_folder(material_dir, wopt, render_once);
    // A watch ends normally by its limits; it fails only when its last render failed.
    return res.failures > 0 && res.renders == res.failures ? 1 : 0;
}

const SubcommandRegistrar reg({"preview", "render the specular design sheet and the object preview", kUsage,
                               preview_cmd});

}  // namespace
}  // namespace matgraph::cli
