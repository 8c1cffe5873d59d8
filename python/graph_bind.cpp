// matgraph — python/graph_bind.cpp: matgraph._matgraph.Graph, a GraphEditor (graph/edit.h: every edit checked
// against the declarations, undo/redo) with an evaluator (and so its cache). The node handles and attribute
// sugar live in matgraph/graph.py; every check is the editor's, and a refused edit raises GraphError (or
// ParameterError for a parameter's value) with the editor's message, leaving the graph unchanged.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cctype>

#include "graph/document.h"
#include "graph/edit.h"
#include "graph/evaluator.h"
#include "graph/registry.h"
#include "python/bind.h"

namespace matgraph::pybind {
namespace {

void check(const EditResult& r, const char* cls = "GraphError") {
    if (!r.ok) raise(cls, r.error);
}

// A parameter edit refused for its value (or an unknown parameter) is a ParameterError; one on a missing
// node a GraphError.
void check_param_edit(const EditResult& r) {
    if (!r.ok) raise(r.error.rfind("no node", 0) == 0 ? "GraphError" : "ParameterError", r.error);
}

class PyGraph {
public:
    PyGraph() {
        GraphDocument doc;
        doc.base_dir = std::filesystem::current_path();
        editor_ = std::make_unique<GraphEditor>(std::move(doc));
    }
    PyGraph(const PyGraph&) = delete;
    PyGraph& operator=(const PyGraph&) = delete;

    static std::unique_ptr<PyGraph> load(const std::filesystem::path& file) {
        auto g = std::make_unique<PyGraph>();
        std::string error;
        if (!GraphEditor::load(file, *g->editor_, error)) raise_classified("GraphError", error);
        return g;
    }
    static std::unique_ptr<PyGraph> from_json(const std::string& text, const std::filesystem::path& base_dir) {
        auto g = std::make_unique<PyGraph>();
        GraphDocument doc;
        std::string error;
        if (!parse_graph(text, std::filesystem::absolute(base_dir), doc, error)) raise("GraphError", error);
        g->editor_ = std::make_unique<GraphEditor>(std::move(doc));
        return g;
    }

    // ---- edit groups: several edits as one undo step (an add with its connections, a list assignment) ----
    // The edits go to a scratch editor over a copy of the document, which checks each; end_group(true)
    // commits the result to the real editor as one step, end_group(false) drops it.
    void begin_group() {
        if (group_depth_++ > 0) return;
        outer_ = std::move(editor_);
        editor_ = std::make_unique<GraphEditor>(outer_->document());
    }
    void end_group(bool commit) {
        if (group_depth_ == 0) raise("GraphError", "end_group without begin_group");
        if (--group_depth_ > 0) return;
        std::unique_ptr<GraphEditor> scratch = std::move(editor_);
        editor_ = std::move(outer_);
        if (!commit || !scratch->can_undo()) return;
        const GraphDocument& result = scratch->document();
        check(editor_->modify([&](GraphDocument& d, std::string&) {
            d = result;
            return true;
        }));
    }

    std::string add(const std::string& type, std::string id, const py::dict& params) {
        if (id.empty()) id = fresh_id(type);
        nlohmann::json j = nlohmann::json::object();
        const NodeDecl* d = find_decl(type);
        for (auto [k, v] : params) {
            const std::string name = py::str(k);
            const ParamDecl* pd = d ? d->find_param(name) : nullptr;
            j[name] = param_json(pd, v, name);
        }
        const EditResult r = editor_->add_node(type, id, j);
        if (!r.ok) raise(r.error.find("parameter '") != std::string::npos ? "ParameterError" : "GraphError", r.error);
        return id;
    }

