// matgraph — python/material_bind.cpp: matgraph.Material, the maps of one material (render/material.h).
// Maps are arrays (read-only views, see arrays.cpp) or constants (lists of floats); matgraph/material.py adds
// the `maps` mapping on top of the properties bound here.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <deque>

#include "python/bind.h"

namespace matgraph::pybind {
namespace {

using render::Material;

render::TiltCurve tilt_from_python(const py::handle& obj) {
    render::TiltCurve t;
    py::object pts = py::reinterpret_borrow<py::object>(obj);
    if (py::isinstance<py::dict>(obj)) {
        py::dict d = obj.cast<py::dict>();
        if (!d.contains("points")) raise_type("tilt: a dict tilt needs 'points'");
        pts = d["points"];
        if (d.contains("interpolation")) {
            const std::string how = py::str(d["interpolation"]);
            if (how != "linear" && how != "monotone")
                raise("ParameterError", "tilt: interpolation is 'linear' or 'monotone', got '" + how + "'");
            t.linear = how == "linear";
        }
    }
    if (!py::isinstance<py::sequence>(pts) && !py::isinstance<py::array>(pts))
        raise_type("tilt: expects a sequence of (x, y) points");
    t.points.clear();
    for (auto p : pts.cast<py::sequence>()) {
        if (!py::isinstance<py::sequence>(p) || py::len(p) != 2) raise_type("tilt: each point is a pair (x, y)");
        const auto xy = p.cast<std::pair<float, float>>();
        if (!(xy.first >= 0.f && xy.first <= 1.f && xy.second >= 0.f && xy.second <= 1.f))
            raise("ParameterError", "tilt: points lie in [0, 1] x [0, 1]");
        if (!t.points.empty() && xy.first <= t.points.back().first)
            raise("ParameterError", "tilt: point x values must increase");
        t.points.push_back(xy);
    }
    if (t.points.size() < 2) raise("ParameterError", "tilt: needs at least two points");
    return t;
}

py::list tilt_to_python(const render::TiltCurve& t) {
    py::list l;
    for (const auto& [x, y] : t.points) l.append(py::make_tuple(x, y));
    return l;
}

std::vector<render::Map> specular_from_python(const py::handle& obj) {
    if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::array>(obj))
        raise_type("specular: expects a list of maps (arrays or constants), one per specular map");
    std::vector<render::Map> maps;
    int k = 0;
    for (auto item : obj.cast<py::sequence>()) maps.push_back(python_to_map(item, "specular[" + std::to_string(k++) + "]"));
    if (int(maps.size()) > render::kMaxSpecularMaps)
        raise("ParameterError", "specular: at most " + std::to_string(render::kMaxSpecularMaps) + " maps");
    return maps;
}

// The named single maps, for the properties and the kwargs constructor.
const std::vector<std::pair<const char*, render::Map Material::*>>& named_maps() {
    static const std::vector<std::pair<const char*, render::Map Material::*>> m = {
        {"height", &Material::height},       {"diffuse", &Material::diffuse},   {"specular_mask", &Material::specular_mask},
        {"fresnel", &Material::fresnel},     {"index", &Material::index},       {"rotation", &Material::rotation}};
    return m;
}

void set_attribute(Material& m, const std::string& name, const py::handle& v) {
    for (const auto& [n, member] : named_maps())
        if (name == n) {
            m.*member = v.is_none() ? render::Map() : python_to_map(v, name);
            return;
        }
    if (name == "specular") m.specular_maps = specular_from_python(v);
    else if (name == "depth") m.depth = v.cast<float>();
    else if (name == "specular_scale") m.specular_scale = v.cast<float>();
    else if (name == "tilt") m.tilt = tilt_from_python(v);
    else if (name == "tiling") std::tie(m.tiling_u, m.tiling_v) = v.cast<std::pair<float, float>>();
    else if (name == "provenance") m.provenance = python_to_json(v, "provenance");
    else raise_type("Material: unknown keyword '" + name + "' (maps: height, diffuse, specular, specular_mask, "
                    "fresnel, index, rotation; settings: depth, specular_scale, tilt, tiling, provenance)");
}

}  // namespace

