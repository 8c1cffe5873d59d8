// matgraph — python/trace_bind.cpp: the path tracer (render/trace) from Python: a loaded Scene (kept between
// renders, so the tiles of one image load it once per process), renders of the whole image, a tile or a
// sample range into a Film (the render with, for parts, its fixed-point sample sums), and the merge of parts
// (render/trace/merge.h, the same code as `matgraph merge`). Every long call releases the GIL.
#include <algorithm>
#include <cstring>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "python/bind.h"
#include "render/shading.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/merge.h"
#include "render/trace/scene.h"

namespace matgraph::pybind {
namespace {

namespace tr = render::trace;
using render::Material;

/// A scene file loaded once, its first material possibly replaced; read-only afterwards.
struct PyScene {
    tr::Scene scene;
    std::string material_id;  ///< what replaced the first material ("" = the scene's own)
};

/// A render's film (RenderResult): the whole image, or a part keeping its sums for merge_parts.
struct PyFilm {
    tr::RenderResult r;
};

// FNV-1a over raw bytes, chained.
uint64_t fnv(const void* data, size_t n, uint64_t h) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

uint64_t hash_map(const render::Map& m, uint64_t h) {
    if (!m.image) return fnv(m.constant.data(), m.constant.size() * sizeof(float), fnv("c", 1, h));
    const OIIO::ImageSpec& s = m.image->spec();
    const int dims[3] = {s.width, s.height, s.nchannels};
    h = fnv(dims, sizeof dims, fnv("i", 1, h));
    std::vector<float> row(size_t(s.width) * size_t(s.nchannels));
    for (int y = s.y; y < s.y + s.height; ++y) {  // a row at a time: no copy of a large map
        OIIO::ROI roi(s.x, s.x + s.width, y, y + 1, 0, 1, 0, s.nchannels);
        m.image->get_pixels(roi, OIIO::TypeDesc::FLOAT, row.data());
        h = fnv(row.data(), row.size() * sizeof(float), h);
    }
    return h;
}

// An in-memory material's identity for the render key: a digest of every map and setting that shades.
std::string material_digest(const Material& m) {
    uint64_t h = 1469598103934665603ull;
    for (const render::Map* map :
         {&m.height, &m.diffuse, &m.specular_mask, &m.fresnel, &m.index, &m.rotation})
        h = hash_map(*map, h);
    for (const auto& s : m.specular_maps) h = hash_map(s, h);
    for (const auto& [x, y] : m.tilt.points) {
        const float xy[2] = {x, y};
        h = fnv(xy, sizeof xy, h);
    }
    const float scalars[5] = {m.depth, m.specular_scale, m.tiling_u, m.tiling_v, m.tilt.linear ? 1.f : 0.f};
    h = fnv(scalars, sizeof scalars, h);
    char hex[24];
    std::snprintf(hex, sizeof hex, "memory:%016llx", (unsigned long long)h);
    return hex;
}

std::shared_ptr<PyScene> load_scene(const std::filesystem::path& file, const py::object& material) {
    auto s = std::make_shared<PyScene>();
    const Material* m = nullptr;
    if (!material.is_none()) {
        if (!py::isinstance<Material>(material))
            raise_type("load_scene: material expects a matgraph.Material");
        m = &material.cast<const Material&>();
        auto problems = m->validate();
        if (!problems.empty()) raise_validation(problems, "load_scene: the material is not valid:");
    }
    std::string error, kind = "Error";
    {
        py::gil_scoped_release release;
        if (!tr::load_scene(file, s->scene, error)) {
            error = "render: " + error;
        } else {
            if (m) {
                tr::MaterialSlot slot;
                if (!tr::make_material_slot(*m, "material", slot, error)) {
                    error = "render: " + error;
                    kind = "ValidationError";
                } else {
                    s->material_id = material_digest(*m);
                    if (s->scene.materials.empty())
                        s->scene.materials.push_back(slot);
                    else {
                        slot.name = s->scene.materials[0].name;
                        s->scene.materials[0] = slot;
                    }
                }
            }
        }
    }
    if (!error.empty()) raise_classified(kind.c_str(), error);
    return s;
}

// (x0, y0, x1, y1) or (first, count) from a Python sequence, or an empty vector for None.
std::vector<int> int_tuple(const py::object& obj, size_t n, const char* what) {
    if (obj.is_none()) return {};
    if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj) || py::len(obj) != n)
        raise_type(std::string("render: ") + what);
    return obj.cast<std::vector<int>>();
}

