// matgraph — python/render_bind.cpp: the previews (render/preview) of a matgraph.Material, returning float32
// arrays, and their writer (the display transform of `matgraph preview`). Every render runs through
// run_cancellable; the path tracer is in trace_bind.cpp.
#include <cmath>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "python/bind.h"
#include "render/preview/display.h"
#include "render/preview/preview.h"
#include "render/shading.h"

namespace matgraph::pybind {
namespace {

using render::Material;

std::shared_ptr<const render::ShadingMaterial> compile(const Material& m, const char* what) {
    auto problems = m.validate();
    if (!problems.empty()) raise_validation(problems, std::string(what) + ": the material is not valid:");
    std::string error;
    std::shared_ptr<const render::ShadingMaterial> sm;
    {
        py::gil_scoped_release release;
        sm = render::ShadingMaterial::build(m, error);
    }
    if (!sm) raise("ValidationError", std::string(what) + ": " + error);
    return sm;
}

render::PreviewOptions shading_options(const std::string& meso, int min_layers, int max_layers, bool self_shadow,
                                       float intensity, const char* what) {
    render::PreviewOptions o;
    if (!render::parse_meso_mode(meso, o.meso.mode))
        raise("ParameterError", std::string(what) + ": meso is 'flat', 'normal', 'pom' or 'displacement', got '" + meso + "'");
    if (min_layers < 1 || max_layers < min_layers || max_layers > 1024)
        raise("ParameterError", std::string(what) + ": layers need 1 <= min_layers <= max_layers <= 1024");
    if (!(intensity >= 0.f) || !std::isfinite(intensity))
        raise("ParameterError", std::string(what) + ": intensity must be a finite number >= 0");
    o.meso.min_layers = min_layers;
    o.meso.max_layers = max_layers;
    o.meso.self_shadow = self_shadow;
    o.light_intensity = intensity;
    return o;
}

std::pair<float, float> light_angles(const py::handle& light, const char* what) {
    if (!py::isinstance<py::sequence>(light) || py::len(light) != 2)
        raise_type(std::string(what) + ": light expects (azimuth, elevation) in degrees");
    auto ae = light.cast<std::pair<float, float>>();
    if (!std::isfinite(ae.first) || !std::isfinite(ae.second) || ae.second < -90.f || ae.second > 90.f)
        raise("ParameterError", std::string(what) + ": light elevation lies in [-90, 90] degrees");
    return ae;
}

py::array finish_image(OIIO::ImageBuf&& img) {
    return image_to_array(std::make_shared<const OIIO::ImageBuf>(std::move(img)));
}

py::array preview_sheet(const Material& m, const py::object& light, const py::object& layout, int viewport_size,
                        bool labels, const std::string& meso, int min_layers, int max_layers, bool self_shadow,
                        float intensity, const py::object& progress, const py::object& cancel) {
    auto sm = compile(m, "preview_sheet");
    auto o = shading_options(meso, min_layers, max_layers, self_shadow, intensity, "preview_sheet");
    render::SheetLayout l = render::default_sheet_layout();
    std::string error;
    if (py::isinstance<py::dict>(layout)) {
        if (!render::sheet_layout_from_json(python_to_json(layout, "layout"), l, error))
            raise("ParameterError", "preview_sheet: layout: " + error);
    } else if (!layout.is_none()) {
        if (!render::read_sheet_layout(layout.cast<std::filesystem::path>(), l, error))
            raise_classified("ParameterError", "preview_sheet: layout: " + error);
    }
    if (viewport_size > 0) {
        if (viewport_size < 8 || viewport_size > 4096) raise("ParameterError", "preview_sheet: viewport_size lies in [8, 4096]");
        l.viewport_size = l.disc_size = viewport_size;
    }
    l.labels = labels;
    if (!light.is_none()) {
        auto [az, el] = light_angles(light, "preview_sheet");
        const glm::vec3 dir = render::preview_light_direction(az, el);
        if (dir.z <= 1e-4f) raise("ParameterError", "preview_sheet: the light must be in front of the sample (z > 0)");
        for (auto& vp : l.viewports) vp.light = dir;
    }
    OIIO::ImageBuf img;
    bool ok = false;
    if (run_cancellable([&](const std::atomic<bool>&, Progress& p) {
            p.report(0, 1, "preview_sheet");
            ok = render::render_design_sheet(*sm, l, img, error, o);
            p.report(1, 1, "preview_sheet");
        }, progress, cancel))
        raise("CancelledError", "preview_sheet: cancelled");
    if (!ok) raise("Error", "preview_sheet: " + error);
    return finish_image(std::move(img));
}

py::array object_preview(const Material& m, const std::string& shape, int size, const py::object& light,
                         float uv_scale, const std::string& meso, int min_layers, int max_layers, bool self_shadow,
                         float intensity, const py::object& progress, const py::object& cancel) {
    auto sm = compile(m, "object_preview");
    render::ObjectPreviewOptions o;
    o.shading = shading_options(meso, min_layers, max_layers, self_shadow, intensity, "object_preview");
    if (!render::parse_preview_shape(shape, o.shape) || o.shape == render::PreviewShape::mesh)
        raise("ParameterError", "object_preview: shape is 'sphere' or 'plane', got '" + shape + "'");
    if (size < 16 || size > 8192) raise("ParameterError", "object_preview: size lies in [16, 8192]");
    o.size = size;
    std::tie(o.light_azimuth_deg, o.light_elevation_deg) = light_angles(light, "object_preview");
    if (!(uv_scale >= 0.f)) raise("ParameterError", "object_preview: uv_scale must be >= 0");
    if (uv_scale > 0.f) o.uv_scale = o.shape == render::PreviewShape::sphere ? glm::vec2(2 * uv_scale, uv_scale)
                                                                             : glm::vec2(uv_scale, uv_scale);
    OIIO::ImageBuf img;
    std::string error;
    bool ok = false;
    if (run_cancellable([&](const std::atomic<bool>&, Progress& p) {
            p.report(0, 1, "object_preview");
            ok = render::render_object_preview(*sm, o, img, error);
            p.report(1, 1, "object_preview");
        }, progress, cancel))
        raise("CancelledError", "object_preview: cancelled");
    if (!ok) raise("Error", "object_preview: " + error);
    return finish_image(std::move(img));
}

void write_preview(const py::handle& image, const std::filesystem::path& file) {
    ImagePtr img = array_to_image(image, "write_preview: image");
    std::string error;
    bool ok;
    {
        py::gil_scoped_release release;
        ok = render::write_preview_image(*img, file, error);
    }
    if (!ok) raise_classified("Error", "write_preview: " + error);
}

}  // namespace

void bind_render(py::module_& m) {
    m.def("preview_sheet", &preview_sheet, py::arg("material"), py::arg("light") = py::none(),
          py::arg("layout") = py::none(), py::arg("viewport_size") = 0, py::arg("labels") = true,
          py::arg("meso") = "pom", py::arg("min_layers") = 8, py::arg("max_layers") = 32, py::arg("self_shadow") = true,
          py::arg("intensity") = 3.14159265f, py::arg("progress") = py::none(), py::arg("cancel") = py::none());
    m.def("object_preview", &object_preview, py::arg("material"), py::arg("shape") = "sphere", py::arg("size") = 512,
          py::arg("light") = py::make_tuple(-35.0, 35.0), py::arg("uv_scale") = 0.f, py::arg("meso") = "pom",
          py::arg("min_layers") = 8, py::arg("max_layers") = 32, py::arg("self_shadow") = true,
          py::arg("intensity") = 3.14159265f, py::arg("progress") = py::none(), py::arg("cancel") = py::none());
    m.def("write_preview", &write_preview, py::arg("image"), py::arg("file"));
}

}  // namespace matgraph::pybind
