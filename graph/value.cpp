#include "graph/value.h"

namespace matgraph {

Value make_float(float v) { return Value::make<float>(types::float_, v); }
Value make_int(int64_t v) { return Value::make<int64_t>(types::int_, v); }
Value make_bool(bool v) { return Value::make<bool>(types::bool_, v); }
Value make_string(std::string v) { return Value::make<std::string>(types::string, std::move(v)); }
Value make_color3(Color3 v) { return Value::make<Color3>(types::color3, v); }
Value make_vector3(Vector3 v) { return Value::make<Vector3>(types::vector3, v); }
Value make_curve(Curve v) { return Value::make<Curve>(types::curve, std::move(v)); }
Value make_image(ImagePtr img) { return Value::share<OIIO::ImageBuf>(types::image, std::move(img)); }
Value make_image(OIIO::ImageBuf&& img) {
    return make_image(std::make_shared<const OIIO::ImageBuf>(std::move(img)));
}

TypeRegistry::TypeRegistry() {
    types_[types::image] = {types::image, "float image (OIIO ImageBuf), any channel count"};
    types_[types::float_] = {types::float_, "32-bit float"};
    types_[types::int_] = {types::int_, "64-bit integer"};
    types_[types::bool_] = {types::bool_, "true or false"};
    types_[types::string] = {types::string, "text"};
    types_[types::color3] = {types::color3, "linear RGB triple"};
    types_[types::vector3] = {types::vector3, "3-vector"};
    types_[types::curve] = {types::curve, "1-D curve by control points"};
}

TypeRegistry& TypeRegistry::global() {
    static TypeRegistry instance;
    return instance;
}

void TypeRegistry::add(TypeInfo info) {
    std::lock_guard lock(mutex_);
    types_[info.name] = std::move(info);
}

bool TypeRegistry::has(const std::string& name) const {
    std::lock_guard lock(mutex_);
    return types_.count(name) != 0;
}

std::vector<TypeInfo> TypeRegistry::all() const {
    std::lock_guard lock(mutex_);
    std::vector<TypeInfo> out;
    for (const auto& [name, info] : types_) out.push_back(info);
    return out;
}

}  // namespace matgraph