std::shared_ptr<PyFilm> render_film(const PyScene& s, int spp, int width, int height, int max_depth, int seed,
                                    int threads, double time_limit, const py::object& tile,
                                    const py::object& samples, const py::object& progress,
                                    const py::object& cancel) {
    tr::RenderOptions opt = tr::options_from_scene(s.scene);
    auto positive = [](int v, int lo, int hi, const char* name) {
        if (v != 0 && (v < lo || v > hi))
            raise("ParameterError", std::string("render: ") + name + " lies in [" + std::to_string(lo) +
                                        ", " + std::to_string(hi) + "] (0 = the scene's)");
        return v;
    };
    if (positive(spp, 1, 1 << 20, "spp")) opt.spp = spp;
    if (positive(width, 1, 16384, "width")) opt.width = width;
    if (positive(height, 1, 16384, "height")) opt.height = height;
    if (positive(max_depth, 1, 1024, "max_depth")) opt.max_depth = max_depth;
    if (seed >= 0) opt.seed = uint32_t(seed);
    if (threads < 0) raise("ParameterError", "render: threads must be >= 0");
    if (!(time_limit >= 0.0)) raise("ParameterError", "render: time_limit must be >= 0");
    opt.threads = threads;
    opt.time_limit = time_limit;
    const auto t = int_tuple(tile, 4, "tile expects (x0, y0, x1, y1)");
    const auto r = int_tuple(samples, 2, "samples expects (first, count)");
    if (!t.empty()) {
        if (t[0] < 0 || t[1] < 0 || t[2] <= t[0] || t[3] <= t[1])
            raise("ParameterError", "render: tile (x0, y0, x1, y1) needs 0 <= x0 < x1 and 0 <= y0 < y1");
        opt.tile_x0 = t[0], opt.tile_y0 = t[1], opt.tile_x1 = t[2], opt.tile_y1 = t[3];
    }
    if (!r.empty()) {
        if (r[0] < 0 || r[1] < 1)
            raise("ParameterError", "render: samples (first, count) needs first >= 0, count >= 1");
        opt.sample_first = r[0], opt.sample_count = r[1];
    }
    opt.keep_sums = !t.empty() || !r.empty();
    auto film = std::make_shared<PyFilm>();
    std::string error;
    bool ok = false;
    const bool cancelled = run_cancellable(
        [&](const std::atomic<bool>& flag, Progress& p) {
            opt.cancel = &flag;
            opt.progress = [&p](double f) { p.report(int(std::lround(f * 1000.0)), 1000, "render"); };
            ok = tr::render(s.scene, opt, film->r, error);
        },
        progress, cancel);
    if (cancelled) raise("CancelledError", "render: cancelled");
    if (!ok) raise("Error", "render: " + error);
    film->r.render_key = tr::render_key(s.scene.source_bytes, s.material_id, opt);
    return film;
}

py::array plane(const std::vector<float>& v, int w, int h, int c) {
    py::array_t<float> a({h, w, c});
    if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(float));
    a.attr("setflags")(py::arg("write") = false);
    return a;
}

std::shared_ptr<PyFilm> merge_parts(const py::sequence& parts) {
    std::vector<tr::RenderPart> in(py::len(parts));
    std::vector<std::filesystem::path> files(in.size());
    for (size_t i = 0; i < in.size(); ++i) {
        py::object p = parts[i];
        if (py::isinstance<PyFilm>(p)) {
            in[i].result = p.cast<const PyFilm&>().r;
            in[i].file = "part " + std::to_string(i);
            if (in[i].result.sums.count.empty())
                raise("Error", "merge_parts: part " + std::to_string(i) +
                                   " has no sample sums (render it with tile= or samples=)");
        } else {
            files[i] = p.cast<std::filesystem::path>();
        }
    }
    auto out = std::make_shared<PyFilm>();
    std::string error;
    {
        py::gil_scoped_release release;
        for (size_t i = 0; i < in.size() && error.empty(); ++i)
            if (!files[i].empty()) tr::read_render_part(files[i], in[i], error);
        if (error.empty()) tr::merge_render_parts(in, out->r, error);
    }
    if (!error.empty()) raise_classified("Error", "merge_parts: " + error);
    return out;
}

