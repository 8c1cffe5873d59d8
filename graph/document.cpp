#include "graph/document.h"

#include "core/atomic_file.h"
#include "core/json_strict.h"
#include "core/read_file.h"

#include <atomic>
#include <functional>
#include <regex>
#include <set>

#include <unistd.h>

namespace matgraph {

using nlohmann::json;
using nlohmann::ordered_json;

bool parse_port_ref(const std::string& text, PortRef& out) {
    if (!text.empty() && text[0] == '@') {
        if (text.size() == 1 || text.find('.') != std::string::npos) return false;
        out = {"@", text.substr(1)};
        return true;
    }
    const auto dot = text.rfind('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == text.size()) return false;
    out.node = text.substr(0, dot);
    out.port = text.substr(dot + 1);
    return true;
}

const PortRef* NodeInstance::source(const std::string& input) const {
    auto it = inputs.find(input);
    if (it == inputs.end() || it->second.sources.empty()) return nullptr;
    return &it->second.sources.front();
}

NodeInstance& GraphDocument::add_node(std::string id, std::string type) {
    if (!nodes.count(id)) order.push_back(id);
    NodeInstance& n = nodes[id];
    n = NodeInstance{};
    n.id = std::move(id);
    n.type = std::move(type);
    return n;
}

NodeInstance& GraphDocument::add_held_image(std::string id, ImagePtr img) {
    static std::atomic<uint64_t> serial{0};
    NodeInstance& n = add_node(std::move(id), "held_image");
    n.held = make_image(std::move(img));
    n.held_serial = ++serial;
    return n;
}

NodeInstance& GraphDocument::add_held_value(std::string id, Value v) {
    static std::atomic<uint64_t> serial{1ull << 62};
    NodeInstance& n = add_node(std::move(id), "held");
    n.held = std::move(v);
    n.held_serial = ++serial;
    return n;
}

std::string output_type(const GraphDocument& doc, const NodeInstance& n, const std::string& port,
                        const Registry& reg) {
    if (n.type == "held") return port == "value" && !n.held.empty() ? n.held.type() : "";
    const NodeDecl* d = doc.find_decl(n.type, reg);
    const PortDecl* p = d ? d->find_output(port) : nullptr;
    return p ? p->type : "";
}

bool GraphDocument::remove_node(const std::string& id) {
    if (!nodes.erase(id)) return false;
    order.erase(std::remove(order.begin(), order.end(), id), order.end());
    for (auto& [nid, n] : nodes) {
        for (auto it = n.inputs.begin(); it != n.inputs.end();) {
            auto& s = it->second.sources;
            s.erase(std::remove_if(s.begin(), s.end(), [&](const PortRef& r) { return r.node == id; }), s.end());
            it = (s.empty() && !it->second.list) ? n.inputs.erase(it) : std::next(it);
        }
    }
    for (auto it = outputs.begin(); it != outputs.end();) it = it->second.node == id ? outputs.erase(it) : std::next(it);
    return true;
}

void GraphDocument::connect(const std::string& from, const std::string& to_node, const std::string& to_input,
                            bool list) {
    PortRef ref;
    if (!parse_port_ref(from, ref)) throw std::logic_error("connect: '" + from + "' is not node.port");
    auto it = nodes.find(to_node);
    if (it == nodes.end()) throw std::logic_error("connect: no node '" + to_node + "'");
    InputBinding& b = it->second.inputs[to_input];
    if (list) {
        b.list = true;
        b.sources.push_back(ref);
    } else {
        b = InputBinding{{ref}, false};
    }
}

const NodeDecl* GraphDocument::find_decl(const std::string& type, const Registry& reg) const {
    if (auto it = local_types.find(type); it != local_types.end()) return it->second.get();
    return reg.find(type);
}

// ---- reading ---------------------------------------------------------------------------------------------

namespace {

constexpr const char* kGraphTypePrefix = "graph:";

// Inputs written with the numbered ports of earlier releases ("specular_0", "specular_1", ...) become the
// elements of the list input they were replaced by, in index order.
void upgrade_numbered_ports(NodeInstance& n, const NodeDecl& d, const std::string& source,
                            std::vector<std::string>& warnings) {
    static const std::regex numbered(R"(^(.+)_(\d+)$)");
    std::map<std::string, std::map<int, PortRef>> found;
    for (const auto& [name, b] : n.inputs) {
        std::smatch m;
        if (d.find_input(name) || d.find_param(name) || b.list || b.sources.size() != 1) continue;
        if (!std::regex_match(name, m, numbered)) continue;
        const PortDecl* list = d.find_input(m[1].str());
        if (!list || !list->list) continue;
        found[m[1].str()][std::stoi(m[2].str())] = b.sources.front();
    }
    for (const auto& [list, by_index] : found) {
        std::string names;
        InputBinding& b = n.inputs[list];
        b.list = true;
        for (const auto& [k, ref] : by_index) {
            const std::string old = list + "_" + std::to_string(k);
            names += (names.empty() ? "" : ", ") + old;
            b.sources.push_back(ref);
            n.inputs.erase(old);
        }
        warnings.push_back(source + ": node '" + n.id + "': inputs " + names + " are deprecated; write \"" + list +
                           "\": [\"node.port\", ...] (read for one more release)");
    }
}

bool parse_binding(const ordered_json& src, InputBinding& b) {
    auto one = [](const ordered_json& v, PortRef& r) { return v.is_string() && parse_port_ref(v.get<std::string>(), r); };
    if (src.is_array()) {
        b.list = true;
        for (const auto& e : src) {
            PortRef r;
            if (!one(e, r)) return false;
            b.sources.push_back(r);
        }
        return true;
    }
    PortRef r;
    if (!one(src, r)) return false;
    b.sources = {r};
    return true;
}

bool parse_interface(const ordered_json& j, GraphInterface& out, std::vector<std::string>& problems) {
    if (!j.is_object()) return problems.push_back("\"interface\" must be an object"), false;
    if (j.contains("doc") && j["doc"].is_string()) out.doc = j["doc"].get<std::string>();
    if (j.contains("inputs")) {
        for (const auto& [name, spec] : j["inputs"].items()) {
            if (!spec.is_object() || !spec.contains("type") || !spec["type"].is_string()) {
                problems.push_back("interface input '" + name + "': needs {\"type\": \"<port type>\"}");
                continue;
            }
            PortDecl p{name, spec["type"].get<std::string>(), spec.value("doc", std::string()),
                       spec.value("optional", false), false};
            out.inputs.push_back(p);
        }
    }
    if (j.contains("params")) {
        for (const auto& [name, spec] : j["params"].items()) {
            if (!spec.is_object() || !spec.contains("type") || !spec["type"].is_string() || !spec.contains("default")) {
                problems.push_back("interface parameter '" + name + "': needs {\"type\": ..., \"default\": ...}");
                continue;
            }
            ParamDecl p;
            p.name = name;
            p.type = spec["type"].get<std::string>();
            p.default_value = json::parse(spec["default"].dump());
            p.doc = spec.value("doc", std::string());
            if (spec.contains("min") && spec["min"].is_number()) p.min = spec["min"].get<double>();
            if (spec.contains("max") && spec["max"].is_number()) p.max = spec["max"].get<double>();
            if (spec.contains("choices") && spec["choices"].is_array())
                for (const auto& c : spec["choices"])
                    if (c.is_string()) p.choices.push_back(c.get<std::string>());
            const std::string why = check_param_value(p, p.default_value);
            if (!why.empty()) problems.push_back("interface parameter '" + name + "': default " + why);
            out.params.push_back(p);
        }
    }
    if (j.contains("outputs")) {
        for (const auto& [name, src] : j["outputs"].items()) {
            PortRef r;
            if (!src.is_string() || !parse_port_ref(src.get<std::string>(), r) || r.is_interface())
                problems.push_back("interface output '" + name + "': expects \"node.port\", got " + src.dump());
            else
                out.outputs.emplace_back(name, r);
        }
    }
    if (out.outputs.empty()) problems.push_back("interface: names no outputs");
    return true;
}

bool parse_graph_impl(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                      std::string& error, const std::string& source_name, const Registry& reg,
                      const std::vector<std::string>& chain);

std::string canonical_name(const std::filesystem::path& p) {
    std::error_code ec;
    auto c = std::filesystem::weakly_canonical(p, ec);
    return (ec ? p : c).lexically_normal().string();
}

// Loads the declarations of the "graph:FILE" types `doc` uses.
void load_local_types(GraphDocument& doc, const Registry& reg, const std::vector<std::string>& chain,
                      std::vector<std::string>& problems) {
    for (const auto& [id, n] : doc.nodes) {
        if (n.type.rfind(kGraphTypePrefix, 0) != 0 || doc.local_types.count(n.type)) continue;
        std::filesystem::path file(n.type.substr(std::string(kGraphTypePrefix).size()));
        if (file.is_relative()) file = doc.base_dir / file;
        std::shared_ptr<const NodeDecl> decl;
        std::string err;
        if (!load_subgraph_decl(file, n.type, decl, err, reg, chain)) {
            problems.push_back("node '" + id + "': " + err);
            continue;
        }
        doc.local_types[n.type] = decl;
    }
}

bool parse_graph_impl(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                      std::string& error, const std::string& source_name, const Registry& reg,
                      const std::vector<std::string>& chain) {
    // The strict parser rejects what nlohmann's would silently resolve: a key given twice in one object.
    ordered_json j;
    core::JsonLimits limits;
    limits.allow_comments = true;
    std::string why;
    if (!core::parse_json_strict(text, j, why, limits)) {
        error = source_name + ": malformed JSON: " + why;
        return false;
    }
    GraphDocument doc;
    doc.base_dir = base_dir;
    doc.source_name = source_name;
    if (!j.is_object()) {
        error = source_name + ": a graph file is a JSON object";
        return false;
    }
    if (!j.contains("matgraph_graph") || !j["matgraph_graph"].is_number_integer()) {
        error = source_name + ": missing \"matgraph_graph\": <format version>";
        return false;
    }
    doc.version = j["matgraph_graph"].get<int>();
    if (doc.version > kGraphFormatVersion || doc.version < 1) {
        error = source_name + ": graph format version " + std::to_string(doc.version) +
                " is not supported (this matgraph reads up to " + std::to_string(kGraphFormatVersion) + ")";
        return false;
    }
    if (!j.contains("nodes") || !j["nodes"].is_object()) {
        error = source_name + ": missing \"nodes\" object";
        return false;
    }
    std::vector<std::string> problems;
    for (const auto& [key, value] : j.items())
        if (key != "matgraph_graph" && key != "nodes" && key != "outputs" && key != "interface") doc.extra[key] = value;
    for (const auto& [id, jn] : j["nodes"].items()) {
        if (!jn.is_object() || !jn.contains("type") || !jn["type"].is_string()) {
            problems.push_back("node '" + id + "': needs \"type\": \"<node type>\"");
            continue;
        }
        NodeInstance& n = doc.add_node(id, jn["type"].get<std::string>());
        for (const auto& [key, value] : jn.items())
            if (key != "type" && key != "params" && key != "inputs") n.extra[key] = value;
        if (jn.contains("params")) {
            if (!jn["params"].is_object()) problems.push_back("node '" + id + "': \"params\" must be an object");
            else n.params = json::parse(jn["params"].dump());
        }
        if (jn.contains("inputs")) {
            if (!jn["inputs"].is_object()) {
                problems.push_back("node '" + id + "': \"inputs\" must be an object");
            } else {
                for (const auto& [port, src] : jn["inputs"].items()) {
                    InputBinding b;
                    if (!parse_binding(src, b))
                        problems.push_back("node '" + id + "' input '" + port +
                                           "': expects \"node.port\" (or an array of them), got " + src.dump());
                    else
                        n.inputs[port] = b;
                }
            }
        }
    }
    if (j.contains("outputs")) {
        if (!j["outputs"].is_object()) {
            problems.push_back("\"outputs\" must be an object of name: \"node.port\"");
        } else {
            for (const auto& [name, src] : j["outputs"].items()) {
                PortRef ref;
                if (!src.is_string() || !parse_port_ref(src.get<std::string>(), ref) || ref.is_interface())
                    problems.push_back("output '" + name + "': expects \"node.port\", got " + src.dump());
                else
                    doc.outputs[name] = ref;
            }
        }
    }
    if (j.contains("interface")) {
        auto iface = std::make_shared<GraphInterface>();
        parse_interface(j["interface"], *iface, problems);
        doc.interface = iface;
    }
    load_local_types(doc, reg, chain, problems);
    for (auto& [id, n] : doc.nodes)
        if (const NodeDecl* d = doc.find_decl(n.type, reg)) upgrade_numbered_ports(n, *d, source_name, doc.warnings);
    if (!problems.empty()) {
        error = source_name + ":";
        for (const auto& p : problems) error += "\n  " + p;
        return false;
    }
    out = std::move(doc);
    return true;
}

bool read_text(const std::filesystem::path& file, std::string& text, std::string& error) {
    if (core::read_file_text(file, text, error)) return true;
    error = "graph file " + error;
    return false;
}

}  // namespace

bool parse_graph(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                 std::string& error, const std::string& source_name, const Registry& reg) {
    return parse_graph_impl(text, base_dir, out, error, source_name, reg, {});
}

bool read_graph(const std::filesystem::path& file, GraphDocument& out, std::string& error, const Registry& reg) {
    std::string text;
    if (!read_text(file, text, error)) return false;
    return parse_graph_impl(text, std::filesystem::absolute(file).parent_path(), out, error, file.string(), reg,
                            {canonical_name(std::filesystem::absolute(file))});
}

bool load_subgraph_decl(const std::filesystem::path& file, const std::string& type_name,
                        std::shared_ptr<const NodeDecl>& out, std::string& error, const Registry& reg,
                        std::vector<std::string> chain) {
    const std::string canon = canonical_name(std::filesystem::absolute(file));
    if (std::find(chain.begin(), chain.end(), canon) != chain.end()) {
        error = "sub-graph cycle: ";
        for (const auto& c : chain) error += c + " -> ";
        error += canon;
        return false;
    }
    std::string text;
    if (!core::read_file_text(file, text, error)) {
        error = "sub-graph file " + error;
        return false;
    }
    chain.push_back(canon);
    auto inner = std::make_shared<GraphDocument>();
    if (!parse_graph_impl(text, std::filesystem::absolute(file).parent_path(), *inner, error, file.string(), reg,
                          chain))
        return false;
    if (!inner->interface) {
        error = file.string() + ": has no \"interface\" block, so it cannot be used as a node type";
        return false;
    }
    const auto problems = validate_graph(*inner, reg);
    if (!problems.empty()) {
        error = file.string() + ":";
        for (const auto& p : problems) error += "\n  " + p;
        return false;
    }
    auto decl = std::make_shared<NodeDecl>(type_name, "graph", inner->interface->doc);
    decl->inputs = inner->interface->inputs;
    decl->params = inner->interface->params;
    for (const auto& [name, ref] : inner->interface->outputs) {
        const NodeDecl* d = inner->nodes.count(ref.node) ? inner->find_decl(inner->nodes.at(ref.node).type, reg) : nullptr;
        const PortDecl* p = d ? d->find_output(ref.port) : nullptr;
        if (!p || inner->nodes.at(ref.node).type == "held") {
            error = file.string() + ": interface output '" + name + "' refers to '" + ref.str() + "', which does not exist";
            return false;
        }
        decl->outputs.push_back({name, p->type, p->doc, false, false});
    }
    decl->source_file = file.string();
    decl->subgraph = inner;
    out = decl;
    return true;
}

// ---- writing ---------------------------------------------------------------------------------------------

ordered_json graph_to_json(const GraphDocument& doc) {
    ordered_json j;
    j["matgraph_graph"] = doc.version;
    for (const auto& [key, value] : doc.extra.items()) j[key] = value;
    if (doc.interface) {
        const GraphInterface& in = *doc.interface;
        ordered_json ji;
        if (!in.doc.empty()) ji["doc"] = in.doc;
        if (!in.inputs.empty()) {
            ordered_json ins = ordered_json::object();
            for (const auto& p : in.inputs) {
                ordered_json jp{{"type", p.type}};
                if (!p.doc.empty()) jp["doc"] = p.doc;
                if (p.optional) jp["optional"] = true;
                ins[p.name] = jp;
            }
            ji["inputs"] = ins;
        }
        if (!in.params.empty()) {
            ordered_json ps = ordered_json::object();
            for (const auto& p : in.params) {
                ordered_json jp{{"type", p.type}, {"default", ordered_json::parse(p.default_value.dump())}};
                if (p.min) jp["min"] = *p.min;
                if (p.max) jp["max"] = *p.max;
                if (!p.choices.empty()) jp["choices"] = p.choices;
                if (!p.doc.empty()) jp["doc"] = p.doc;
                ps[p.name] = jp;
            }
            ji["params"] = ps;
        }
        ordered_json outs = ordered_json::object();
        for (const auto& [name, ref] : in.outputs) outs[name] = ref.str();
        ji["outputs"] = outs;
        j["interface"] = ji;
    }
    ordered_json nodes = ordered_json::object();
    for (const auto& id : doc.order) {
        const NodeInstance& n = doc.nodes.at(id);
        ordered_json jn{{"type", n.type}};
        if (!n.inputs.empty()) {
            ordered_json ins = ordered_json::object();
            for (const auto& [port, b] : n.inputs) {
                if (b.list) {
                    ordered_json arr = ordered_json::array();
                    for (const auto& r : b.sources) arr.push_back(r.str());
                    ins[port] = arr;
                } else if (!b.sources.empty()) {
                    ins[port] = b.sources.front().str();
                }
            }
            jn["inputs"] = ins;
        }
        if (!n.params.empty()) jn["params"] = ordered_json::parse(n.params.dump());
        for (const auto& [key, value] : n.extra.items()) jn[key] = value;
        nodes[id] = jn;
    }
    j["nodes"] = nodes;
    if (!doc.outputs.empty()) {
        ordered_json outs = ordered_json::object();
        for (const auto& [name, ref] : doc.outputs) outs[name] = ref.str();
        j["outputs"] = outs;
    }
    return j;
}

bool write_graph(const GraphDocument& doc, const std::filesystem::path& file, std::string& error) {
    for (const auto& id : doc.order)
        if (!doc.nodes.at(id).held.empty()) {
            error = file.string() + ": node '" + id +
                    "' holds an in-memory image; write the image to a file and load it with load_image first";
            return false;
        }
    return core::write_file_atomic(file, graph_to_json(doc).dump(2) + "\n", error);
}

// ---- editing helpers -------------------------------------------------------------------------------------

bool set_param_from_string(GraphDocument& doc, const std::string& assignment, std::string& error,
                           const Registry& reg) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos) {
        error = "--set '" + assignment + "': expects node.param=value";
        return false;
    }
    const std::string lhs = assignment.substr(0, eq), value = assignment.substr(eq + 1);
    PortRef ref;  // same "a.b" shape
    if (!parse_port_ref(lhs, ref) || ref.is_interface()) {
        error = "--set '" + assignment + "': expects node.param=value";
        return false;
    }
    auto it = doc.nodes.find(ref.node);
    if (it == doc.nodes.end()) {
        error = "--set '" + assignment + "': no node '" + ref.node + "' in the graph";
        return false;
    }
    const NodeDecl* d = doc.find_decl(it->second.type, reg);
    if (!d) {
        error = "--set '" + assignment + "': node '" + ref.node + "' has unknown type '" + it->second.type + "'";
        return false;
    }
    const ParamDecl* pd = d->find_param(ref.port);
    if (!pd) {
        error = "--set '" + assignment + "': node '" + ref.node + "' (" + d->type_name + ") has no parameter '" +
                ref.port + "'";
        return false;
    }
    if (it->second.inputs.count(ref.port)) {
        error = "--set '" + assignment + "': parameter '" + ref.port + "' of node '" + ref.node +
                "' is connected to '" + it->second.inputs.at(ref.port).sources.front().str() + "'";
        return false;
    }
    json v;
    std::string why;
    if (!parse_param_string(*pd, value, v, why)) {
        error = "--set '" + assignment + "': node '" + ref.node + "': " + why;
        return false;
    }
    it->second.params[ref.port] = v;
    return true;
}

std::vector<std::string> downstream_of(const GraphDocument& doc, const std::string& id) {
    std::set<std::string> found;
    std::vector<std::string> frontier{id};
    while (!frontier.empty()) {
        const std::string cur = frontier.back();
        frontier.pop_back();
        for (const auto& [nid, n] : doc.nodes)
            for (const auto& [port, b] : n.inputs)
                for (const auto& r : b.sources)
                    if (r.node == cur && nid != id && found.insert(nid).second) frontier.push_back(nid);
    }
    std::vector<std::string> out;
    for (const auto& nid : doc.order)
        if (found.count(nid)) out.push_back(nid);
    return out;
}

}  // namespace matgraph
