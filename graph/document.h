// matgraph — graph/document.h
// The JSON graph file: read, validate (collecting every problem), write, and set parameters by
// "node.param=value" strings.
//
// Format (version 1):
//   { "matgraph_graph": 1,
//     "nodes": { "photo":  { "type": "load_image", "params": { "file": "photo.png" } },
//                "height": { "type": "grayscale_to_height", "inputs": { "image": "photo.image" } } },
//     "outputs": { "height": "height.height" } }
// Paths in parameters are relative to the file's folder. Unknown top-level keys are kept but ignored.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/registry.h"

namespace matgraph {

inline constexpr int kGraphFormatVersion = 1;

/// "node.port" reference to an output.
struct PortRef {
    std::string node;
    std::string port;
    std::string str() const { return node + "." + port; }
    bool operator<(const PortRef& o) const { return str() < o.str(); }
    bool operator==(const PortRef&) const = default;
};
/// Parses "node.port" (the port is what follows the last '.'); false when malformed.
bool parse_port_ref(const std::string& text, PortRef& out);

/// One node of a graph: its id, type, explicit parameters and connected inputs.
struct NodeInstance {
    std::string id;
    std::string type;
    nlohmann::json params = nlohmann::json::object();
    std::map<std::string, PortRef> inputs;
};

/// A graph: nodes by id, named outputs, and the folder relative paths resolve against.
struct GraphDocument {
    int version = kGraphFormatVersion;
    std::map<std::string, NodeInstance> nodes;
    std::map<std::string, PortRef> outputs;
    std::filesystem::path base_dir;

    /// Adds (or replaces) a node; returns it for further setup.
    NodeInstance& add_node(std::string id, std::string type);
    /// Connects `to_node.to_port` to the output "from" ("node.port"). Programmer misuse throws.
    void connect(const std::string& from, const std::string& to_node, const std::string& to_port);
};

/// Reads a graph file. On failure returns false and sets `error` naming the file (and the JSON position).
bool read_graph(const std::filesystem::path& file, GraphDocument& out, std::string& error);
/// Parses graph JSON text; `base_dir` resolves relative paths.
bool parse_graph(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                 std::string& error, const std::string& source_name = "<graph>");
nlohmann::json graph_to_json(const GraphDocument& doc);
/// Writes atomically (temporary file, then rename).
bool write_graph(const GraphDocument& doc, const std::filesystem::path& file, std::string& error);

/// Every problem in the graph, each a sentence naming the node, port or parameter: unknown node types,
/// unknown or missing inputs, dangling or mistyped connections, unknown parameters, parameters of the wrong
/// kind or out of range, unknown graph outputs, and cycles (naming the nodes on the cycle). Empty = valid.
std::vector<std::string> validate_graph(const GraphDocument& doc, const Registry& reg = Registry::global());

/// Applies "node.param=value" (value parsed per the declared kind). False with a message on an unknown
/// node or parameter, or a value that does not parse.
bool set_param_from_string(GraphDocument& doc, const std::string& assignment, std::string& error,
                           const Registry& reg = Registry::global());

}  // namespace matgraph
