// matgraph — graph/document.h
// The JSON graph file: read, validate (collecting every problem), write, and set parameters by
// "node.param=value" strings. The file format is described in docs/graphs.md; in short:
//   { "matgraph_graph": 1,
//     "nodes": { "photo":  { "type": "load_image", "params": { "file": "photo.png" } },
//                "height": { "type": "grayscale_to_height", "inputs": { "image": "photo.image" } },
//                "normal": { "type": "sobel_normal",
//                            "inputs": { "height": "height.height", "depth": "d.value" } } },
//     "outputs": { "height": "height.height" } }
// `inputs` connects ports and parameters alike ("depth" above is a parameter driven by another node); a
// list input takes an array of "node.port"; a graph with an "interface" block is itself a node type.
// Paths in parameters are relative to the file's folder. Unknown keys (at the top and in each node, such as
// "description" or "ui") are kept and written back.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/registry.h"

namespace matgraph {

inline constexpr int kGraphFormatVersion = 1;

/// "node.port" reference to an output, or "@name" to an input or parameter of the enclosing graph's
/// interface (node "@", port "name").
struct PortRef {
    std::string node;
    std::string port;
    bool is_interface() const { return node == "@"; }
    std::string str() const { return is_interface() ? "@" + port : node + "." + port; }
    bool operator<(const PortRef& o) const { return str() < o.str(); }
    bool operator==(const PortRef&) const = default;
};
/// Parses "node.port" (the port is what follows the last '.') or "@name"; false when malformed.
bool parse_port_ref(const std::string& text, PortRef& out);

/// What feeds one input port or parameter of a node: one source, or several for a list input.
struct InputBinding {
    std::vector<PortRef> sources;
    bool list = false;  ///< written as a JSON array (list inputs)
    bool operator==(const InputBinding&) const = default;
};

/// One node of a graph: its id, type, explicit parameters, connected inputs (ports and parameters) and the
/// keys of its JSON object that matgraph does not interpret (kept for writing back).
struct NodeInstance {
    std::string id;
    std::string type;
    nlohmann::json params = nlohmann::json::object();
    std::map<std::string, InputBinding> inputs;
    nlohmann::ordered_json extra = nlohmann::ordered_json::object();
    /// A node of type "held_image" (output "image") or "held" (output "value") outputs this in-memory
    /// value; it is not saved to files. `held_serial` identifies the value in cache keys.
    Value held;
    uint64_t held_serial = 0;
    /// Where this node's relative paths resolve when not the document's folder (nodes inlined from a
    /// sub-graph file resolve against that file's folder).
    std::filesystem::path base_dir;

    /// The single source of a non-list input, or nullptr when the input is not connected.
    const PortRef* source(const std::string& input) const;
};

/// The "interface" block that makes a graph file a node type.
struct GraphInterface {
    std::string doc;
    std::vector<PortDecl> inputs;
    std::vector<ParamDecl> params;
    std::vector<std::pair<std::string, PortRef>> outputs;  ///< name -> inner "node.port", in file order
};

/// A graph: nodes by id (and in file order), named outputs, and the folder relative paths resolve against.
struct GraphDocument {
    int version = kGraphFormatVersion;
    std::map<std::string, NodeInstance> nodes;
    std::vector<std::string> order;  ///< node ids in file order (new nodes appended), for stable writing
    std::map<std::string, PortRef> outputs;
    std::filesystem::path base_dir;
    std::string source_name;  ///< the file it was read from ("" when built in memory), for messages
    std::shared_ptr<const GraphInterface> interface;  ///< set for a graph file usable as a node type
    nlohmann::ordered_json extra = nlohmann::ordered_json::object();  ///< uninterpreted top-level keys
    /// Declarations of the "graph:FILE" types this document uses, loaded with it (FILE relative to base_dir).
    std::map<std::string, std::shared_ptr<const NodeDecl>> local_types;
    std::vector<std::string> warnings;  ///< deprecations met while reading (naming the file and node)

    /// Adds (or replaces) a node; returns it for further setup.
    NodeInstance& add_node(std::string id, std::string type);
    /// Adds a node of type "held_image" whose output "image" is `img` (shared, not copied).
    NodeInstance& add_held_image(std::string id, ImagePtr img);
    /// Adds a node of type "held" whose output "value" is `v` (any port type).
    NodeInstance& add_held_value(std::string id, Value v);
    /// Removes a node and every connection from it; false if there is none.
    bool remove_node(const std::string& id);
    /// Connects `to_node.to_input` (a port or a parameter) to the output "from" ("node.port"). For a list
    /// input the source is appended. Programmer misuse (a malformed ref, a missing node) throws.
    void connect(const std::string& from, const std::string& to_node, const std::string& to_input,
                 bool list = false);
    /// The declaration of `type`: a "graph:" type this document loaded, else the registry's; nullptr if none.
    const NodeDecl* find_decl(const std::string& type, const Registry& reg = Registry::global()) const;
};

/// Reads a graph file, loading the sub-graph files it uses ("graph:..." types). On failure returns false
/// and sets `error` naming the file (and the JSON position, or the chain of sub-graph files).
bool read_graph(const std::filesystem::path& file, GraphDocument& out, std::string& error,
                const Registry& reg = Registry::global());
/// Parses graph JSON text; `base_dir` resolves relative paths and sub-graph files.
bool parse_graph(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                 std::string& error, const std::string& source_name = "<graph>",
                 const Registry& reg = Registry::global());
/// The document as JSON, keys in a stable order (nodes in `order`; within a node type, inputs, params,
/// then its other keys as read).
nlohmann::ordered_json graph_to_json(const GraphDocument& doc);
/// Writes atomically (temporary file, then rename). Fails, naming the node, when a node holds an
/// in-memory image.
bool write_graph(const GraphDocument& doc, const std::filesystem::path& file, std::string& error);

/// Loads a graph file with an "interface" block as a node declaration (type name `type_name`). `chain` is
/// the stack of files being loaded, to report cycles. False with a message naming the file on failure.
bool load_subgraph_decl(const std::filesystem::path& file, const std::string& type_name,
                        std::shared_ptr<const NodeDecl>& out, std::string& error,
                        const Registry& reg = Registry::global(), std::vector<std::string> chain = {});

/// Every problem in the graph, each a sentence naming the node, port or parameter: unknown node types,
/// unknown or missing inputs, dangling or mistyped connections (ports, parameters and list elements),
/// parameters given both a value and a connection, unknown parameters, parameters of the wrong kind or out
/// of range, unknown graph outputs, interface references, and cycles (naming the nodes on the cycle).
/// Empty = valid.
std::vector<std::string> validate_graph(const GraphDocument& doc, const Registry& reg = Registry::global());

/// Applies "node.param=value" (value parsed per the declared kind). False with a message on an unknown
/// node or parameter, a parameter that is connected, or a value that does not parse.
bool set_param_from_string(GraphDocument& doc, const std::string& assignment, std::string& error,
                           const Registry& reg = Registry::global());

/// The port type of output `port` of node `n` ("" when it has none): the declaration's, or a held value's.
std::string output_type(const GraphDocument& doc, const NodeInstance& n, const std::string& port,
                        const Registry& reg = Registry::global());

/// Node ids that (transitively) consume an output of `id`, in a stable order; `id` itself not included.
std::vector<std::string> downstream_of(const GraphDocument& doc, const std::string& id);

}  // namespace matgraph
