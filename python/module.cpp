// matgraph — python/module.cpp: the pybind11 module `matgraph`.
// Graphs load, take parameters and evaluate with the GIL released; images come back as float32 numpy arrays
// (height x width x channels) and numpy arrays are accepted as images by run_node. Errors that the C++ side
// returns as values become matgraph.Error exceptions here, naming the node, port or file as in C++.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <tbb/task_arena.h>

#include "graph/memory.h"
#include "graph/document.h"
#include "graph/evaluator.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "render/material.h"

namespace py = pybind11;
using namespace matgraph;

namespace {

py::object g_error;  // matgraph.Error

[[noreturn]] void raise(const std::string& message) {
    PyErr_SetString(g_error.ptr(), message.c_str());
    throw py::error_already_set();
}

py::array_t<float> image_to_numpy(const OIIO::ImageBuf& img) {
    const auto& spec = img.spec();
    py::array_t<float> out({spec.height, spec.width, spec.nchannels});
    img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, out.mutable_data());
    return out;
}

ImagePtr numpy_to_image(const py::array& any, const std::string& what) {
    py::array_t<float, py::array::c_style | py::array::forcecast> a(any);
    if (a.ndim() != 2 && a.ndim() != 3) raise(what + ": expects a 2-D (h, w) or 3-D (h, w, c) array");
    const int h = int(a.shape(0)), w = int(a.shape(1)), c = a.ndim() == 3 ? int(a.shape(2)) : 1;
    if (h <= 0 || w <= 0 || c <= 0) raise(what + ": empty array");
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT));
    img->set_pixels(img->roi(), OIIO::TypeDesc::FLOAT, a.data());
    return img;
}

py::object value_to_python(const Value& v) {
    if (auto img = v.shared<OIIO::ImageBuf>()) return image_to_numpy(*img);
    if (auto* f = v.get<float>()) return py::float_(*f);
    if (auto* i = v.get<int64_t>()) return py::int_(*i);
    if (auto* b = v.get<bool>()) return py::bool_(*b);
    if (auto* s = v.get<std::string>()) return py::str(*s);
    if (auto* c = v.get<Color3>()) return py::make_tuple((*c)[0], (*c)[1], (*c)[2]);
    if (auto* m = v.get<render::Material>()) return py::cast(*m);
    if (auto* c = v.get<Curve>()) {
        py::list pts;
        for (const auto& p : c->points) pts.append(py::make_tuple(p.x, p.y));
        return pts;
    }
    return py::none();
}

nlohmann::json python_to_json(const py::handle& h) {
    if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
    if (py::isinstance<py::int_>(h)) return h.cast<int64_t>();
    if (py::isinstance<py::float_>(h)) return h.cast<double>();
    if (py::isinstance<py::str>(h)) return h.cast<std::string>();
    if (py::isinstance<py::sequence>(h)) {
        nlohmann::json arr = nlohmann::json::array();
        for (auto item : h.cast<py::sequence>()) arr.push_back(python_to_json(item));
        return arr;
    }
    raise("cannot use a value of Python type '" + std::string(py::str(h.get_type().attr("__name__"))) +
          "' as a parameter");
}

/// A graph document plus its evaluator (and so its cache): re-evaluating after set() reruns only what changed.
class PyGraph {
public:
    explicit PyGraph(GraphDocument doc) : doc_(std::move(doc)) {}

    static PyGraph load(const std::filesystem::path& file) {
        GraphDocument doc;
        std::string error;
        if (!read_graph(file, doc, error)) raise(error);
        return PyGraph(std::move(doc));
    }
    static PyGraph from_json(const std::string& text, const std::filesystem::path& base_dir) {
        GraphDocument doc;
        std::string error;
        if (!parse_graph(text, base_dir, doc, error)) raise(error);
        return PyGraph(std::move(doc));
    }

    void set(const std::string& node_param, const py::handle& value) {
        PortRef ref;
        if (!parse_port_ref(node_param, ref)) raise("set('" + node_param + "'): expects 'node.param'");
        auto it = doc_.nodes.find(ref.node);
        if (it == doc_.nodes.end()) raise("set('" + node_param + "'): no node '" + ref.node + "'");
        const NodeDecl* d = Registry::global().find(it->second.type);
        const ParamDecl* pd = d ? d->find_param(ref.port) : nullptr;
        if (!pd) raise("set('" + node_param + "'): node '" + ref.node + "' has no parameter '" + ref.port + "'");
        nlohmann::json j = python_to_json(value);
        if (pd->type == params::float_ && j.is_number_integer()) j = j.get<double>();
        const std::string why = check_param_value(*pd, j);
        if (!why.empty()) raise("set('" + node_param + "'): parameter '" + ref.port + "' " + why);
        it->second.params[ref.port] = j;
    }

