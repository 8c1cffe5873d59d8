// matgraph — python/graph_bind.cpp: matgraph._matgraph.Graph, a graph document with its evaluator (and so its
// cache) and an undo history. The node handles, attribute sugar and save-with-Python-nodes live in
// matgraph/graph.py; this file keeps every check next to the C++ that knows the declarations.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cctype>
#include <mutex>
#include <set>

#include "graph/document.h"
#include "graph/evaluator.h"
#include "graph/registry.h"
#include "python/bind.h"

namespace matgraph::pybind {
namespace {

// ---- arrays as graph inputs: a node type whose kernel hands out an image held by the Python graph ----------
constexpr const char* kArrayNode = "python_array";

std::mutex g_arrays_mutex;
std::map<std::string, std::weak_ptr<const OIIO::ImageBuf>> g_arrays;  // key -> image owned by a PyGraph
uint64_t g_array_serial = 0;

const NodeRegistrar reg_array([] {
    return NodeDecl(kArrayNode, "python", "A numpy array given by Graph.add_array (exists only inside Python).")
        .param_string("key", "", "the array's handle in this Python session")
        .output("image", types::image, "the array as an image (float32 arrays are not copied)")
        .set_kernel([](NodeContext& ctx) {
            ImagePtr img;
            {
                std::lock_guard<std::mutex> lock(g_arrays_mutex);
                auto it = g_arrays.find(ctx.param_string("key"));
                if (it != g_arrays.end()) img = it->second.lock();
            }
            if (!img)
                return ctx.fail("parameter 'key': no array '" + ctx.param_string("key") +
                                "' in this session (a graph with add_array inputs runs only from the Python session "
                                "that added them)");
            ctx.set_output("image", make_image(img));
            return true;
        });
});

bool valid_id(const std::string& id) {
    if (id.empty()) return false;
    for (char c : id)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
    return true;
}

class PyGraph {
public:
    PyGraph() { doc_.base_dir = std::filesystem::current_path(); }
    ~PyGraph() {
        std::lock_guard<std::mutex> lock(g_arrays_mutex);
        for (const auto& [key, img] : arrays_) g_arrays.erase(key);
    }
    PyGraph(const PyGraph&) = delete;
    PyGraph& operator=(const PyGraph&) = delete;

    static std::unique_ptr<PyGraph> load(const std::filesystem::path& file) {
        auto g = std::make_unique<PyGraph>();
        std::string error;
        if (!read_graph(file, g->doc_, error)) raise_classified("GraphError", error);
        return g;
    }
    static std::unique_ptr<PyGraph> from_json(const std::string& text, const std::filesystem::path& base_dir) {
        auto g = std::make_unique<PyGraph>();
        std::string error;
        if (!parse_graph(text, base_dir, g->doc_, error)) raise("GraphError", error);
        return g;
    }

    std::string add(const std::string& type, std::string id, const py::dict& params) {
        const NodeDecl* d = Registry::global().find(type);
        if (!d) raise("GraphError", "add: unknown node type '" + type + "' (matgraph.nodes() lists them)");
        if (id.empty()) id = fresh_id(type);
        if (!valid_id(id)) raise("GraphError", "add: node id '" + id + "' must be letters, digits, '_' or '-'");
        if (doc_.nodes.count(id)) raise("GraphError", "add: there is already a node '" + id + "'");
        nlohmann::json checked = nlohmann::json::object();
        for (auto [k, v] : params) {
            const std::string name = py::str(k);
            checked[name] = checked_param(*d, id, name, v);
        }
        checkpoint();
        NodeInstance& n = doc_.add_node(id, type);
        n.params = std::move(checked);
        return id;
    }

    std::string add_array(std::string id, const py::handle& array) {
        ImagePtr img = array_to_image(array, "add_array('" + id + "')");
        std::string key;
        {
            std::lock_guard<std::mutex> lock(g_arrays_mutex);
            key = "array-" + std::to_string(++g_array_serial);
            g_arrays[key] = img;
        }
        arrays_[key] = img;
        py::dict p;
        p["key"] = key;
        if (doc_.nodes.count(id) && doc_.nodes[id].type == kArrayNode) {  // replace the array, keep connections
            checkpoint();
            doc_.nodes[id].params["key"] = key;
            return id;
        }
        return add(kArrayNode, std::move(id), p);
    }

    void set_param(const std::string& node, const std::string& param, const py::handle& value) {
        NodeInstance& n = node_ref(node, "set");
        const NodeDecl* d = Registry::global().find(n.type);
        nlohmann::json j = checked_param(*d, node, param, value);
        checkpoint();
        n.params[param] = std::move(j);
    }

    void reset_param(const std::string& node, const std::string& param) {
        NodeInstance& n = node_ref(node, "reset");
        const NodeDecl* d = Registry::global().find(n.type);
        if (!d || !d->find_param(param))
            raise("ParameterError", "reset: node '" + node + "' has no parameter '" + param + "'");
        checkpoint();
        n.params.erase(param);
    }

