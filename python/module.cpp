// matgraph — python/module.cpp: the extension `matgraph._matgraph`. Each area binds itself from its own file
// (graph_bind, nodes_bind, material_bind, render_bind, trace_bind, pynode_bind); matgraph/__init__.py is the
// public face.
#include <memory>

#include <OpenImageIO/imageio.h>
#include <tbb/global_control.h>

#include "graph/memory.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "python/bind.h"
#include "render/version.h"

namespace py = pybind11;

namespace {

// The process-wide cap on matgraph's threads: TBB's (graphs, previews, the path tracer) and OIIO's pool.
std::unique_ptr<tbb::global_control> g_thread_cap;

void set_threads(int n) {
    if (n < 0) matgraph::pybind::raise("ParameterError", "set_threads: n must be >= 0 (0 = all cores)");
    g_thread_cap.reset();  // before the new one: the smallest of several live caps would win
    if (n > 0)
        g_thread_cap =
            std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(n));
    OIIO::attribute("threads", n);  // 0 = OIIO's default, the hardware's
}

int thread_cap() {
    return int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

}  // namespace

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
    pybind::bind_trace(m);
    pybind::bind_python_nodes(m);
    std::vector<std::string> errors;
    Registry::global().load_plugins_from_env(errors);
    py::list plugin_errors;
    for (const auto& e : errors) plugin_errors.append(e);
    m.def("set_threads", &set_threads, py::arg("n"));
    m.def("threads", &thread_cap);
    m.attr("version") = render::version_string();
    m.attr("plugin_errors") = plugin_errors;  // MATGRAPH_PLUGIN_PATH problems, reported by matgraph/__init__.py
}
