// matgraph — graph/value_nodes.cpp: the `value` family (one slider driving many nodes) and `held_image`.
#include "graph/registry.h"

namespace matgraph {
namespace {

// value.TYPE outputs its parameter `value`; connect it to parameters (or inputs) of the same type.
NodeDecl value_node(const char* type, const char* doc, void (*declare)(NodeDecl&)) {
    NodeDecl d(std::string("value.") + type, "value", doc);
    declare(d);
    d.output("value", param_port_type(d.params.front()), "the parameter's value");
    d.set_kernel([](NodeContext& ctx) {
        ctx.set_output("value", value_from_param_json(ctx.decl().params.front(), ctx.param_value(0)));
        return true;
    });
    return d;
}

const NodeRegistrar reg_float(value_node("float", "A float value, to drive float parameters of many nodes.",
                                         [](NodeDecl& d) { d.param_float("value", 0.0, -1e9, 1e9, "the value"); }));
const NodeRegistrar reg_int(value_node("int", "An integer value, to drive int parameters of many nodes.",
                                       [](NodeDecl& d) { d.param_int("value", 0, -(1ll << 53), 1ll << 53, "the value"); }));
const NodeRegistrar reg_bool(value_node("bool", "A boolean value, to drive bool parameters of many nodes.",
                                        [](NodeDecl& d) { d.param_bool("value", false, "the value"); }));
const NodeRegistrar reg_string(value_node(
    "string", "A text value, to drive string, choice and path parameters of many nodes.",
    [](NodeDecl& d) { d.param_string("value", "", "the value"); }));
const NodeRegistrar reg_color3(value_node("color3", "A linear RGB colour, to drive colour parameters of many nodes.",
                                          [](NodeDecl& d) { d.param_color3("value", {1, 1, 1}, "the value"); }));
const NodeRegistrar reg_vector3(value_node("vector3", "A 3-vector, to drive vector parameters of many nodes.",
                                           [](NodeDecl& d) { d.param_vector3("value", {0, 0, 1}, "the value"); }));
const NodeRegistrar reg_curve(value_node("curve", "A curve, to drive curve parameters of many nodes.",
                                         [](NodeDecl& d) { d.param_curve("value", Curve{}, "the value"); }));

// The output of a held_image node is set by the evaluator from the document (GraphDocument::add_held_image);
// the kernel only runs when a document names the type without holding an image.
const NodeRegistrar reg_held([] {
    return NodeDecl("held_image", "value", "An in-memory image given by the program that built the graph (Python "
                                           "arrays, the studio); it cannot be saved in a graph file.")
        .output("image", types::image, "the held image")
        .set_kernel([](NodeContext& ctx) { return ctx.fail("holds no image (build it with add_held_image)"); });
}());

}  // namespace
}  // namespace matgraph