    py::dict evaluate(const std::vector<std::string>& outputs, int threads) {
        EvalResults results;
        EvalReport report;
        {
            py::gil_scoped_release release;
            EvalOptions opt;
            opt.threads = threads;
            report = evaluator_->evaluate(doc_, outputs, results, opt);
        }
        last_report_ = report;
        if (!report.ok) {
            std::string msg;
            for (const auto& e : report.errors) msg += (msg.empty() ? "" : "\n") + e;
            raise(msg.empty() ? "evaluation failed" : msg);
        }
        py::dict out;
        for (const auto& [name, v] : results) out[py::str(name)] = value_to_python(v);
        return out;
    }

    std::vector<std::string> validate() const { return validate_graph(doc_); }
    std::string to_json() const { return graph_to_json(doc_).dump(2); }
    std::vector<std::string> node_ids() const {
        std::vector<std::string> ids;
        for (const auto& [id, n] : doc_.nodes) ids.push_back(id);
        return ids;
    }
    py::dict report() const {
        py::dict r;
        r["ok"] = last_report_.ok;
        r["kernel_calls"] = last_report_.kernel_calls;
        r["cache_hits"] = last_report_.cache_hits;
        r["seconds"] = last_report_.seconds;
        py::list nodes;
        for (const auto& n : last_report_.nodes) {
            py::dict d;
            d["id"] = n.id;
            d["type"] = n.type;
            d["seconds"] = n.seconds;
            d["cache_hit"] = n.cache_hit;
            d["error"] = n.error;
            nodes.append(d);
        }
        r["nodes"] = nodes;
        return r;
    }

private:
    GraphDocument doc_;
    std::unique_ptr<Evaluator> evaluator_ = std::make_unique<Evaluator>();  // owns a mutex: keep PyGraph movable
    EvalReport last_report_;
};

/// Runs one node directly: numpy arrays (or materials, floats, strings) as inputs, a dict of parameters.
py::dict run_node_py(const std::string& type, const py::dict& inputs, const py::dict& parameters, int threads) {
    const NodeDecl* d = Registry::global().find(type);
    if (!d) raise("unknown node type '" + type + "'");
    std::map<std::string, std::vector<Value>> ins;
    for (auto [k, v] : inputs) {
        const std::string port = k.cast<std::string>();
        const PortDecl* pd = d->find_input(port);
        if (!pd) raise("node type '" + type + "' has no input '" + port + "'");
        auto& slot = ins[port];
        if (pd->type == types::image) slot.push_back(make_image(numpy_to_image(py::reinterpret_borrow<py::array>(v), "input '" + port + "'")));
        else if (pd->type == types::float_) slot.push_back(make_float(v.cast<float>()));
        else if (pd->type == types::int_) slot.push_back(make_int(v.cast<int64_t>()));
        else if (pd->type == types::string) slot.push_back(make_string(v.cast<std::string>()));
        else if (pd->type == nodes::kMaterialType) slot.push_back(nodes::make_material(v.cast<render::Material>()));
        else raise("input '" + port + "' of type " + pd->type + " cannot be given from Python");
    }
    for (const auto& in : d->inputs)
        if (!in.optional && !ins.count(in.name)) raise("node type '" + type + "': missing required input '" + in.name + "'");
    nlohmann::json params = nlohmann::json::object();
    for (auto [k, v] : parameters) {
        const std::string name = k.cast<std::string>();
        const ParamDecl* pd = d->find_param(name);
        if (!pd) raise("node type '" + type + "' has no parameter '" + name + "'");
        nlohmann::json j = python_to_json(v);
        if (pd->type == params::float_ && j.is_number_integer()) j = j.get<double>();
        const std::string why = check_param_value(*pd, j);
        if (!why.empty()) raise("parameter '" + name + "' " + why);
        params[name] = j;
    }
    EvalResults results;
    EvalReport report;
    {
        py::gil_scoped_release release;
        EvalOptions opt;
        opt.threads = threads;
        report = matgraph::run_node(type, ins, params, results, opt, Registry::global(), std::filesystem::current_path());
    }
    if (!report.ok) {
        std::string msg;
        for (const auto& e : report.errors) msg += (msg.empty() ? "" : "\n") + e;
        raise(msg);
    }
    py::dict out;
    for (const auto& [name, v] : results) out[py::str(name)] = value_to_python(v);
    return out;
}

