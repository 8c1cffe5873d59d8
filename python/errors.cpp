// matgraph — python/errors.cpp: C++ error values -> the exception classes of matgraph/errors.py.
#include <regex>

#include <pybind11/stl.h>

#include "python/bind.h"

namespace matgraph::pybind {
namespace {

py::object& errors_module() {
    // Leaked on purpose: module objects must outlive every static destructor that could still raise.
    static py::object* mod = new py::object(py::module_::import("matgraph.errors"));
    return *mod;
}

[[noreturn]] void throw_instance(const py::object& cls, const py::object& instance) {
    PyErr_SetObject(cls.ptr(), instance.ptr());
    throw py::error_already_set();
}

bool about_a_file(const std::string& m) {
    static const std::regex re(R"(cannot (open|read|write|create|rename|remove)|no such file|not found|does not exist|)"
                               R"(permission denied|could not open|unable to open|failed to open|is a folder|is not a folder)",
                               std::regex::icase);
    return std::regex_search(m, re);
}

}  // namespace

void init_errors() {
    (void)errors_module();
    // The last line of defence: a C++ exception that escapes a binding (a failed cast, a logic error) becomes
    // a matgraph error too, never pybind's bare RuntimeError.
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const py::error_already_set&) {
            throw;
        } catch (const py::cast_error& e) {
            PyErr_SetString(errors_module().attr("ArrayTypeError").ptr(), e.what());
        } catch (const py::builtin_exception&) {
            throw;
        } catch (const std::exception& e) {
            PyErr_SetString(errors_module().attr("Error").ptr(), (std::string("internal error: ") + e.what()).c_str());
        }
    });
}

[[noreturn]] void raise(const char* cls, const std::string& message) {
    py::object c = errors_module().attr(cls);
    throw_instance(c, c(message));
}

[[noreturn]] void raise_classified(const char* cls, const std::string& message) {
    raise(about_a_file(message) ? "IOError" : cls, message);
}

[[noreturn]] void raise_validation(const std::vector<std::string>& messages, const std::string& what) {
    std::string text = what;
    for (const auto& m : messages) text += (text.empty() ? "" : "\n") + m;
    py::object c = errors_module().attr("ValidationError");
    throw_instance(c, c(text, py::cast(messages)));
}

[[noreturn]] void raise_node(const std::string& message, const std::string& node, const std::string& port) {
    py::object c = errors_module().attr(about_a_file(message) ? "NodeIOError" : "NodeError");
    throw_instance(c, c(message, node, port));
}

[[noreturn]] void raise_type(const std::string& message) { raise("ArrayTypeError", message); }

std::string port_named_in(const std::string& message) {
    static const std::regex re(R"((input|output|parameter) '([^']+)')");
    std::smatch m;
    if (std::regex_search(message, m, re)) return m[2].str();
    return "";
}

}  // namespace matgraph::pybind