    // A numpy array as a held_image node (graph/document.h): shared, not copied. Adding to an existing
    // held_image node replaces its image and keeps the connections from it.
    std::string add_array(const std::string& id, const py::handle& array) {
        ImagePtr img = array_to_image(array, "add_array('" + id + "')");
        const auto& nodes = editor_->document().nodes;
        auto it = nodes.find(id);
        if (it != nodes.end() && it->second.type != "held_image")
            raise("GraphError", "add_array: node '" + id + "' already exists (" + it->second.type + ")");
        const bool exists = it != nodes.end();
        begin_group();
        try {
            if (!exists) check(editor_->add_node("held_image", id));
            check(editor_->modify([&](GraphDocument& d, std::string&) {
                d.add_held_image(id, img);
                return true;
            }));
        } catch (...) {
            end_group(false);
            throw;
        }
        end_group(true);
        return id;
    }

    void set_param(const std::string& node, const std::string& param, const py::handle& value) {
        const NodeInstance& n = node_ref(node, "set");
        const NodeDecl* d = find_decl(n.type);
        check_param_edit(editor_->set_param(node, param, param_json(d ? d->find_param(param) : nullptr, value, param)));
    }
    // "node.param=value" with the value parsed per the parameter's declaration, as the CLI's --set does.
    void set_from_string(const std::string& assignment) {
        const EditResult r = editor_->modify([&](GraphDocument& d, std::string& error) {
            return set_param_from_string(d, assignment, error);
        });
        if (!r.ok) raise(r.error.find("no node") != std::string::npos ? "GraphError" : "ParameterError", r.error);
    }
    void reset_param(const std::string& node, const std::string& param) {
        check_param_edit(editor_->reset_param(node, param));
    }

    py::object get_param(const std::string& node, const std::string& param) {
        const NodeInstance& n = node_ref(node, "get");
        const NodeDecl* d = find_decl(n.type);
        const ParamDecl* pd = d ? d->find_param(param) : nullptr;
        if (!pd) raise("ParameterError", "node '" + node + "' has no parameter '" + param + "'");
        auto it = n.params.find(param);
        return json_to_python(it != n.params.end() ? *it : pd->default_value);
    }

    void connect(const std::string& from, const std::string& to_node, const std::string& to_port, int list_index) {
        // The editor accepts a source port its node lacks (validate reports it later); a Python edit names it
        // at once.
        PortRef ref;
        const auto& nodes = editor_->document().nodes;
        if (parse_port_ref(from, ref) && !ref.is_interface()) {
            auto it = nodes.find(ref.node);
            if (it != nodes.end() && output_type(editor_->document(), it->second, ref.port).empty())
                raise("GraphError", "connect: node '" + ref.node + "' (" + it->second.type + ") has no output '" +
                                        ref.port + "'");
        }
        check(editor_->connect(from, to_node, to_port, list_index));
    }
    void disconnect(const std::string& to_node, const std::string& to_port, int list_index) {
        check(editor_->disconnect(to_node, to_port, list_index));
    }
    void remove(const std::string& id) { check(editor_->remove_node(id)); }
    void rename(const std::string& id, const std::string& new_id) { check(editor_->rename_node(id, new_id)); }
    void set_output(const std::string& name, const std::string& from) { check(editor_->set_output(name, from)); }
    std::vector<std::string> undo() { return checked(editor_->undo()); }
    std::vector<std::string> redo() { return checked(editor_->redo()); }

    py::dict evaluate(const std::vector<std::string>& wanted_in, int threads, const py::object& progress,
                      const py::object& cancel) {
        const GraphDocument& doc = editor_->document();
        std::vector<std::string> wanted = wanted_in;
        if (wanted.empty())
            for (const auto& [name, ref] : doc.outputs) wanted.push_back(ref.str());
        if (wanted.empty()) raise("GraphError", "evaluate: name the outputs to compute (the graph has no outputs)");
        for (const auto& w : wanted) {
            PortRef ref;
            if (!parse_port_ref(w, ref)) raise("GraphError", "evaluate: '" + w + "' is not node.port");
            node_ref(ref.node, "evaluate");
        }
        EvalResults results;
        EvalReport report;
        const bool cancelled = run_cancellable(
            [&](const std::atomic<bool>& flag, Progress& p) {
                EvalOptions opt;
                opt.threads = threads;
                opt.cancel = &flag;
                opt.progress = [&p](const ProgressEvent& e) { p.report(e.done, e.total, e.node ? e.node->id : ""); };
                report = evaluator_->evaluate(doc, wanted, results, opt);
            },
            progress, cancel);
        last_report_ = report;
        if (cancelled || report.cancelled) raise("CancelledError", "evaluate: cancelled");
        if (!report.ok && report.nodes.empty()) raise_validation(report.errors);  // it validates first, runs nothing
        if (!report.ok) {
            for (const auto& n : report.nodes)
                if (!n.error.empty() && n.error.rfind("skipped", 0) != 0)
                    raise_node("node '" + n.id + "' (" + n.type + "): " + n.error, n.id, port_named_in(n.error));
            raise_validation(report.errors, "evaluate failed:");
        }
        py::dict out;
        for (const auto& w : wanted) {
            auto it = results.find(w);
            if (it != results.end()) out[py::str(w)] = value_to_python(it->second);
        }
        return out;
    }

