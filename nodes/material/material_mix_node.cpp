// Graph adapter of nodes/material/material_mix.h.
#include "nodes/common.h"
#include "nodes/material/material_mix.h"

namespace matgraph::nodes {
namespace {

const NodeRegistrar reg_material_mix([] {
    return NodeDecl("material_mix", "material",
                    "In-between material: a and b mixed by a constant weight or a mask (height-aware option).")
        .input("a", kMaterialType, "the material at weight 0")
        .input("b", kMaterialType, "the material at weight 1")
        .input("mask", types::image, "1-channel mask: b's weight per texel, times parameter 'weight' (absent: uniform)",
               true)
        .param_float("weight", 0.5, 0.0, 1.0, "weight of b (0 = a, 1 = b); multiplies the mask when connected")
        .param_bool("height_aware", false, "in the transition the higher surface wins (height-blended layers)")
        .param_float("transition", 0.1, 0.001, 1.0, "width of the height-aware transition, in 0..1 height")
        .output("material", kMaterialType, "the mixed material")
        .set_kernel([](NodeContext& ctx) {
            const auto* a = ctx.input_as<render::Material>("a");
            const auto* b = ctx.input_as<render::Material>("b");
            if (!a) return ctx.fail("input 'a': not a material");
            if (!b) return ctx.fail("input 'b': not a material");
            MixOptions o;
            o.weight = float(ctx.param_float("weight"));
            o.height_aware = ctx.param_bool("height_aware");
            o.transition = float(ctx.param_float("transition"));
            if (ctx.has_input("mask")) {
                o.mask = ctx.input_image("mask");
                if (!require_image(ctx, "mask", o.mask, 1)) return false;
            }
            render::Material m;
            std::string e;
            if (!mix_materials(*a, *b, o, m, e)) return ctx.fail(e);
            ctx.set_output("material", make_material(std::move(m)));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
