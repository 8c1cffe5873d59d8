// matgraph run GRAPH.json [--set node.param=value ...] [-o DIR] [--output NAME ...]
#include <iostream>

#include "apps/cli.h"
#include "apps/graph_runner.h"

namespace matgraph::cli {
namespace {

int run_cmd(const std::vector<std::string>& args) {
    std::string graph_file, out_dir, error;
    std::vector<std::string> wanted;
    RunSettings settings;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        if (parse_common_option(args, i, settings, error)) {
        } else if (take_value(args, i, "-o", v, error)) {
            out_dir = v;
        } else if (take_value(args, i, "--output", v, error)) {
            wanted.push_back(v);
        } else if (!args[i].empty() && args[i][0] == '-') {
            return fail("run", "unknown option '" + args[i] + "' (see matgraph run --help)", 2);
        } else if (graph_file.empty()) {
            graph_file = args[i];
        } else {
            return fail("run", "unexpected argument '" + args[i] + "'", 2);
        }
        if (!error.empty()) return fail("run", error, 2);
    }
    if (graph_file.empty()) return fail("run", "needs a graph file (see matgraph run --help)", 2);
    GraphDocument doc;
    if (!read_graph(graph_file, doc, error)) return fail("run", error);
    EvalResults results;
    if (int rc = run_graph("run", doc, wanted, settings, results)) return rc;
    if (!out_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(out_dir, ec);
        if (ec) return fail("run", out_dir + ": cannot create folder: " + ec.message());
        for (const auto& [name, ref] : doc.outputs) {
            auto it = results.find(name);
            if (it == results.end()) continue;
            std::string ext = ".txt";
            if (it->second.type() == types::image) ext = ".exr";
            else if (it->second.type() == "material") ext = ".material";
            const auto file = std::filesystem::path(out_dir) / (name + ext);
            if (!write_value(it->second, file, error)) return fail("run", "output '" + name + "': " + error);
            std::cout << name << " -> " << file.string() << "\n";
        }
    }
    return 0;
}

const SubcommandRegistrar reg({"run", "evaluate a graph file",
                               "usage: matgraph run GRAPH.json [--set node.param=value ...] [-o DIR]\n"
                               "                    [--output NAME ...] [--threads N] [--quiet] [--report]\n\n"
                               "Evaluates the graph's named outputs (or those given with --output) and, with -o,\n"
                               "writes each to DIR (images as EXR, materials as folders). Exit code 0 only on\n"
                               "success; every error names its node, port or parameter.\n",
                               run_cmd});

}  // namespace
}  // namespace matgraph::cli
