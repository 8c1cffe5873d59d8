// matgraph — nodes/render/preview_nodes.cpp: the previews as nodes (thin adapters over render/preview).
#include "nodes/common.h"
#include "render/preview/display.h"
#include "render/preview/patterns.h"
#include "render/preview/preview.h"
#include "render/shading.h"

namespace matgraph::nodes {
namespace {

// The spellings of render::MesoMode and of the shapes object_preview offers (render/ knows no graph
// files, so the tables live with the nodes).
const std::vector<std::pair<std::string, render::MesoMode>> kMesoModeNames = {
    {"flat", render::MesoMode::flat}, {"normal", render::MesoMode::normal}, {"pom", render::MesoMode::pom},
    {"displacement", render::MesoMode::displacement}};
const std::vector<std::pair<std::string, render::PreviewShape>> kPreviewShapeNames = {
    {"sphere", render::PreviewShape::sphere}, {"plane", render::PreviewShape::plane}};

// The parameters both previews share; each node's struct derives from it.
struct MesoParams {
    render::MesoMode meso;
    int min_layers, max_layers;
    bool self_shadow;
    float intensity;
    std::filesystem::path file;
};

// Declares the MesoParams parameters on `d`, bound to P (a struct derived from MesoParams). One call per
// parameter: a chained call would need `.template` on each, its object depending on P.
template <class P>
NodeDecl& meso_params(NodeDecl& d) {
    d.param_enum<P>(&P::meso, "meso", render::MesoMode::pom, kMesoModeNames,
                    "meso-geometry: none, normal mapping, or parallax occlusion mapping + self-shadow");
    d.param_int<P>(&P::min_layers, "min_layers", 8, 1, 1024, "POM layers at normal incidence");
    d.param_int<P>(&P::max_layers, "max_layers", 32, 1, 1024, "POM layers at grazing view");
    d.param_bool<P>(&P::self_shadow, "self_shadow", true, "POM soft self-shadowing (Tatarchuk 2006)");
    d.param_float<P>(&P::intensity, "intensity", 3.14159265, 0.0, 1000.0,
                     "light intensity (pi: white diffuse head-on = 1)");
    d.param_path<P>(&P::file, "file", "",
                    "optional: also write the preview here (PNG display-encoded, EXR linear)");
    return d;
}

// Shared front half of both kernels: the material, compiled, and the shading options.
bool prepare(NodeContext& ctx, const MesoParams& p, std::shared_ptr<const render::ShadingMaterial>& sm,
             render::PreviewOptions& o) {
    const render::Material* m = ctx.input_as<render::Material>("material");
    if (!m) return ctx.fail("input 'material': no material");
    std::string err;
    sm = render::ShadingMaterial::build(*m, err);
    if (!sm) return ctx.fail("input 'material': " + err);
    if (p.max_layers < p.min_layers) return ctx.fail("parameter 'max_layers': must be at least min_layers");
    o.meso.mode = p.meso;
    o.meso.min_layers = p.min_layers;
    o.meso.max_layers = p.max_layers;
    o.meso.self_shadow = p.self_shadow;
    o.light_intensity = p.intensity;
    return true;
}

bool finish(NodeContext& ctx, const MesoParams& p, const char* port, OIIO::ImageBuf&& img) {
    if (!p.file.empty()) {
        std::string err;
        if (!render::write_preview_image(img, p.file, err)) return ctx.fail("parameter 'file': " + err);
    }
    ctx.set_output_image(port, std::move(img));
    return true;
}

struct SheetParams : MesoParams {
    std::filesystem::path layout;
    int viewport_size;
    bool labels;
};

const NodeRegistrar reg_sheet([] {
    using P = SheetParams;
    NodeDecl d("preview_sheet", "render",
               "Specular design sheet (SPEC 8): nine viewports of a flat sample under their own (L, V), then each "
               "specular colour map with red dots at the viewports' half vectors.");
    d.input("material", kMaterialType, "the material to preview")
        .param_path<P>(&P::layout, "layout", "",
                       "optional sheet layout JSON (viewports: [{light, view}], sizes); '' = default")
        .param_int<P>(&P::viewport_size, "viewport_size", 170, 8, 4096,
                      "pixels per viewport side (overrides the layout)")
        .param_bool<P>(&P::labels, "labels", true, "number the viewports and dots");
    meso_params<P>(d)
        .output("sheet", types::image, "the sheet, linear RGB")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            std::shared_ptr<const render::ShadingMaterial> sm;
            render::PreviewOptions o;
            if (!prepare(ctx, p, sm, o)) return false;
            render::SheetLayout layout = render::default_sheet_layout();
            std::string err;
            if (!p.layout.empty() && !render::read_sheet_layout(p.layout, layout, err))
                return ctx.fail("parameter 'layout': " + err);
            layout.viewport_size = p.viewport_size;
            layout.disc_size = layout.viewport_size;
            layout.labels = p.labels;
            OIIO::ImageBuf img;
            if (!render::render_design_sheet(*sm, layout, img, err, o)) return ctx.fail(err);
            return finish(ctx, p, "sheet", std::move(img));
        });
    return d;
});

struct ObjectParams : MesoParams {
    render::PreviewShape shape;
    int size;
    float light_azimuth, light_elevation, uv_scale;
};

