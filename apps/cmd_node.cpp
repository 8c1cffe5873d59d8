// matgraph node TYPE --input PORT=FILE ... --set PARAM=VALUE ... --output PORT=FILE ...
// Runs one node on files, so a single step can be scripted. Uses the one "run one node" path of graph/.
#include <iostream>

#include "apps/cli.h"
#include "apps/graph_runner.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/image/image_io.h"
#include "render/material.h"

namespace matgraph::cli {
namespace {

bool split_assignment(const std::string& text, std::string& lhs, std::string& rhs) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0) return false;
    lhs = text.substr(0, eq);
    rhs = text.substr(eq + 1);
    return true;
}

// Reads the file given for input `port` as the port's type.
bool read_input(const PortDecl& in, const std::string& file, bool color, Value& out, std::string& error) {
    if (in.type == types::image) {
        OIIO::ImageBuf img;
        nodes::LoadOptions opt;
        opt.kind = color ? nodes::ImageKind::color : nodes::ImageKind::data;
        if (!nodes::load_image(file, img, opt, error)) return false;
        out = make_image(std::move(img));
        return true;
    }
    if (in.type == nodes::kMaterialType) {
        render::Material m;
        if (!render::load_material(file, m, error)) return false;
        out = nodes::make_material(std::move(m));
        return true;
    }
    error = "input '" + in.name + "' is a " + in.type + "; only image and material inputs can be read from files";
    return false;
}

int run_node_cmd(const std::vector<std::string>& args) {
    if (args.empty()) return fail("node", "needs a node type (see matgraph nodes)", 2);
    const std::string type = args[0];
    const NodeDecl* decl = Registry::global().find(type);
    if (!decl) return fail("node", "unknown node type '" + type + "' (see matgraph nodes)", 2);
    std::map<std::string, std::vector<Value>> inputs;
    nlohmann::json params = nlohmann::json::object();
    std::vector<std::pair<std::string, std::string>> outputs;
    RunSettings settings;
    std::string error;
    for (size_t i = 1; i < args.size(); ++i) {
        std::string v, port, file;
        const bool color = args[i] == "--input-color";
        if (take_value(args, i, "--input", v, error) || (color && take_value(args, i, "--input-color", v, error))) {
            if (!error.empty()) break;
            if (!split_assignment(v, port, file)) return fail("node", "--input expects PORT=FILE, got '" + v + "'", 2);
            const PortDecl* in = decl->find_input(port);
            if (!in) return fail("node", "node type '" + type + "' has no input '" + port + "'", 2);
            Value value;
            if (!read_input(*in, file, color, value, error)) return fail("node", "input '" + port + "': " + error);
            inputs[port].push_back(std::move(value));
        } else if (take_value(args, i, "--output", v, error)) {
            if (!error.empty()) break;
            if (!split_assignment(v, port, file)) return fail("node", "--output expects PORT=FILE, got '" + v + "'", 2);
            if (!decl->find_output(port)) return fail("node", "node type '" + type + "' has no output '" + port + "'", 2);
            outputs.emplace_back(port, file);
        } else if (take_value(args, i, "--set", v, error)) {
            if (!error.empty()) break;
            std::string name, text;
            if (!split_assignment(v, name, text)) return fail("node", "--set expects PARAM=VALUE, got '" + v + "'", 2);
            const ParamDecl* pd = decl->find_param(name);
            if (!pd) return fail("node", "node type '" + type + "' has no parameter '" + name + "'", 2);
            nlohmann::json j;
            if (!parse_param_string(*pd, text, j, error)) return fail("node", error, 2);
            params[name] = j;
        } else if (parse_common_option(args, i, settings, error)) {
        } else {
            return fail("node", "unexpected argument '" + args[i] + "' (see matgraph node --help)", 2);
        }
        if (!error.empty()) break;
    }
    if (!error.empty()) return fail("node", error, 2);
    if (outputs.empty()) return fail("node", "nothing to do: give at least one --output PORT=FILE", 2);
    EvalOptions opt;
    opt.threads = settings.threads;
    EvalResults results;
    const EvalReport report = run_node(type, inputs, params, results, opt, Registry::global(),
                                       std::filesystem::current_path());
    if (!report.ok) {
        for (const auto& e : report.errors) std::cerr << "matgraph node: " << e << "\n";
        return 1;
    }
    for (const auto& [port, file] : outputs)
        if (!write_value(results.at(port), file, error)) return fail("node", "output '" + port + "': " + error);
    return 0;
}

const SubcommandRegistrar reg({"node", "run one node on files",
                               "usage: matgraph node TYPE [--input PORT=FILE ...] [--input-color PORT=FILE ...]\n"
                               "                     [--set PARAM=VALUE ...] --output PORT=FILE ...\n\n"
                               "Runs a single node. --input reads an image as data (no colour conversion) or a\n"
                               "material folder; --input-color converts a colour image to linear with OCIO. A\n"
                               "list input (e.g. material_assemble's specular) takes --input once per element.\n"
                               "Outputs: images by extension (.exr float, .png/.tif 16-bit), materials as folders.\n"
                               "e.g. matgraph node sobel_normal --input height=h.png --set depth=0.02 --output normal=n.exr\n",
                               run_node_cmd});

}  // namespace
}  // namespace matgraph::cli
