// matgraph render SCENE.json -o OUT.exr [options]: the Embree path tracer from the command line.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "render/shading.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/merge.h"
#include "render/trace/scene.h"

namespace matgraph::cli {
namespace {

namespace trace = matgraph::render::trace;

std::atomic<bool> g_interrupted{false};
extern "C" void on_sigint(int) { g_interrupted.store(true); }

const char* kUsage =
    "usage: matgraph render SCENE.json -o OUT.exr [options]\n"
    "\n"
    "Path traces a scene file (meshes, materials, camera, lights, environment) with Embree.\n"
    "The EXR holds R G B, albedo.*, N.*, Z, spp and variance channels and spp/time/seed metadata;\n"
    "any other extension (e.g. .png) gets the beauty through the sRGB curve.\n"
    "Ctrl-C stops early and still writes what has been rendered.\n"
    "\n"
    "options:\n"
    "  -o, --output FILE      output image (.exr recommended)\n"
    "  --png FILE             also write a display-referred PNG\n"
    "  --spp N                samples per pixel (maximum when adaptive)\n"
    "  --time-limit S         stop after S seconds\n"
    "  --threads N            worker threads (default: all cores); the image does not depend on it\n"
    "  --seed N               random seed\n"
    "  --width W, --height H  image size\n"
    "  --max-depth N          maximum bounces (1 = direct lighting)\n"
    "  --target-error E       adaptive sampling: aim at relative RMSE E of the image (samples go\n"
    "                         where the noise is, between --min-spp and --spp)\n"
    "  --min-spp N            adaptive sampling: samples before a pixel may stop\n"
    "  --strategy S           mis (default), bsdf or light\n"
    "  --light-choice C       bsdf (default): at glossy points, lights the BSDF reflects get more of the\n"
    "                         light samples; geometric: by unoccluded irradiance alone\n"
    "  --meso M               normal (default), displacement, flat; pom = displacement here.\n"
    "                         Displacement tessellates each object to its size on screen and normal-maps\n"
    "                         objects whose relief is below a pixel; what each got is printed\n"
    "  --material DIR         a material folder replacing the scene's first material\n"
    "  --tile X0,Y0,X1,Y1     render only pixels X0 <= x < X1, Y0 <= y < Y1 (a part for matgraph merge)\n"
    "  --samples FIRST:COUNT  render only sample indices FIRST .. FIRST+COUNT-1 of --spp (a part)\n"
    "  --quiet                no progress bar\n"
    "\n"
    "A part (--tile and/or --samples) is an EXR holding its placement in the full image, its sample\n"
    "range and its exact sample sums; `matgraph merge` joins the parts into an image bit-identical to\n"
    "the whole render.\n";

// "A,B,C,D" or "A:B" as integers >= 0.
bool parse_ints(const std::string& s, char sep, size_t count, std::vector<int>& out) {
    out.clear();
    size_t start = 0;
    for (size_t i = 0; i < count; ++i) {
        const size_t end = i + 1 < count ? s.find(sep, start) : s.size();
        if (end == std::string::npos) return false;
        int v = 0;
        const std::string piece = s.substr(start, end - start);
        if (piece.empty() || piece.find_first_not_of("0123456789") != std::string::npos || piece.size() > 9) return false;
        v = std::stoi(piece);
        out.push_back(v);
        start = end + 1;
    }
    return true;
}

bool parse_int(const std::string& s, int lo, int hi, int& out) {
    try {
        size_t pos = 0;
        const long v = std::stol(s, &pos);
        if (pos != s.size() || v < lo || v > hi) return false;
        out = int(v);
        return true;
    } catch (...) {
        return false;
    }
}
bool parse_float(const std::string& s, double lo, double hi, double& out) {
    try {
        size_t pos = 0;
        const double v = std::stod(s, &pos);
        if (pos != s.size() || !(v >= lo && v <= hi)) return false;
        out = v;
        return true;
    } catch (...) {
        return false;
    }
}

int run_render(const std::vector<std::string>& args) {
    std::string scene_path, output, png, material_dir, error, v;
    int spp = -1, threads = 0, width = -1, height = -1, max_depth = -1, min_spp = -1, seed = -1;
    double time_limit = 0.0, target_error = -1.0;
    std::string strategy, meso, tile, samples, light_choice;
    bool quiet = false;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto int_opt = [&](const char* flag, int lo, int hi, int& dst) {
            if (!take_value(args, i, flag, v, error)) return false;
            if (error.empty() && !parse_int(v, lo, hi, dst))
                error = std::string(flag) + ": '" + v + "' is not an integer in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]";
            return true;
        };
        auto float_opt = [&](const char* flag, double lo, double hi, double& dst) {
            if (!take_value(args, i, flag, v, error)) return false;
            if (error.empty() && !parse_float(v, lo, hi, dst)) {
                // Say the range: "-1" is a number, just not an allowed one.
                char range[64];
                std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
                error = std::string(flag) + ": '" + v + "' is not a number in " + range;
            }
            return true;
        };
        if (take_value(args, i, "-o", output, error) || take_value(args, i, "--output", output, error) ||
            take_value(args, i, "--png", png, error) ||
            take_value(args, i, "--material", material_dir, error) ||
            take_value(args, i, "--strategy", strategy, error) ||
            take_value(args, i, "--meso", meso, error) ||
            take_value(args, i, "--light-choice", light_choice, error) ||
            take_value(args, i, "--tile", tile, error) || take_value(args, i, "--samples", samples, error)) {
        } else if (int_opt("--spp", 1, 1 << 24, spp) || int_opt("--threads", 1, 1024, threads) ||
                   int_opt("--width", 0, 65536, width) || int_opt("--height", 0, 65536, height) ||
                   int_opt("--max-depth", 1, 1024, max_depth) || int_opt("--min-spp", 1, 1 << 24, min_spp) ||
                   int_opt("--seed", 0, 2147483647, seed)) {
        } else if (float_opt("--time-limit", 0.0, 1e9, time_limit) ||
                   float_opt("--target-error", 0.0, 1e3, target_error)) {
        } else if (a == "--quiet" || a == "-q") {
            quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            return fail("render", "unknown option '" + a + "' (see matgraph render --help)", 2);
        } else if (scene_path.empty()) {
            scene_path = a;
        } else {
            return fail("render", "unexpected argument '" + a + "'", 2);
        }
        if (!error.empty()) return fail("render", error, 2);
    }
    if (scene_path.empty()) return fail("render", "needs a scene file (see matgraph render --help)", 2);
    if (output.empty()) return fail("render", "needs -o OUT.exr", 2);
    std::vector<int> tile_rect, sample_range;
    if (!tile.empty() && (!parse_ints(tile, ',', 4, tile_rect) || tile_rect[2] <= tile_rect[0] || tile_rect[3] <= tile_rect[1]))
        return fail("render", "--tile: '" + tile + "' is not X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1", 2);
    if (!samples.empty() && (!parse_ints(samples, ':', 2, sample_range) || sample_range[1] == 0))
        return fail("render", "--samples: '" + samples + "' is not FIRST:COUNT with COUNT >= 1", 2);
    const bool part = !tile.empty() || !samples.empty();
    if (part && std::filesystem::path(output).extension() != ".exr")
        return fail("render", "a part (--tile/--samples) must be written as .exr (it carries the sample sums)", 2);
    {
        std::vector<PlannedOutput> outs{{"-o", output, PlannedOutput::Kind::image}};
        if (!png.empty()) outs.push_back({"--png", png, PlannedOutput::Kind::image});
        if (!check_outputs(outs, {scene_path}, error)) return fail("render", error, 2);
    }

