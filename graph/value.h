// matgraph — graph/value.h
// Port types and immutable values. Big values (images, materials, meshes) are shared, never copied:
// a Value holds a shared_ptr<const T>, so passing it down a graph or caching it costs one refcount.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <typeindex>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph {

/// RGB triple (linear) and 3-vector; plain arrays so they travel through JSON and numpy unchanged.
using Color3 = std::array<float, 3>;
using Vector3 = std::array<float, 3>;

/// One control point of a 1-D curve, in [0,1] x [0,1] for curves-tool style remappings.
struct CurvePoint {
    float x = 0.f;
    float y = 0.f;
    bool operator==(const CurvePoint&) const = default;
};

/// A 1-D curve given by control points, like an image editor's curves tool. `interpolation` is
/// "monotone" (monotone cubic, Fritsch–Carlson) or "linear". What the curve means is up to its user.
struct Curve {
    std::vector<CurvePoint> points{{0.f, 0.f}, {1.f, 1.f}};
    std::string interpolation = "monotone";
    bool operator==(const Curve&) const = default;
};

/// Images travel as shared, immutable float ImageBufs.
using ImagePtr = std::shared_ptr<const OIIO::ImageBuf>;

/// Built-in port type names. More (material, mesh, scene) are registered by the libraries that own them.
namespace types {
inline constexpr const char* image = "image";
inline constexpr const char* float_ = "float";
inline constexpr const char* int_ = "int";
inline constexpr const char* bool_ = "bool";
inline constexpr const char* string = "string";
inline constexpr const char* color3 = "color3";
inline constexpr const char* vector3 = "vector3";
inline constexpr const char* curve = "curve";
}  // namespace types

/// An immutable, type-tagged value on a port. Empty when default-constructed.
class Value {
public:
    Value() = default;

    /// Wraps `v` (moved into shared storage) under the port type name `type`.
    template <class T>
    static Value make(std::string type, T v) {
        Value out;
        out.type_ = std::move(type);
        out.cpp_type_ = std::type_index(typeid(T));
        out.data_ = std::make_shared<const T>(std::move(v));
        return out;
    }

    /// Wraps an already shared object without copying it.
    template <class T>
    static Value share(std::string type, std::shared_ptr<const T> v) {
        Value out;
        out.type_ = std::move(type);
        out.cpp_type_ = std::type_index(typeid(T));
        out.data_ = std::move(v);
        return out;
    }

    bool empty() const { return data_ == nullptr; }
    const std::string& type() const { return type_; }

    /// The held object if it is a T, else nullptr.
    template <class T>
    const T* get() const {
        if (!data_ || cpp_type_ != std::type_index(typeid(T))) return nullptr;
        return static_cast<const T*>(data_.get());
    }

    /// The held object; a wrong T is programmer misuse and throws std::logic_error.
    template <class T>
    const T& as() const {
        const T* p = get<T>();
        if (!p) throw std::logic_error("matgraph::Value: value of type '" + type_ + "' read as another C++ type");
        return *p;
    }

    /// Shared ownership of the held object, for types stored with share().
    template <class T>
    std::shared_ptr<const T> shared() const {
        if (!get<T>()) return nullptr;
        return std::static_pointer_cast<const T>(data_);
    }

private:
    std::string type_;
    std::type_index cpp_type_{typeid(void)};
    std::shared_ptr<const void> data_;
};

/// Convenience constructors for the built-in types.
Value make_float(float v);
Value make_int(int64_t v);
Value make_bool(bool v);
Value make_string(std::string v);
Value make_color3(Color3 v);
Value make_vector3(Vector3 v);
Value make_curve(Curve v);
Value make_image(ImagePtr img);
Value make_image(OIIO::ImageBuf&& img);

/// Description of a port type, for validation, `matgraph nodes` and the docs.
struct TypeInfo {
    std::string name;
    std::string doc;
};

/// Registry of port type names. The built-in types are always present; libraries add their own
/// (nodes/ adds "material"). Thread-safe.
class TypeRegistry {
public:
    static TypeRegistry& global();
    void add(TypeInfo info);
    bool has(const std::string& name) const;
    std::vector<TypeInfo> all() const;

private:
    TypeRegistry();
    mutable std::mutex mutex_;
    std::map<std::string, TypeInfo> types_;
};

}  // namespace matgraph
