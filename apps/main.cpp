// matgraph — the command line, in the spirit of oiiotool: one subcommand per step, exit code 0 only on
// success, errors naming the culprit.
#include <iostream>

#include "apps/cli.h"
#include "graph/memory.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "render/version.h"

using namespace matgraph;

static void print_help() {
    std::cout << "usage: matgraph COMMAND [ARGS...]\n\n"
              << "A material design system for technical artists (Huang et al., 'An Artist Friendly Material\n"
              << "Design System'). Commands:\n\n";
    for (const auto& c : cli::subcommands()) {
        std::string name = c.name;
        name.resize(std::max<size_t>(name.size(), 10), ' ');
        std::cout << "  " << name << "  " << c.summary << "\n";
    }
    std::cout << "\n'matgraph COMMAND --help' describes one command. Plug-in nodes load from the folders in\n"
              << "MATGRAPH_PLUGIN_PATH (':'-separated).\n";
}

int main(int argc, char** argv) {
    keep_freed_memory_for_reuse();
    nodes::ensure_registered();
    std::vector<std::string> plugin_errors;
    if (!Registry::global().load_plugins_from_env(plugin_errors))
        for (const auto& e : plugin_errors) std::cerr << "matgraph: warning: " << e << "\n";
    if (argc < 2) {
        print_help();
        return 2;
    }
    const std::string cmd = argv[1];
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
        print_help();
        return 0;
    }
    if (cmd == "--version") {
        std::cout << render::version_string() << "\n";
        return 0;
    }
    std::vector<std::string> args(argv + 2, argv + argc);
    for (const auto& c : cli::subcommands()) {
        if (c.name != cmd) continue;
        if (cli::wants_help(args)) {
            std::cout << c.usage;
            return 0;
        }
        return c.run(args);
    }
    std::cerr << "matgraph: unknown command '" << cmd << "' (see matgraph --help)\n";
    return 2;
}