py::list node_list() {
    py::list all;
    const Registry& reg = Registry::global();
    for (const auto& name : reg.type_names()) {
        const NodeDecl& d = *reg.find(name);
        py::dict n;
        n["type"] = d.type_name;
        n["category"] = d.category;
        n["doc"] = d.doc;
        auto ports = [](const std::vector<PortDecl>& ps) {
            py::list l;
            for (const auto& p : ps) l.append(py::dict(py::arg("name") = p.name, py::arg("type") = p.type,
                                                       py::arg("doc") = p.doc, py::arg("optional") = p.optional));
            return l;
        };
        n["inputs"] = ports(d.inputs);
        n["outputs"] = ports(d.outputs);
        py::list ps;
        for (const auto& p : d.params)
            ps.append(py::dict(py::arg("name") = p.name, py::arg("type") = p.type,
                               py::arg("default") = py::module_::import("json").attr("loads")(p.default_value.dump()),
                               py::arg("doc") = p.doc));
        n["params"] = ps;
        all.append(n);
    }
    return all;
}

py::object map_to_python(const render::Map& m) {
    if (m.image) return image_to_numpy(*m.image);
    return py::cast(m.constant);
}

}  // namespace

PYBIND11_MODULE(matgraph, m) {
    m.doc() = "matgraph: artist-friendly material design (node graphs, materials, previews, path tracing)";
    keep_freed_memory_for_reuse();  // see graph/memory.h; MATGRAPH_KEEP_FREED_MEMORY=0 opts out
    nodes::ensure_registered();
    g_error = py::exception<std::runtime_error>(m, "Error", PyExc_RuntimeError);
    {
        std::vector<std::string> errors;
        Registry::global().load_plugins_from_env(errors);
    }

    py::class_<render::Material>(m, "Material", "The maps of one material (SPEC section 2).")
        .def_property_readonly("diffuse", [](const render::Material& mt) { return map_to_python(mt.diffuse); })
        .def_property_readonly("height", [](const render::Material& mt) { return map_to_python(mt.height); })
        .def_property_readonly("specular_mask", [](const render::Material& mt) { return map_to_python(mt.specular_mask); })
        .def_property_readonly("fresnel", [](const render::Material& mt) { return map_to_python(mt.fresnel); })
        .def_property_readonly("rotation", [](const render::Material& mt) { return map_to_python(mt.rotation); })
        .def_property_readonly("index", [](const render::Material& mt) { return map_to_python(mt.index); })
        .def_property_readonly("specular_maps", [](const render::Material& mt) {
            py::list l;
            for (const auto& s : mt.specular_maps) l.append(map_to_python(s));
            return l;
        })
        .def_readwrite("depth", &render::Material::depth)
        .def_readwrite("specular_scale", &render::Material::specular_scale)
        .def("save", [](const render::Material& mt, const std::filesystem::path& dir) {
            std::string error;
            if (!render::save_material(mt, dir, error)) raise(error);
        }, py::arg("dir"), "Writes the material folder atomically.");

    m.def("load_material", [](const std::filesystem::path& dir) {
        render::Material mt;
        std::string error;
        if (!render::load_material(dir, mt, error)) raise(error);
        return mt;
    }, py::arg("dir"), "Reads a material folder.");

    py::class_<PyGraph>(m, "Graph", "A node graph with its result cache.")
        .def_static("load", &PyGraph::load, py::arg("file"), "Reads a graph file (paths relative to it).")
        .def_static("from_json", &PyGraph::from_json, py::arg("text"), py::arg("base_dir") = std::filesystem::path("."),
                    "Parses graph JSON text.")
        .def("set", &PyGraph::set, py::arg("node_param"), py::arg("value"),
             "Sets a parameter: g.set('height.blur', 2.0). Raises matgraph.Error on an unknown node or bad value.")
        .def("evaluate", &PyGraph::evaluate, py::arg("outputs") = std::vector<std::string>{}, py::arg("threads") = 0,
             "Evaluates the named outputs (default: the graph's outputs); returns {name: value}, images as numpy.")
        .def("validate", &PyGraph::validate, "Every problem in the graph (empty = valid).")
        .def("to_json", &PyGraph::to_json)
        .def_property_readonly("nodes", &PyGraph::node_ids)
        .def_property_readonly("report", &PyGraph::report, "The last evaluation's report.");

    m.def("run_node", &run_node_py, py::arg("type"), py::arg("inputs") = py::dict(), py::arg("params") = py::dict(),
          py::arg("threads") = 0, "Runs one node on numpy images; returns {output: value}.");
    m.def("nodes", &node_list, "Every registered node declaration.");
    m.def("load_plugins", [](const std::string& path) {
        std::vector<std::string> errors;
        if (!Registry::global().load_plugins(path, errors)) {
            std::string msg;
            for (const auto& e : errors) msg += (msg.empty() ? "" : "\n") + e;
            raise(msg);
        }
    }, py::arg("path"), "Loads plug-in libraries from ':'-separated folders.");
    m.attr("__version__") = "0.1.0";
}
