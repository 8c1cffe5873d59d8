// matgraph — python/arrays.cpp: numpy arrays <-> images and Python objects <-> port values and parameters.
// The conventions (docs/python.md): float32/float64 are linear values; uint8/uint16 are scaled to 0..1 like
// OIIO does; (h, w) is one channel; any memory layout works; a C-contiguous float32 array is not copied.
// Images come back as read-only float32 (h, w, c) arrays over the image's own pixels.
#include <cmath>

#include "python/bind.h"

#include <pybind11/stl.h>

#include "graph/node.h"
#include "nodes/common.h"

namespace matgraph::pybind {
namespace {

std::string type_name(const py::handle& obj) { return py::str(py::type::of(obj).attr("__name__")); }

// Drops a Python reference from any thread (images die on worker threads), unless Python is already gone.
struct PyRefDeleter {
    PyObject* owner;
    void operator()(const OIIO::ImageBuf* img) const {
        delete img;
        if (Py_IsInitialized()) {
            py::gil_scoped_acquire gil;
            Py_XDECREF(owner);
        }
    }
};

template <class T>
ImagePtr scaled_copy(const py::array& a, int h, int w, int c, float scale) {
    auto src = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT));
    float* dst = static_cast<float*>(img->localpixels());
    const T* s = src.data();
    const size_t n = size_t(h) * size_t(w) * size_t(c);
    for (size_t i = 0; i < n; ++i) dst[i] = float(s[i]) * scale;
    return img;
}

}  // namespace

ImagePtr array_to_image(const py::handle& obj, const std::string& what) {
    if (!py::isinstance<py::array>(obj))
        raise_type(what + ": expects a numpy array of shape (h, w) or (h, w, c), got " + type_name(obj));
    py::array a = py::reinterpret_borrow<py::array>(obj);
    if (a.ndim() != 2 && a.ndim() != 3)
        raise_type(what + ": expects a numpy array of shape (h, w) or (h, w, c), got " + std::to_string(a.ndim()) +
                   " dimensions");
    const py::ssize_t h = a.shape(0), w = a.shape(1), c = a.ndim() == 3 ? a.shape(2) : 1;
    if (h <= 0 || w <= 0 || c <= 0) raise_type(what + ": expects a non-empty array, got an empty one");
    if (h > (1 << 20) || w > (1 << 20) || c > 1024) raise_type(what + ": array too large for an image");
    const char kind = a.dtype().kind();
    const py::ssize_t size = a.dtype().itemsize();
    const int H = int(h), W = int(w), C = int(c);
    if (kind == 'f' && size == 4) {
        if (a.flags() & py::array::c_style) {
            // Zero copy: the image reads the array's memory and holds a reference to it.
            OIIO::ImageSpec spec(W, H, C, OIIO::TypeDesc::FLOAT);
            auto* img = new OIIO::ImageBuf(spec, const_cast<void*>(a.data()));
            Py_INCREF(a.ptr());
            return ImagePtr(img, PyRefDeleter{a.ptr()});
        }
        return scaled_copy<float>(a, H, W, C, 1.0f);
    }
    if (kind == 'f' && size == 8) return scaled_copy<double>(a, H, W, C, 1.0f);
    if (kind == 'u' && size == 1) return scaled_copy<uint8_t>(a, H, W, C, 1.0f / 255.0f);
    if (kind == 'u' && size == 2) return scaled_copy<uint16_t>(a, H, W, C, 1.0f / 65535.0f);
    raise_type(what + ": expects float32, float64, uint8 or uint16 values, got dtype " +
               std::string(py::str(a.dtype())));
}

py::array image_to_array(const ImagePtr& img) {
    const auto& spec = img->spec();
    const py::ssize_t h = spec.height, w = spec.width, c = spec.nchannels;
    const py::ssize_t fs = sizeof(float);
    py::array_t<float> out;
    const auto* pixels = static_cast<const float*>(img->localpixels());
    if (pixels && spec.format == OIIO::TypeDesc::FLOAT && spec.depth <= 1 &&
        img->pixel_stride() == c * fs && img->scanline_stride() == w * c * fs) {
        auto* keep = new ImagePtr(img);
        py::capsule owner(keep, [](void* p) { delete static_cast<ImagePtr*>(p); });
        out = py::array_t<float>({h, w, c}, {w * c * fs, c * fs, fs}, pixels, owner);
    } else {
        out = py::array_t<float>({h, w, c});
        img->get_pixels(img->roi(), OIIO::TypeDesc::FLOAT, out.mutable_data());
    }
    out.attr("setflags")(py::arg("write") = false);  // cached images are shared and immutable
    return out;
}

