// matgraph — apps/cli.h
// Subcommands register themselves (one file each); main() dispatches on the first argument.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace matgraph::cli {

/// One subcommand: `matgraph NAME ARGS...`. `run` gets the arguments after NAME and returns the exit code
/// (0 only on success). It prints errors to stderr naming the culprit (file, node, port or parameter).
struct Subcommand {
    std::string name;
    std::string summary;  ///< one line for `matgraph --help`
    std::string usage;    ///< full text for `matgraph NAME --help`
    std::function<int(const std::vector<std::string>& args)> run;
};

/// Registers a subcommand from a static object in its own file:
///   static const matgraph::cli::SubcommandRegistrar reg({"ps", "...", "usage...", run_ps});
struct SubcommandRegistrar {
    explicit SubcommandRegistrar(Subcommand cmd);
};

const std::vector<Subcommand>& subcommands();

/// Small argument helpers shared by subcommands.
/// True if args[i] is `flag`; then `value` = args[i+1] (and i advances). False with error if it is missing.
bool take_value(const std::vector<std::string>& args, size_t& i, const std::string& flag, std::string& value,
                std::string& error);
/// Prints "matgraph NAME: message" to stderr and returns exit code 1 (2 for usage errors).
int fail(const std::string& cmd, const std::string& message, int code = 1);
/// True when args contains -h or --help.
bool wants_help(const std::vector<std::string>& args);

}  // namespace matgraph::cli