    std::vector<std::string> validate() const { return editor_->validate(); }
    std::string to_json() const {
        check_no_held("to_json");
        return graph_to_json(editor_->document()).dump(2);
    }
    void save(const std::filesystem::path& file) const {
        check_no_held("save");
        std::string error;
        if (!editor_->save(file, error)) raise_classified("GraphError", error);
    }
    std::vector<std::string> node_ids() const {
        std::vector<std::string> ids;
        for (const auto& [id, n] : editor_->document().nodes) ids.push_back(id);
        return ids;
    }
    std::string node_type(const std::string& id) const { return node_ref(id, "node").type; }
    py::dict node_params(const std::string& id) const {
        return json_to_python(node_ref(id, "node").params).cast<py::dict>();
    }
    /// port -> "node.port", or a list of them for a list input.
    py::dict node_inputs(const std::string& id) const {
        py::dict m;
        for (const auto& [port, b] : node_ref(id, "node").inputs) {
            if (b.list) {
                py::list l;
                for (const auto& r : b.sources) l.append(r.str());
                m[py::str(port)] = l;
            } else if (!b.sources.empty()) {
                m[py::str(port)] = b.sources.front().str();
            }
        }
        return m;
    }
    std::map<std::string, std::string> outputs() const {
        std::map<std::string, std::string> m;
        for (const auto& [name, ref] : editor_->document().outputs) m[name] = ref.str();
        return m;
    }
    /// The declaration of `type` as declaration_to_json gives it: a registered type, a "graph:FILE" type this
    /// graph uses, or a "graph:FILE" resolved against the graph's folder.
    py::object decl(const std::string& type) const {
        if (const NodeDecl* d = find_decl(type)) return json_to_python(declaration_to_json(*d));
        if (type.rfind("graph:", 0) == 0) {
            std::filesystem::path file(type.substr(6));
            if (file.is_relative()) file = editor_->document().base_dir / file;
            std::shared_ptr<const NodeDecl> d;
            std::string error;
            if (!load_subgraph_decl(file, type, d, error)) raise_classified("GraphError", error);
            return json_to_python(declaration_to_json(*d));
        }
        raise("GraphError", "unknown node type '" + type + "' (matgraph.nodes() lists them)");
    }
    std::vector<std::string> downstream(const std::string& id) const {
        node_ref(id, "downstream");
        return editor_->downstream(id);
    }
    bool can_undo() const { return editor_->can_undo(); }
    bool can_redo() const { return editor_->can_redo(); }
    void clear_cache() { evaluator_->clear_cache(); }
    std::filesystem::path base_dir() const { return editor_->document().base_dir; }
    std::vector<std::string> warnings() const { return editor_->document().warnings; }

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
    static std::vector<std::string> checked(const EditResult& r) {
        check(r);
        return r.invalidated;
    }
    const NodeInstance& node_ref(const std::string& id, const char* what) const {
        const auto& nodes = editor_->document().nodes;
        auto it = nodes.find(id);
        if (it == nodes.end()) raise("GraphError", std::string(what) + ": no node '" + id + "'");
        return it->second;
    }
    const NodeDecl* find_decl(const std::string& type) const { return editor_->document().find_decl(type); }
    void check_no_held(const char* what) const {
        for (const auto& [id, n] : editor_->document().nodes)
            if (!n.held.empty())
                raise("GraphError", std::string(what) + ": node '" + id +
                                        "' holds a numpy array, which a graph file cannot carry; write it with "
                                        "save_image and load it with load_image instead");
    }
    // A Python value as a parameter's JSON; integers given to float parameters become floats. The editor
    // checks the value against the declaration.
    static nlohmann::json param_json(const ParamDecl* pd, const py::handle& v, const std::string& name) {
        nlohmann::json j = python_to_json(v, "parameter '" + name + "'");
        if (pd && pd->type == params::float_ && j.is_number_integer()) j = j.get<double>();
        return j;
    }
    std::string fresh_id(const std::string& type) const {
        std::string base = type;
        if (base.rfind("graph:", 0) == 0) base = std::filesystem::path(base.substr(6)).stem().string();
        for (char& c : base)
            if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
        const auto& nodes = editor_->document().nodes;
        for (int i = 1;; ++i)
            if (!nodes.count(base + std::to_string(i))) return base + std::to_string(i);
    }