void bind_material(py::module_& m) {
    auto cls = py::class_<Material>(m, "Material",
                                    "The maps of one material (docs/SPEC.md section 2): arrays or constants.");
    cls.def(py::init([](const py::kwargs& kw) {
                Material mt;
                for (auto [k, v] : kw) set_attribute(mt, py::str(k), v);
                return mt;
            }),
            "Material(**maps_and_settings): e.g. Material(diffuse=arr, height=h, specular=[s0, s1], index=idx).")
        .def_static("load", [](const std::filesystem::path& dir) {
            Material mt;
            std::string error;
            bool ok;
            {
                py::gil_scoped_release release;
                ok = render::load_material(dir, mt, error);
            }
            if (!ok) raise_classified("IOError", error);
            return mt;
        }, py::arg("dir"), "Reads a material folder (colour maps converted to linear).")
        .def("save", [](const Material& mt, const std::filesystem::path& dir, bool sixteen_bit) {
            auto problems = mt.validate();
            if (!problems.empty()) raise_validation(problems, "save: the material is not valid:");
            std::string error;
            render::SaveOptions o;
            o.sixteen_bit = sixteen_bit;
            bool ok;
            {
                py::gil_scoped_release release;
                ok = render::save_material(mt, dir, error, o);
            }
            if (!ok) raise("IOError", error);
        }, py::arg("dir"), py::arg("sixteen_bit") = true, "Writes the material folder atomically.")
        .def("validate", &Material::validate, py::arg("validated") = nullptr,
             "Every problem that makes the material unusable (empty = valid).")
        .def("copy", [](const Material& mt) { return Material(mt); }, "A copy (images are shared: they are immutable).")
        .def_property("specular",
                      [](const Material& mt) {
                          py::list l;
                          for (const auto& s : mt.specular_maps) l.append(map_to_python(s));
                          return l;
                      },
                      [](Material& mt, const py::object& v) { mt.specular_maps = specular_from_python(v); },
                      "The specular colour maps S_k (a list; parabolic RGB over the disc).")
        .def_readwrite("depth", &Material::depth, "Height range in units of the texture's width.")
        .def_readwrite("specular_scale", &Material::specular_scale, "Multiplier of every specular map.")
        .def_property("tiling", [](const Material& mt) { return std::make_pair(mt.tiling_u, mt.tiling_v); },
                      [](Material& mt, std::pair<float, float> t) { std::tie(mt.tiling_u, mt.tiling_v) = t; },
                      "Texture repeats (u, v).")
        .def_property("tilt", [](const Material& mt) { return tilt_to_python(mt.tilt); },
                      [](Material& mt, const py::object& v) { mt.tilt = tilt_from_python(v); },
                      "The tilt curve T as [(x, y), ...] in [0,1]^2 (SPEC section 6); set a list of points or "
                      "{'points': [...], 'interpolation': 'linear'|'monotone'}.")
        .def_property("tilt_linear", [](const Material& mt) { return mt.tilt.linear; },
                      [](Material& mt, bool b) { mt.tilt.linear = b; },
                      "True when the tilt curve is piecewise linear (else monotone cubic).")
        .def_property("provenance", [](const Material& mt) { return json_to_python(mt.provenance); },
                      [](Material& mt, const py::object& v) { mt.provenance = python_to_json(v, "provenance"); },
                      "Free-form JSON: graph, source photo, tool version.")
        .def("__repr__", [](const Material& mt) {
            auto shape = [](const render::Map& mp) {
                if (!mp.image) return std::string(mp.constant.empty() ? "none" : "constant");
                const auto& s = mp.image->spec();
                return std::to_string(s.height) + "x" + std::to_string(s.width) + "x" + std::to_string(s.nchannels);
            };
            return "<matgraph.Material diffuse=" + shape(mt.diffuse) + " height=" + shape(mt.height) +
                   " specular=" + std::to_string(mt.specular_maps.size()) + " depth=" + std::to_string(mt.depth) + ">";
        });
    static std::deque<std::string> docs;  // pybind keeps the pointer
    for (const auto& [name, member] : named_maps()) {
        auto mem = member;
        docs.push_back(std::string("The ") + name + " map: a float32 array (h, w, c) or a constant list.");
        cls.def_property(name, [mem](const Material& mt) { return map_to_python(mt.*mem); },
                         [mem, n = std::string(name)](Material& mt, const py::object& v) {
                             mt.*mem = v.is_none() ? render::Map() : python_to_map(v, n);
                         },
                         docs.back().c_str());
    }
}

}  // namespace matgraph::pybind
