// matgraph — graph/node.h
// A node is declared once: type name, typed inputs, parameters (type, default, range or choices, doc),
// outputs, a one-line doc and its kernel. Everything else (validation, `matgraph nodes`, the generated
// docs, the CLI's `node` subcommand, Python) is derived from that declaration.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/value.h"

namespace matgraph {

/// A typed input or output port.
struct PortDecl {
    std::string name;
    std::string type;  ///< a TypeRegistry name: "image", "float", "material", ...
    std::string doc;
    bool optional = false;  ///< inputs only: the node runs without it
};

/// Parameter kinds. Parameters are static settings stored in the graph file as JSON.
namespace params {
inline constexpr const char* float_ = "float";
inline constexpr const char* int_ = "int";
inline constexpr const char* bool_ = "bool";
inline constexpr const char* string = "string";
inline constexpr const char* enum_ = "enum";  ///< a string from `choices`
inline constexpr const char* color3 = "color3";
inline constexpr const char* vector3 = "vector3";
inline constexpr const char* curve = "curve";  ///< [[x,y],...] or {"points": [[x,y],...], "interpolation": "linear"}
inline constexpr const char* path = "path";    ///< a file path, relative to the graph file; its mtime is hashed
}  // namespace params

/// A parameter: kind, default, optional numeric range or enum choices, and a one-line doc.
struct ParamDecl {
    std::string name;
    std::string type;
    nlohmann::json default_value;
    std::optional<double> min;
    std::optional<double> max;
    std::vector<std::string> choices;
    std::string doc;
};

class NodeContext;

/// The kernel: reads inputs and parameters from the context, sets every output and returns true, or
/// returns ctx.fail("message") on bad input. Kernels must be deterministic and thread-safe.
using Kernel = std::function<bool(NodeContext&)>;

/// The declaration of one node type. Built with the fluent helpers below, then registered.
struct NodeDecl {
    std::string type_name;
    std::string category;
    std::string doc;
    std::vector<PortDecl> inputs;
    std::vector<ParamDecl> params;
    std::vector<PortDecl> outputs;
    Kernel kernel;

    NodeDecl() = default;
    NodeDecl(std::string type_name, std::string category, std::string doc)
        : type_name(std::move(type_name)), category(std::move(category)), doc(std::move(doc)) {}

    NodeDecl& input(std::string name, std::string type, std::string doc, bool optional = false);
    NodeDecl& output(std::string name, std::string type, std::string doc);
    NodeDecl& param_float(std::string name, double def, double min, double max, std::string doc);
    NodeDecl& param_int(std::string name, int64_t def, int64_t min, int64_t max, std::string doc);
    NodeDecl& param_bool(std::string name, bool def, std::string doc);
    NodeDecl& param_string(std::string name, std::string def, std::string doc);
    NodeDecl& param_enum(std::string name, std::string def, std::vector<std::string> choices, std::string doc);
    NodeDecl& param_color3(std::string name, Color3 def, std::string doc);
    NodeDecl& param_vector3(std::string name, Vector3 def, std::string doc);
    NodeDecl& param_curve(std::string name, Curve def, std::string doc);
    NodeDecl& param_path(std::string name, std::string def, std::string doc);
    NodeDecl& set_kernel(Kernel k);

    const PortDecl* find_input(std::string_view name) const;
    const PortDecl* find_output(std::string_view name) const;
    const ParamDecl* find_param(std::string_view name) const;
};

/// Checks a JSON parameter value against its declaration; returns "" when valid, else why not.
std::string check_param_value(const ParamDecl& decl, const nlohmann::json& value);
/// Parses a command-line string ("0.5", "true", "1,0,0", "0,0;0.5,0.7;1,1") into the JSON a param takes.
bool parse_param_string(const ParamDecl& decl, const std::string& text, nlohmann::json& out, std::string& error);
/// JSON -> Curve, accepting both curve spellings above. Returns false on malformed input.
bool curve_from_json(const nlohmann::json& j, Curve& out);
nlohmann::json curve_to_json(const Curve& c);

/// What a kernel sees while it runs: its inputs, its parameters (defaults already applied), a place for
/// its outputs and errors, the cancellation flag.
class NodeContext {
public:
    NodeContext(const NodeDecl& decl, std::string node_id, std::map<std::string, Value> inputs,
                nlohmann::json params, std::filesystem::path base_dir, const std::atomic<bool>* cancel);

    const std::string& node_id() const { return node_id_; }
    const NodeDecl& decl() const { return decl_; }

    /// True when the input is connected (optional inputs may be absent).
    bool has_input(std::string_view port) const;
    /// The value on an input; empty when an optional input is unconnected.
    const Value& input(std::string_view port) const;
    /// The image on an input, or nullptr.
    ImagePtr input_image(std::string_view port) const;
    template <class T>
    const T* input_as(std::string_view port) const {
        return input(port).get<T>();
    }

    /// Parameters, with the declaration's default where the graph sets none. Asking for an undeclared
    /// parameter or the wrong kind is programmer misuse (std::logic_error).
    double param_float(std::string_view name) const;
    int64_t param_int(std::string_view name) const;
    bool param_bool(std::string_view name) const;
    std::string param_string(std::string_view name) const;  ///< string and enum parameters
    Color3 param_color3(std::string_view name) const;
    Vector3 param_vector3(std::string_view name) const;
    Curve param_curve(std::string_view name) const;
    /// A path parameter resolved against the graph file's folder ("" stays "").
    std::filesystem::path param_path(std::string_view name) const;
    const nlohmann::json& params() const { return params_; }
    const std::filesystem::path& base_dir() const { return base_dir_; }

    void set_output(std::string_view port, Value v);
    void set_output_image(std::string_view port, OIIO::ImageBuf&& img);
    std::map<std::string, Value>& outputs() { return outputs_; }

    /// Records an error message (the evaluator prefixes the node id and type) and returns false.
    bool fail(std::string message);
    const std::string& error() const { return error_; }

    bool cancelled() const { return cancel_ && cancel_->load(std::memory_order_relaxed); }

private:
    const nlohmann::json& param_json(std::string_view name, const char* kind) const;

    const NodeDecl& decl_;
    std::string node_id_;
    std::map<std::string, Value> inputs_;
    nlohmann::json params_;
    std::filesystem::path base_dir_;
    const std::atomic<bool>* cancel_;
    std::map<std::string, Value> outputs_;
    std::string error_;
};

}  // namespace matgraph
