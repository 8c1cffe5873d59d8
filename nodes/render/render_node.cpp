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


// Zero (or -1 for the seed) keeps the scene file's setting.
struct RenderParams {
    std::filesystem::path scene;
    int spp, width, height, max_depth;
    int64_t seed;
    float target_error;
    double time_limit;
    render::MesoMode meso;
};

bool render_kernel(NodeContext& ctx, const RenderParams& p) {
    const std::filesystem::path& scene_file = p.scene;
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
    if (p.spp > 0) opt.spp = p.spp;
    if (p.width > 0) opt.width = p.width;
    if (p.height > 0) opt.height = p.height;
    if (p.max_depth > 0) opt.max_depth = p.max_depth;
    if (p.seed >= 0) opt.seed = uint32_t(p.seed);
    if (p.target_error > 0.f) opt.target_error = p.target_error;
    opt.time_limit = p.time_limit;
    opt.meso = p.meso;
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
    using P = RenderParams;
    return NodeDecl("render", "render",
                    "Path traces a scene file (Embree) with the input material; linear RGB image.")
        .input("material", kMaterialType, "material replacing the scene's first material", true)
        .param_path(&P::scene, "scene", "", "scene file (JSON, see samples/scenes)")
        .param_int(&P::spp, "spp", 0, 0, 1 << 20, "samples per pixel (0 = the scene's)")
        .param_int(&P::width, "width", 0, 0, 16384, "image width (0 = the scene's)")
        .param_int(&P::height, "height", 0, 0, 16384, "image height (0 = the scene's)")
        .param_int(&P::max_depth, "max_depth", 0, 0, 1024, "maximum bounces (0 = the scene's)")
        .param_int(&P::seed, "seed", -1, -1, 2147483647, "random seed (-1 = the scene's)")
        .param_float(&P::target_error, "target_error", 0.0, 0.0, 10.0,
                     "adaptive sampling: the image's relative RMSE to aim at (0 = the scene's)")
        .param_float(&P::time_limit, "time_limit", 0.0, 0.0, 1e6, "seconds (0 = no limit)")
        .param_enum(&P::meso, "meso", render::MesoMode::normal, render::meso_mode_spellings(),
                    "how the height map reaches the geometry: normal mapping, displacement (pom: the same), "
                    "flat; none and normal_map are the first spellings of flat and normal")
        .output("image", types::image, "beauty, linear RGB float")
        .set_kernel<P>(render_kernel);
});

}  // namespace
}  // namespace matgraph::nodes
