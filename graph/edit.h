// matgraph — graph/edit.h
// The one editing API for graph documents, used by the CLI, Python and the studio alike: add, remove and
// rename nodes, connect and disconnect ports and parameters, set and reset parameters, name graph outputs,
// with undo/redo. Every edit is checked against the declarations before it is applied (a refused edit
// changes nothing) and reports which nodes' results it invalidates.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/document.h"

namespace matgraph {

/// The outcome of one edit.
struct EditResult {
    bool ok = false;
    std::string error;                     ///< why the edit was refused (naming node, port or parameter)
    std::vector<std::string> invalidated;  ///< nodes whose results may change: the edited node and downstream
};

/// A graph document under edit, with its undo/redo history.
class GraphEditor {
public:
    explicit GraphEditor(GraphDocument doc = {}, const Registry& reg = Registry::global());
    /// Reads `file` (see read_graph). False with a message naming the file on failure.
    static bool load(const std::filesystem::path& file, GraphEditor& out, std::string& error,
                     const Registry& reg = Registry::global());

    const GraphDocument& document() const { return doc_; }
    /// Edits that cannot be expressed below (held images, bulk changes) go through here; they join the
    /// undo history as one step.
    EditResult modify(const std::function<bool(GraphDocument&, std::string&)>& change);

    /// Adds a node of `type` (a registered type or "graph:FILE") with explicit parameters and, in `extra`,
    /// uninterpreted keys kept with it (an editor's "ui" position): one step of the history.
    EditResult add_node(const std::string& type, const std::string& id,
                        const nlohmann::json& params = nlohmann::json::object(),
                        const nlohmann::json& extra = nlohmann::json::object());
    /// Removes a node, its connections and the graph outputs naming it.
    EditResult remove_node(const std::string& id);
    /// Renames a node; connections and graph outputs follow.
    EditResult rename_node(const std::string& id, const std::string& new_id);
    /// Connects "node.port" to `to_node`'s input port or parameter `to_input`. A list input appends the
    /// source (or inserts it at `list_index`); a single input or a parameter is replaced. A parameter
    /// loses its value when connected. The connection's type must match, and no cycle may result.
    EditResult connect(const std::string& from, const std::string& to_node, const std::string& to_input,
                       int list_index = -1);
    /// Removes the connection of `to_input` (for a list: element `list_index`, or all when -1).
    EditResult disconnect(const std::string& to_node, const std::string& to_input, int list_index = -1);
    /// Sets a parameter's value (checked against its declaration); a connected parameter is refused.
    EditResult set_param(const std::string& node, const std::string& param, const nlohmann::json& value);
    /// Sets a parameter from text as `--set` takes it ("0.5", "1,0,0", "[1,0.5,0.2]").
    EditResult set_param_text(const std::string& node, const std::string& param, const std::string& text);
    /// Returns a parameter to its declared default.
    EditResult reset_param(const std::string& node, const std::string& param);
    /// Names a graph output ("" `from` removes it).
    EditResult set_output(const std::string& name, const std::string& from);
    /// Stores uninterpreted data on a node (e.g. "ui": {"x": 10, "y": 20} for an editor), kept in the file.
    EditResult set_node_extra(const std::string& id, const std::string& key, const nlohmann::json& value);

    bool can_undo() const { return !undo_.empty(); }
    bool can_redo() const { return !redo_.empty(); }
    EditResult undo();
    EditResult redo();
    /// Drops the history (e.g. after loading another file).
    void clear_history();

    /// Nodes that consume `id`'s outputs, transitively.
    std::vector<std::string> downstream(const std::string& id) const { return downstream_of(doc_, id); }
    std::vector<std::string> validate() const { return validate_graph(doc_, reg_); }
    /// Writes the document (stable key order; uninterpreted keys kept). See write_graph.
    bool save(const std::filesystem::path& file, std::string& error) const { return write_graph(doc_, file, error); }

private:
    EditResult commit(GraphDocument next, std::vector<std::string> touched);
    EditResult step(std::vector<GraphDocument>& from, std::vector<GraphDocument>& to, const char* what);
    const NodeDecl* decl_of(const std::string& id) const;
    const Registry& reg_;
    GraphDocument doc_;
    std::vector<GraphDocument> undo_, redo_;
};

}  // namespace matgraph
