#include "apps/graph_runner.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>

#include <OpenImageIO/imagebufalgo.h>

#include "apps/cli.h"
#include "nodes/common.h"
#include "render/material.h"

namespace matgraph::cli {

bool parse_common_option(const std::vector<std::string>& args, size_t& i, RunSettings& s, std::string& error) {
    std::string v;
    if (take_value(args, i, "--set", v, error)) {
        if (error.empty()) s.sets.push_back(v);
        return true;
    }
    if (take_value(args, i, "--threads", v, error)) {
        if (error.empty()) {
            try {
                s.threads = std::stoi(v);
            } catch (...) {
                error = "--threads expects a number, got '" + v + "'";
            }
        }
        return true;
    }
    if (args[i] == "--quiet" || args[i] == "-q") {
        s.progress = false;
        return true;
    }
    if (args[i] == "--report") {
        s.report = true;
        return true;
    }
    return false;
}

int run_graph(const std::string& cmd, GraphDocument& doc, const std::vector<std::string>& wanted,
              const RunSettings& settings, EvalResults& results) {
    std::string error;
    for (const auto& w : doc.warnings) std::cerr << "matgraph " << cmd << ": warning: " << w << "\n";
    for (const auto& s : settings.sets)
        if (!set_param_from_string(doc, s, error)) return fail(cmd, error, 2);
    EvalOptions opt;
    opt.threads = settings.threads;
    std::mutex print;
    if (settings.progress) {
        opt.progress = [&](const ProgressEvent& ev) {
            std::lock_guard lock(print);
            std::fprintf(stderr, "\r[%d/%d] %-40s", ev.done, ev.total,
                         (ev.node->id + " (" + ev.node->type + ")").c_str());
            if (ev.done == ev.total) std::fprintf(stderr, "\n");
            std::fflush(stderr);
        };
    }
    Evaluator evaluator;
    EvalReport report = evaluator.evaluate(doc, wanted, results, opt);
    if (settings.progress && report.kernel_calls + report.cache_hits == 0) std::fprintf(stderr, "\n");
    if (settings.report || !report.ok) std::cerr << report.summary();
    if (!report.ok) {
        for (const auto& e : report.errors) std::cerr << "matgraph " << cmd << ": " << e << "\n";
        return 1;
    }
    return 0;
}

bool write_value(const Value& v, const std::filesystem::path& file, std::string& error) {
    if (const auto img = v.shared<OIIO::ImageBuf>()) {
        const std::string ext = file.extension().string();
        OIIO::TypeDesc type = OIIO::TypeDesc::FLOAT;
        if (ext == ".png" || ext == ".tif" || ext == ".tiff") type = OIIO::TypeDesc::UINT16;
        else if (ext == ".jpg" || ext == ".jpeg") type = OIIO::TypeDesc::UINT8;
        else if (ext != ".exr") {
            error = file.string() + ": unknown image extension (use .exr, .png, .tif)";
            return false;
        }
        const auto tmp = file.parent_path() / ("." + file.filename().string() + ".tmp" + ext);
        if (!img->write(tmp.string(), type)) {
            error = file.string() + ": " + img->geterror();
            return false;
        }
        std::error_code ec;
        std::filesystem::rename(tmp, file, ec);
        if (ec) {
            error = file.string() + ": " + ec.message();
            return false;
        }
        return true;
    }
    if (const auto* m = v.get<render::Material>()) return render::save_material(*m, file, error);
    std::ofstream out(file);
    if (const auto* s = v.get<std::string>()) out << *s << "\n";
    else if (const auto* f = v.get<float>()) out << *f << "\n";
    else if (const auto* i = v.get<int64_t>()) out << *i << "\n";
    else if (const auto* b = v.get<bool>()) out << (*b ? "true" : "false") << "\n";
    else {
        error = file.string() + ": cannot write a value of type '" + v.type() + "'";
        return false;
    }
    if (!out.good()) {
        error = file.string() + ": cannot write";
        return false;
    }
    return true;
}

}  // namespace matgraph::cli