// Pickling: a dict of the fields and the raw bytes of every buffer, so a part travels between processes (a
// Dask result) with its sums exact.
template <class T>
py::bytes raw(const std::vector<T>& v) {
    return py::bytes(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
template <class T>
void unraw(const py::handle& b, size_t expected, std::vector<T>& v, const char* what) {
    char* data = nullptr;
    Py_ssize_t n = 0;
    if (PyBytes_AsStringAndSize(b.ptr(), &data, &n) != 0) throw py::error_already_set();
    if (size_t(n) != expected * sizeof(T))
        raise("Error", std::string("Film: a pickled '") + what + "' has the wrong size");
    v.resize(expected);
    if (n) std::memcpy(v.data(), data, size_t(n));
}

py::dict film_state(const PyFilm& f) {
    const tr::RenderResult& r = f.r;
    py::dict d;
    d["ints"] = py::make_tuple(r.width, r.height, r.x, r.y, r.full_width, r.full_height, r.sample_first,
                               r.sample_count, r.spp_total, r.max_spp, r.seed, r.adaptive, r.stopped_early,
                               r.sums.width, r.sums.height);
    d["counts"] = py::make_tuple(r.samples, r.rays, r.rejected);
    d["times"] = py::make_tuple(r.seconds, r.build_seconds);
    d["strings"] = py::make_tuple(r.render_key, r.strategy);
    d["beauty"] = raw(r.beauty), d["albedo"] = raw(r.albedo), d["normal"] = raw(r.normal);
    d["depth"] = raw(r.depth), d["spp"] = raw(r.spp), d["variance"] = raw(r.variance);
    d["sums"] = raw(r.sums.q), d["sum_counts"] = raw(r.sums.count);
    py::list objects;
    for (const tr::ObjectGeometry& g : r.objects)
        objects.append(py::make_tuple(g.name, int(g.meso), g.level, g.triangles, g.relief_px, g.edge_px,
                                      g.texel_level, g.reason));
    d["objects"] = objects;
    return d;
}

// One object's geometry as Python sees it (Film.objects).
py::dict object_geometry_dict(const tr::ObjectGeometry& g) {
    py::dict o;
    o["name"] = g.name, o["meso"] = matgraph::render::meso_mode_name(g.meso), o["level"] = g.level;
    o["triangles"] = g.triangles, o["relief_px"] = g.relief_px, o["edge_px"] = g.edge_px;
    o["texel_level"] = g.texel_level, o["reason"] = g.reason, o["summary"] = tr::describe(g);
    return o;
}

std::shared_ptr<PyFilm> film_from_state(const py::dict& d) {
    auto f = std::make_shared<PyFilm>();
    tr::RenderResult& r = f->r;
    auto i = d["ints"].cast<py::tuple>();
    if (i.size() != 15) raise("Error", "Film: not a pickled film");
    r.width = i[0].cast<int>(), r.height = i[1].cast<int>(), r.x = i[2].cast<int>(), r.y = i[3].cast<int>();
    r.full_width = i[4].cast<int>(), r.full_height = i[5].cast<int>(), r.sample_first = i[6].cast<int>();
    r.sample_count = i[7].cast<int>(), r.spp_total = i[8].cast<int>(), r.max_spp = i[9].cast<int>();
    r.seed = i[10].cast<uint32_t>(), r.adaptive = i[11].cast<bool>(), r.stopped_early = i[12].cast<bool>();
    r.sums.width = i[13].cast<int>(), r.sums.height = i[14].cast<int>();
    std::tie(r.samples, r.rays, r.rejected) = d["counts"].cast<std::tuple<uint64_t, uint64_t, uint64_t>>();
    std::tie(r.seconds, r.build_seconds) = d["times"].cast<std::pair<double, double>>();
    std::tie(r.render_key, r.strategy) = d["strings"].cast<std::pair<std::string, std::string>>();
    if (d.contains("objects"))
        for (const auto& t : d["objects"].cast<py::list>()) {
            const auto o =
                t.cast<std::tuple<std::string, int, int, size_t, float, float, int, std::string>>();
            tr::ObjectGeometry g;
            int meso = 0;
            std::tie(g.name, meso, g.level, g.triangles, g.relief_px, g.edge_px, g.texel_level, g.reason) = o;
            g.meso = matgraph::render::MesoMode(std::clamp(meso, 0, 3));
            r.objects.push_back(std::move(g));
        }
    if (r.width < 0 || r.height < 0 || r.sums.width < 0 || r.sums.height < 0)
        raise("Error", "Film: a pickled film has a negative size");
    const size_t n = size_t(r.width) * size_t(r.height), ns = size_t(r.sums.width) * size_t(r.sums.height);
    unraw(d["beauty"], n * 3, r.beauty, "beauty"), unraw(d["albedo"], n * 3, r.albedo, "albedo");
    unraw(d["normal"], n * 3, r.normal, "normal"), unraw(d["depth"], n, r.depth, "depth");
    unraw(d["spp"], n, r.spp, "spp"), unraw(d["variance"], n, r.variance, "variance");
    unraw(d["sums"], ns * tr::kSumQuantities, r.sums.q, "sums");
    unraw(d["sum_counts"], ns, r.sums.count, "sum_counts");
    return f;
}

void write_film(const PyFilm& f, const std::filesystem::path& file) {
    std::string error;
    bool ok;
    {
        py::gil_scoped_release release;
        ok = tr::write_render(f.r, file, error);
    }
    if (!ok) raise_classified("Error", "Film.write: " + error);
}

}  // namespace

void bind_trace(py::module_& m) {
    py::class_<PyScene, std::shared_ptr<PyScene>>(m, "Scene",
                                                  "A loaded scene file (see matgraph.load_scene).")
        .def_property_readonly(
            "file", [](const PyScene& s) { return s.scene.file; }, "The scene file.")
        .def_property_readonly(
            "width", [](const PyScene& s) { return s.scene.settings.width; },
            "The scene's image width (pixels).")
        .def_property_readonly(
            "height", [](const PyScene& s) { return s.scene.settings.height; },
            "The scene's image height (pixels).")
        .def_property_readonly(
            "spp", [](const PyScene& s) { return s.scene.settings.spp; }, "The scene's samples per pixel.")
        .def("__repr__", [](const PyScene& s) {
            return "<matgraph.Scene '" + s.scene.file.string() + "' " +
                   std::to_string(s.scene.settings.width) + "x" + std::to_string(s.scene.settings.height) +
                   (s.material_id.empty() ? "" : ", material replaced") + ">";
        });
    py::class_<PyFilm, std::shared_ptr<PyFilm>>(m, "Film",
                                                "A render, or a part of one (see matgraph.render).")
        .def_property_readonly(
            "width", [](const PyFilm& f) { return f.r.width; }, "Width of this film (the tile's for a part).")
        .def_property_readonly(
            "height", [](const PyFilm& f) { return f.r.height; },
            "Height of this film (the tile's for a part).")
        .def_property_readonly(
            "x", [](const PyFilm& f) { return f.r.x; }, "Column of the film's first pixel in the full image.")
        .def_property_readonly(
            "y", [](const PyFilm& f) { return f.r.y; }, "Row of the film's first pixel in the full image.")
        .def_property_readonly(
            "full_width", [](const PyFilm& f) { return f.r.full_width; }, "Width of the full image.")
        .def_property_readonly(
            "full_height", [](const PyFilm& f) { return f.r.full_height; }, "Height of the full image.")
        .def_property_readonly(
            "sample_first", [](const PyFilm& f) { return f.r.sample_first; }, "First sample index rendered.")
        .def_property_readonly(
            "sample_count", [](const PyFilm& f) { return f.r.sample_count; },
            "Number of sample indices rendered.")
        .def_property_readonly(
            "spp_total", [](const PyFilm& f) { return f.r.spp_total; },
            "Samples per pixel of the whole render.")
        .def_property_readonly(
            "is_part", [](const PyFilm& f) { return !f.r.sums.count.empty(); },
            "True when the film keeps its sample sums (a tile or sample range, for merge_parts).")
        .def_property_readonly(
            "render_key", [](const PyFilm& f) { return f.r.render_key; },
            "Identifies scene, material and settings; parts merge only with equal keys.")
        .def_property_readonly(
            "stopped_early", [](const PyFilm& f) { return f.r.stopped_early; },
            "True when cancelled or out of time.")
        .def_property_readonly(
            "seconds", [](const PyFilm& f) { return f.r.seconds; },
            "Wall time of the sampling (summed over parts for a merge).")
        .def_property_readonly(
            "build_seconds", [](const PyFilm& f) { return f.r.build_seconds; },
            "Wall time of the scene build (Embree, displacement).")
        .def_property_readonly(
            "samples", [](const PyFilm& f) { return f.r.samples; }, "Camera paths traced.")
        .def_property_readonly(
            "rays", [](const PyFilm& f) { return f.r.rays; }, "Rays traced.")
        .def_property_readonly(
            "objects",
            [](const PyFilm& f) {
                py::list l;
                for (const tr::ObjectGeometry& g : f.r.objects) l.append(object_geometry_dict(g));
                return l;
            },
            "What each object's height map became, in scene order: dicts of name, meso (displacement, normal "
            "or flat), level, triangles, relief_px, edge_px, texel_level, reason and a one-line summary.")
        .def_property_readonly(
            "beauty", [](const PyFilm& f) { return plane(f.r.beauty, f.r.width, f.r.height, 3); },
            "Linear RGB, float32 (h, w, 3).")
        .def_property_readonly(
            "albedo", [](const PyFilm& f) { return plane(f.r.albedo, f.r.width, f.r.height, 3); },
            "First-hit albedo, float32 (h, w, 3).")
        .def_property_readonly(
            "normal", [](const PyFilm& f) { return plane(f.r.normal, f.r.width, f.r.height, 3); },
            "First-hit shading normal, float32 (h, w, 3).")
        .def_property_readonly(
            "depth", [](const PyFilm& f) { return plane(f.r.depth, f.r.width, f.r.height, 1); },
            "First-hit distance, float32 (h, w, 1).")
        .def_property_readonly(
            "spp", [](const PyFilm& f) { return plane(f.r.spp, f.r.width, f.r.height, 1); },
            "Samples per pixel, float32 (h, w, 1).")
        .def_property_readonly(
            "variance", [](const PyFilm& f) { return plane(f.r.variance, f.r.width, f.r.height, 1); },
            "Variance of each pixel's mean luminance, float32 (h, w, 1).")
        .def(py::pickle(&film_state, &film_from_state))
        .def("write", &write_film, py::arg("file"),
             "Writes the film by extension: .exr with every channel and metadata (and a part's sample sums), "
             "anything else (.png) display-encoded 8-bit; atomically.")
        .def("__repr__", [](const PyFilm& f) {
            return "<matgraph.Film " + std::to_string(f.r.width) + "x" + std::to_string(f.r.height) +
                   " at (" + std::to_string(f.r.x) + ", " + std::to_string(f.r.y) + ") of " +
                   std::to_string(f.r.full_width) + "x" + std::to_string(f.r.full_height) + ", samples " +
                   std::to_string(f.r.sample_first) + ".." +
                   std::to_string(f.r.sample_first + f.r.sample_count - 1) +
                   (f.r.sums.count.empty() ? "" : ", part") + ">";
        });
    m.def("load_scene", &load_scene, py::arg("file"), py::arg("material") = py::none());
    m.def("render_film", &render_film, py::arg("scene"), py::arg("spp") = 0, py::arg("width") = 0,
          py::arg("height") = 0, py::arg("max_depth") = 0, py::arg("seed") = -1, py::arg("threads") = 0,
          py::arg("time_limit") = 0.0, py::arg("tile") = py::none(), py::arg("samples") = py::none(),
          py::arg("progress") = py::none(), py::arg("cancel") = py::none());
    m.def("merge_parts", &merge_parts, py::arg("parts"));
}

}  // namespace matgraph::pybind