const NodeRegistrar reg_object([] {
    using P = ObjectParams;
    NodeDecl d("object_preview", "render",
               "Object preview (SPEC 8): a sphere or plane under one directional light, direct lighting only.");
    d.input("material", kMaterialType, "the material to preview")
        .param_enum<P>(&P::shape, "shape", render::PreviewShape::sphere, kPreviewShapeNames, "the object")
        .param_int<P>(&P::size, "size", 512, 16, 8192, "image side in pixels")
        .param_float<P>(&P::light_azimuth, "light_azimuth", -35.0, -360.0, 360.0,
                        "degrees; 0 = from the camera, 90 = from the right")
        .param_float<P>(&P::light_elevation, "light_elevation", 35.0, -90.0, 90.0, "degrees; 90 = from above")
        .param_float<P>(&P::uv_scale, "uv_scale", 0.0, 0.0, 1000.0,
                        "texture repeats across the object (0 = automatic: sphere 2 x 1, plane 1 x 1)");
    meso_params<P>(d)
        .output("image", types::image, "the preview, linear RGB")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            std::shared_ptr<const render::ShadingMaterial> sm;
            render::ObjectPreviewOptions o;
            if (!prepare(ctx, p, sm, o.shading)) return false;
            o.shape = p.shape;
            o.size = p.size;
            o.light_azimuth_deg = p.light_azimuth;
            o.light_elevation_deg = p.light_elevation;
            const float s = p.uv_scale;
            if (s > 0.f)
                o.uv_scale = o.shape == render::PreviewShape::sphere ? glm::vec2(2 * s, s) : glm::vec2(s, s);
            OIIO::ImageBuf img;
            std::string err;
            if (!render::render_object_preview(*sm, o, img, err)) return ctx.fail(err);
            return finish(ctx, p, "image", std::move(img));
        });
    return d;
});

// Procedural sources for the effect samples (render/preview/patterns.h).
const NodeRegistrar reg_text([] {
    using P = render::TextMaskOptions;
    NodeDecl d("text_mask", "image",
               "Text written into a map (the paper's 'Hello', Fig. 10/12): a mask and a 2-channel index map.");
    d.param_string(&P::text, "text", "Hello", "the text")
        .param_int(&P::width, "width", 256, 1, 16384, "image width")
        .param_int(&P::height, "height", 256, 1, 16384, "image height")
        .param_int(&P::font_size, "font_size", 80, 1, 4096, "pixels")
        .param_float(&P::centre_x, "centre_x", 0.5, -1.0, 2.0,
                     "text centre, fraction of the width from the left")
        .param_float(&P::centre_y, "centre_y", 0.5, -1.0, 2.0,
                     "text centre, fraction of the height from the top")
        .param_string(&P::font, "font", "DejaVuSans-Bold",
                      "OIIO font name (block letters when it cannot be loaded)")
        .param_bool(&P::force_block_letters, "block_letters", false,
                    "always use the built-in 5x7 block letters")
        .output("mask", types::image, "1 inside the text, 0 outside, 1 channel")
        .output("index", types::image, "2 channels: (1 - mask, mask), weights of specular maps 0 and 1")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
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
    using P = render::SprayOptions;
    NodeDecl d("spray_dots", "image", "Spray-like dots (the sparkle map, Fig. 15): a mask and a random hue per dot.");
    d.param_int(&P::width, "width", 256, 1, 16384, "image width")
        .param_int(&P::height, "height", 256, 1, 16384, "image height")
        .param_int(&P::count, "count", 300, 0, 10000000, "number of dots")
        .param_float(&P::radius_min, "radius_min", 0.8, 0.01, 1000.0, "smallest dot radius, pixels")
        .param_float(&P::radius_max, "radius_max", 2.5, 0.01, 1000.0, "largest dot radius, pixels")
        .param_int(&P::seed, "seed", 1, 0, 2147483647, "random seed")
        .output("mask", types::image, "dots, 1 channel, soft edges")
        .output("rotation", types::image, "hue-encoded rotation: a random angle per dot, 0 (black) elsewhere")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            OIIO::ImageBuf mask, rot;
            std::string err;
            if (!render::spray_dots(o, mask, rot, err)) return ctx.fail(err);
            ctx.set_output_image("mask", std::move(mask));
            ctx.set_output_image("rotation", std::move(rot));
            return true;
        });
    return d;
});

// CellOptions keeps its colour as float[3]; the parameter arrives as a Color3 and is copied in.
struct CellParams : render::CellOptions {
    Color3 base_color;
};

const NodeRegistrar reg_cells([] {
    using P = CellParams;
    NodeDecl d("cell_pattern", "image", "Tileable cell relief (leather grain, pebbles): height and base colour.");
    d.param_int<P>(&P::width, "width", 256, 1, 16384, "image width")
        .param_int<P>(&P::height, "height", 256, 1, 16384, "image height")
        .param_int<P>(&P::cells, "cells", 12, 1, 1024, "cells per side")
        .param_float<P>(&P::roundness, "roundness", 0.6, 0.0, 1.0, "0 = sharp ridges, 1 = rounded pebbles")
        .param_float<P>(&P::grain, "grain", 0.15, 0.0, 1.0, "fine noise in the height")
        .param_color3<P>(&P::base_color, "color", Color3{0.55f, 0.42f, 0.30f}, "linear base colour")
        .param_float<P>(&P::color_variation, "color_variation", 0.35, 0.0, 1.0, "darkening of the grooves")
        .param_int<P>(&P::seed, "seed", 1, 0, 2147483647, "random seed")
        .output("height", types::image, "height, 1 channel, 0..1")
        .output("color", types::image, "linear RGB colour")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            render::CellOptions o = p;
            for (int k = 0; k < 3; ++k) o.color[k] = p.base_color[size_t(k)];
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
