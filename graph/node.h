// matgraph — graph/node.h
// A node is declared once: type name, typed inputs, parameters (type, default, range or choices, doc),
// outputs, a one-line doc and its kernel. Everything else (validation, `matgraph nodes`, the generated
// docs, the CLI's `node` subcommand, Python) is derived from that declaration.
#pragma once

#include <atomic>
#include <filesystem>
#include <type_traits>
#include <typeindex>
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
    bool list = false;      ///< inputs only: takes any number of connections of `type`, in order (a JSON array)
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
struct GraphDocument;

/// Fills one member of a kernel's parameter struct from the parameter's (validated) JSON value.
using ParamSetter = std::function<void(void* params, const nlohmann::json& value, const NodeContext& ctx)>;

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
    /// Set for a node type defined by a graph file with an "interface" block: the inner graph, which the
    /// evaluator inlines (so every inner node is cached and scheduled like any other). No kernel then.
    std::shared_ptr<const GraphDocument> subgraph;
    std::string source_file;  ///< the graph file of a sub-graph type, for messages
    /// Typed parameter access: `param_setters[i]` fills the member bound to `params[i]` (see the
    /// member-pointer overloads below); `params_struct` is the struct they belong to.
    std::vector<ParamSetter> param_setters;
    std::type_index params_struct{typeid(void)};

    NodeDecl() = default;
    NodeDecl(std::string type_name, std::string category, std::string doc)
        : type_name(std::move(type_name)), category(std::move(category)), doc(std::move(doc)) {}

    NodeDecl& input(std::string name, std::string type, std::string doc, bool optional = false);
    /// A list input: any number of connections of `type`, in order (zero is allowed when `optional`).
    NodeDecl& input_list(std::string name, std::string type, std::string doc, bool optional = true);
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

    /// Typed parameters: each binds the parameter to a member of the kernel's parameter struct, so a kernel
    /// reads `p.depth` instead of retyping "depth" (a misspelt member does not compile) and an enum arrives
    /// as its C++ value (the string choices are written once, here). The struct is the member's class, or
    /// the first template argument when the member belongs to a base of it:
    /// `param_float<SobelParams>(&SobelParams::depth, ...)` with `depth` declared in SobelOptions.
    template <class P = void, class M, class C>
    NodeDecl& param_float(M C::*m, std::string name, double def, double min, double max, std::string doc) {
        static_assert(std::is_floating_point_v<M>);
        param_float(std::move(name), def, min, max, std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) { p.*m = M(v.get<double>()); });
    }
    template <class P = void, class M, class C>
    NodeDecl& param_int(M C::*m, std::string name, int64_t def, int64_t min, int64_t max, std::string doc) {
        static_assert(std::is_integral_v<M> && !std::is_same_v<M, bool>);
        param_int(std::move(name), def, min, max, std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) { p.*m = M(v.get<int64_t>()); });
    }
    template <class P = void, class C>
    NodeDecl& param_bool(bool C::*m, std::string name, bool def, std::string doc) {
        param_bool(std::move(name), def, std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) { p.*m = v.get<bool>(); });
    }
    template <class P = void, class C>
    NodeDecl& param_string(std::string C::*m, std::string name, std::string def, std::string doc) {
        param_string(std::move(name), std::move(def), std::move(doc));
        return bind<struct_of<P, C>>(
            [m](auto& p, const nlohmann::json& v, const NodeContext&) { p.*m = v.get<std::string>(); });
    }
    template <class P = void, class E, class C>
    NodeDecl& param_enum(E C::*m, std::string name, E def, std::vector<std::pair<std::string, E>> choices,
                         std::string doc) {
        std::vector<std::string> names;
        std::string def_name;
        for (const auto& [n, e] : choices) {
            names.push_back(n);
            if (e == def && def_name.empty()) def_name = n;
        }
        param_enum(std::move(name), def_name, names, std::move(doc));
        return bind<struct_of<P, C>>([m, choices](auto& p, const nlohmann::json& v, const NodeContext&) {
            const std::string s = v.get<std::string>();
            for (const auto& [n, e] : choices)
                if (n == s) p.*m = e;
        });
    }
    template <class P = void, class C>
    NodeDecl& param_color3(Color3 C::*m, std::string name, Color3 def, std::string doc) {
        param_color3(std::move(name), def, std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) {
            p.*m = {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
        });
    }
    template <class P = void, class C>
    NodeDecl& param_vector3(Vector3 C::*m, std::string name, Vector3 def, std::string doc) {
        param_vector3(std::move(name), def, std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) {
            p.*m = {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
        });
    }
    template <class P = void, class C>
    NodeDecl& param_curve(Curve C::*m, std::string name, Curve def, std::string doc) {
        param_curve(std::move(name), std::move(def), std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext&) { curve_from_json(v, p.*m); });
    }
    /// A path parameter, resolved against the graph file's folder ("" stays "").
    template <class P = void, class C>
    NodeDecl& param_path(std::filesystem::path C::*m, std::string name, std::string def, std::string doc) {
        param_path(std::move(name), std::move(def), std::move(doc));
        return bind<struct_of<P, C>>([m](auto& p, const nlohmann::json& v, const NodeContext& ctx) {
            p.*m = resolve_param_path(v.get<std::string>(), ctx);
        });
    }
    /// A kernel that receives its parameters as a filled P. Every parameter must be bound to P: a
    /// declaration that mixes untyped parameters in, or binds members of another struct, is rejected here.
    template <class P>
    NodeDecl& set_kernel(std::function<bool(NodeContext&, const P&)> k) {
        if (params_struct != std::type_index(typeid(P)) && !params.empty())
            throw std::logic_error("node '" + type_name + "': typed kernel for a struct its parameters are not bound to");
        for (size_t i = 0; i < params.size(); ++i)
            if (i >= param_setters.size() || !param_setters[i])
                throw std::logic_error("node '" + type_name + "': parameter '" + params[i].name +
                                       "' is not bound to a member of the kernel's parameter struct");
        std::vector<ParamSetter> setters = param_setters;
        return set_kernel(Kernel([setters, k = std::move(k)](NodeContext& ctx) {
            P p{};
            fill_params(setters, &p, ctx);
            return k(ctx, p);
        }));
    }

    const PortDecl* find_input(std::string_view name) const;
    const PortDecl* find_output(std::string_view name) const;
    const ParamDecl* find_param(std::string_view name) const;

