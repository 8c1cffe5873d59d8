// Graph adapters for nodes/interchange: detect_normal_convention.
#include <string>

#include "nodes/common.h"
#include "nodes/interchange/normal_convention.h"

namespace matgraph::nodes {
namespace {

bool run_detect(NodeContext& ctx) {
    ImagePtr normal = ctx.input_image("normal");
    if (!require_image(ctx, "normal", normal)) return false;
    ImagePtr height;
    if (ctx.has_input("height")) {
        height = ctx.input_image("height");
        if (!require_image(ctx, "height", height, 1)) return false;
    }
    DetectConventionOptions opt;
    opt.min_curl_confidence = ctx.param_float("min_confidence");
    opt.premultiplied = ctx.param_string("premultiplied");
    NormalConventionReport rep;
    std::string error;
    if (!detect_normal_convention(*normal, height.get(), opt, rep, error)) return ctx.fail(error);
    ctx.set_output("convention", make_string(rep.convention));
    ctx.set_output("confidence", make_float(float(rep.confidence)));
    ctx.set_output("curl_score", make_float(float(rep.curl.score)));
    ctx.set_output("premultiplied", make_bool(rep.undone));
    ctx.set_output_image("normal", std::move(rep.normal));
    ctx.set_output_image("alpha", std::move(rep.alpha));
    return true;
}

const NodeRegistrar reg_detect([] {
    return NodeDecl("detect_normal_convention", "interchange",
                    "A normal-map file's Y convention (opengl/directx, or unknown when unsure) from curl "
                    "energy and, when given, its height map; undoes premultiplied alpha.")
        .input("normal", types::image, "normal map file, encoded 0..1 (loaded as data), 3+ channels")
        .input("height", types::image, "its height map, 1 channel, same size", true)
        .param_float("min_confidence", 0.15, 0.0, 1.0, "curl scores of smaller magnitude abstain")
        .param_enum("premultiplied", "auto", {"auto", "yes", "no"},
                    "undo rgb = alpha * (n/2 + 1/2): auto detects it from the decoded length")
        .output("convention", types::string, "opengl, directx or unknown")
        .output("confidence", types::float_, "confidence of the deciding test, 0..1 (0 when unknown)")
        .output("curl_score", types::float_, "(E_dx - E_gl)/(E_dx + E_gl): +1 opengl, -1 directx, ~0 unsure")
        .output("premultiplied", types::bool_, "whether premultiplied alpha was undone")
        .output("normal", types::image, "unit normals, OpenGL frame (read as opengl when unknown)")
        .output("alpha", types::image, "the alpha solved from unit length, 1 channel (1 when none)")
        .set_kernel(run_detect);
}());

}  // namespace
}  // namespace matgraph::nodes
