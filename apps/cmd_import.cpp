// matgraph import SOURCE... -o OUT.material [--normal-y opengl|directx|auto] [--map ROLE=FILE ...]
// A PBR texture set (albedo, normal, height, roughness or gloss, metallic, AO, specular) -> a material folder.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <system_error>

#include <nlohmann/json.hpp>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "nodes/common.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"
#include "nodes/interchange/normal_convention.h"
#include "nodes/interchange/pbr_import.h"
#include "nodes/interchange/texture_roles.h"
#include "render/material.h"

namespace matgraph::cli {
namespace {

namespace fs = std::filesystem;
using namespace matgraph::nodes;

struct ImportArgs {
    std::vector<fs::path> sources;
    fs::path out;
    std::string normal_y = "auto";
    std::map<std::string, fs::path> overrides;
    PbrImportOptions fit;
};

int parse_args(const std::vector<std::string>& args, ImportArgs& a) {
    std::string error;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        if (take_value(args, i, "-o", v, error)) {
            a.out = v;
        } else if (take_value(args, i, "--normal-y", v, error)) {
            if (error.empty() && v != "opengl" && v != "directx" && v != "auto")
                error = "--normal-y must be opengl, directx or auto, got '" + v + "'";
            a.normal_y = v;
        } else if (take_value(args, i, "--map", v, error)) {
            const auto eq = v.find('=');
            if (error.empty() && (eq == std::string::npos || eq == 0 || eq + 1 == v.size()))
                error = "--map needs ROLE=FILE, got '" + v + "'";
            else if (error.empty())
                a.overrides[v.substr(0, eq)] = fs::path(v.substr(eq + 1));
        } else if (take_value(args, i, "--levels", v, error)) {
            try {
                a.fit.max_levels = std::stoi(v);
            } catch (...) {
                error = "--levels needs an integer, got '" + v + "'";
            }
        } else if (take_value(args, i, "--depth", v, error)) {
            try {
                a.fit.depth = std::stof(v);
            } catch (...) {
                error = "--depth needs a number, got '" + v + "'";
            }
        } else if (!args[i].empty() && args[i][0] == '-') {
            return fail("import", "unknown option '" + args[i] + "' (see matgraph import --help)", 2);
        } else {
            a.sources.push_back(args[i]);
        }
        if (!error.empty()) return fail("import", error, 2);
    }
    if (a.sources.empty() && a.overrides.empty()) return fail("import", "needs a folder or files (see --help)", 2);
    if (a.out.empty()) return fail("import", "needs -o OUT.material", 2);
    std::vector<std::string> inputs;
    for (const auto& src : a.sources) inputs.push_back(src.string());
    for (const auto& [role, file] : a.overrides) inputs.push_back(file.string());
    if (!check_outputs({{"-o", a.out.string(), PlannedOutput::Kind::folder}}, inputs, error))
        return fail("import", error, 2);
    return 0;
}

bool load_data_channel(const fs::path& file, OIIO::ImageBuf& out, std::string& error) {
    LoadOptions lo;
    lo.kind = ImageKind::data;
    OIIO::ImageBuf raw;
    if (!load_image(file, raw, lo, error)) return false;
    // Grey maps saved as RGB keep their first channel; alpha is never data here.
    return raw.spec().nchannels == 1 ? (out = std::move(raw), true) : channel_pick(raw, "0", out, error);
}

int run_import(const std::vector<std::string>& args) {
    ImportArgs a;
    if (int rc = parse_args(args, a)) return rc;
    std::vector<fs::path> files;
    for (const auto& s : a.sources) {
        std::error_code ec;
        if (fs::is_directory(s, ec)) {
            std::vector<fs::path> listed;
            for (fs::directory_iterator it(s, ec), end; !ec && it != end; it.increment(ec))
                if (it->is_regular_file(ec)) listed.push_back(it->path());
            if (ec) return fail("import", s.string() + ": cannot list the folder: " + ec.message());
            std::sort(listed.begin(), listed.end());  // the same roles and notes in the same order every run
            files.insert(files.end(), listed.begin(), listed.end());
        } else if (fs::is_regular_file(s, ec)) {
            files.push_back(s);
        } else {
            return fail("import", s.string() + ": no such file or folder");
        }
    }
    for (const auto& [role, f] : a.overrides)
        if (!fs::is_regular_file(f)) return fail("import", "--map " + role + "=" + f.string() + ": no such file");
    RoleAssignment roles;
    std::string error;
    if (!assign_roles(files, a.overrides, roles, error)) return fail("import", error, 2);
    if (roles.files.empty()) return fail("import", "no texture with a known role name (use --map ROLE=FILE)");

    nlohmann::json prov = {{"importer", "matgraph import"}, {"roles", nlohmann::json::object()}};
    std::vector<std::string> missing;
    for (const auto& role : texture_roles()) {
        auto it = roles.files.find(role);
        // Roughness and gloss are one map read two ways: either one found, the other is not missing.
        const char* twin = role == "gloss" ? "roughness" : role == "roughness" ? "gloss" : nullptr;
        if (it == roles.files.end() && twin && roles.files.count(twin)) continue;
        if (it == roles.files.end()) {
            missing.push_back(role);
            std::cout << "  " << role << ": not found\n";
            continue;
        }
        prov["roles"][role] = fs::absolute(it->second).lexically_normal().string();
        std::cout << "  " << role << ": " << it->second.string() << "\n";
    }
    prov["missing"] = missing;
    prov["unmatched"] = nlohmann::json::array();
    for (const auto& f : roles.unmatched) {
        prov["unmatched"].push_back(f.string());
        std::cout << "  (no role) " << f.string() << "\n";
    }
    for (const auto& note : roles.notes) std::cout << "  note: " << note << "\n";

    PbrMaps maps;
    auto has = [&](const char* r) { return roles.files.count(r) > 0; };
    if (has("albedo") && !load_image(roles.files["albedo"], maps.albedo, LoadOptions{}, error))
        return fail("import", error);
    if (maps.albedo.initialized() && maps.albedo.spec().nchannels < 3) {
        OIIO::ImageBuf rgb;
        if (!channel_pick(maps.albedo, "0,0,0", rgb, error)) return fail("import", error);
        maps.albedo = std::move(rgb);
    }
    for (const auto& [role, target] : std::vector<std::pair<const char*, OIIO::ImageBuf*>>{
             {"height", &maps.height}, {"metallic", &maps.metallic}, {"specular", &maps.specular}}) {
        if (has(role) && !load_data_channel(roles.files[role], *target, error)) return fail("import", error);
    }
    const bool gloss = !has("roughness") && has("gloss");
    if (has("roughness") || gloss) {
        if (!load_data_channel(roles.files[gloss ? "gloss" : "roughness"], maps.roughness, error))
            return fail("import", error);
        if (gloss) {
            auto px = read_pixels(maps.roughness);
            for (auto& v : px) v = 1.f - v;
            maps.roughness = image_from_pixels(maps.roughness.spec().width, maps.roughness.spec().height, 1, px);
        }
        prov["roughness_from"] = gloss ? "gloss (1 - gloss)" : "roughness";
    }
    if (has("ao")) prov["ao"] = "recorded, not applied (Eq. 3 has no occlusion term)";
    prov["normal_y"] = "unknown";
    prov["normal_y_confidence"] = 0.0;
    if (has("normal")) {
        LoadOptions lo;
        lo.kind = ImageKind::data;
        OIIO::ImageBuf file;
        if (!load_image(roles.files["normal"], file, lo, error)) return fail("import", error);
        NormalConventionReport rep;
        if (!detect_normal_convention(file, maps.height.initialized() ? &maps.height : nullptr, {}, rep, error))
            return fail("import", roles.files["normal"].string() + ": " + error);
        std::string chosen = rep.convention, why = "detected (" + rep.method + ")";
        if (a.normal_y != "auto") {
            chosen = a.normal_y;
            why = "--normal-y";
        } else if (chosen == "unknown" && roles.variants.count("normal")) {
            chosen = roles.variants["normal"];
            why = "file name";
        } else if (chosen == "unknown") {
            chosen = "opengl";
            why = "default (detection abstained: " + rep.note + ")";
        }
        maps.normal = std::move(rep.normal);
        const bool read_as_dx = rep.convention == "directx";
        if ((chosen == "directx") != read_as_dx) {
            auto px = read_pixels(maps.normal);
            for (size_t i = 1; i < px.size(); i += 3) px[i] = -px[i];
            maps.normal = image_from_pixels(maps.normal.spec().width, maps.normal.spec().height, 3, px);
        }
        prov["normal_y"] = chosen;
        prov["normal_y_confidence"] = chosen == rep.convention ? rep.confidence : 0.0;
        prov["normal_y_detected"] = rep.convention;
        prov["normal_y_source"] = why;
        prov["normal_y_curl_score"] = rep.curl.score;
        if (rep.has_height) prov["normal_y_height_correlation"] = rep.height.correlation_y;
        if (roles.variants.count("normal")) prov["normal_y_name"] = roles.variants["normal"];
        prov["normal_premultiplied"] = rep.undone;
        std::cout << "normal Y: " << chosen << " (" << why << ", detected " << rep.convention << ", confidence "
                  << rep.confidence << ")" << (rep.undone ? "; premultiplied alpha undone" : "") << "\n";
    }

    render::Material m;
    PbrImportReport rep;
    if (!pbr_to_material(maps, a.fit, m, rep, error)) return fail("import", error);
    nlohmann::json levels = nlohmann::json::array();
    std::cout << "specular fit (GGX -> Eq. 3, RMSE of the cosine-weighted specular over " << a.fit.error_grid
              << "^2 x " << a.fit.error_grid << "^2 directions, relative to the GGX RMS):\n";
    for (const auto& lv : rep.levels) {
        levels.push_back({{"roughness", lv.roughness},
                          {"color", lv.color},
                          {"share", lv.share},
                          {"rmse", lv.at_level.rmse},
                          {"relative_rmse", lv.at_level.relative()},
                          {"class_mean_roughness", lv.class_mean_roughness},
                          {"class_relative_rmse", lv.in_class.relative()}});
        std::printf("  level roughness %.3f  share %5.1f%%  at level %.3f  class mean %.3f: %.3f\n", lv.roughness,
                    100.0 * lv.share, lv.at_level.relative(), lv.class_mean_roughness, lv.in_class.relative());
    }
    prov["specular_fit"] = {{"model", "ggx"}, {"levels", levels}, {"index", "hat weights over roughness"}};
    prov["height_source"] = rep.height_source;
    prov["depth_source"] = rep.depth_source;
    m.provenance = prov;
    if (!render::save_material(m, a.out, error)) return fail("import", error);
    std::cout << "height: " << rep.height_source << ", depth " << rep.depth << " (" << rep.depth_source << ")\n"
              << "material written to " << a.out.string() << "\n";
    return 0;
}

const SubcommandRegistrar reg({"import", "turn a PBR texture set (albedo, normal, roughness, ...) into a material",
                               "usage: matgraph import SOURCE... -o OUT.material [--normal-y opengl|directx|auto]\n"
                               "                       [--map ROLE=FILE ...] [--levels K] [--depth D]\n\n"
                               "SOURCE: a folder or image files. Roles come from the file names (case-insensitive):\n"
                               "  albedo   albedo, basecolor, diffuse, diff, color, col\n"
                               "  normal   normal, nrm, nor, norm (gl/opengl or dx/directx variants)\n"
                               "  height   height, displacement, disp, bump\n"
                               "  roughness  roughness, rough;  gloss  gloss, glossiness, smoothness (inverted)\n"
                               "  metallic metallic, metalness, metal;  ao  ao, occlusion;  specular  specular, spec\n"
                               "--map ROLE=FILE sets a role by hand. --normal-y auto (default) detects the normal\n"
                               "map's Y convention (curl energy, and the height map when present) and undoes\n"
                               "premultiplied alpha. Roughness becomes K <= --levels (4) fitted GGX specular maps\n"
                               "with an index map; the fit error is printed and stored in material.json provenance.\n",
                               run_import});

}  // namespace
}  // namespace matgraph::cli
