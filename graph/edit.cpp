#include "graph/edit.h"

#include <algorithm>
#include <set>

namespace matgraph {

using nlohmann::json;

namespace {

EditResult refuse(std::string why) {
    EditResult r;
    r.error = std::move(why);
    return r;
}

// Document snapshots are small (JSON parameters and shared values), so undo keeps whole documents: every
// edit is undone exactly, whatever it touched.
constexpr size_t kHistoryLimit = 500;

// Ids the editor gives out: no '@' (interface references), '/' (inlined sub-graph nodes) or '.' (port refs).
bool valid_new_id(const std::string& id) {
    return !id.empty() && id[0] != '@' && id.find_first_of("/.") == std::string::npos;
}
std::string id_rule(const std::string& id) {
    return "node id '" + id + "': ids may not be empty, start with '@' or contain '/' or '.'";
}

}  // namespace

GraphEditor::GraphEditor(GraphDocument doc, const Registry& reg) : reg_(reg), doc_(std::move(doc)) {}

bool GraphEditor::load(const std::filesystem::path& file, GraphEditor& out, std::string& error, const Registry& reg) {
    GraphDocument doc;
    if (!read_graph(file, doc, error, reg)) return false;
    out.doc_ = std::move(doc);
    out.clear_history();
    return true;
}

void GraphEditor::clear_history() {
    undo_.clear();
    redo_.clear();
}

const NodeDecl* GraphEditor::decl_of(const std::string& id) const {
    auto it = doc_.nodes.find(id);
    return it == doc_.nodes.end() ? nullptr : doc_.find_decl(it->second.type, reg_);
}

EditResult GraphEditor::commit(GraphDocument next, std::vector<std::string> touched) {
    // An edit may not create a cycle or a type error; other problems (a required input not yet connected)
    // are allowed while a graph is being built.
    for (const auto& p : validate_graph(next, reg_))
        if (p.rfind("cycle:", 0) == 0 || p.find(" expects ") != std::string::npos) return refuse(p);
    EditResult r;
    r.ok = true;
    std::set<std::string> all;
    for (const auto& t : touched) {
        if (!next.nodes.count(t)) continue;
        all.insert(t);
        for (const auto& d : downstream_of(next, t)) all.insert(d);
    }
    for (const auto& id : next.order)
        if (all.count(id)) r.invalidated.push_back(id);
    undo_.push_back(std::move(doc_));
    if (undo_.size() > kHistoryLimit) undo_.erase(undo_.begin());
    redo_.clear();
    doc_ = std::move(next);
    return r;
}

EditResult GraphEditor::modify(const std::function<bool(GraphDocument&, std::string&)>& change) {
    GraphDocument next = doc_;
    std::string error;
    if (!change(next, error)) return refuse(error);
    std::vector<std::string> touched(next.order.begin(), next.order.end());
    return commit(std::move(next), touched);
}

EditResult GraphEditor::add_node(const std::string& type, const std::string& id, const json& params,
                                 const json& extra) {
    if (!valid_new_id(id)) return refuse(id_rule(id));
    if (doc_.nodes.count(id)) return refuse("node '" + id + "' already exists");
    GraphDocument next = doc_;
    if (type.rfind("graph:", 0) == 0 && !next.local_types.count(type)) {
        std::filesystem::path file(type.substr(6));
        if (file.is_relative()) file = next.base_dir / file;
        std::shared_ptr<const NodeDecl> decl;
        std::string error;
        if (!load_subgraph_decl(file, type, decl, error, reg_)) return refuse("node '" + id + "': " + error);
        next.local_types[type] = decl;
    }
    const NodeDecl* d = next.find_decl(type, reg_);
    if (!d) return refuse("node '" + id + "': unknown node type '" + type + "'");
    NodeInstance& n = next.add_node(id, type);
    if (!params.is_null()) {
        if (!params.is_object()) return refuse("node '" + id + "': parameters must be an object");
        for (const auto& [name, value] : params.items()) {
            const ParamDecl* pd = d->find_param(name);
            if (!pd) return refuse("node '" + id + "' (" + type + "): unknown parameter '" + name + "'");
            const std::string why = check_param_value(*pd, value);
            if (!why.empty()) return refuse("node '" + id + "' (" + type + "): parameter '" + name + "' " + why);
            n.params[name] = value;
        }
    }
    if (!extra.is_object()) return refuse("node '" + id + "': extra data must be an object");
    for (const auto& [key, value] : extra.items()) {
        if (key == "type" || key == "inputs" || key == "params") return refuse("'" + key + "' is not extra data");
        n.extra[key] = nlohmann::ordered_json::parse(value.dump());
    }
    return commit(std::move(next), {id});
}

EditResult GraphEditor::remove_node(const std::string& id) {
    if (!doc_.nodes.count(id)) return refuse("no node '" + id + "'");
    const auto down = downstream_of(doc_, id);
    GraphDocument next = doc_;
    next.remove_node(id);
    return commit(std::move(next), down);
}

EditResult GraphEditor::rename_node(const std::string& id, const std::string& new_id) {
    if (!doc_.nodes.count(id)) return refuse("no node '" + id + "'");
    if (id == new_id) return commit(doc_, {});
    if (doc_.nodes.count(new_id)) return refuse("node '" + new_id + "' already exists");
    if (!valid_new_id(new_id)) return refuse(id_rule(new_id));
    GraphDocument next = doc_;
    auto node = next.nodes.extract(id);
    node.key() = new_id;
    node.mapped().id = new_id;
    next.nodes.insert(std::move(node));
    std::replace(next.order.begin(), next.order.end(), id, new_id);
    for (auto& [nid, n] : next.nodes)
        for (auto& [port, b] : n.inputs)
            for (auto& r : b.sources)
                if (r.node == id) r.node = new_id;
    for (auto& [name, r] : next.outputs)
        if (r.node == id) r.node = new_id;
    return commit(std::move(next), {});  // ids are not part of any result
}

EditResult GraphEditor::connect(const std::string& from, const std::string& to_node, const std::string& to_input,
                                int list_index) {
    PortRef ref;
    if (!parse_port_ref(from, ref) || (ref.is_interface() && !doc_.interface))
        return refuse("connect: '" + from + "' is not node.port");
    if (!ref.is_interface() && !doc_.nodes.count(ref.node)) return refuse("connect: no node '" + ref.node + "'");
    const NodeDecl* d = decl_of(to_node);
    if (!d) return refuse("connect: no node '" + to_node + "'");
    const PortDecl* port = d->find_input(to_input);
    const ParamDecl* param = port ? nullptr : d->find_param(to_input);
    if (!port && !param)
        return refuse("node '" + to_node + "' (" + d->type_name + ") has no input or parameter '" + to_input + "'");
    GraphDocument next = doc_;
    NodeInstance& n = next.nodes.at(to_node);
    InputBinding& b = n.inputs[to_input];
    if (port && port->list) {
        b.list = true;
        const auto at = list_index < 0 || size_t(list_index) > b.sources.size() ? b.sources.end()
                                                                               : b.sources.begin() + list_index;
        b.sources.insert(at, ref);
    } else {
        b = InputBinding{{ref}, false};
        if (param) n.params.erase(to_input);
    }
    return commit(std::move(next), {to_node});
}

EditResult GraphEditor::disconnect(const std::string& to_node, const std::string& to_input, int list_index) {
    auto it = doc_.nodes.find(to_node);
    if (it == doc_.nodes.end()) return refuse("disconnect: no node '" + to_node + "'");
    auto b = it->second.inputs.find(to_input);
    if (b == it->second.inputs.end()) return refuse("node '" + to_node + "': '" + to_input + "' is not connected");
    GraphDocument next = doc_;
    InputBinding& nb = next.nodes.at(to_node).inputs.at(to_input);
    if (list_index >= 0) {
        if (size_t(list_index) >= nb.sources.size())
            return refuse("node '" + to_node + "': list '" + to_input + "' has no element " + std::to_string(list_index));
        nb.sources.erase(nb.sources.begin() + list_index);
        if (nb.sources.empty()) next.nodes.at(to_node).inputs.erase(to_input);
    } else {
        next.nodes.at(to_node).inputs.erase(to_input);
    }
    return commit(std::move(next), {to_node});
}

EditResult GraphEditor::set_param(const std::string& node, const std::string& param, const json& value) {
    const NodeDecl* d = decl_of(node);
    if (!d) return refuse("no node '" + node + "'");
    const ParamDecl* pd = d->find_param(param);
    if (!pd) return refuse("node '" + node + "' (" + d->type_name + ") has no parameter '" + param + "'");
    if (doc_.nodes.at(node).inputs.count(param))
        return refuse("node '" + node + "': parameter '" + param + "' is connected; disconnect it first");
    const std::string why = check_param_value(*pd, value);
    if (!why.empty()) return refuse("node '" + node + "' (" + d->type_name + "): parameter '" + param + "' " + why);
    GraphDocument next = doc_;
    next.nodes.at(node).params[param] = value;
    return commit(std::move(next), {node});
}

EditResult GraphEditor::set_param_text(const std::string& node, const std::string& param, const std::string& text) {
    const NodeDecl* d = decl_of(node);
    if (!d) return refuse("no node '" + node + "'");
    const ParamDecl* pd = d->find_param(param);
    if (!pd) return refuse("node '" + node + "' (" + d->type_name + ") has no parameter '" + param + "'");
    json v;
    std::string why;
    if (!parse_param_string(*pd, text, v, why)) return refuse("node '" + node + "': " + why);
    return set_param(node, param, v);
}

EditResult GraphEditor::reset_param(const std::string& node, const std::string& param) {
    const NodeDecl* d = decl_of(node);
    if (!d) return refuse("no node '" + node + "'");
    if (!d->find_param(param)) return refuse("node '" + node + "' (" + d->type_name + ") has no parameter '" + param + "'");
    GraphDocument next = doc_;
    next.nodes.at(node).params.erase(param);
    return commit(std::move(next), {node});
}

EditResult GraphEditor::set_output(const std::string& name, const std::string& from) {
    GraphDocument next = doc_;
    if (from.empty()) {
        if (!next.outputs.erase(name)) return refuse("no graph output '" + name + "'");
        return commit(std::move(next), {});
    }
    PortRef ref;
    if (!parse_port_ref(from, ref) || ref.is_interface()) return refuse("output '" + name + "': expects node.port");
    auto n = next.nodes.find(ref.node);
    if (n == next.nodes.end() || output_type(next, n->second, ref.port, reg_).empty())
        return refuse("output '" + name + "': no node output '" + from + "'");
    next.outputs[name] = ref;
    return commit(std::move(next), {});
}

EditResult GraphEditor::set_node_extra(const std::string& id, const std::string& key, const json& value) {
    if (!doc_.nodes.count(id)) return refuse("no node '" + id + "'");
    if (key == "type" || key == "inputs" || key == "params") return refuse("'" + key + "' is not extra data");
    GraphDocument next = doc_;
    next.nodes.at(id).extra[key] = nlohmann::ordered_json::parse(value.dump());
    return commit(std::move(next), {});
}

// Moves the current document onto `to` and the newest of `from` into its place.
EditResult GraphEditor::step(std::vector<GraphDocument>& from, std::vector<GraphDocument>& to, const char* what) {
    if (from.empty()) return refuse(std::string("nothing to ") + what);
    to.push_back(std::move(doc_));
    doc_ = std::move(from.back());
    from.pop_back();
    EditResult r;
    r.ok = true;
    r.invalidated = doc_.order;
    return r;
}

EditResult GraphEditor::undo() { return step(undo_, redo_, "undo"); }
EditResult GraphEditor::redo() { return step(redo_, undo_, "redo"); }

}  // namespace matgraph
