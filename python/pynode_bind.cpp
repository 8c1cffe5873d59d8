// matgraph — python/pynode_bind.cpp: node types defined in Python (matgraph.node). The declaration goes into
// the C++ registry like any other, so validation, the evaluator's scheduling and caching apply unchanged; the
// kernel takes the GIL only around the call into Python, so C++ nodes keep running in parallel. An exception
// in the callable becomes the node's error with the Python traceback.
#include <pybind11/stl.h>

#include <mutex>

#include "graph/registry.h"
#include "nodes/common.h"
#include "python/bind.h"

namespace matgraph::pybind {
namespace {

struct PythonNode {
    std::string signature;      // the declaration as JSON text: re-registering needs the same one
    PyObject* fn = nullptr;     // owned; never released (the registry lives until exit)
    std::mutex mutex;           // guards fn against a concurrent re-registration
};

std::mutex g_mutex;
std::map<std::string, std::shared_ptr<PythonNode>> g_nodes;

std::string format_python_error(py::error_already_set& e) {
    try {
        py::list lines = py::module_::import("traceback").attr("format_exception")(e.type(), e.value(), e.trace());
        std::string text;
        for (auto l : lines) text += py::str(l).cast<std::string>();
        while (!text.empty() && text.back() == '\n') text.pop_back();
        return text;
    } catch (...) {
        return e.what();
    }
}

bool python_kernel(const std::shared_ptr<PythonNode>& entry, NodeContext& ctx) {
    const NodeDecl& d = ctx.decl();
    if (!Py_IsInitialized()) return ctx.fail("Python node '" + d.type_name + "': Python is not running");
    py::gil_scoped_acquire gil;
    // Keep this worker thread's Python thread state instead of creating and deleting one per call.
    static thread_local bool keep_thread_state = (gil.inc_ref(), true);
    (void)keep_thread_state;
    try {
        py::object fn;
        {
            std::lock_guard<std::mutex> lock(entry->mutex);
            fn = py::reinterpret_borrow<py::object>(entry->fn);
        }
        py::dict kw;
        for (const auto& in : d.inputs) {
            if (in.list) {
                py::list values;
                for (const auto& v : ctx.input_list(in.name)) values.append(value_to_python(v));
                kw[py::str(in.name)] = values;
            } else {
                kw[py::str(in.name)] = ctx.has_input(in.name) ? value_to_python(ctx.input(in.name)) : py::none();
            }
        }
        for (size_t i = 0; i < d.params.size(); ++i)  // the graph's value, a connected value, or the default
            kw[py::str(d.params[i].name)] = json_to_python(ctx.param_value(i));
        py::object r = fn(**kw);
        if (d.outputs.size() == 1 && !py::isinstance<py::dict>(r)) {
            py::dict one;
            one[py::str(d.outputs[0].name)] = r;
            r = one;
        }
        if (!py::isinstance<py::dict>(r))
            return ctx.fail("Python node '" + d.type_name + "' returned " +
                            std::string(py::str(py::type::of(r).attr("__name__"))) + ", expected a dict of outputs");
        py::dict outs = r.cast<py::dict>();
        for (const auto& o : d.outputs) {
            if (!outs.contains(o.name)) return ctx.fail("output '" + o.name + "': the Python function did not return it");
            Value v = python_to_value(outs[py::str(o.name)], o.type, "output '" + o.name + "'");
            if (auto img = v.shared<OIIO::ImageBuf>(); img && !nodes::all_finite(*img))
                return ctx.fail("output '" + o.name + "': the Python function returned NaN or Inf values");
            ctx.set_output(o.name, std::move(v));
        }
        return true;
    } catch (py::error_already_set& e) {
        return ctx.fail("Python node '" + d.type_name + "' raised:\n" + format_python_error(e));
    }
}

void add_param(NodeDecl& d, const py::dict& p) {
    const std::string name = py::str(p["name"]), type = py::str(p["type"]), doc = py::str(p["doc"]);
    const py::object def = p["default"];
    auto num = [&](const char* key, double fallback) {
        return p.contains(key) && !p[key].is_none() ? p[key].cast<double>() : fallback;
    };
    try {
        if (type == params::float_) d.param_float(name, def.cast<double>(), num("min", -1e30), num("max", 1e30), doc);
        else if (type == params::int_)
            d.param_int(name, def.cast<int64_t>(), int64_t(num("min", -9e15)), int64_t(num("max", 9e15)), doc);
        else if (type == params::bool_) d.param_bool(name, def.cast<bool>(), doc);
        else if (type == params::string) d.param_string(name, def.cast<std::string>(), doc);
        else if (type == params::path) d.param_path(name, def.cast<std::string>(), doc);
        else if (type == params::enum_)
            d.param_enum(name, def.cast<std::string>(), p["choices"].cast<std::vector<std::string>>(), doc);
        else if (type == params::color3) d.param_color3(name, def.cast<Color3>(), doc);
        else if (type == params::vector3) d.param_vector3(name, def.cast<Vector3>(), doc);
        else raise("GraphError", "node: parameter '" + name + "' has unsupported type '" + type +
                                     "' (float, int, bool, string, path, enum, color3, vector3)");
    } catch (const py::cast_error&) {
        raise("GraphError", "node: parameter '" + name + "': default does not fit type '" + type + "'");
    }
    const std::string why = check_param_value(d.params.back(), d.params.back().default_value);
    if (!why.empty()) raise("GraphError", "node: parameter '" + name + "': default " + why);
}

/// Declares (or, with the same declaration, re-binds) a Python node type.
void register_python_node(const std::string& type, const std::string& category, const std::string& doc,
                          const std::vector<std::tuple<std::string, std::string, std::string, bool, bool>>& inputs,
                          const py::list& params, const std::vector<std::tuple<std::string, std::string, std::string>>& outputs,
                          const py::function& fn, const std::string& signature) {
    if (type.empty()) raise("GraphError", "node: the type name is empty");
    std::lock_guard<std::mutex> lock(g_mutex);
    if (auto it = g_nodes.find(type); it != g_nodes.end()) {
        if (it->second->signature != signature)
            raise("GraphError", "node: Python node type '" + type +
                                    "' is already registered with other inputs, parameters or outputs");
        std::lock_guard<std::mutex> fl(it->second->mutex);
        Py_XDECREF(it->second->fn);
        it->second->fn = fn.inc_ref().ptr();
        return;
    }
    if (Registry::global().find(type)) raise("GraphError", "node: type '" + type + "' is already a C++ node");
    if (outputs.empty()) raise("GraphError", "node: '" + type + "' declares no outputs");
    NodeDecl d(type, category, doc);
    for (const auto& [name, t, pdoc, optional, list] : inputs) {
        if (!TypeRegistry::global().has(t)) raise("GraphError", "node: input '" + name + "': unknown port type '" + t + "'");
        if (list) d.input_list(name, t, pdoc, optional);
        else d.input(name, t, pdoc, optional);
    }
    for (auto p : params) add_param(d, p.cast<py::dict>());
    for (const auto& [name, t, pdoc] : outputs) {
        if (!TypeRegistry::global().has(t)) raise("GraphError", "node: output '" + name + "': unknown port type '" + t + "'");
        d.output(name, t, pdoc);
    }
    auto entry = std::make_shared<PythonNode>();
    entry->signature = signature;
    entry->fn = fn.inc_ref().ptr();
    d.set_kernel([entry](NodeContext& ctx) { return python_kernel(entry, ctx); });
    Registry::global().add(std::move(d));
    g_nodes[type] = entry;
}

}  // namespace

void bind_python_nodes(py::module_& m) {
    m.def("register_python_node", &register_python_node, py::arg("type"), py::arg("category"), py::arg("doc"),
          py::arg("inputs"), py::arg("params"), py::arg("outputs"), py::arg("fn"), py::arg("signature"));
    m.def("is_python_node", [](const std::string& type) {
        std::lock_guard<std::mutex> lock(g_mutex);
        return g_nodes.count(type) > 0;
    });
}

}  // namespace matgraph::pybind
