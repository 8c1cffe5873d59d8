// matgraph create PHOTO -o OUT.material [--set node.param=value ...] [--graph FLOW.json]
// The single-photo creation flow (SPEC section 7): samples/graphs/single_photo.json, built into the binary.
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>

#include <unistd.h>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "apps/graph_runner.h"

namespace matgraph::cli {

// Generated from samples/graphs/: (path relative to that folder, file text).
extern const std::vector<std::pair<const char*, const char*>> kDefaultFlowFiles;

namespace {

// The built-in flow uses sub-graph files; they are written to a private temporary folder for the run.
class BuiltinFlow {
public:
    bool materialise(std::string& error) {
        char pattern[] = "/tmp/matgraph-flow-XXXXXX";
        if (!::mkdtemp(pattern)) return error = std::string("cannot create a temporary folder: ") + std::strerror(errno), false;
        dir_ = pattern;
        for (const auto& [name, text] : kDefaultFlowFiles) {
            const auto file = dir_ / name;
            std::error_code ec;
            std::filesystem::create_directories(file.parent_path(), ec);
            if (ec) return error = file.parent_path().string() + ": " + ec.message(), false;
            std::ofstream out(file, std::ios::binary);
            out << text;
            out.close();  // a full disk may only report at the flush
            if (!out) return error = file.string() + ": cannot write the built-in flow", false;
        }
        return true;
    }
    std::filesystem::path main_file() const { return dir_ / "single_photo.json"; }
    ~BuiltinFlow() {
        std::error_code ec;
        if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
    }

private:
    std::filesystem::path dir_;
};

int run_create(const std::vector<std::string>& args) {
    std::string photo, out, graph_file, error;
    RunSettings settings;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        if (parse_common_option(args, i, settings, error)) {
        } else if (take_value(args, i, "-o", v, error)) {
            out = v;
        } else if (take_value(args, i, "--graph", v, error)) {
            graph_file = v;
        } else if (!args[i].empty() && args[i][0] == '-') {
            return fail("create", "unknown option '" + args[i] + "' (see matgraph create --help)", 2);
        } else if (photo.empty()) {
            photo = args[i];
        } else {
            return fail("create", "unexpected argument '" + args[i] + "'", 2);
        }
        if (!error.empty()) return fail("create", error, 2);
    }
    if (photo.empty()) return fail("create", "needs a photo (see matgraph create --help)", 2);
    if (out.empty()) return fail("create", "needs -o OUT.material", 2);
    if (!std::filesystem::exists(photo)) return fail("create", photo + ": no such file");
    if (!check_outputs({{"-o", out, PlannedOutput::Kind::folder}}, {photo, graph_file}, error))
        return fail("create", error, 2);
    GraphDocument doc;
    BuiltinFlow builtin;
    if (!graph_file.empty()) {
        if (!read_graph(graph_file, doc, error)) return fail("create", error);
    } else if (!builtin.materialise(error) || !read_graph(builtin.main_file(), doc, error)) {
        return fail("create", error);
    }
    if (!doc.nodes.count("photo") || !doc.nodes.count("save"))
        return fail("create", "the flow graph needs a 'photo' (load_image) and a 'save' (save_material) node");
    const auto abs = [](const std::string& p) { return std::filesystem::absolute(p).lexically_normal().string(); };
    doc.nodes["photo"].params["file"] = abs(photo);
    doc.nodes["save"].params["dir"] = abs(out);
    EvalResults results;
    if (int rc = run_graph("create", doc, {"save.dir"}, settings, results)) return rc;
    std::cout << "material written to " << out << "\n";
    return 0;
}

const SubcommandRegistrar reg({"create", "make an editable material from one photo",
                               "usage: matgraph create PHOTO -o OUT.material [--set node.param=value ...]\n"
                               "                       [--graph FLOW.json] [--threads N] [--quiet] [--report]\n\n"
                               "Runs the single-photo flow (samples/graphs/single_photo.json): photo -> diffuse,\n"
                               "height, index, mask, Fresnel, rotation, specular lobe, tilt -> material folder.\n"
                               "Node ids of the default flow for --set: see that file (e.g. --set height.blur=2).\n",
                               run_create});

}  // namespace
}  // namespace matgraph::cli
