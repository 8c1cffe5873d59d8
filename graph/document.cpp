#include "graph/document.h"

#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <unistd.h>

namespace matgraph {

using nlohmann::json;

bool parse_port_ref(const std::string& text, PortRef& out) {
    const auto dot = text.rfind('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == text.size()) return false;
    out.node = text.substr(0, dot);
    out.port = text.substr(dot + 1);
    return true;
}

NodeInstance& GraphDocument::add_node(std::string id, std::string type) {
    NodeInstance& n = nodes[id];
    n.id = std::move(id);
    n.type = std::move(type);
    return n;
}

void GraphDocument::connect(const std::string& from, const std::string& to_node, const std::string& to_port) {
    PortRef ref;
    if (!parse_port_ref(from, ref)) throw std::logic_error("connect: '" + from + "' is not node.port");
    auto it = nodes.find(to_node);
    if (it == nodes.end()) throw std::logic_error("connect: no node '" + to_node + "'");
    it->second.inputs[to_port] = ref;
}

bool parse_graph(const std::string& text, const std::filesystem::path& base_dir, GraphDocument& out,
                 std::string& error, const std::string& source_name) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        error = source_name + ": malformed JSON: " + e.what();
        return false;
    }
    GraphDocument doc;
    doc.base_dir = base_dir;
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
    for (const auto& [id, jn] : j["nodes"].items()) {
        if (!jn.is_object() || !jn.contains("type") || !jn["type"].is_string()) {
            problems.push_back("node '" + id + "': needs \"type\": \"<node type>\"");
            continue;
        }
        NodeInstance& n = doc.add_node(id, jn["type"].get<std::string>());
        if (jn.contains("params")) {
            if (!jn["params"].is_object()) problems.push_back("node '" + id + "': \"params\" must be an object");
            else n.params = jn["params"];
        }
        if (jn.contains("inputs")) {
            if (!jn["inputs"].is_object()) {
                problems.push_back("node '" + id + "': \"inputs\" must be an object");
            } else {
                for (const auto& [port, src] : jn["inputs"].items()) {
                    PortRef ref;
                    if (!src.is_string() || !parse_port_ref(src.get<std::string>(), ref))
                        problems.push_back("node '" + id + "' input '" + port + "': expects \"node.port\", got " +
                                           src.dump());
                    else
                        n.inputs[port] = ref;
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
                if (!src.is_string() || !parse_port_ref(src.get<std::string>(), ref))
                    problems.push_back("output '" + name + "': expects \"node.port\", got " + src.dump());
                else
                    doc.outputs[name] = ref;
            }
        }
    }
    if (!problems.empty()) {
        error = source_name + ":";
        for (const auto& p : problems) error += "\n  " + p;
        return false;
    }
    out = std::move(doc);
    return true;
}

bool read_graph(const std::filesystem::path& file, GraphDocument& out, std::string& error) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        error = file.string() + ": cannot open graph file";
        return false;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    return parse_graph(ss.str(), std::filesystem::absolute(file).parent_path(), out, error, file.string());
}

json graph_to_json(const GraphDocument& doc) {
    json j;
    j["matgraph_graph"] = doc.version;
    json nodes = json::object();
    for (const auto& [id, n] : doc.nodes) {
        json jn{{"type", n.type}};
        if (!n.params.empty()) jn["params"] = n.params;
        if (!n.inputs.empty()) {
            json ins = json::object();
            for (const auto& [port, ref] : n.inputs) ins[port] = ref.str();
            jn["inputs"] = ins;
        }
        nodes[id] = jn;
    }
    j["nodes"] = nodes;
    if (!doc.outputs.empty()) {
        json outs = json::object();
        for (const auto& [name, ref] : doc.outputs) outs[name] = ref.str();
        j["outputs"] = outs;
    }
    return j;
}

bool write_graph(const GraphDocument& doc, const std::filesystem::path& file, std::string& error) {
    const auto tmp = file.string() + ".tmp-" + std::to_string(::getpid());
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        out << graph_to_json(doc).dump(2) << "\n";
        if (!out.good()) {
            error = file.string() + ": cannot write graph file";
            std::error_code ec;
            std::filesystem::remove(tmp, ec);
            return false;
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, file, ec);
    if (ec) {
        error = file.string() + ": cannot replace graph file: " + ec.message();
        std::filesystem::remove(tmp, ec);
        return false;
    }
    return true;
}

