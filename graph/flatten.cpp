#include "graph/flatten.h"

#include <functional>
#include <set>

namespace matgraph {

namespace {

// The declaration of the node that carries interface parameter `p` of the sub-graph `sub` into its inner
// nodes: one parameter "value" with the interface's kind, range and default, one output "value".
std::shared_ptr<const NodeDecl> interface_param_decl(const NodeDecl& sub, const ParamDecl& p) {
    auto d = std::make_shared<NodeDecl>("@" + p.name + " of " + sub.type_name, "graph",
                                        "interface parameter '" + p.name + "' of " + sub.source_file);
    ParamDecl value = p;
    value.name = "value";
    d->params.push_back(value);
    d->output("value", param_port_type(p), p.doc);
    d->set_kernel([](NodeContext& ctx) {
        ctx.set_output("value", value_from_param_json(ctx.decl().params.front(), ctx.param_value(0)));
        return true;
    });
    return d;
}

struct Flattener {
    const Registry& reg;
    FlatGraph& out;
    std::set<std::string> inlined;  // prefixes of the instances inlined so far

    struct Scope {
        const GraphDocument* doc;
        std::string prefix;                // "" at the top, "a/b/" inside instance b of instance a
        const NodeInstance* instance;      // the instance this scope inlines (nullptr at the top)
        const Scope* parent;
    };

    const NodeDecl* decl_of(const Scope& s, const std::string& id) const {
        auto it = s.doc->nodes.find(id);
        return it == s.doc->nodes.end() ? nullptr : s.doc->find_decl(it->second.type, reg);
    }

    // The flat sources `ref` (as written in scope `s`) stands for: none for an unconnected optional
    // interface input, else one.
    std::vector<PortRef> translate(const Scope& s, const PortRef& ref) {
        if (ref.is_interface()) {
            const GraphInterface& in = *s.doc->interface;
            for (const auto& p : in.params)
                if (p.name == ref.port) return {PortRef{s.prefix + "@" + p.name, "value"}};
            auto b = s.instance->inputs.find(ref.port);
            if (b == s.instance->inputs.end()) return {};
            std::vector<PortRef> all;
            for (const auto& r : b->second.sources)
                for (const auto& t : translate(*s.parent, r)) all.push_back(t);
            return all;
        }
        const NodeDecl* d = decl_of(s, ref.node);
        if (d && d->subgraph) {
            inline_instance(s, ref.node, *d);
            auto it = out.instance_outputs.find(s.prefix + ref.node + "." + ref.port);
            if (it == out.instance_outputs.end()) return {};
            return {it->second};
        }
        return {PortRef{s.prefix + ref.node, ref.port}};
    }

    InputBinding translate_binding(const Scope& s, const InputBinding& b) {
        InputBinding t;
        t.list = b.list;
        for (const auto& r : b.sources)
            for (const auto& x : translate(s, r)) t.sources.push_back(x);
        return t;
    }

    void add_plain(const Scope& s, const std::string& id) {
        const NodeInstance& n = s.doc->nodes.at(id);
        NodeInstance& f = out.doc.add_node(s.prefix + id, n.type);
        f.params = n.params;
        f.held = n.held;
        f.held_serial = n.held_serial;
        f.base_dir = n.base_dir.empty() ? s.doc->base_dir : n.base_dir;
        for (const auto& [name, b] : n.inputs) {
            InputBinding t = translate_binding(s, b);
            if (!t.sources.empty() || t.list) f.inputs[name] = t;
        }
    }

    void inline_instance(const Scope& s, const std::string& id, const NodeDecl& d) {
        const std::string prefix = s.prefix + id + "/";
        if (!inlined.insert(prefix).second) return;  // done already (reached from another consumer)
        const NodeInstance& inst = s.doc->nodes.at(id);
        const GraphDocument& inner = *d.subgraph;
        Scope child{&inner, prefix, &inst, &s};
        for (const auto& p : inner.interface->params) {
            auto pd = interface_param_decl(d, p);
            out.doc.local_types[pd->type_name] = pd;
            NodeInstance& pn = out.doc.add_node(prefix + "@" + p.name, pd->type_name);
            if (inst.params.contains(p.name)) pn.params["value"] = inst.params[p.name];
            if (auto b = inst.inputs.find(p.name); b != inst.inputs.end()) {
                InputBinding t = translate_binding(s, b->second);
                if (!t.sources.empty()) pn.inputs["value"] = t;
            }
        }
        for (const auto& inner_id : inner.order) {
            const NodeDecl* idecl = inner.find_decl(inner.nodes.at(inner_id).type, reg);
            if (idecl && idecl->subgraph) inline_instance(child, inner_id, *idecl);
            else add_plain(child, inner_id);
        }
        for (const auto& [name, ref] : inner.interface->outputs) {
            const auto t = translate(child, ref);
            if (!t.empty()) out.instance_outputs[s.prefix + id + "." + name] = t.front();
        }
    }
};

}  // namespace

bool FlatGraph::translate(const PortRef& ref, PortRef& t) const {
    if (auto it = instance_outputs.find(ref.str()); it != instance_outputs.end()) {
        t = it->second;
        return true;
    }
    if (!doc.nodes.count(ref.node)) return false;
    t = ref;
    return true;
}

bool has_subgraphs(const GraphDocument& doc, const Registry& reg) {
    for (const auto& [id, n] : doc.nodes)
        if (const NodeDecl* d = doc.find_decl(n.type, reg); d && d->subgraph) return true;
    return false;
}

void flatten_graph(const GraphDocument& doc, const Registry& reg, FlatGraph& out) {
    out.doc = GraphDocument{};
    out.doc.base_dir = doc.base_dir;
    out.doc.source_name = doc.source_name;
    out.doc.local_types = doc.local_types;
    Flattener f{reg, out, {}};
    Flattener::Scope top{&doc, "", nullptr, nullptr};
    for (const auto& id : doc.order) {
        const NodeDecl* d = doc.find_decl(doc.nodes.at(id).type, reg);
        if (d && d->subgraph) f.inline_instance(top, id, *d);
        else f.add_plain(top, id);
    }
    for (const auto& [name, ref] : doc.outputs) {
        PortRef t;
        if (out.translate(ref, t)) out.doc.outputs[name] = t;
    }
}

}  // namespace matgraph
