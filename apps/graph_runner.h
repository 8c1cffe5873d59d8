// matgraph — apps/graph_runner.h: what `run`, `create` and `node` share: evaluate with a progress line,
// then write each requested output (images to files, materials to folders, scalars to stdout).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "graph/evaluator.h"

namespace matgraph::cli {

struct RunSettings {
    std::vector<std::string> sets;  ///< node.param=value
    int threads = 0;
    bool progress = true;
    bool report = false;  ///< print the per-node table
};

/// Applies the settings, evaluates `wanted` (empty = the graph's outputs) and returns the exit code. Prints
/// errors naming node/port/param to stderr. Results land in `results`.
int run_graph(const std::string& cmd, GraphDocument& doc, const std::vector<std::string>& wanted,
              const RunSettings& settings, EvalResults& results);

/// Writes a value to `file`: images by extension (.png/.tif 16-bit data, .exr float), materials as folders,
/// other types as text. False with a message naming the file.
bool write_value(const Value& v, const std::filesystem::path& file, std::string& error);

/// Parses the options shared by graph commands (--set, --threads, --quiet, --report). Returns true if
/// args[i] was one of them (advancing i); sets error on a malformed one.
bool parse_common_option(const std::vector<std::string>& args, size_t& i, RunSettings& s, std::string& error);

}  // namespace matgraph::cli
