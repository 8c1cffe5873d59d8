// matgraph — nodes/render/preview_nodes.cpp: the previews as nodes (thin adapters over render/preview).
#include "nodes/common.h"
#include "render/preview/display.h"
#include "render/preview/patterns.h"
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

// Procedural sources for the effect samples (render/preview/patterns.h).
const NodeRegistrar reg_text([] {
    NodeDecl d("text_mask", "image",
               "Text written into a map (the paper's 'Hello', Fig. 10/12): a mask and a 2-channel index map.");
    d.param_string("text", "Hello", "the text")
        .param_int("width", 256, 1, 16384, "image width")
        .param_int("height", 256, 1, 16384, "image height")
        .param_int("font_size", 80, 1, 4096, "pixels")
        .param_float("centre_x", 0.5, -1.0, 2.0, "text centre, fraction of the width from the left")
        .param_float("centre_y", 0.5, -1.0, 2.0, "text centre, fraction of the height from the top")
        .param_string("font", "DejaVuSans-Bold", "OIIO font name (block letters when it cannot be loaded)")
        .param_bool("block_letters", false, "always use the built-in 5x7 block letters")
        .output("mask", types::image, "1 inside the text, 0 outside, 1 channel")
        .output("index", types::image, "2 channels: (1 - mask, mask), weights of specular maps 0 and 1")
        .set_kernel([](NodeContext& ctx) {
            render::TextMaskOptions o;
            o.text = ctx.param_string("text");
            o.width = int(ctx.param_int("width"));
            o.height = int(ctx.param_int("height"));
            o.font_size = int(ctx.param_int("font_size"));
            o.centre_x = float(ctx.param_float("centre_x"));
            o.centre_y = float(ctx.param_float("centre_y"));
            o.font = ctx.param_string("font");
            o.force_block_letters = ctx.param_bool("block_letters");
            OIIO::ImageBuf mask;
            std::string how, err;
            if (!render::text_mask(o, mask, how, err)) return ctx.fail(err);
            std::vector<float> m = read_pixels(mask), idx(m.size() * 2);
            for (size_t i = 0; i < m.size(); ++i) {
                m[i] = std::clamp(m[i], 0.f, 1.f);
                idx[2 * i] = 1.f - m[i];
                idx[2 * i + 1] = m[i];
            }
            ctx.set_output_image("mask", image_from_pixels(o.width, o.height, 1, m));
            ctx.set_output_image("index", image_from_pixels(o.width, o.height, 2, idx));
            return true;
        });
    return d;
});

const NodeRegistrar reg_spray([] {
    NodeDecl d("spray_dots", "image", "Spray-like dots (the sparkle map, Fig. 15): a mask and a random hue per dot.");
    d.param_int("width", 256, 1, 16384, "image width")
        .param_int("height", 256, 1, 16384, "image height")
        .param_int("count", 300, 0, 10000000, "number of dots")
        .param_float("radius_min", 0.8, 0.01, 1000.0, "smallest dot radius, pixels")
        .param_float("radius_max", 2.5, 0.01, 1000.0, "largest dot radius, pixels")
        .param_int("seed", 1, 0, 2147483647, "random seed")
        .output("mask", types::image, "dots, 1 channel, soft edges")
        .output("rotation", types::image, "hue-encoded rotation: a random angle per dot, 0 (black) elsewhere")
        .set_kernel([](NodeContext& ctx) {
            render::SprayOptions o;
            o.width = int(ctx.param_int("width"));
            o.height = int(ctx.param_int("height"));
            o.count = int(ctx.param_int("count"));
            o.radius_min = float(ctx.param_float("radius_min"));
            o.radius_max = float(ctx.param_float("radius_max"));
            o.seed = uint32_t(ctx.param_int("seed"));
            OIIO::ImageBuf mask, rot;
            std::string err;
            if (!render::spray_dots(o, mask, rot, err)) return ctx.fail(err);
            ctx.set_output_image("mask", std::move(mask));
            ctx.set_output_image("rotation", std::move(rot));
            return true;
        });
    return d;
});

const NodeRegistrar reg_cells([] {
    NodeDecl d("cell_pattern", "image", "Tileable cell relief (leather grain, pebbles): height and base colour.");
    d.param_int("width", 256, 1, 16384, "image width")
        .param_int("height", 256, 1, 16384, "image height")
        .param_int("cells", 12, 1, 1024, "cells per side")
        .param_float("roundness", 0.6, 0.0, 1.0, "0 = sharp ridges, 1 = rounded pebbles")
        .param_float("grain", 0.15, 0.0, 1.0, "fine noise in the height")
        .param_color3("color", Color3{0.55f, 0.42f, 0.30f}, "linear base colour")
        .param_float("color_variation", 0.35, 0.0, 1.0, "darkening of the grooves")
        .param_int("seed", 1, 0, 2147483647, "random seed")
        .output("height", types::image, "height, 1 channel, 0..1")
        .output("color", types::image, "linear RGB colour")
        .set_kernel([](NodeContext& ctx) {
            render::CellOptions o;
            o.width = int(ctx.param_int("width"));
            o.height = int(ctx.param_int("height"));
            o.cells = int(ctx.param_int("cells"));
            o.roundness = float(ctx.param_float("roundness"));
            o.grain = float(ctx.param_float("grain"));
            const Color3 c = ctx.param_color3("color");
            for (int k = 0; k < 3; ++k) o.color[k] = c[size_t(k)];
            o.color_variation = float(ctx.param_float("color_variation"));
            o.seed = uint32_t(ctx.param_int("seed"));
            OIIO::ImageBuf h, col;
            std::string err;
            if (!render::cell_pattern(o, h, col, err)) return ctx.fail(err);
            ctx.set_output_image("height", std::move(h));
            ctx.set_output_image("color", std::move(col));
            return true;
        });
    return d;
});

}  // namespace
}  // namespace matgraph::nodes
