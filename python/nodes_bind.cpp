// matgraph — python/nodes_bind.cpp: the node declarations as data, and run_node (one node on arrays).
#include <pybind11/stl.h>

#include "graph/evaluator.h"
#include "graph/registry.h"
#include "python/bind.h"

namespace matgraph::pybind {
namespace {

/// Every declaration as plain dicts (declaration_to_json's, the one writer); matgraph/nodes.py turns them
/// into NodeInfo objects.
py::list declarations() {
    py::list all;
    const Registry& reg = Registry::global();
    for (const auto& name : reg.type_names()) all.append(json_to_python(declaration_to_json(*reg.find(name))));
    return all;
}

/// Runs one node through matgraph::run_node (graph/evaluator.h). A list input takes a Python list (or tuple)
/// of values, other inputs one value; None leaves an input unconnected.
py::dict run_node(const std::string& type, const py::dict& inputs, const py::dict& parameters, int threads,
                  const py::object& progress, const py::object& cancel) {
    const NodeDecl* d = Registry::global().find(type);
    if (!d) raise("GraphError", "run_node: unknown node type '" + type + "' (matgraph.nodes() lists them)");
    std::map<std::string, std::vector<Value>> ins;
    for (auto [k, v] : inputs) {
        const std::string port = py::str(k);
        const PortDecl* pd = d->find_input(port);
        if (!pd) raise("GraphError", "run_node: node type '" + type + "' has no input '" + port + "'");
        if (v.is_none()) continue;
        auto& slot = ins[port];
        if (pd->list) {
            if (!py::isinstance<py::list>(v) && !py::isinstance<py::tuple>(v))
                raise_type("input '" + port + "': a list input takes a list of values (" + pd->type + ")");
            size_t i = 0;
            for (auto item : v.cast<py::sequence>())
                slot.push_back(python_to_value(item, pd->type, "input '" + port + "' element " + std::to_string(i++)));
        } else {
            slot.push_back(python_to_value(v, pd->type, "input '" + port + "'"));
        }
    }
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
    EvalResults outs;
    EvalReport report;
    const bool cancelled = run_cancellable(
        [&](const std::atomic<bool>& flag, Progress& p) {
            EvalOptions opt;
            opt.threads = threads;
            opt.cancel = &flag;
            opt.progress = [&p, &type](const ProgressEvent& e) { p.report(e.done, e.total, type); };
            report = matgraph::run_node(type, ins, params, outs, opt, Registry::global(),
                                        std::filesystem::current_path());
        },
        progress, cancel);
    if (cancelled || report.cancelled) raise("CancelledError", "run_node: cancelled");
    if (!report.ok) {
        for (const auto& n : report.nodes)
            if (n.id == type && !n.error.empty() && n.error.rfind("skipped", 0) != 0)
                raise_node("node '" + type + "': " + n.error, type, port_named_in(n.error));
        std::string msg = "run_node:";
        for (const auto& e : report.errors) msg += " " + e;
        raise("GraphError", msg);
    }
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
