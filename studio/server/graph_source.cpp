// matgraph — studio/server/graph_source.cpp
#include "studio/server/graph_source.h"

#include <algorithm>
#include <set>

#include "core/read_file.h"
#include "graph/registry.h"
#include "nodes/common.h"

namespace matgraph::studio {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// The file's bytes, or false (a missing file is the caller's case: it has its own message).
bool read_text(const fs::path& f, std::string& out) {
    std::string ignored;
    return core::read_file_text(f, out, ignored);
}

// A field of an edit request, or a message naming it.
bool field(const json& op, const char* key, std::string& out, std::string& error) {
    if (!op.contains(key) || !op[key].is_string())
        return (error = "graph edit '" + op.value("op", std::string()) + "': expected a string \"" + key + "\""),
               false;
    out = op[key].get<std::string>();
    return true;
}

int index_of(const json& op) {
    return op.contains("index") && op["index"].is_number_integer() ? op["index"].get<int>() : -1;
}

// An id for a node added without one: the type's last word ("graph:flow/height.json" -> "height"), numbered
// when taken.
std::string fresh_id(const GraphDocument& doc, const std::string& type) {
    std::string base = type;
    if (base.rfind("graph:", 0) == 0) base = fs::path(base.substr(6)).stem().string();
    for (char& c : base)
        if (c == '.' || c == '/' || c == '@' || c == ' ') c = '_';
    if (base.empty()) base = "node";
    if (!doc.nodes.count(base)) return base;
    for (int k = 2;; ++k)
        if (!doc.nodes.count(base + "_" + std::to_string(k))) return base + "_" + std::to_string(k);
}

// The evaluation's report for the page. A node the evaluation did not visit (its consumer's result was
// cached) keeps its last entry, marked cached: the page shows every node's latest known state. `last_run`
// is the number of the evaluation that last ran the node's kernel: one save of a file may come as two
// bursts of events, and the second evaluation finds the first one's result cached.
json report_json(const EvalReport& r, const json& previous, const GraphDocument& doc, uint64_t number) {
    json nodes = json::object();
    for (const auto& [id, e] : previous.items()) {
        const std::string top = id.substr(0, id.find('/'));
        if (!doc.nodes.count(top)) continue;
        nodes[id] = e;
        nodes[id]["cache_hit"] = true;
        nodes[id].erase("error");
    }
    for (const auto& n : r.nodes) {
        const bool known = n.cache_hit && nodes.contains(n.id);
        json e = {{"seconds", known ? nodes[n.id].value("seconds", 0.0) : n.seconds},
                  {"cache_hit", n.cache_hit},
                  {"last_run", known ? nodes[n.id].value("last_run", uint64_t(0)) : number}};
        if (!n.error.empty()) e["error"] = n.error;
        nodes[n.id] = e;
    }
    return {{"number", number},
            {"ok", r.ok},
            {"seconds", r.seconds},
            {"kernel_calls", r.kernel_calls},
            {"cache_hits", r.cache_hits},
            {"errors", r.errors},
            {"nodes", nodes}};
}

}  // namespace

std::string find_material_output(const GraphDocument& doc, const Registry& reg) {
    auto is_material = [&](const PortRef& ref) {
        auto it = doc.nodes.find(ref.node);
        return it != doc.nodes.end() && output_type(doc, it->second, ref.port, reg) == nodes::kMaterialType;
    };
    if (auto it = doc.outputs.find("material"); it != doc.outputs.end() && is_material(it->second)) return "material";
    for (const auto& [name, ref] : doc.outputs)
        if (is_material(ref)) return name;
    std::string found;
    for (const auto& id : doc.order) {
        const NodeInstance& n = doc.nodes.at(id);
        const NodeDecl* d = doc.find_decl(n.type, reg);
        if (!d) continue;
        for (const auto& o : d->outputs)
            if (o.type == nodes::kMaterialType) found = id + "." + o.name;
    }
    return found;
}

