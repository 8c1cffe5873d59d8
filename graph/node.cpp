#include "graph/node.h"

#include <cmath>
#include <sstream>

namespace matgraph {

using nlohmann::json;

NodeDecl& NodeDecl::input(std::string name, std::string type, std::string doc, bool optional) {
    inputs.push_back({std::move(name), std::move(type), std::move(doc), optional});
    return *this;
}
NodeDecl& NodeDecl::input_list(std::string name, std::string type, std::string doc, bool optional) {
    inputs.push_back({std::move(name), std::move(type), std::move(doc), optional, true});
    return *this;
}
NodeDecl& NodeDecl::output(std::string name, std::string type, std::string doc) {
    outputs.push_back({std::move(name), std::move(type), std::move(doc), false});
    return *this;
}
NodeDecl& NodeDecl::param_float(std::string name, double def, double min, double max, std::string doc) {
    params.push_back({std::move(name), params::float_, def, min, max, {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_int(std::string name, int64_t def, int64_t min, int64_t max, std::string doc) {
    params.push_back({std::move(name), params::int_, def, double(min), double(max), {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_bool(std::string name, bool def, std::string doc) {
    params.push_back({std::move(name), params::bool_, def, {}, {}, {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_string(std::string name, std::string def, std::string doc) {
    params.push_back({std::move(name), params::string, def, {}, {}, {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_enum(std::string name, std::string def, std::vector<std::string> choices,
                               std::string doc) {
    params.push_back({std::move(name), params::enum_, def, {}, {}, std::move(choices), std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_color3(std::string name, Color3 def, std::string doc) {
    params.push_back({std::move(name), params::color3, json::array({def[0], def[1], def[2]}), {}, {}, {},
                      std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_vector3(std::string name, Vector3 def, std::string doc) {
    params.push_back({std::move(name), params::vector3, json::array({def[0], def[1], def[2]}), {}, {}, {},
                      std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_curve(std::string name, Curve def, std::string doc) {
    params.push_back({std::move(name), params::curve, curve_to_json(def), {}, {}, {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::param_path(std::string name, std::string def, std::string doc) {
    params.push_back({std::move(name), params::path, def, {}, {}, {}, std::move(doc)});
    return *this;
}
NodeDecl& NodeDecl::set_kernel(Kernel k) {
    kernel = std::move(k);
    return *this;
}

void NodeDecl::fill_params(const std::vector<ParamSetter>& setters, void* obj, const NodeContext& ctx) {
    for (size_t i = 0; i < setters.size(); ++i) setters[i](obj, ctx.param_value(i), ctx);
}

std::filesystem::path NodeDecl::resolve_param_path(const std::string& value, const NodeContext& ctx) {
    if (value.empty()) return {};
    std::filesystem::path p(value);
    return p.is_absolute() || ctx.base_dir().empty() ? p : ctx.base_dir() / p;
}

const PortDecl* NodeDecl::find_input(std::string_view name) const {
    for (const auto& p : inputs)
        if (p.name == name) return &p;
    return nullptr;
}
const PortDecl* NodeDecl::find_output(std::string_view name) const {
    for (const auto& p : outputs)
        if (p.name == name) return &p;
    return nullptr;
}
const ParamDecl* NodeDecl::find_param(std::string_view name) const {
    for (const auto& p : params)
        if (p.name == name) return &p;
    return nullptr;
}

// ---- curves ---------------------------------------------------------------------------------------------

bool curve_from_json(const json& j, Curve& out) {
    const json* pts = &j;
    Curve c;
    if (j.is_object()) {
        if (!j.contains("points")) return false;
        pts = &j["points"];
        if (j.contains("interpolation")) {
            if (!j["interpolation"].is_string()) return false;
            c.interpolation = j["interpolation"].get<std::string>();
            if (c.interpolation != "monotone" && c.interpolation != "linear") return false;
        }
    }
    if (!pts->is_array() || pts->size() < 2) return false;
    c.points.clear();
    for (const auto& p : *pts) {
        if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) return false;
        const float x = p[0].get<float>(), y = p[1].get<float>();
        if (!std::isfinite(x) || !std::isfinite(y) || x < 0.f || x > 1.f || y < 0.f || y > 1.f) return false;
        if (!c.points.empty() && x <= c.points.back().x) return false;  // strictly increasing x
        c.points.push_back({x, y});
    }
    out = std::move(c);
    return true;
}

json curve_to_json(const Curve& c) {
    json pts = json::array();
    for (const auto& p : c.points) pts.push_back(json::array({p.x, p.y}));
    return json{{"points", pts}, {"interpolation", c.interpolation}};
}

// ---- parameter checks -----------------------------------------------------------------------------------

namespace {

bool is_triple(const json& v) {
    if (!v.is_array() || v.size() != 3) return false;
    for (const auto& e : v)
        if (!e.is_number() || !std::isfinite(e.get<double>())) return false;
    return true;
}

std::string range_text(const ParamDecl& d) {
    std::ostringstream s;
    s << "[" << (d.min ? std::to_string(*d.min) : "-inf") << ", " << (d.max ? std::to_string(*d.max) : "inf")
      << "]";
    return s.str();
}

}  // namespace

std::string check_param_value(const ParamDecl& d, const json& v) {
    const std::string& t = d.type;
    if (t == params::float_ || t == params::int_) {
        if (!v.is_number()) return "expects a number (" + t + "), got " + v.dump();
        if (t == params::int_ && !v.is_number_integer()) return "expects an integer, got " + v.dump();
        const double x = v.get<double>();
        if (!std::isfinite(x)) return "is not finite";
        if ((d.min && x < *d.min) || (d.max && x > *d.max))
            return "value " + v.dump() + " is out of range " + range_text(d);
        return "";
    }
    if (t == params::bool_) return v.is_boolean() ? "" : "expects true or false, got " + v.dump();
    if (t == params::string || t == params::path) return v.is_string() ? "" : "expects a string, got " + v.dump();
    if (t == params::enum_) {
        if (!v.is_string()) return "expects one of its choices as a string, got " + v.dump();
        for (const auto& c : d.choices)
            if (c == v.get<std::string>()) return "";
        std::string all;
        for (const auto& c : d.choices) all += (all.empty() ? "" : "|") + c;
        return "value '" + v.get<std::string>() + "' is not one of " + all;
    }
    if (t == params::color3 || t == params::vector3)
        return is_triple(v) ? "" : "expects three numbers [x, y, z], got " + v.dump();
    if (t == params::curve) {
        Curve c;
        return curve_from_json(v, c) ? ""
                                     : "expects control points [[x,y],...] in [0,1] with increasing x, got " +
                                           v.dump();
    }
    return "has an unknown parameter kind '" + t + "'";
}

bool parse_param_string(const ParamDecl& d, const std::string& text, json& out, std::string& error) {
    const std::string& t = d.type;
    auto fail = [&](const std::string& why) {
        error = "parameter '" + d.name + "': cannot parse '" + text + "': " + why;
        return false;
    };
    try {
        if (t == params::float_ || t == params::int_) {
            size_t used = 0;
            if (t == params::int_) {
                const long long v = std::stoll(text, &used);
                if (used != text.size()) return fail("not an integer");
                out = int64_t(v);
            } else {
                const double v = std::stod(text, &used);
                if (used != text.size()) return fail("not a number");
                out = v;
            }
        } else if (t == params::bool_) {
            if (text == "true" || text == "1" || text == "on" || text == "yes") out = true;
            else if (text == "false" || text == "0" || text == "off" || text == "no") out = false;
            else return fail("expects true or false");
        } else if (t == params::string || t == params::path || t == params::enum_) {
            out = text;
        } else if (t == params::color3 || t == params::vector3) {
            json arr = json::array();
            std::stringstream ss(text);
            std::string item;
            while (std::getline(ss, item, ',')) {
                size_t used = 0;
                arr.push_back(std::stod(item, &used));
                if (used != item.size()) return fail("expects x,y,z");
            }
            out = arr;
        } else if (t == params::curve) {
            // "x,y;x,y;..." or JSON.
            if (!text.empty() && (text[0] == '[' || text[0] == '{')) {
                out = json::parse(text);
            } else {
                json pts = json::array();
                std::stringstream ss(text);
                std::string pair;
                while (std::getline(ss, pair, ';')) {
                    const auto comma = pair.find(',');
                    if (comma == std::string::npos) return fail("expects x,y;x,y;...");
                    pts.push_back(json::array({std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1))}));
                }
                out = pts;
            }
        } else {
            return fail("unknown parameter kind '" + t + "'");
        }
    } catch (const std::exception& e) {
        return fail("malformed value");
    }
    const std::string why = check_param_value(d, out);
    if (!why.empty()) {
        error = "parameter '" + d.name + "' " + why;
        return false;
    }
    return true;
}

// ---- connected parameters ------------------------------------------------------------------------------

std::string param_port_type(const ParamDecl& d) {
    if (d.type == params::enum_ || d.type == params::path) return types::string;
    return d.type;  // float, int, bool, string, color3, vector3, curve share their names with port types
}

std::string param_json_from_value(const ParamDecl& d, const Value& v, json& out) {
    const std::string want = param_port_type(d);
    if (v.type() != want) return "expects a " + want + " connection, got a " + v.type();
    if (const auto* f = v.get<float>()) out = double(*f);
    else if (const auto* i = v.get<int64_t>()) out = *i;
    else if (const auto* b = v.get<bool>()) out = *b;
    else if (const auto* s = v.get<std::string>()) out = *s;
    else if (const auto* c = v.get<Color3>()) out = json::array({(*c)[0], (*c)[1], (*c)[2]});
    else if (const auto* cv = v.get<Curve>()) out = curve_to_json(*cv);
    else return "cannot take a value of type " + v.type();
    const std::string why = check_param_value(d, out);
    return why.empty() ? "" : "connected value " + out.dump() + ": " + why;
}

Value value_from_param_json(const ParamDecl& d, const json& j) {
    const std::string t = param_port_type(d);
    if (t == types::float_) return make_float(j.get<float>());
    if (t == types::int_) return make_int(j.get<int64_t>());
    if (t == types::bool_) return make_bool(j.get<bool>());
    if (t == types::string) return make_string(j.get<std::string>());
    if (t == types::color3) return make_color3({j[0].get<float>(), j[1].get<float>(), j[2].get<float>()});
    if (t == types::vector3) return make_vector3({j[0].get<float>(), j[1].get<float>(), j[2].get<float>()});
    if (t == types::curve) {
        Curve c;
        curve_from_json(j, c);
        return make_curve(std::move(c));
    }
    throw std::logic_error("value_from_param_json: parameter kind '" + d.type + "' has no port type");
}

json declaration_to_json(const NodeDecl& d) {
    json j{{"type", d.type_name}, {"category", d.category}, {"doc", d.doc}};
    auto ports = [](const std::vector<PortDecl>& ps, bool inputs) {
        json a = json::array();
        for (const auto& p : ps) {
            json jp{{"name", p.name}, {"type", p.type}, {"doc", p.doc}};
            if (inputs) {
                jp["optional"] = p.optional;
                jp["list"] = p.list;
            }
            a.push_back(jp);
        }
        return a;
    };
    j["inputs"] = ports(d.inputs, true);
    j["outputs"] = ports(d.outputs, false);
    json ps = json::array();
    for (const auto& p : d.params) {
        json jp{{"name", p.name}, {"type", p.type}, {"default", p.default_value}, {"doc", p.doc},
                {"connectable_as", param_port_type(p)}};
        if (p.min) jp["min"] = *p.min;
        if (p.max) jp["max"] = *p.max;
        if (!p.choices.empty()) jp["choices"] = p.choices;
        ps.push_back(jp);
    }
    j["params"] = ps;
    if (d.subgraph) j["graph_file"] = d.source_file;
    return j;
}

// ---- NodeContext -----------------------------------------------------------------------------------------

NodeContext::NodeContext(const NodeDecl& decl, std::string node_id, std::map<std::string, std::vector<Value>> inputs,
                         json params, std::filesystem::path base_dir, const std::atomic<bool>* cancel)
    : decl_(decl),
      node_id_(std::move(node_id)),
      inputs_(std::move(inputs)),
      params_(std::move(params)),
      base_dir_(std::move(base_dir)),
      cancel_(cancel) {}

bool NodeContext::has_input(std::string_view port) const {
    auto it = inputs_.find(std::string(port));
    return it != inputs_.end() && !it->second.empty() && !it->second.front().empty();
}

const Value& NodeContext::input(std::string_view port) const {
    static const Value empty;
    auto it = inputs_.find(std::string(port));
    return it == inputs_.end() || it->second.empty() ? empty : it->second.front();
}

const std::vector<Value>& NodeContext::input_list(std::string_view port) const {
    static const std::vector<Value> none;
    auto it = inputs_.find(std::string(port));
    return it == inputs_.end() ? none : it->second;
}

const json& NodeContext::param_value(size_t index) const {
    const ParamDecl& d = decl_.params.at(index);
    auto it = params_.find(d.name);
    return it != params_.end() ? *it : d.default_value;
}

ImagePtr NodeContext::input_image(std::string_view port) const { return input(port).shared<OIIO::ImageBuf>(); }

const json& NodeContext::param_json(std::string_view name, const char* kind) const {
    const ParamDecl* d = decl_.find_param(name);
    if (!d)
        throw std::logic_error("node type '" + decl_.type_name + "' has no parameter '" + std::string(name) + "'");
    const std::string want = kind;
    const bool compatible = d->type == want || (want == params::string && d->type == params::enum_) ||
                            (want == params::string && d->type == params::path) ||
                            (want == params::float_ && d->type == params::int_);
    if (!compatible)
        throw std::logic_error("parameter '" + std::string(name) + "' of '" + decl_.type_name + "' is a " + d->type +
                               ", read as " + want);
    auto it = params_.find(std::string(name));
    return it != params_.end() ? *it : d->default_value;
}

double NodeContext::param_float(std::string_view name) const { return param_json(name, params::float_).get<double>(); }
int64_t NodeContext::param_int(std::string_view name) const { return param_json(name, params::int_).get<int64_t>(); }
bool NodeContext::param_bool(std::string_view name) const { return param_json(name, params::bool_).get<bool>(); }
std::string NodeContext::param_string(std::string_view name) const {
    return param_json(name, params::string).get<std::string>();
}
Color3 NodeContext::param_color3(std::string_view name) const {
    const json& j = param_json(name, params::color3);
    return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}
Vector3 NodeContext::param_vector3(std::string_view name) const {
    const json& j = param_json(name, params::vector3);
    return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}
Curve NodeContext::param_curve(std::string_view name) const {
    Curve c;
    if (!curve_from_json(param_json(name, params::curve), c))
        throw std::logic_error("parameter '" + std::string(name) + "' holds an invalid curve (validation missed it)");
    return c;
}
std::filesystem::path NodeContext::param_path(std::string_view name) const {
    const std::string s = param_json(name, params::path).get<std::string>();
    if (s.empty()) return {};
    std::filesystem::path p(s);
    return p.is_absolute() || base_dir_.empty() ? p : base_dir_ / p;
}

void NodeContext::set_output(std::string_view port, Value v) { outputs_[std::string(port)] = std::move(v); }
void NodeContext::set_output_image(std::string_view port, OIIO::ImageBuf&& img) {
    set_output(port, make_image(std::move(img)));
}

bool NodeContext::fail(std::string message) {
    if (error_.empty()) error_ = std::move(message);
    return false;
}

}  // namespace matgraph
