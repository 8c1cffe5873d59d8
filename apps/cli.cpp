#include "apps/cli.h"

#include <algorithm>
#include <iostream>

namespace matgraph::cli {

namespace {
std::vector<Subcommand>& table() {
    static std::vector<Subcommand> t;
    return t;
}
}  // namespace

SubcommandRegistrar::SubcommandRegistrar(Subcommand cmd) {
    auto& t = table();
    t.push_back(std::move(cmd));
    std::sort(t.begin(), t.end(), [](const Subcommand& a, const Subcommand& b) { return a.name < b.name; });
}

const std::vector<Subcommand>& subcommands() { return table(); }

bool take_value(const std::vector<std::string>& args, size_t& i, const std::string& flag, std::string& value,
                std::string& error) {
    if (args[i] != flag) return false;
    if (i + 1 >= args.size()) {
        error = flag + " needs a value";
        value.clear();
        return true;
    }
    value = args[++i];
    return true;
}

int fail(const std::string& cmd, const std::string& message, int code) {
    std::cerr << "matgraph " << cmd << ": " << message << "\n";
    return code;
}

bool wants_help(const std::vector<std::string>& args) {
    return std::any_of(args.begin(), args.end(), [](const std::string& a) { return a == "-h" || a == "--help"; });
}

}  // namespace matgraph::cli
