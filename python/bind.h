// matgraph — python/bind.h: what the binding files of the extension `matgraph._matgraph` share.
// Errors are raised as the classes of matgraph/errors.py; arrays follow the conventions of docs/python.md;
// long calls run through run_cancellable so progress, cancel tokens and Ctrl-C behave the same everywhere.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "graph/value.h"
#include "render/material.h"

namespace matgraph::pybind {

namespace py = pybind11;

// ---- errors (errors.cpp) ---------------------------------------------------------------------------------
/// Imports matgraph.errors; called once from the module initialiser.
void init_errors();
/// Raises matgraph.<cls>(message), cls one of Error, GraphError, ParameterError, IOError, CancelledError.
[[noreturn]] void raise(const char* cls, const std::string& message);
/// Raises matgraph.IOError when the message is about a file that cannot be read or written, else `cls`.
[[noreturn]] void raise_classified(const char* cls, const std::string& message);
/// Raises matgraph.ValidationError carrying every message (`.messages`).
[[noreturn]] void raise_validation(const std::vector<std::string>& messages, const std::string& what = "");
/// Raises matgraph.NodeError (or NodeIOError for file problems) with `.node` and `.port` set.
[[noreturn]] void raise_node(const std::string& message, const std::string& node, const std::string& port);
/// Raises matgraph.ArrayTypeError (a TypeError) naming the parameter.
[[noreturn]] void raise_type(const std::string& message);
/// The port or parameter a kernel message names first ("input 'height': ..." -> "height"), or "".
std::string port_named_in(const std::string& message);

// ---- arrays (arrays.cpp) ---------------------------------------------------------------------------------
/// A numpy array as an image: float32 C-contiguous (h,w[,c]) arrays are wrapped without a copy (the image
/// keeps the array alive); float64 and non-contiguous arrays are converted; uint8/uint16 scaled to 0..1.
/// Anything else raises ArrayTypeError naming `what`.
ImagePtr array_to_image(const py::handle& obj, const std::string& what);
/// An image as a read-only float32 (h,w,c) array sharing the image's pixels where they are float and local
/// (the array keeps the image alive), else a converted copy.
py::array image_to_array(const ImagePtr& img);
/// A port value as a Python object (images as arrays, materials as Material, colours as tuples).
py::object value_to_python(const Value& v);
/// A Python object as a value of port type `type` (images from arrays, materials, numbers, strings).
Value python_to_value(const py::handle& obj, const std::string& type, const std::string& what);
/// A Python parameter value as JSON (numbers, bools, strings, sequences, dicts).
nlohmann::json python_to_json(const py::handle& obj, const std::string& what);
py::object json_to_python(const nlohmann::json& j);
/// A map (constant or image) as a Python object: an array, or a list of floats for a constant.
py::object map_to_python(const render::Map& m);
render::Map python_to_map(const py::handle& obj, const std::string& what);

// ---- progress, cancel and Ctrl-C (cancel.cpp) ------------------------------------------------------------
/// Reports progress from any thread; delivered to the Python callback on the calling thread.
class Progress {
public:
    virtual ~Progress() = default;
    virtual void report(int done, int total, const std::string& label) = 0;
};

/// Runs `work` on a worker thread with the GIL released while the calling thread waits, every 20 ms
/// delivering queued progress to `progress(done, total, label)`, polling `cancel.is_set()` and Ctrl-C; either
/// sets the atomic flag `work` receives. A KeyboardInterrupt or an exception from the callback is re-raised
/// once `work` has returned. Returns true when the run was cancelled (by the token or Ctrl-C re-raised).
/// With no callback and no token on a thread other than the main one (no Ctrl-C reaches it), `work` runs
/// inline on the calling thread with the GIL released: nothing to poll, so no thread and no wake-ups.
bool run_cancellable(const std::function<void(const std::atomic<bool>& cancel, Progress& progress)>& work,
                     const py::object& progress, const py::object& cancel);

// ---- binding entry points --------------------------------------------------------------------------------
void bind_graph(py::module_& m);
void bind_material(py::module_& m);
void bind_render(py::module_& m);
void bind_trace(py::module_& m);
void bind_nodes(py::module_& m);
void bind_python_nodes(py::module_& m);

}  // namespace matgraph::pybind