    py::object get_param(const std::string& node, const std::string& param) {
        NodeInstance& n = node_ref(node, "get");
        const NodeDecl* d = Registry::global().find(n.type);
        const ParamDecl* pd = d ? d->find_param(param) : nullptr;
        if (!pd) raise("ParameterError", "node '" + node + "' has no parameter '" + param + "'");
        auto it = n.params.find(param);
        return json_to_python(it != n.params.end() ? *it : pd->default_value);
    }

    void connect(const std::string& from, const std::string& to_node, const std::string& to_port) {
        PortRef ref;
        if (!parse_port_ref(from, ref)) raise("GraphError", "connect: '" + from + "' is not node.port");
        NodeInstance& src = node_ref(ref.node, "connect");
        NodeInstance& dst = node_ref(to_node, "connect");
        const NodeDecl* sd = Registry::global().find(src.type);
        const NodeDecl* dd = Registry::global().find(dst.type);
        const PortDecl* out = sd ? sd->find_output(ref.port) : nullptr;
        if (!out) raise("GraphError", "connect: node '" + ref.node + "' (" + src.type + ") has no output '" + ref.port + "'");
        const PortDecl* in = dd ? dd->find_input(to_port) : nullptr;
        if (!in) {
            if (dd && dd->find_param(to_port))
                raise("GraphError", "connect: '" + to_node + "." + to_port +
                                        "' is a parameter; parameters take connections from graph core v2 on");
            raise("GraphError", "connect: node '" + to_node + "' (" + dst.type + ") has no input '" + to_port + "'");
        }
        if (in->type != out->type)
            raise("GraphError", "connect: '" + from + "' is " + out->type + " but input '" + to_node + "." + to_port +
                                    "' takes " + in->type);
        if (ref.node == to_node || reaches(to_node, ref.node))
            raise("GraphError", "connect: '" + from + "' -> '" + to_node + "." + to_port + "' would make a cycle");
        checkpoint();
        dst.inputs[to_port] = ref;
    }

    void disconnect(const std::string& to_node, const std::string& to_port) {
        NodeInstance& n = node_ref(to_node, "disconnect");
        if (!n.inputs.count(to_port))
            raise("GraphError", "disconnect: input '" + to_node + "." + to_port + "' is not connected");
        checkpoint();
        n.inputs.erase(to_port);
    }

    void remove(const std::string& id) {
        node_ref(id, "remove");
        checkpoint();
        doc_.nodes.erase(id);
        for (auto& [nid, n] : doc_.nodes)
            std::erase_if(n.inputs, [&](const auto& kv) { return kv.second.node == id; });
        std::erase_if(doc_.outputs, [&](const auto& kv) { return kv.second.node == id; });
    }

    void rename(const std::string& id, const std::string& new_id) {
        node_ref(id, "rename");
        if (!valid_id(new_id)) raise("GraphError", "rename: node id '" + new_id + "' must be letters, digits, '_' or '-'");
        if (doc_.nodes.count(new_id)) raise("GraphError", "rename: there is already a node '" + new_id + "'");
        checkpoint();
        NodeInstance n = std::move(doc_.nodes[id]);
        doc_.nodes.erase(id);
        n.id = new_id;
        doc_.nodes[new_id] = std::move(n);
        for (auto& [nid, m] : doc_.nodes)
            for (auto& [port, ref] : m.inputs)
                if (ref.node == id) ref.node = new_id;
        for (auto& [name, ref] : doc_.outputs)
            if (ref.node == id) ref.node = new_id;
    }

    void set_output(const std::string& name, const std::string& from) {
        PortRef ref;
        if (!parse_port_ref(from, ref)) raise("GraphError", "set_output: '" + from + "' is not node.port");
        const NodeInstance& n = node_ref(ref.node, "set_output");
        const NodeDecl* d = Registry::global().find(n.type);
        if (!d || !d->find_output(ref.port))
            raise("GraphError", "set_output: node '" + ref.node + "' has no output '" + ref.port + "'");
        checkpoint();
        doc_.outputs[name] = ref;
    }

    void undo() {
        if (undo_.empty()) raise("GraphError", "undo: nothing to undo");
        redo_.push_back(doc_);
        doc_ = std::move(undo_.back());
        undo_.pop_back();
    }
    void redo() {
        if (redo_.empty()) raise("GraphError", "redo: nothing to redo");
        undo_.push_back(doc_);
        doc_ = std::move(redo_.back());
        redo_.pop_back();
    }

