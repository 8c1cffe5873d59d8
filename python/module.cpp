// matgraph — python/module.cpp: the extension `matgraph._matgraph`. Each area binds itself from its own file
// (graph_bind, nodes_bind, material_bind, render_bind, pynode_bind); matgraph/__init__.py is the public face.
#include "graph/memory.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "python/bind.h"

namespace py = pybind11;

PYBIND11_MODULE(_matgraph, m) {
    using namespace matgraph;
    m.doc() = "matgraph's C++ core; import matgraph instead.";
    keep_freed_memory_for_reuse();  // see graph/memory.h; MATGRAPH_KEEP_FREED_MEMORY=0 opts out
    nodes::ensure_registered();
    pybind::init_errors();
    pybind::bind_material(m);  // first: other bindings return Material values
    pybind::bind_graph(m);
    pybind::bind_nodes(m);
    pybind::bind_render(m);
    pybind::bind_python_nodes(m);
    std::vector<std::string> errors;
    Registry::global().load_plugins_from_env(errors);
    py::list plugin_errors;
    for (const auto& e : errors) plugin_errors.append(e);
    m.attr("plugin_errors") = plugin_errors;  // MATGRAPH_PLUGIN_PATH problems, reported by matgraph/__init__.py
}