private:
    template <class P, class C>
    using struct_of = std::conditional_t<std::is_void_v<P>, C, P>;
    template <class P, class F>
    NodeDecl& bind(F&& f) {
        if (params_struct != std::type_index(typeid(void)) && params_struct != std::type_index(typeid(P)))
            throw std::logic_error("node '" + type_name + "': parameters bound to two different structs");
        params_struct = std::type_index(typeid(P));
        param_setters.resize(params.size());
        param_setters.back() = [f = std::forward<F>(f)](void* obj, const nlohmann::json& v, const NodeContext& ctx) {
            f(*static_cast<P*>(obj), v, ctx);
        };
        return *this;
    }
    static void fill_params(const std::vector<ParamSetter>& setters, void* obj, const NodeContext& ctx);
    static std::filesystem::path resolve_param_path(const std::string& value, const NodeContext& ctx);
};

/// The port type a parameter of this kind takes when it is connected: float -> float, int -> int,
/// bool -> bool, string/enum/path -> string, color3, vector3, curve -> the same.
std::string param_port_type(const ParamDecl& decl);
/// Converts a value arriving on a connected parameter to the parameter's JSON form and checks it against
/// the declaration (kind, range, choices). Returns "" when valid, else why not (the value included).
std::string param_json_from_value(const ParamDecl& decl, const Value& v, nlohmann::json& out);
/// The value a parameter's JSON holds, as a port value of param_port_type(decl) (for value nodes).
Value value_from_param_json(const ParamDecl& decl, const nlohmann::json& j);

/// The one declaration -> JSON writer (`matgraph nodes --json`, Python, the studio's sliders): type,
/// category, doc, inputs/outputs (name, type, doc, optional, list) and params (name, type, default, doc,
/// min/max, choices; `connectable_as`: the port type a connection must have).
nlohmann::json declaration_to_json(const NodeDecl& decl);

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
    NodeContext(const NodeDecl& decl, std::string node_id, std::map<std::string, std::vector<Value>> inputs,
                nlohmann::json params, std::filesystem::path base_dir, const std::atomic<bool>* cancel);

    const std::string& node_id() const { return node_id_; }
    const NodeDecl& decl() const { return decl_; }

    /// True when the input is connected (optional inputs may be absent).
    bool has_input(std::string_view port) const;
    /// The value on an input; empty when an optional input is unconnected.
    const Value& input(std::string_view port) const;
    /// Every value on a list input, in connection order (empty when none is connected).
    const std::vector<Value>& input_list(std::string_view port) const;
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
    /// The JSON of the i-th declared parameter (the graph's value, a connected value, or the default).
    const nlohmann::json& param_value(size_t index) const;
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
    std::map<std::string, std::vector<Value>> inputs_;
    nlohmann::json params_;
    std::filesystem::path base_dir_;
    const std::atomic<bool>* cancel_;
    std::map<std::string, Value> outputs_;
    std::string error_;
};

}  // namespace matgraph
