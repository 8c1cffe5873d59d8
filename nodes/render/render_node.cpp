// matgraph — nodes/render/render_node.cpp
// The `render` node: path traces a scene file (render/trace) with the material on its input, so a creation
// graph can end in a render. A thin adapter: everything happens in render::trace.
#include <atomic>

#include "nodes/common.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/scene.h"

namespace matgraph::nodes {
namespace {

bool render_kernel(NodeContext& ctx) {
    const std::filesystem::path scene_file = ctx.param_path("scene");
    if (scene_file.empty()) return ctx.fail("parameter 'scene': no scene file given");
    render::trace::Scene scene;
    std::string error;
    if (!render::trace::load_scene(scene_file, scene, error)) return ctx.fail("parameter 'scene': " + error);
    if (const auto* m = ctx.input_as<render::Material>("material")) {
        render::trace::MaterialSlot slot;
        if (!render::trace::make_material_slot(*m, "input 'material'", slot, error)) return ctx.fail(error);
        if (scene.materials.empty()) {
            scene.materials.push_back(slot);
        } else {
            slot.name = scene.materials[0].name;
            scene.materials[0] = slot;
        }
    } else if (ctx.has_input("material")) {
        return ctx.fail("input 'material': not a material");
    }
    render::trace::RenderOptions opt = render::trace::options_from_scene(scene);
    if (ctx.param_int("spp") > 0) opt.spp = int(ctx.param_int("spp"));
    if (ctx.param_int("width") > 0) opt.width = int(ctx.param_int("width"));
    if (ctx.param_int("height") > 0) opt.height = int(ctx.param_int("height"));
    if (ctx.param_int("max_depth") > 0) opt.max_depth = int(ctx.param_int("max_depth"));
    if (ctx.param_int("seed") >= 0) opt.seed = uint32_t(ctx.param_int("seed"));
    if (ctx.param_float("target_error") > 0.0) opt.target_error = float(ctx.param_float("target_error"));
    opt.time_limit = ctx.param_float("time_limit");
    const std::string meso = ctx.param_string("meso");
    if (meso == "normal_map") opt.meso = render::trace::MesoMode::normal_map;
    else if (meso == "displacement") opt.meso = render::trace::MesoMode::displacement;
    else if (meso == "none") opt.meso = render::trace::MesoMode::none;
    // The evaluator's cancel flag is polled from the progress callback and forwarded to the integrator.
    std::atomic<bool> cancel{false};
    opt.cancel = &cancel;
    opt.progress = [&](double) {
        if (ctx.cancelled()) cancel.store(true);
    };
    render::trace::RenderResult result;
    if (!render::trace::render(scene, opt, result, error)) return ctx.fail(error);
    if (cancel.load()) return ctx.fail("cancelled");
    ctx.set_output_image("image", render::trace::beauty_image(result));
    return true;
}

const NodeRegistrar reg_render([] {
    return NodeDecl("render", "render", "Path traces a scene file (Embree) with the input material; linear RGB image.")
        .input("material", kMaterialType, "material replacing the scene's first material", true)
        .param_path("scene", "", "scene file (JSON, see samples/scenes)")
        .param_int("spp", 0, 0, 1 << 20, "samples per pixel (0 = the scene's)")
        .param_int("width", 0, 0, 16384, "image width (0 = the scene's)")
        .param_int("height", 0, 0, 16384, "image height (0 = the scene's)")
        .param_int("max_depth", 0, 0, 1024, "maximum bounces (0 = the scene's)")
        .param_int("seed", -1, -1, 2147483647, "random seed (-1 = the scene's)")
        .param_float("target_error", 0.0, 0.0, 10.0, "adaptive sampling target relative error (0 = the scene's)")
        .param_float("time_limit", 0.0, 0.0, 1e6, "seconds (0 = no limit)")
        .param_enum("meso", "normal_map", {"normal_map", "displacement", "none"}, "how the height map reaches the geometry")
        .output("image", types::image, "beauty, linear RGB float")
        .set_kernel(render_kernel);
});

}  // namespace
}  // namespace matgraph::nodes
