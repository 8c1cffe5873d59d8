// matgraph export MATERIAL -o OUT.mtlx | OUT.gltf | OUT.glb [--size N] [--lossless] [--fit-csv FILE]
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <system_error>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "core/atomic_file.h"
#include "core/read_file.h"
#include "nodes/interchange/export_maps.h"
#include "nodes/interchange/gltf_export.h"
#include "render/material.h"

namespace matgraph::cli {
namespace {

namespace fs = std::filesystem;
using namespace matgraph::nodes;

int run_export(const std::vector<std::string>& args) {
    fs::path in, out, csv;
    int size = 0, grid = 8;
    bool lossless = false;
    std::string error;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        if (take_value(args, i, "-o", v, error)) {
            out = v;
        } else if (take_value(args, i, "--size", v, error)) {
            try {
                size = std::stoi(v);
            } catch (...) {
                size = -1;
            }
            if (error.empty() && (size < 1 || size > 16384)) error = "--size needs an integer in 1..16384, got '" + v + "'";
        } else if (take_value(args, i, "--fit-csv", v, error)) {
            csv = v;
        } else if (args[i] == "--lossless") {
            lossless = true;
        } else if (!args[i].empty() && args[i][0] == '-') {
            return fail("export", "unknown option '" + args[i] + "' (see matgraph export --help)", 2);
        } else if (in.empty()) {
            in = args[i];
        } else {
            return fail("export", "unexpected argument '" + args[i] + "'", 2);
        }
        if (!error.empty()) return fail("export", error, 2);
    }
    if (in.empty()) return fail("export", "needs a material folder (see matgraph export --help)", 2);
    if (out.empty()) return fail("export", "needs -o OUT.mtlx, OUT.gltf or OUT.glb", 2);
    const std::string ext = out.extension().string();
    if (ext != ".mtlx" && ext != ".gltf" && ext != ".glb")
        return fail("export", out.string() + ": the extension must be .mtlx, .gltf or .glb", 2);
    if (lossless && ext != ".mtlx") return fail("export", "--lossless applies to MaterialX (.mtlx) only", 2);
    std::vector<PlannedOutput> outs{{"-o", out.string(), PlannedOutput::Kind::file}};
    if (!csv.empty()) outs.push_back({"--fit-csv", csv.string(), PlannedOutput::Kind::file});
    if (!check_outputs(outs, {in.string()}, error)) return fail("export", error, 2);
    render::Material m;
    if (!render::load_material(in, m, error)) return fail("export", error);
    PbrExport pbr;
    if (!material_to_pbr(m, grid, pbr, error)) return fail("export", in.string() + ": " + error);
    std::error_code ec;
    if (!out.parent_path().empty()) fs::create_directories(out.parent_path(), ec);
    if (ec) return fail("export", "-o " + out.string() + ": cannot create its folder: " + ec.message());
    fs::path norm = in.lexically_normal();
    if (norm.filename().empty()) norm = norm.parent_path();  // "dir/rock.material/"
    const std::string name = norm.filename().replace_extension().string();
    const bool ok = ext == ".mtlx" ? write_materialx(m, pbr, out, size, lossless, name.empty() ? "material" : name, error)
                                   : write_gltf(pbr, out, size, name.empty() ? "material" : name, error);
    if (!ok) return fail("export", error);

    std::printf("specular maps fitted by GGX lobes (relative RMSE of each lobe against its map):\n");
    for (size_t k = 0; k < pbr.lobes.size(); ++k) {
        const auto& l = pbr.lobes[k];
        std::printf("  map %zu: roughness %.3f anisotropy %.3f angle %.1f deg%s  error %.3f\n", k, l.lobe.roughness,
                    l.lobe.anisotropy, l.lobe.angle * 57.29578, l.from_provenance ? " (import)" : "",
                    l.error.relative());
    }
    std::vector<ClassFitError> errs;
    if (!export_fit_errors(m, pbr, grid, errs, error)) return fail("export", error);
    std::printf("fit error against Eq. 3 per texel class (relative RMSE over %d^2 x %d^2 directions):\n", grid, grid);
    std::printf("  class  share   glTF-core  glTF+KHR/standard_surface  MaterialX-lossless\n");
    // The rows are appended by rewriting the whole file through the atomic writer: a full disk leaves the
    // old rows as they were, never a torn last line.
    std::string csv_text;
    if (!csv.empty()) {
        if (fs::exists(csv, ec) && !core::read_file_text(csv, csv_text, error))
            return fail("export", "--fit-csv " + error);
        if (csv_text.empty())
            csv_text = "material,class,share,gltf_core,gltf_khr,mtlx_lossless\n";
        else if (csv_text.back() != '\n')
            csv_text += '\n';
    }
    for (const auto& e : errs) {
        std::printf("  %5d  %5.1f%%  %9.3f  %25.3f  %18.3f\n", e.map, 100.0 * e.share, e.gltf_core, e.gltf_khr,
                    e.mtlx_lossless);
        std::ostringstream row;
        row << name << ',' << e.map << ',' << e.share << ',' << e.gltf_core << ',' << e.gltf_khr << ','
            << e.mtlx_lossless << '\n';
        csv_text += row.str();
    }
    if (!csv.empty() && !core::write_file_atomic(csv, csv_text, error))
        return fail("export", "--fit-csv: " + error);
    std::cout << "exported " << in.string() << " to " << out.string() << "\n";
    return 0;
}

const SubcommandRegistrar reg({"export", "export a material to MaterialX (.mtlx) or glTF 2.0 (.gltf/.glb)",
                               "usage: matgraph export MATERIAL -o OUT.mtlx|OUT.gltf|OUT.glb [--size N] [--lossless]\n"
                               "                       [--fit-csv FILE]\n\n"
                               "glTF: metallic-roughness textures on a plane, plus KHR_materials_anisotropy and\n"
                               "KHR_materials_specular when the material needs them. MaterialX 1.38: a\n"
                               "standard_surface fit, or with --lossless a node graph with one GGX lobe per specular\n"
                               "map weighted by its index channel. Textures are written beside OUT (embedded in\n"
                               ".glb), resized to N x N with --size. Prints what each target loses against Eq. 3 per\n"
                               "texel class; --fit-csv appends those figures to FILE.\n",
                               run_export});

}  // namespace
}  // namespace matgraph::cli
