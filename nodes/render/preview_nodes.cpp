// matgraph — nodes/render/preview_nodes.cpp: the previews as nodes (thin adapters over render/preview).
#include "nodes/common.h"
#include "render/preview/display.h"
#include "render/preview/preview.h"
#include "render/shading.h"

namespace matgraph::nodes {
namespace {

NodeDecl& meso_params(NodeDecl& d) {
    return d.param_enum("meso", "pom", {"flat", "normal", "pom"},
                        "meso-geometry: none, normal mapping, or parallax occlusion mapping + self-shadow")
        .param_int("min_layers", 8, 1, 1024, "POM layers at normal incidence")
        .param_int("max_layers", 32, 1, 1024, "POM layers at grazing view")
        .param_bool("self_shadow", true, "POM soft self-shadowing (Tatarchuk 2006)")
        .param_float("intensity", 3.14159265, 0.0, 1000.0, "light intensity (pi: white diffuse head-on = 1)")
        .param_path("file", "", "optional: also write the preview here (PNG display-encoded, EXR linear)");
}

// Shared front half of both kernels: the material, compiled, and the shading options.
bool prepare(NodeContext& ctx, std::shared_ptr<const render::ShadingMaterial>& sm, render::PreviewOptions& o) {
    const render::Material* m = ctx.input_as<render::Material>("material");
    if (!m) return ctx.fail("input 'material': no material");
    std::string err;
    sm = render::ShadingMaterial::build(*m, err);
    if (!sm) return ctx.fail("input 'material': " + err);
    if (!render::parse_meso_mode(ctx.param_string("meso"), o.meso.mode))
        return ctx.fail("parameter 'meso': unknown mode '" + ctx.param_string("meso") + "'");
    o.meso.min_layers = int(ctx.param_int("min_layers"));
    o.meso.max_layers = int(ctx.param_int("max_layers"));
    if (o.meso.max_layers < o.meso.min_layers)
        return ctx.fail("parameter 'max_layers': must be at least min_layers");
    o.meso.self_shadow = ctx.param_bool("self_shadow");
    o.light_intensity = float(ctx.param_float("intensity"));
    return true;
}

bool finish(NodeContext& ctx, const char* port, OIIO::ImageBuf&& img) {
    const auto file = ctx.param_path("file");
    if (!file.empty()) {
        std::string err;
        if (!render::write_preview_image(img, file, err)) return ctx.fail("parameter 'file': " + err);
    }
    ctx.set_output_image(port, std::move(img));
    return true;
}

const NodeRegistrar reg_sheet([] {
    NodeDecl d("preview_sheet", "render",
               "Specular design sheet (SPEC 8): nine viewports of a flat sample under their own (L, V), then each "
               "specular colour map with red dots at the viewports' half vectors.");
    d.input("material", kMaterialType, "the material to preview")
        .param_path("layout", "", "optional sheet layout JSON (viewports: [{light, view}], sizes); '' = default")
        .param_int("viewport_size", 170, 8, 4096, "pixels per viewport side (overrides the layout)")
        .param_bool("labels", true, "number the viewports and dots");
    meso_params(d)
        .output("sheet", types::image, "the sheet, linear RGB")
        .set_kernel([](NodeContext& ctx) {
            std::shared_ptr<const render::ShadingMaterial> sm;
            render::PreviewOptions o;
            if (!prepare(ctx, sm, o)) return false;
            render::SheetLayout layout = render::default_sheet_layout();
            std::string err;
            const auto lf = ctx.param_path("layout");
            if (!lf.empty() && !render::read_sheet_layout(lf, layout, err)) return ctx.fail("parameter 'layout': " + err);
            layout.viewport_size = int(ctx.param_int("viewport_size"));
            layout.disc_size = layout.viewport_size;
            layout.labels = ctx.param_bool("labels");
            OIIO::ImageBuf img;
            if (!render::render_design_sheet(*sm, layout, img, err, o)) return ctx.fail(err);
            return finish(ctx, "sheet", std::move(img));
        });
    return d;
});

const NodeRegistrar reg_object([] {
    NodeDecl d("object_preview", "render",
               "Object preview (SPEC 8): a sphere or plane under one directional light, direct lighting only.");
    d.input("material", kMaterialType, "the material to preview")
        .param_enum("shape", "sphere", {"sphere", "plane"}, "the object")
        .param_int("size", 512, 16, 8192, "image side in pixels")
        .param_float("light_azimuth", -35.0, -360.0, 360.0, "degrees; 0 = from the camera, 90 = from the right")
        .param_float("light_elevation", 35.0, -90.0, 90.0, "degrees; 90 = from above")
        .param_float("uv_scale", 0.0, 0.0, 1000.0,
                     "texture repeats across the object (0 = automatic: sphere 2 x 1, plane 1 x 1)");
    meso_params(d)
        .output("image", types::image, "the preview, linear RGB")
        .set_kernel([](NodeContext& ctx) {
            std::shared_ptr<const render::ShadingMaterial> sm;
            render::ObjectPreviewOptions o;
            if (!prepare(ctx, sm, o.shading)) return false;
            if (!render::parse_preview_shape(ctx.param_string("shape"), o.shape))
                return ctx.fail("parameter 'shape': unknown shape '" + ctx.param_string("shape") + "'");
            o.size = int(ctx.param_int("size"));
            o.light_azimuth_deg = float(ctx.param_float("light_azimuth"));
            o.light_elevation_deg = float(ctx.param_float("light_elevation"));
            const float s = float(ctx.param_float("uv_scale"));
            if (s > 0.f) o.uv_scale = o.shape == render::PreviewShape::sphere ? glm::vec2(2 * s, s) : glm::vec2(s, s);
            OIIO::ImageBuf img;
            std::string err;
            if (!render::render_object_preview(*sm, o, img, err)) return ctx.fail(err);
            return finish(ctx, "image", std::move(img));
        });
    return d;
});

}  // namespace
}  // namespace matgraph::nodes