py::object value_to_python(const Value& v) {
    if (auto img = v.shared<OIIO::ImageBuf>()) return image_to_array(img);
    if (auto* f = v.get<float>()) return py::float_(*f);
    if (auto* i = v.get<int64_t>()) return py::int_(*i);
    if (auto* b = v.get<bool>()) return py::bool_(*b);
    if (auto* s = v.get<std::string>()) return py::str(*s);
    if (auto* c = v.get<Color3>()) return py::make_tuple((*c)[0], (*c)[1], (*c)[2]);
    if (auto* m = v.get<render::Material>()) return py::cast(*m);
    if (auto* c = v.get<Curve>()) {
        py::list pts;
        for (const auto& p : c->points) pts.append(py::make_tuple(p.x, p.y));
        return pts;
    }
    if (v.empty()) return py::none();
    raise("Error", "a value of port type '" + v.type() + "' cannot be passed to Python");
}

Value python_to_value(const py::handle& obj, const std::string& type, const std::string& what) {
    try {
        if (type == types::image) return make_image(array_to_image(obj, what));
        if (type == nodes::kMaterialType) {
            if (!py::isinstance<render::Material>(obj)) raise_type(what + ": expects a matgraph.Material, got " + type_name(obj));
            return nodes::make_material(obj.cast<render::Material>());
        }
        if (type == types::float_) return make_float(obj.cast<float>());
        if (type == types::int_ && !py::isinstance<py::float_>(obj)) return make_int(obj.cast<int64_t>());
        if (type == types::bool_) return make_bool(obj.cast<bool>());
        if (type == types::string && py::isinstance<py::str>(obj)) return make_string(obj.cast<std::string>());
        if (type == types::color3) return make_color3(obj.cast<Color3>());
        if (type == types::vector3) return make_vector3(obj.cast<Vector3>());
        if (type == types::curve) {
            Curve c;
            if (!curve_from_json(python_to_json(obj, what), c)) raise_type(what + ": expects a curve [(x, y), ...]");
            return make_curve(std::move(c));
        }
    } catch (const py::cast_error&) {
    }
    raise_type(what + ": expects a value of port type '" + type + "', got " + type_name(obj));
}

nlohmann::json python_to_json(const py::handle& h, const std::string& what) {
    if (h.is_none()) return nullptr;
    if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
    if (py::isinstance<py::int_>(h)) return h.cast<int64_t>();
    if (py::isinstance<py::float_>(h)) {
        const double d = h.cast<double>();
        if (!std::isfinite(d)) raise("ParameterError", what + ": expects a finite number, got " + std::to_string(d));
        return d;
    }
    if (py::isinstance<py::str>(h)) return h.cast<std::string>();
    if (py::hasattr(h, "__fspath__")) return py::str(h.attr("__fspath__")()).cast<std::string>();
    if (py::isinstance<py::dict>(h)) {
        nlohmann::json obj = nlohmann::json::object();
        for (auto [k, v] : h.cast<py::dict>()) obj[py::str(k).cast<std::string>()] = python_to_json(v, what);
        return obj;
    }
    if (py::isinstance<py::array>(h) && py::reinterpret_borrow<py::array>(h).ndim() <= 2)
        return python_to_json(h.attr("tolist")(), what);
    if (py::isinstance<py::sequence>(h)) {
        nlohmann::json arr = nlohmann::json::array();
        for (auto item : h.cast<py::sequence>()) arr.push_back(python_to_json(item, what));
        return arr;
    }
    if (py::hasattr(h, "__float__")) return python_to_json(py::float_(h.attr("__float__")()), what);
    raise_type(what + ": cannot use a value of Python type '" + type_name(h) + "' as a parameter");
}

py::object json_to_python(const nlohmann::json& j) {
    switch (j.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    case nlohmann::json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
        py::list l;
        for (const auto& v : j) l.append(json_to_python(v));
        return l;
    }
    case nlohmann::json::value_t::object: {
        py::dict d;
        for (const auto& [k, v] : j.items()) d[py::str(k)] = json_to_python(v);
        return d;
    }
    default: return py::none();
    }
}

py::object map_to_python(const render::Map& m) {
    if (m.image) return image_to_array(m.image);
    return py::cast(m.constant);
}

render::Map python_to_map(const py::handle& obj, const std::string& what) {
    if (py::isinstance<py::array>(obj)) {
        py::array a = py::reinterpret_borrow<py::array>(obj);
        if (a.ndim() == 1 || a.ndim() == 0) return python_to_map(a.attr("tolist")(), what);
        return render::Map(array_to_image(obj, what));
    }
    if (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj))
        return render::Map(std::vector<float>{obj.cast<float>()});
    if (py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj)) {
        std::vector<float> c;
        for (auto v : obj.cast<py::sequence>()) {
            if (!py::isinstance<py::float_>(v) && !py::isinstance<py::int_>(v))
                raise_type(what + ": a constant map is a list of numbers, got an item of type " + type_name(v));
            c.push_back(v.cast<float>());
        }
        if (c.empty()) raise_type(what + ": a constant map needs at least one value");
        return render::Map(std::move(c));
    }
    raise_type(what + ": expects a numpy array (h, w[, c]) or a constant (number or list of numbers), got " +
               type_name(obj));
}

}  // namespace matgraph::pybind
