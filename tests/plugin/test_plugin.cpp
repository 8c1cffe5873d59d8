// A plug-in built by the test suite: proves that shared libraries on MATGRAPH_PLUGIN_PATH can add nodes.
#include "graph/registry.h"

namespace {
struct ScaleParams {
    float factor;
};
}  // namespace

MATGRAPH_PLUGIN_ENTRY(matgraph::Registry& reg) {
    reg.add(matgraph::NodeDecl("plugin_scale", "plugin", "Multiplies a float by a factor (test plug-in).")
                .input("value", matgraph::types::float_, "the number to scale")
                .param_float(&ScaleParams::factor, "factor", 2.0, -100.0, 100.0, "the multiplier")
                .output("value", matgraph::types::float_, "value * factor")
                .set_kernel<ScaleParams>([](matgraph::NodeContext& ctx, const ScaleParams& p) {
                    const float v = ctx.input("value").as<float>();
                    ctx.set_output("value", matgraph::make_float(v * p.factor));
                    return true;
                }));
}