    std::unique_ptr<GraphEditor> editor_;
    std::unique_ptr<GraphEditor> outer_;  // the real editor while a group edits a scratch copy
    int group_depth_ = 0;
    std::unique_ptr<Evaluator> evaluator_ = std::make_unique<Evaluator>();
    EvalReport last_report_;
};

}  // namespace

void bind_graph(py::module_& m) {
    py::class_<PyGraph>(m, "Graph", "A GraphEditor with its evaluator and result cache (see matgraph.Graph).")
        .def(py::init<>())
        .def_static("load", &PyGraph::load, py::arg("file"))
        .def_static("from_json", &PyGraph::from_json, py::arg("text"), py::arg("base_dir") = std::filesystem::path("."))
        .def("begin_group", &PyGraph::begin_group)
        .def("end_group", &PyGraph::end_group, py::arg("commit"))
        .def("add", &PyGraph::add, py::arg("type"), py::arg("id") = "", py::arg("params") = py::dict())
        .def("add_array", &PyGraph::add_array, py::arg("id"), py::arg("array"))
        .def("set_param", &PyGraph::set_param)
        .def("set_from_string", &PyGraph::set_from_string, py::arg("assignment"))
        .def("reset_param", &PyGraph::reset_param)
        .def("get_param", &PyGraph::get_param)
        .def("connect", &PyGraph::connect, py::arg("source"), py::arg("node"), py::arg("port"),
             py::arg("list_index") = -1)
        .def("disconnect", &PyGraph::disconnect, py::arg("node"), py::arg("port"), py::arg("list_index") = -1)
        .def("remove", &PyGraph::remove)
        .def("rename", &PyGraph::rename)
        .def("set_output", &PyGraph::set_output)
        .def("undo", &PyGraph::undo)
        .def("redo", &PyGraph::redo)
        .def_property_readonly("can_undo", &PyGraph::can_undo)
        .def_property_readonly("can_redo", &PyGraph::can_redo)
        .def("evaluate", &PyGraph::evaluate, py::arg("outputs"), py::arg("threads") = 0,
             py::arg("progress") = py::none(), py::arg("cancel") = py::none())
        .def("validate", &PyGraph::validate)
        .def("to_json", &PyGraph::to_json)
        .def("save", &PyGraph::save, py::arg("file"))
        .def("node_ids", &PyGraph::node_ids)
        .def("node_type", &PyGraph::node_type)
        .def("node_params", &PyGraph::node_params)
        .def("node_inputs", &PyGraph::node_inputs)
        .def("outputs", &PyGraph::outputs)
        .def("decl", &PyGraph::decl, py::arg("type"))
        .def("downstream", &PyGraph::downstream, py::arg("node"))
        .def("clear_cache", &PyGraph::clear_cache)
        .def_property_readonly("base_dir", &PyGraph::base_dir)
        .def_property_readonly("warnings", &PyGraph::warnings)
        .def_property_readonly("report", &PyGraph::report);
}

}  // namespace matgraph::pybind