bool GraphSource::load(const fs::path& file, std::string& error) {
    auto editor = std::make_unique<GraphEditor>();
    if (!GraphEditor::load(file, *editor, error)) return false;
    const auto problems = editor->validate();
    if (!problems.empty()) return (error = file.string() + ": " + problems.front()), false;
    if (find_material_output(editor->document()).empty())
        return (error = file.string() +
                        ": the graph makes no material (no node with a material output); the studio shows a "
                        "material, so serve a graph with a material_assemble node"),
               false;
    std::lock_guard<std::mutex> lk(mu_);
    file_ = file;
    editor_ = std::move(editor);
    read_text(file, last_saved_);
    ++version_;
    ++revision_;
    return true;
}

EditResult GraphSource::apply_locked(const json& op) {
    EditResult bad;
    const std::string kind = op.value("op", std::string());
    std::string id, node, input, param, from, type, name;
    auto need = [&](const char* key, std::string& out) { return field(op, key, out, bad.error); };
    if (kind == "undo") return editor_->undo();
    if (kind == "redo") return editor_->redo();
    if (kind == "add_node") {
        if (!need("type", type)) return bad;
        id = op.contains("id") ? op["id"].is_string() ? op["id"].get<std::string>() : "" : fresh_id(editor_->document(), type);
        if (id.empty()) return (bad.error = "graph edit 'add_node': \"id\" must be a string"), bad;
        const json extra = op.contains("ui") ? json{{"ui", op["ui"]}} : json::object();
        return editor_->add_node(type, id, op.value("params", json::object()), extra);
    }
    if (kind == "remove_node") return need("id", id) ? editor_->remove_node(id) : bad;
    if (kind == "rename_node")
        return need("id", id) && need("new_id", name) ? editor_->rename_node(id, name) : bad;
    if (kind == "connect")
        return need("from", from) && need("node", node) && need("input", input)
                   ? editor_->connect(from, node, input, index_of(op))
                   : bad;
    if (kind == "disconnect")
        return need("node", node) && need("input", input) ? editor_->disconnect(node, input, index_of(op)) : bad;
    if (kind == "set_param") {
        if (!need("node", node) || !need("param", param)) return bad;
        if (!op.contains("value")) return (bad.error = "graph edit 'set_param': expected \"value\""), bad;
        return editor_->set_param(node, param, op["value"]);
    }
    if (kind == "reset_param") return need("node", node) && need("param", param) ? editor_->reset_param(node, param) : bad;
    if (kind == "set_output") return need("name", name) && need("from", from) ? editor_->set_output(name, from) : bad;
    if (kind == "set_ui") {
        if (!need("id", id)) return bad;
        if (!op.contains("ui") || !op["ui"].is_object())
            return (bad.error = "graph edit 'set_ui': expected an object \"ui\" ({\"x\": .., \"y\": ..})"), bad;
        return editor_->set_node_extra(id, "ui", op["ui"]);
    }
    bad.error = "unknown graph edit '" + kind +
                "' (add_node, remove_node, rename_node, connect, disconnect, set_param, reset_param, set_output, "
                "set_ui, undo, redo)";
    return bad;
}

bool GraphSource::apply(const json& op, std::vector<std::string>& invalidated, std::string& error) {
    std::lock_guard<std::mutex> lk(mu_);
    if (!op.is_object()) return (error = "a graph edit is a JSON object with an \"op\""), false;
    EditResult r = apply_locked(op);
    if (!r.ok) return (error = r.error), false;
    // A layout move changes no result: it is saved with the file but needs no new frame.
    if (op.value("op", std::string()) != "set_ui") ++version_;
    ++revision_;
    invalidated = std::move(r.invalidated);
    return true;
}

bool GraphSource::save(std::string& error) {
    std::lock_guard<std::mutex> lk(mu_);
    if (!editor_->save(file_, error)) return false;
    read_text(file_, last_saved_);
    file_error_.clear();
    return true;
}

bool GraphSource::reload_if_changed(std::string& error) {
    std::lock_guard<std::mutex> lk(mu_);
    std::string text;
    if (!read_text(file_, text)) return false;
    if (text == last_saved_) {
        file_error_.clear();
        return false;
    }
    GraphDocument doc;
    if (!parse_graph(text, file_.parent_path(), doc, error, file_.string())) {
        file_error_ = error;
        return false;
    }
    file_error_.clear();
    last_saved_ = text;
    const EditResult r = editor_->modify([&](GraphDocument& d, std::string&) {
        d = std::move(doc);
        return true;
    });
    if (!r.ok) return (error = r.error), false;
    ++version_;
    ++revision_;
    return true;
}