    py::dict evaluate(const std::vector<std::string>& wanted_in, int threads, const py::object& progress,
                      const py::object& cancel) {
        std::vector<std::string> wanted = wanted_in;
        if (wanted.empty())
            for (const auto& [name, ref] : doc_.outputs) wanted.push_back(ref.str());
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
                report = evaluator_->evaluate(doc_, wanted, results, opt);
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

    std::vector<std::string> validate() const { return validate_graph(doc_); }
    std::string to_json() const {
        for (const auto& [id, n] : doc_.nodes)
            if (n.type == kArrayNode)
                raise("GraphError", "save: node '" + id + "' holds a numpy array, which a graph file cannot carry; "
                                    "write it with save_image and load it with load_image instead");
        return graph_to_json(doc_).dump(2);
    }
    std::vector<std::string> node_ids() const {
        std::vector<std::string> ids;
        for (const auto& [id, n] : doc_.nodes) ids.push_back(id);
        return ids;
    }
    std::string node_type(const std::string& id) { return node_ref(id, "node").type; }
    py::dict node_params(const std::string& id) { return json_to_python(node_ref(id, "node").params).cast<py::dict>(); }
    std::map<std::string, std::string> node_inputs(const std::string& id) {
        std::map<std::string, std::string> m;
        for (const auto& [port, ref] : node_ref(id, "node").inputs) m[port] = ref.str();
        return m;
    }
    std::map<std::string, std::string> outputs() const {
        std::map<std::string, std::string> m;
        for (const auto& [name, ref] : doc_.outputs) m[name] = ref.str();
        return m;
    }
    bool can_undo() const { return !undo_.empty(); }
    bool can_redo() const { return !redo_.empty(); }
    void clear_cache() { evaluator_->clear_cache(); }
    std::filesystem::path base_dir() const { return doc_.base_dir; }
    void set_base_dir(const std::filesystem::path& p) { doc_.base_dir = p; }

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
    NodeInstance& node_ref(const std::string& id, const char* what) {
        auto it = doc_.nodes.find(id);
        if (it == doc_.nodes.end()) raise("GraphError", std::string(what) + ": no node '" + id + "'");
        return it->second;
    }
    nlohmann::json checked_param(const NodeDecl& d, const std::string& node, const std::string& name,
                                 const py::handle& v) {
        const ParamDecl* pd = d.find_param(name);
        if (!pd) raise("ParameterError", "node '" + node + "' (" + d.type_name + ") has no parameter '" + name + "'");
        nlohmann::json j = python_to_json(v, "parameter '" + name + "'");
        if (pd->type == params::float_ && j.is_number_integer()) j = j.get<double>();
        const std::string why = check_param_value(*pd, j);
        if (!why.empty()) raise("ParameterError", "node '" + node + "': parameter '" + name + "' " + why);
        return j;
    }
    std::string fresh_id(const std::string& type) {
        std::string base;
        for (char c : type) base += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
        for (int i = 1;; ++i)
            if (!doc_.nodes.count(base + std::to_string(i))) return base + std::to_string(i);
    }
    bool reaches(const std::string& from, const std::string& target) const {  // is `target` downstream of `from`?
        std::vector<std::string> stack{from};
        std::set<std::string> seen;
        while (!stack.empty()) {
            std::string cur = stack.back();
            stack.pop_back();
            if (cur == target) return true;
            if (!seen.insert(cur).second) continue;
            for (const auto& [id, n] : doc_.nodes)
                for (const auto& [port, ref] : n.inputs)
                    if (ref.node == cur) stack.push_back(id);
        }
        return false;
    }
    void checkpoint() {
        undo_.push_back(doc_);
        if (undo_.size() > 256) undo_.erase(undo_.begin());
        redo_.clear();
    }

    GraphDocument doc_;
    std::unique_ptr<Evaluator> evaluator_ = std::make_unique<Evaluator>();
    std::vector<GraphDocument> undo_, redo_;
    std::map<std::string, ImagePtr> arrays_;  // key -> image, alive as long as this graph
    EvalReport last_report_;
};

}  // namespace

void bind_graph(py::module_& m) {
    py::class_<PyGraph>(m, "Graph", "A node graph, its result cache and its undo history (see matgraph.Graph).")
        .def(py::init<>())
        .def_static("load", &PyGraph::load, py::arg("file"))
        .def_static("from_json", &PyGraph::from_json, py::arg("text"), py::arg("base_dir") = std::filesystem::path("."))
        .def("add", &PyGraph::add, py::arg("type"), py::arg("id") = "", py::arg("params") = py::dict())
        .def("add_array", &PyGraph::add_array, py::arg("id"), py::arg("array"))
        .def("set_param", &PyGraph::set_param)
        .def("reset_param", &PyGraph::reset_param)
        .def("get_param", &PyGraph::get_param)
        .def("connect", &PyGraph::connect)
        .def("disconnect", &PyGraph::disconnect)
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
        .def("node_ids", &PyGraph::node_ids)
        .def("node_type", &PyGraph::node_type)
        .def("node_params", &PyGraph::node_params)
        .def("node_inputs", &PyGraph::node_inputs)
        .def("outputs", &PyGraph::outputs)
        .def("clear_cache", &PyGraph::clear_cache)
        .def_property("base_dir", &PyGraph::base_dir, &PyGraph::set_base_dir)
        .def_property_readonly("report", &PyGraph::report);
}

}  // namespace matgraph::pybind