std::vector<std::string> validate_graph(const GraphDocument& doc, const Registry& reg) {
    std::vector<std::string> problems;
    const TypeRegistry& types = TypeRegistry::global();
    for (const auto& [id, n] : doc.nodes) {
        const std::string where = "node '" + id + "'";
        const NodeDecl* d = reg.find(n.type);
        if (!d) {
            problems.push_back(where + ": unknown node type '" + n.type + "'");
            continue;
        }
        const std::string what = where + " (" + n.type + ")";
        for (const auto& [pname, pval] : n.params.items()) {
            const ParamDecl* pd = d->find_param(pname);
            if (!pd) {
                problems.push_back(what + ": unknown parameter '" + pname + "'");
                continue;
            }
            const std::string why = check_param_value(*pd, pval);
            if (!why.empty()) problems.push_back(what + ": parameter '" + pname + "' " + why);
        }
        for (const auto& [port, ref] : n.inputs) {
            const PortDecl* in = d->find_input(port);
            if (!in) {
                problems.push_back(what + ": unknown input '" + port + "'");
                continue;
            }
            auto src = doc.nodes.find(ref.node);
            if (src == doc.nodes.end()) {
                problems.push_back(what + ": input '" + port + "' connects to missing node '" + ref.node + "'");
                continue;
            }
            const NodeDecl* sd = reg.find(src->second.type);
            if (!sd) continue;  // reported on that node
            const PortDecl* out = sd->find_output(ref.port);
            if (!out) {
                problems.push_back(what + ": input '" + port + "' connects to '" + ref.str() + "', but node type '" +
                                   sd->type_name + "' has no output '" + ref.port + "'");
                continue;
            }
            if (out->type != in->type)
                problems.push_back(what + ": input '" + port + "' expects " + in->type + " but '" + ref.str() +
                                   "' is " + out->type);
        }
        for (const auto& in : d->inputs) {
            if (!types.has(in.type))
                problems.push_back(what + ": input '" + in.name + "' has unregistered type '" + in.type + "'");
            if (!in.optional && !n.inputs.count(in.name))
                problems.push_back(what + ": missing required input '" + in.name + "' (" + in.type + ")");
        }
    }
    for (const auto& [name, ref] : doc.outputs) {
        auto src = doc.nodes.find(ref.node);
        if (src == doc.nodes.end()) {
            problems.push_back("output '" + name + "': no node '" + ref.node + "'");
            continue;
        }
        const NodeDecl* sd = reg.find(src->second.type);
        if (sd && !sd->find_output(ref.port))
            problems.push_back("output '" + name + "': node '" + ref.node + "' (" + sd->type_name +
                               ") has no output '" + ref.port + "'");
    }
    // Cycles: depth-first search with colours; report each cycle once, by its nodes in order.
    std::map<std::string, int> colour;  // 0 white, 1 on stack, 2 done
    std::vector<std::string> stack;
    std::set<std::string> reported;
    std::function<void(const std::string&)> visit = [&](const std::string& id) {
        colour[id] = 1;
        stack.push_back(id);
        const auto& n = doc.nodes.at(id);
        for (const auto& [port, ref] : n.inputs) {
            if (!doc.nodes.count(ref.node)) continue;
            if (colour[ref.node] == 1) {
                auto start = std::find(stack.begin(), stack.end(), ref.node);
                std::vector<std::string> cyc(start, stack.end());
                std::string key;
                auto sorted = cyc;
                std::sort(sorted.begin(), sorted.end());
                for (const auto& s : sorted) key += s + ",";
                if (reported.insert(key).second) {
                    std::string text;
                    for (auto it = cyc.rbegin(); it != cyc.rend(); ++it) text += "'" + *it + "' -> ";
                    problems.push_back("cycle: " + text + "'" + cyc.back() + "'");
                }
            } else if (colour[ref.node] == 0) {
                visit(ref.node);
            }
        }
        stack.pop_back();
        colour[id] = 2;
    };
    for (const auto& [id, n] : doc.nodes)
        if (colour[id] == 0) visit(id);
    return problems;
}

bool set_param_from_string(GraphDocument& doc, const std::string& assignment, std::string& error,
                           const Registry& reg) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos) {
        error = "--set '" + assignment + "': expects node.param=value";
        return false;
    }
    const std::string lhs = assignment.substr(0, eq), value = assignment.substr(eq + 1);
    PortRef ref;  // same "a.b" shape
    if (!parse_port_ref(lhs, ref)) {
        error = "--set '" + assignment + "': expects node.param=value";
        return false;
    }
    auto it = doc.nodes.find(ref.node);
    if (it == doc.nodes.end()) {
        error = "--set '" + assignment + "': no node '" + ref.node + "' in the graph";
        return false;
    }
    const NodeDecl* d = reg.find(it->second.type);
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
    json v;
    std::string why;
    if (!parse_param_string(*pd, value, v, why)) {
        error = "--set '" + assignment + "': node '" + ref.node + "': " + why;
        return false;
    }
    it->second.params[ref.port] = v;
    return true;
}

}  // namespace matgraph
