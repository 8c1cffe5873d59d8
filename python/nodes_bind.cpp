// matgraph — python/nodes_bind.cpp: the node declarations as data, and run_node (one node on arrays).
#include <pybind11/stl.h>

#include <tbb/task_arena.h>

#include "graph/registry.h"
#include "python/bind.h"

namespace matgraph::pybind {
namespace {

py::dict port_dict(const PortDecl& p) {
    py::dict d;
    d["name"] = p.name;
    d["type"] = p.type;
    d["doc"] = p.doc;
    d["optional"] = p.optional;
    return d;
}

py::dict param_dict(const ParamDecl& p) {
    py::dict d;
    d["name"] = p.name;
    d["type"] = p.type;
    d["default"] = json_to_python(p.default_value);
    d["min"] = p.min ? py::object(py::float_(*p.min)) : py::object(py::none());
    d["max"] = p.max ? py::object(py::float_(*p.max)) : py::object(py::none());
    d["choices"] = py::cast(p.choices);
    d["doc"] = p.doc;
    return d;
}

/// Every declaration as plain dicts; matgraph/nodes.py turns them into NodeInfo objects.
py::list declarations() {
    py::list all;
    const Registry& reg = Registry::global();
    for (const auto& name : reg.type_names()) {
        const NodeDecl& d = *reg.find(name);
        py::dict n;
        n["type"] = d.type_name;
        n["category"] = d.category;
        n["doc"] = d.doc;
        py::list ins, outs, ps;
        for (const auto& p : d.inputs) ins.append(port_dict(p));
        for (const auto& p : d.outputs) outs.append(port_dict(p));
        for (const auto& p : d.params) ps.append(param_dict(p));
        n["inputs"] = ins;
        n["outputs"] = outs;
        n["params"] = ps;
        all.append(n);
    }
    return all;
}

py::dict run_node(const std::string& type, const py::dict& inputs, const py::dict& parameters, int threads,
                  const py::object& progress, const py::object& cancel) {
    const NodeDecl* d = Registry::global().find(type);
    if (!d) raise("GraphError", "run_node: unknown node type '" + type + "' (matgraph.nodes() lists them)");
    std::map<std::string, Value> ins;
    for (auto [k, v] : inputs) {
        const std::string port = py::str(k);
        const PortDecl* pd = d->find_input(port);
        if (!pd) raise("GraphError", "run_node: node type '" + type + "' has no input '" + port + "'");
        if (v.is_none()) continue;
        ins[port] = python_to_value(v, pd->type, "input '" + port + "'");
    }
    for (const auto& in : d->inputs)
        if (!in.optional && !ins.count(in.name))
            raise("GraphError", "run_node: node type '" + type + "' needs input '" + in.name + "' (" + in.type + ")");
    nlohmann::json params = nlohmann::json::object();
    for (auto [k, v] : parameters) {
        const std::string name = py::str(k);
        const ParamDecl* pd = d->find_param(name);
        if (!pd) raise("ParameterError", "run_node: node type '" + type + "' has no parameter '" + name + "'");
        nlohmann::json j = python_to_json(v, "parameter '" + name + "'");
        if (pd->type == params::float_ && j.is_number_integer()) j = j.get<double>();
        const std::string why = check_param_value(*pd, j);
        if (!why.empty()) raise("ParameterError", "run_node: parameter '" + name + "' " + why);
        params[name] = j;
    }
    bool ok = false;
    std::string error;
    std::map<std::string, Value> outs;
    const bool cancelled = run_cancellable(
        [&](const std::atomic<bool>& flag, Progress& p) {
            NodeContext ctx(*d, type, std::move(ins), params, std::filesystem::current_path(), &flag);
            try {
                tbb::task_arena arena(threads > 0 ? threads : tbb::this_task_arena::max_concurrency());
                arena.execute([&] { ok = d->kernel(ctx); });
            } catch (const std::exception& e) {
                ctx.fail(std::string("internal error: ") + e.what());
                ok = false;
            }
            error = ctx.error();
            outs = std::move(ctx.outputs());
            p.report(1, 1, type);
        },
        progress, cancel);
    if (cancelled) raise("CancelledError", "run_node: cancelled");
    if (!ok) raise_node("node '" + type + "': " + error, type, port_named_in(error));
    py::dict out;
    for (const auto& [name, v] : outs) out[py::str(name)] = value_to_python(v);
    return out;
}

}  // namespace

void bind_nodes(py::module_& m) {
    m.def("declarations", &declarations, "Every registered node declaration as dicts.");
    m.def("run_node", &run_node, py::arg("type"), py::arg("inputs") = py::dict(), py::arg("params") = py::dict(),
          py::arg("threads") = 0, py::arg("progress") = py::none(), py::arg("cancel") = py::none());
    m.def("load_plugins", [](const std::string& path) {
        std::vector<std::string> errors;
        if (!Registry::global().load_plugins(path, errors)) {
            std::string msg;
            for (const auto& e : errors) msg += (msg.empty() ? "" : "\n") + e;
            raise_classified("Error", msg);
        }
    }, py::arg("path"));
}

}  // namespace matgraph::pybind
