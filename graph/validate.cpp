// matgraph — graph/validate.cpp: validate_graph, every problem of a graph document at once.
#include <algorithm>
#include <functional>
#include <set>

#include "graph/document.h"

namespace matgraph {

namespace {

struct Checker {
    const GraphDocument& doc;
    const Registry& reg;
    std::vector<std::string>& problems;

    // The type of what `ref` names: an output of a node, or an input/parameter of the interface. "" when it
    // does not exist (and the problem has been reported).
    std::string source_type(const std::string& what, const std::string& input, const PortRef& ref) {
        if (ref.is_interface()) {
            if (!doc.interface) {
                problems.push_back(what + ": input '" + input + "' refers to '" + ref.str() +
                                   "', but the graph has no \"interface\" block");
                return "";
            }
            for (const auto& p : doc.interface->inputs)
                if (p.name == ref.port) return p.type;
            for (const auto& p : doc.interface->params)
                if (p.name == ref.port) return param_port_type(p);
            problems.push_back(what + ": input '" + input + "' refers to '" + ref.str() +
                               "', which the interface does not declare");
            return "";
        }
        auto src = doc.nodes.find(ref.node);
        if (src == doc.nodes.end()) {
            problems.push_back(what + ": input '" + input + "' connects to missing node '" + ref.node + "'");
            return "";
        }
        if (!doc.find_decl(src->second.type, reg) && src->second.type != "held") return "";  // reported there
        const std::string t = output_type(doc, src->second, ref.port, reg);
        if (t.empty())
            problems.push_back(what + ": input '" + input + "' connects to '" + ref.str() + "', but node type '" +
                               src->second.type + "' has no output '" + ref.port + "'");
        return t;
    }

    void check_port(const std::string& what, const std::string& name, const PortDecl& in, const InputBinding& b) {
        if (!in.list && (b.list || b.sources.size() != 1)) {
            problems.push_back(what + ": input '" + name + "' takes one connection, not a list");
            return;
        }
        for (size_t k = 0; k < b.sources.size(); ++k) {
            const std::string t = source_type(what, name, b.sources[k]);
            if (t.empty() || t == in.type) continue;
            if (in.list)
                problems.push_back(what + ": input '" + name + "' element " + std::to_string(k) + " expects " +
                                   in.type + " but '" + b.sources[k].str() + "' is " + t);
            else
                problems.push_back(what + ": input '" + name + "' expects " + in.type + " but '" +
                                   b.sources[k].str() + "' is " + t);
        }
    }

    void check_param_connection(const std::string& what, const NodeInstance& n, const ParamDecl& p,
                                const InputBinding& b) {
        if (n.params.contains(p.name)) {
            problems.push_back(what + ": parameter '" + p.name + "' is given both a value and a connection");
            return;
        }
        if (b.list || b.sources.size() != 1) {
            problems.push_back(what + ": parameter '" + p.name + "' takes one connection, not a list");
            return;
        }
        const std::string want = param_port_type(p), t = source_type(what, p.name, b.sources.front());
        if (!t.empty() && t != want)
            problems.push_back(what + ": parameter '" + p.name + "' (" + p.type + ") expects a " + want +
                               " connection but '" + b.sources.front().str() + "' is " + t);
    }

    void check_node(const std::string& id, const NodeInstance& n) {
        const std::string where = "node '" + id + "'";
        if (id.empty() || id[0] == '@' || id.find('/') != std::string::npos)
            problems.push_back(where + ": ids may not be empty, start with '@' or contain '/'");
        if (n.type == "held") {
            if (n.held.empty()) problems.push_back(where + " (held): holds no value (build it with add_held_value)");
            return;
        }
        const NodeDecl* d = doc.find_decl(n.type, reg);
        if (!d) {
            problems.push_back(where + ": unknown node type '" + n.type + "'");
            return;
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
        for (const auto& [name, b] : n.inputs) {
            if (const PortDecl* in = d->find_input(name)) check_port(what, name, *in, b);
            else if (const ParamDecl* pd = d->find_param(name)) check_param_connection(what, n, *pd, b);
            else problems.push_back(what + ": unknown input or parameter '" + name + "'");
        }
        const TypeRegistry& types = TypeRegistry::global();
        for (const auto& in : d->inputs) {
            if (!types.has(in.type))
                problems.push_back(what + ": input '" + in.name + "' has unregistered type '" + in.type + "'");
            auto b = n.inputs.find(in.name);
            const bool connected = b != n.inputs.end() && !b->second.sources.empty();
            if (!in.optional && !connected)
                problems.push_back(what + ": missing required input '" + in.name + "' (" + in.type +
                                   (in.list ? " list" : "") + ")");
        }
        if (n.type == "held_image" && n.held.empty())
            problems.push_back(what + ": holds no image (build it with add_held_image)");
    }

    void check_outputs() {
        for (const auto& [name, ref] : doc.outputs) {
            auto src = doc.nodes.find(ref.node);
            if (src == doc.nodes.end()) {
                problems.push_back("output '" + name + "': no node '" + ref.node + "'");
                continue;
            }
            const bool known = doc.find_decl(src->second.type, reg) || src->second.type == "held";
            if (known && output_type(doc, src->second, ref.port, reg).empty())
                problems.push_back("output '" + name + "': node '" + ref.node + "' (" + src->second.type +
                                   ") has no output '" + ref.port + "'");
        }
        if (doc.interface)
            for (const auto& [name, ref] : doc.interface->outputs)
                if (!doc.nodes.count(ref.node))
                    problems.push_back("interface output '" + name + "': no node '" + ref.node + "'");
    }

    // Depth-first search with colours; each cycle reported once, by its nodes in order.
    void check_cycles() {
        std::map<std::string, int> colour;  // 0 white, 1 on stack, 2 done
        std::vector<std::string> stack;
        std::set<std::string> reported;
        std::function<void(const std::string&)> visit = [&](const std::string& id) {
            colour[id] = 1;
            stack.push_back(id);
            for (const auto& [port, b] : doc.nodes.at(id).inputs) {
                for (const auto& ref : b.sources) {
                    if (!doc.nodes.count(ref.node)) continue;
                    if (colour[ref.node] == 1) report_cycle(stack, ref.node, reported);
                    else if (colour[ref.node] == 0) visit(ref.node);
                }
            }
            stack.pop_back();
            colour[id] = 2;
        };
        for (const auto& [id, n] : doc.nodes)
            if (colour[id] == 0) visit(id);
    }

    void report_cycle(const std::vector<std::string>& stack, const std::string& back_to, std::set<std::string>& reported) {
        auto start = std::find(stack.begin(), stack.end(), back_to);
        std::vector<std::string> cyc(start, stack.end());
        auto sorted = cyc;
        std::sort(sorted.begin(), sorted.end());
        std::string key;
        for (const auto& s : sorted) key += s + ",";
        if (!reported.insert(key).second) return;
        std::string text;
        for (auto it = cyc.rbegin(); it != cyc.rend(); ++it) text += "'" + *it + "' -> ";
        problems.push_back("cycle: " + text + "'" + cyc.back() + "'");
    }
};

}  // namespace

std::vector<std::string> validate_graph(const GraphDocument& doc, const Registry& reg) {
    std::vector<std::string> problems;
    Checker c{doc, reg, problems};
    for (const auto& [id, n] : doc.nodes) c.check_node(id, n);
    c.check_outputs();
    c.check_cycles();
    return problems;
}

}  // namespace matgraph
