// matgraph node TYPE --input PORT=FILE ... --set PARAM=VALUE ... --output PORT=FILE ...
// Runs one node on files, so a single step can be scripted.
#include <iostream>

#include "apps/cli.h"
#include "apps/graph_runner.h"
#include "graph/registry.h"

namespace matgraph::cli {
namespace {

bool split_assignment(const std::string& text, std::string& lhs, std::string& rhs) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0) return false;
    lhs = text.substr(0, eq);
    rhs = text.substr(eq + 1);
    return true;
}

int run_node_cmd(const std::vector<std::string>& args) {
    if (args.empty()) return fail("node", "needs a node type (see matgraph nodes)", 2);
    const std::string type = args[0];
    const NodeDecl* decl = Registry::global().find(type);
    if (!decl) return fail("node", "unknown node type '" + type + "' (see matgraph nodes)", 2);
    GraphDocument doc;
    doc.base_dir = std::filesystem::current_path();
    NodeInstance& node = doc.add_node("node", type);
    std::vector<std::pair<std::string, std::string>> outputs;
    RunSettings settings;
    std::string error;
    int loaders = 0;
    for (size_t i = 1; i < args.size(); ++i) {
        std::string v, port, file;
        const bool color = args[i] == "--input-color";
        if (take_value(args, i, "--input", v, error) || (color && take_value(args, i, "--input-color", v, error))) {
            if (!error.empty()) break;
            if (!split_assignment(v, port, file)) return fail("node", "--input expects PORT=FILE, got '" + v + "'", 2);
            const PortDecl* in = decl->find_input(port);
            if (!in) return fail("node", "node type '" + type + "' has no input '" + port + "'", 2);
            const std::string loader_id = "input_" + std::to_string(loaders++);
            if (in->type == types::image) {
                auto& l = doc.add_node(loader_id, "load_image");
                l.params["file"] = file;
                l.params["kind"] = color ? "color" : "data";
                doc.nodes.at("node").inputs[port] = {loader_id, "image"};
            } else if (in->type == "material") {
                auto& l = doc.add_node(loader_id, "load_material");
                l.params["dir"] = file;
                doc.nodes.at("node").inputs[port] = {loader_id, "material"};
            } else {
                return fail("node", "input '" + port + "' is a " + in->type + "; only image and material inputs can be read from files", 2);
            }
        } else if (take_value(args, i, "--output", v, error)) {
            if (!error.empty()) break;
            if (!split_assignment(v, port, file)) return fail("node", "--output expects PORT=FILE, got '" + v + "'", 2);
            if (!decl->find_output(port)) return fail("node", "node type '" + type + "' has no output '" + port + "'", 2);
            outputs.emplace_back(port, file);
        } else if (args[i] == "--set" && i + 1 < args.size()) {
            settings.sets.push_back("node." + args[++i]);
        } else if (parse_common_option(args, i, settings, error)) {
        } else {
            return fail("node", "unexpected argument '" + args[i] + "' (see matgraph node --help)", 2);
        }
        if (!error.empty()) break;
    }
    if (!error.empty()) return fail("node", error, 2);
    (void)node;
    if (outputs.empty()) return fail("node", "nothing to do: give at least one --output PORT=FILE", 2);
    std::vector<std::string> wanted;
    for (const auto& [port, file] : outputs) wanted.push_back("node." + port);
    settings.progress = false;
    EvalResults results;
    if (int rc = run_graph("node", doc, wanted, settings, results)) return rc;
    for (const auto& [port, file] : outputs) {
        if (!write_value(results.at("node." + port), file, error))
            return fail("node", "output '" + port + "': " + error);
    }
    return 0;
}

const SubcommandRegistrar reg({"node", "run one node on files",
                               "usage: matgraph node TYPE [--input PORT=FILE ...] [--input-color PORT=FILE ...]\n"
                               "                     [--set PARAM=VALUE ...] --output PORT=FILE ...\n\n"
                               "Runs a single node. --input reads an image as data (no colour conversion) or a\n"
                               "material folder; --input-color converts a colour image to linear with OCIO.\n"
                               "Outputs: images by extension (.exr float, .png/.tif 16-bit), materials as folders.\n"
                               "e.g. matgraph node sobel_normal --input height=h.png --set depth=0.02 --output normal=n.exr\n",
                               run_node_cmd});

}  // namespace
}  // namespace matgraph::cli