std::string GraphSource::file_error() const {
    std::lock_guard<std::mutex> lk(mu_);
    return file_error_;
}

uint64_t GraphSource::revision() const {
    std::lock_guard<std::mutex> lk(mu_);
    return revision_;
}

uint64_t GraphSource::version() const {
    std::lock_guard<std::mutex> lk(mu_);
    return version_;
}

GraphDocument GraphSource::snapshot(uint64_t& version) const {
    std::lock_guard<std::mutex> lk(mu_);
    version = version_;
    return editor_->document();
}

bool GraphSource::evaluate(const GraphDocument& doc, const std::atomic<bool>* cancel,
                           std::shared_ptr<const render::Material>& out, std::string& error) {
    const std::string want = find_material_output(doc);
    if (want.empty()) return (error = "the graph makes no material any more (no node with a material output)"), false;
    EvalResults results;
    EvalOptions eo;
    eo.cancel = cancel;
    const EvalReport rep = evaluator_.evaluate(doc, {want}, results, eo);
    {
        std::lock_guard<std::mutex> lk(mu_);
        last_report_ = report_json(rep, last_report_.value("nodes", json::object()), doc, ++evaluations_);
        last_report_["output"] = want;
    }
    if (rep.cancelled) return (error = "cancelled"), false;
    if (!rep.ok) {
        error.clear();
        for (const auto& e : rep.errors) error += (error.empty() ? "" : "; ") + e;
        return false;
    }
    auto it = results.find(want);
    auto m = it == results.end() ? nullptr : it->second.shared<render::Material>();
    if (!m) return (error = "output '" + want + "' holds no material"), false;
    out = std::move(m);
    return true;
}

std::vector<fs::path> GraphSource::watched_folders() const {
    std::lock_guard<std::mutex> lk(mu_);
    const GraphDocument& doc = editor_->document();
    std::set<fs::path> dirs{fs::absolute(file_).parent_path().lexically_normal()};
    std::error_code ec;
    for (const auto& [id, n] : doc.nodes) {
        const NodeDecl* d = doc.find_decl(n.type);
        if (!d) continue;
        for (const auto& p : d->params) {
            if (p.type != params::path || !n.params.contains(p.name) || !n.params[p.name].is_string()) continue;
            fs::path f = n.params[p.name].get<std::string>();
            if (f.is_relative()) f = (n.base_dir.empty() ? doc.base_dir : n.base_dir) / f;
            const fs::path dir = fs::absolute(f).parent_path().lexically_normal();
            if (fs::is_directory(dir, ec)) dirs.insert(dir);
        }
    }
    // The watch is recursive: a folder inside another watched one adds nothing.
    std::vector<fs::path> out;
    for (const auto& d : dirs) {
        const bool inside = std::any_of(out.begin(), out.end(), [&](const fs::path& o) {
            const std::string a = d.string(), b = o.string();
            return a.size() > b.size() && a.compare(0, b.size(), b) == 0 && a[b.size()] == '/';
        });
        if (!inside) out.push_back(d);
    }
    return out;
}

json GraphSource::to_json(bool with_types) const {
    std::lock_guard<std::mutex> lk(mu_);
    const GraphDocument& doc = editor_->document();
    json out = {{"file", file_.string()},
                {"document", json::parse(graph_to_json(doc).dump())},
                {"material_output", find_material_output(doc)},
                {"can_undo", editor_->can_undo()},
                {"can_redo", editor_->can_redo()},
                {"version", version_},
                {"revision", revision_},
                {"problems", editor_->validate()},
                {"evaluation", last_report_}};
    if (!with_types) return out;
    json& types = out["types"] = json::array();
    for (const auto& name : Registry::global().type_names())
        if (const NodeDecl* d = Registry::global().find(name)) types.push_back(declaration_to_json(*d));
    for (const auto& [name, d] : doc.local_types) types.push_back(declaration_to_json(*d));
    return out;
}

}  // namespace matgraph::studio