    trace::Scene scene;
    if (!trace::load_scene(scene_path, scene, error)) return fail("render", error);
    if (!material_dir.empty()) {
        render::Material m;
        if (!render::load_material(material_dir, m, error)) return fail("render", "--material: " + error);
        trace::MaterialSlot slot;
        if (!trace::make_material_slot(m, material_dir, slot, error)) return fail("render", "--material: " + error);
        if (scene.materials.empty()) scene.materials.push_back(slot);
        else {
            slot.name = scene.materials[0].name;
            scene.materials[0] = slot;
        }
    }
    trace::RenderOptions opt = trace::options_from_scene(scene);
    if (spp > 0) opt.spp = spp;
    if (width >= 0) opt.width = width;
    if (height >= 0) opt.height = height;
    if (max_depth > 0) opt.max_depth = max_depth;
    if (min_spp > 0) opt.min_spp = min_spp;
    if (seed >= 0) opt.seed = uint32_t(seed);
    if (target_error >= 0.0) opt.target_error = float(target_error);
    opt.threads = threads;
    opt.time_limit = time_limit;
    if (!tile_rect.empty()) {
        opt.tile_x0 = tile_rect[0];
        opt.tile_y0 = tile_rect[1];
        opt.tile_x1 = tile_rect[2];
        opt.tile_y1 = tile_rect[3];
    }
    if (!sample_range.empty()) {
        opt.sample_first = sample_range[0];
        opt.sample_count = sample_range[1];
    }
    opt.keep_sums = part;
    if (!strategy.empty()) {
        if (strategy == "mis") opt.strategy = trace::Strategy::mis;
        else if (strategy == "bsdf") opt.strategy = trace::Strategy::bsdf;
        else if (strategy == "light") opt.strategy = trace::Strategy::light;
        else return fail("render", "--strategy: '" + strategy + "' is not mis, bsdf or light", 2);
    }
    if (light_choice == "geometric")
        opt.bsdf_light_choice = 0.f;
    else if (!light_choice.empty() && light_choice != "bsdf")
        return fail("render", "--light-choice: '" + light_choice + "' is not bsdf or geometric", 2);
    if (!meso.empty()) {
        if (!render::parse_meso_mode(meso, opt.meso))
            return fail("render", "--meso: '" + meso + "' is not normal, displacement, flat or pom", 2);
    }
    opt.cancel = &g_interrupted;
    int last_percent = -1;
    if (!quiet) {
        opt.progress = [&last_percent](double f) {
            const int p = int(f * 100.0);
            if (p == last_percent) return;
            last_percent = p;
            const int bar = p * 40 / 100;
            std::fprintf(stderr, "\rrendering [%s%s] %3d%%", std::string(size_t(bar), '#').c_str(),
                         std::string(size_t(40 - bar), ' ').c_str(), p);
            std::fflush(stderr);
        };
    }
    g_interrupted.store(false);
    auto previous = std::signal(SIGINT, on_sigint);
    trace::RenderResult result;
    const bool ok = trace::render(scene, opt, result, error);
    std::signal(SIGINT, previous);
    if (!quiet) std::fprintf(stderr, "\n");
    if (!ok) return fail("render", error);
    // The key of the scene as rendered: a part merged with parts of an edited scene is refused.
    result.render_key = trace::render_key(scene.source_bytes, material_dir, opt);
    if (!trace::write_render(result, output, error)) return fail("render", error);
    if (!png.empty() && !trace::write_display(result, png, error)) return fail("render", error);
    if (!quiet) {
        std::fprintf(stderr, "%s: %dx%d, up to %d spp, %.2f s, %.3g paths/s, %.3g rays/s%s\n", output.c_str(),
                     result.width, result.height, result.max_spp, result.seconds,
                     result.seconds > 0 ? result.samples / result.seconds : 0.0,
                     result.seconds > 0 ? result.rays / result.seconds : 0.0,
                     g_interrupted.load() ? " (interrupted: partial image written)" : "");
        for (const trace::ObjectGeometry& g : result.objects)
            if (g.meso != render::MesoMode::flat) std::fprintf(stderr, "  %s\n", trace::describe(g).c_str());
    }
    return g_interrupted.load() ? 130 : 0;
}

const SubcommandRegistrar reg({"render", "path trace a scene file to an EXR (Embree)", kUsage, run_render});

}  // namespace
}  // namespace matgraph::cli
