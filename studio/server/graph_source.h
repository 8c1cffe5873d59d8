// matgraph — studio/server/graph_source.h
// The graph a studio serves (`matgraph serve GRAPH.json`): the document under edit (one GraphEditor, so the
// page edits it exactly as the CLI and Python do), the evaluator whose cache makes an edit re-run only the
// nodes downstream of it, and the material output the previews show.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/edit.h"
#include "graph/evaluator.h"
#include "render/material.h"

namespace matgraph::studio {

/// The output whose material the previews show: the graph output named "material" when it is one, else the
/// first named output of type material, else the last node (in file order) with a material output. "" when
/// the graph makes no material.
std::string find_material_output(const GraphDocument& doc, const Registry& reg = Registry::global());

class GraphSource {
public:
    /// Reads the graph file. False with the message naming the file (or the node) when it cannot be read or
    /// makes no material.
    bool load(const std::filesystem::path& file, std::string& error);
    const std::filesystem::path& file() const { return file_; }

    /// One edit from the page, as JSON: {"op": "add_node", "type", "id", "params"?} · {"op": "remove_node",
    /// "id"} · {"op": "rename_node", "id", "new_id"} · {"op": "connect", "from": "node.port", "node", "input",
    /// "index"?} · {"op": "disconnect", "node", "input", "index"?} · {"op": "set_param", "node", "param",
    /// "value"} · {"op": "reset_param", "node", "param"} · {"op": "set_output", "name", "from"} ·
    /// {"op": "set_ui", "id", "ui"} · {"op": "undo"} · {"op": "redo"}. False with the editor's message
    /// (nothing changed) when refused.
    bool apply(const nlohmann::json& op, std::vector<std::string>& invalidated, std::string& error);
    /// Writes the document back to its file (temporary sibling + rename; uninterpreted keys kept).
    bool save(std::string& error);
    /// Takes the file's new content after an edit made elsewhere (a text editor) as one undoable step;
    /// true when the document changed. A file that does not parse leaves the document as it was.
    bool reload_if_changed(std::string& error);
    /// Why the file's newest content was not taken ("" when it was, or the studio saved over it).
    std::string file_error() const;

    /// The current document and its edit counter (bumped by every accepted edit).
    GraphDocument snapshot(uint64_t& version) const;
    /// The edit counter alone (no copy of the document).
    uint64_t version() const;
    /// Evaluates `doc`'s material output (cached: unchanged nodes do not run). False with the errors, each
    /// naming its node, or when `cancel` was set mid-way.
    bool evaluate(const GraphDocument& doc, const std::atomic<bool>* cancel,
                  std::shared_ptr<const render::Material>& out, std::string& error);
    /// Folders whose files the graph reads (its own folder and those of its path parameters): the studio
    /// watches them so a repainted input re-runs what depends on it.
    std::vector<std::filesystem::path> watched_folders() const;

    /// For the page: the document as written to file, the declarations of every type it may use, the
    /// material output, undo/redo availability, validation problems, the last evaluation's node reports
    /// and the document's revision (bumped by every change, layout moves included).
    /// Without `with_types` (the answer to an edit: the page has them) the declarations are left out.
    nlohmann::json to_json(bool with_types = true) const;
    /// The document's revision alone (as in to_json()).
    uint64_t revision() const;

private:
    EditResult apply_locked(const nlohmann::json& op);

    mutable std::mutex mu_;
    std::filesystem::path file_;
    std::unique_ptr<GraphEditor> editor_;
    uint64_t version_ = 0;
    // Bumped by every change of the document, layout moves included: answers to requests made at once can
    // arrive out of order, and the page keeps the newest document it has seen by this number.
    uint64_t revision_ = 0;
    std::string last_saved_;  // the text last read or written, to tell our own saves from outside edits
    std::string file_error_;
    Evaluator evaluator_;     // the render thread's alone
    nlohmann::json last_report_ = nlohmann::json::object();
    uint64_t evaluations_ = 0;
};

}  // namespace matgraph::studio
