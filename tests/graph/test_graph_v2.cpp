// Tests of graph core v2: connected parameters, the value family, list inputs (and the numbered ports they
// replace), graphs as nodes, typed parameter access, run_node, and the editing API with undo/redo.
// Uses the test nodes of test_graph.cpp (t_const, t_add, t_scale, t_text, t_file_size) and its own.
#include <fstream>

#include <gtest/gtest.h>

#include "graph/document.h"
#include "graph/edit.h"
#include "graph/evaluator.h"
#include "graph/registry.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

std::atomic<int> g_sum_calls{0};

// t_sum: the sum of a list of floats; t_typed: typed parameters (float, enum, string) -> float.
const NodeRegistrar reg_sum([] {
    return NodeDecl("t_sum", "test", "Sum of a list of floats.")
        .input_list("values", types::float_, "the numbers")
        .output("out", types::float_, "their sum")
        .set_kernel([](NodeContext& ctx) {
            ++g_sum_calls;
            float s = 0;
            for (const auto& v : ctx.input_list("values")) s += v.as<float>();
            ctx.set_output("out", make_float(s));
            return true;
        });
}());

enum class Op { add, mul };
struct TypedParams {
    float amount = 0;
    Op op = Op::add;
    std::string label;
    int64_t times = 0;
};
const NodeRegistrar reg_typed([] {
    using P = TypedParams;
    return NodeDecl("t_typed", "test", "in (op) amount, `times` times.")
        .input("in", types::float_, "value")
        .param_float(&P::amount, "amount", 1.0, -100.0, 100.0, "operand")
        .param_enum(&P::op, "op", Op::mul, {{"add", Op::add}, {"mul", Op::mul}}, "operation")
        .param_string(&P::label, "label", "x", "unused text")
        .param_int(&P::times, "times", 1, 0, 5, "repetitions")
        .output("out", types::float_, "result")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            float v = ctx.input("in").as<float>();
            for (int64_t i = 0; i < p.times; ++i) v = p.op == Op::add ? v + p.amount : v * p.amount;
            ctx.set_output("out", make_float(v));
            return true;
        });
}());

GraphDocument parse(const std::string& text, const std::filesystem::path& base = {}) {
    GraphDocument doc;
    std::string error;
    EXPECT_TRUE(parse_graph(text, base, doc, error)) << error;
    return doc;
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& e : v) s += e + "\n";
    return s;
}

bool any_contains(const std::vector<std::string>& v, const std::string& needle) {
    for (const auto& e : v)
        if (e.find(needle) != std::string::npos) return true;
    return false;
}

float eval_float(const GraphDocument& doc, const std::string& out, Evaluator& ev, EvalReport* rep = nullptr) {
    EvalResults res;
    EvalReport r = ev.evaluate(doc, {out}, res);
    EXPECT_TRUE(r.ok) << joined(r.errors);
    if (rep) *rep = r;
    return r.ok ? res.at(out).as<float>() : NAN;
}

void write_file(const std::filesystem::path& p, const std::string& text) {
    std::ofstream(p) << text;
}

}  // namespace

// ---- connected parameters and the value family --------------------------------------------------------

TEST(ConnectedParams, OneSliderDrivesTwoNodesLikeTheFlatGraph) {
    const auto driven = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 2}},
        "k": {"type": "value.float", "params": {"value": 3}},
        "a": {"type": "t_scale", "inputs": {"in": "x.out", "factor": "k.value"}},
        "b": {"type": "t_scale", "inputs": {"in": "a.out", "factor": "k.value"}}}})");
    const auto flat = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 2}},
        "a": {"type": "t_scale", "inputs": {"in": "x.out"}, "params": {"factor": 3}},
        "b": {"type": "t_scale", "inputs": {"in": "a.out"}, "params": {"factor": 3}}}})");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(driven, "b.out", ev), 18.f);
    EXPECT_FLOAT_EQ(eval_float(flat, "b.out", ev), eval_float(driven, "b.out", ev));
}

TEST(ConnectedParams, MovingTheSliderRerunsOnlyItsDependents) {
    auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 2}},
        "y": {"type": "t_const", "params": {"value": 5}},
        "k": {"type": "value.float", "params": {"value": 3}},
        "a": {"type": "t_scale", "inputs": {"in": "x.out", "factor": "k.value"}},
        "c": {"type": "t_scale", "inputs": {"in": "y.out"}, "params": {"factor": 2}},
        "s": {"type": "t_add", "inputs": {"a": "a.out", "b": "c.out"}}}})");
    Evaluator ev;
    EvalReport rep;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev, &rep), 16.f);
    EXPECT_EQ(rep.kernel_calls, 6);
    doc.nodes["k"].params["value"] = 4.0;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev, &rep), 18.f);
    // k, a and s run again; x, y and c come from the cache.
    EXPECT_EQ(rep.kernel_calls, 3);
    std::set<std::string> ran;
    for (const auto& n : rep.nodes)
        if (n.ran) ran.insert(n.id);
    EXPECT_EQ(ran, (std::set<std::string>{"k", "a", "s"}));
}

TEST(ConnectedParams, ValidationNamesEveryMistake) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const"},
        "t": {"type": "t_text"},
        "k": {"type": "value.float"},
        "wrong_type": {"type": "t_scale", "inputs": {"in": "x.out", "factor": "t.out"}},
        "both": {"type": "t_scale", "inputs": {"in": "x.out", "factor": "k.value"}, "params": {"factor": 2}},
        "as_list": {"type": "t_scale", "inputs": {"in": "x.out", "factor": ["k.value"]}},
        "nothing": {"type": "t_scale", "inputs": {"in": "x.out", "nonsense": "k.value"}}}})");
    const auto problems = validate_graph(doc);
    const std::string all = joined(problems);
    EXPECT_TRUE(any_contains(problems, "node 'wrong_type' (t_scale): parameter 'factor' (float) expects a float "
                                       "connection but 't.out' is string")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'both' (t_scale): parameter 'factor' is given both a value and a "
                                       "connection")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'as_list' (t_scale): parameter 'factor' takes one connection")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'nothing' (t_scale): unknown input or parameter 'nonsense'")) << all;
}

TEST(ConnectedParams, OutOfRangeValueIsReportedWhenItArrives) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const"},
        "k": {"type": "value.float", "params": {"value": 12.5}},
        "a": {"type": "t_scale", "inputs": {"in": "x.out", "factor": "k.value"}}}})");
    EXPECT_TRUE(validate_graph(doc).empty());
    Evaluator ev;
    EvalResults res;
    const auto rep = ev.evaluate(doc, {"a.out"}, res);
    ASSERT_FALSE(rep.ok);
    EXPECT_TRUE(any_contains(rep.errors, "node 'a' (t_scale): parameter 'factor' (connected to 'k.value'): "
                                         "connected value 12.5: value 12.5 is out of range")) << joined(rep.errors);
}

TEST(ConnectedParams, EnumAndIntParametersTakeStringAndIntValues) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 3}},
        "mode": {"type": "value.string", "params": {"value": "div"}},
        "n": {"type": "value.int", "params": {"value": 2}},
        "a": {"type": "t_scale", "inputs": {"in": "x.out", "mode": "mode.value", "repeat": "n.value"},
              "params": {"factor": 2}},
        "bad": {"type": "value.string", "params": {"value": "pow"}},
        "b": {"type": "t_scale", "inputs": {"in": "x.out", "mode": "bad.value"}}}})");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "a.out", ev), 0.75f);
    EvalResults res;
    const auto rep = ev.evaluate(doc, {"b.out"}, res);
    EXPECT_TRUE(any_contains(rep.errors, "value 'pow' is not one of mul|div")) << joined(rep.errors);
}

TEST(ConnectedParams, ConnectedPathFollowsTheFileOnDisk) {
    test::TempDir dir;
    test::write_bytes(dir / "data.bin", "12345");
    auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "name": {"type": "value.string", "params": {"value": "data.bin"}},
        "f": {"type": "t_file_size", "inputs": {"file": "name.value"}}}})", dir.path());
    Evaluator ev;
    EvalReport rep;
    EXPECT_FLOAT_EQ(eval_float(doc, "f.out", ev, &rep), 5.f);
    eval_float(doc, "f.out", ev, &rep);
    EXPECT_EQ(rep.kernel_calls, 0);  // unchanged file: cached
    test::write_bytes(dir / "data.bin", "1234567");
    EXPECT_FLOAT_EQ(eval_float(doc, "f.out", ev, &rep), 7.f);
    EXPECT_EQ(rep.kernel_calls, 1);
}

// ---- list inputs ---------------------------------------------------------------------------------------

TEST(ListInputs, ArrayOfConnectionsInOrder) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "a": {"type": "t_const", "params": {"value": 1}},
        "b": {"type": "t_const", "params": {"value": 20}},
        "s": {"type": "t_sum", "inputs": {"values": ["a.out", "b.out", "a.out"]}}}})");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev), 22.f);
    const auto text = graph_to_json(doc).dump();
    EXPECT_NE(text.find(R"("values":["a.out","b.out","a.out"])"), std::string::npos) << text;
}

TEST(ListInputs, ElementOfTheWrongTypeIsNamed) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "a": {"type": "t_const"}, "t": {"type": "t_text"},
        "s": {"type": "t_sum", "inputs": {"values": ["a.out", "t.out"]}},
        "single": {"type": "t_add", "inputs": {"a": ["a.out", "a.out"]}}}})");
    const auto problems = validate_graph(doc);
    EXPECT_TRUE(any_contains(problems, "node 's' (t_sum): input 'values' element 1 expects float but 't.out' is "
                                       "string")) << joined(problems);
    EXPECT_TRUE(any_contains(problems, "node 'single' (t_add): input 'a' takes one connection, not a list"))
        << joined(problems);
}

TEST(ListInputs, NumberedPortsOfOldFilesAreReadWithAWarning) {
    GraphDocument doc;
    std::string error;
    ASSERT_TRUE(parse_graph(R"({"matgraph_graph": 1, "nodes": {
        "a": {"type": "t_const", "params": {"value": 1}},
        "b": {"type": "t_const", "params": {"value": 20}},
        "s": {"type": "t_sum", "inputs": {"values_1": "b.out", "values_0": "a.out"}}}})",
                            {}, doc, error, "old.json"))
        << error;
    ASSERT_EQ(doc.warnings.size(), 1u);
    EXPECT_NE(doc.warnings[0].find("old.json: node 's': inputs values_0, values_1 are deprecated"), std::string::npos)
        << doc.warnings[0];
    ASSERT_EQ(doc.nodes["s"].inputs["values"].sources.size(), 2u);
    EXPECT_EQ(doc.nodes["s"].inputs["values"].sources[0].str(), "a.out");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev), 21.f);
}

// ---- graphs as nodes -----------------------------------------------------------------------------------

namespace {
// scaler.json: out = in * factor * factor, factor an interface parameter in [0, 10].
const char* kScaler = R"({"matgraph_graph": 1,
  "interface": {"doc": "scales twice", "inputs": {"in": {"type": "float", "doc": "the number"}},
                "params": {"factor": {"type": "float", "default": 2, "min": 0, "max": 10}},
                "outputs": {"out": "second.out"}},
  "nodes": {"first": {"type": "t_scale", "inputs": {"in": "@in", "factor": "@factor"}},
            "second": {"type": "t_scale", "inputs": {"in": "first.out", "factor": "@factor"}}}})";
}  // namespace

TEST(Subgraphs, SubgraphGivesTheSameResultAsTheFlatGraphAndCachesPerInnerNode) {
    test::TempDir dir;
    write_file(dir / "scaler.json", kScaler);
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 1.5}},
        "k": {"type": "value.float", "params": {"value": 3}},
        "s": {"type": "graph:scaler.json", "inputs": {"in": "x.out", "factor": "k.value"}},
        "d": {"type": "graph:scaler.json", "inputs": {"in": "x.out"}}},
      "outputs": {"scaled": "s.out"}})", dir.path());
    Evaluator ev;
    EvalReport rep;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev, &rep), 13.5f);
    EXPECT_FLOAT_EQ(eval_float(doc, "d.out", ev), 6.f);  // the interface default
    EvalResults res;
    rep = ev.evaluate(doc, {"scaled"}, res);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_EQ(res.size(), 1u);
    EXPECT_FLOAT_EQ(res.at("scaled").as<float>(), 13.5f);
    EXPECT_EQ(rep.kernel_calls, 0);
    bool saw_inner = false;
    for (const auto& n : rep.nodes) saw_inner = saw_inner || n.id == "s/second";
    EXPECT_TRUE(saw_inner);
}

TEST(Subgraphs, NestedSubgraphsAndInterfaceRangeOnArrival) {
    test::TempDir dir;
    write_file(dir / "scaler.json", kScaler);
    write_file(dir / "outer.json", R"({"matgraph_graph": 1,
      "interface": {"inputs": {"in": {"type": "float"}},
                    "params": {"f": {"type": "float", "default": 1, "min": 0, "max": 5}},
                    "outputs": {"out": "inner.out"}},
      "nodes": {"inner": {"type": "graph:scaler.json", "inputs": {"in": "@in", "factor": "@f"}}}})");
    auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 2}},
        "k": {"type": "value.float", "params": {"value": 3}},
        "o": {"type": "graph:outer.json", "inputs": {"in": "x.out", "f": "k.value"}}}})", dir.path());
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "o.out", ev), 18.f);
    doc.nodes["k"].params["value"] = 7.0;  // within value.float's range, outside the interface's [0, 5]
    EvalResults res;
    const auto rep = ev.evaluate(doc, {"o.out"}, res);
    ASSERT_FALSE(rep.ok);
    EXPECT_TRUE(any_contains(rep.errors, "node 'o/@f'")) << joined(rep.errors);
    EXPECT_TRUE(any_contains(rep.errors, "out of range")) << joined(rep.errors);
}

TEST(Subgraphs, MissingFileAndCycleAreErrorsNamingTheFiles) {
    test::TempDir dir;
    GraphDocument doc;
    std::string error;
    EXPECT_FALSE(parse_graph(R"({"matgraph_graph": 1, "nodes": {"s": {"type": "graph:nowhere.json"}}})", dir.path(),
                             doc, error, "top.json"));
    EXPECT_NE(error.find("node 's': sub-graph file"), std::string::npos) << error;
    EXPECT_NE(error.find("nowhere.json"), std::string::npos) << error;

    const char* a = R"({"matgraph_graph": 1, "interface": {"outputs": {"out": "b.out"}},
                        "nodes": {"b": {"type": "graph:b.json"}}})";
    const char* b = R"({"matgraph_graph": 1, "interface": {"outputs": {"out": "a.out"}},
                        "nodes": {"a": {"type": "graph:a.json"}}})";
    write_file(dir / "a.json", a);
    write_file(dir / "b.json", b);
    EXPECT_FALSE(read_graph(dir / "a.json", doc, error));
    EXPECT_NE(error.find("sub-graph cycle: "), std::string::npos) << error;
    EXPECT_NE(error.find("a.json -> "), std::string::npos) << error;
    EXPECT_NE(error.find("b.json -> "), std::string::npos) << error;
}

TEST(Subgraphs, ValidatedLikeAnyNode) {
    test::TempDir dir;
    write_file(dir / "scaler.json", kScaler);
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "t": {"type": "t_text"},
        "s": {"type": "graph:scaler.json", "inputs": {"in": "t.out"}, "params": {"factor": 11}}}})", dir.path());
    const auto problems = validate_graph(doc);
    EXPECT_TRUE(any_contains(problems, "node 's' (graph:scaler.json): input 'in' expects float but 't.out' is string"))
        << joined(problems);
    EXPECT_TRUE(any_contains(problems, "parameter 'factor' value 11 is out of range")) << joined(problems);
}

TEST(Subgraphs, NamedGraphNodesFromThePluginPath) {
    test::TempDir dir;
    write_file(dir / "double_scale.graph.json", kScaler);
    std::vector<std::string> errors;
    ASSERT_TRUE(Registry::global().load_plugins(dir.path().string(), errors)) << joined(errors);
    const NodeDecl* d = Registry::global().find("double_scale");
    ASSERT_NE(d, nullptr);
    EXPECT_TRUE(d->subgraph != nullptr);
    EXPECT_EQ(d->doc, "scales twice");
    ASSERT_EQ(d->outputs.size(), 1u);
    EXPECT_EQ(d->outputs[0].type, "float");
    const auto j = declaration_to_json(*d);
    EXPECT_EQ(j["params"][0]["max"].get<double>(), 10.0);
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 1}},
        "s": {"type": "double_scale", "inputs": {"in": "x.out"}, "params": {"factor": 4}}}})");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "s.out", ev), 16.f);
}

// ---- typed parameters, declarations, run_node ----------------------------------------------------------

TEST(TypedParams, KernelReceivesTheStructWithEnumsMapped) {
    const auto doc = parse(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_const", "params": {"value": 3}},
        "m": {"type": "t_typed", "inputs": {"in": "x.out"}, "params": {"amount": 2, "times": 2}},
        "a": {"type": "t_typed", "inputs": {"in": "x.out"}, "params": {"amount": 2, "op": "add"}}}})");
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(doc, "m.out", ev), 12.f);
    EXPECT_FLOAT_EQ(eval_float(doc, "a.out", ev), 5.f);
    const NodeDecl* d = Registry::global().find("t_typed");
    ASSERT_NE(d, nullptr);
    EXPECT_EQ(d->find_param("op")->default_value, "mul");
    EXPECT_EQ(d->find_param("op")->choices, (std::vector<std::string>{"add", "mul"}));
}

TEST(TypedParams, UnboundParameterIsARegistrationError) {
    struct P {
        float a = 0;
    };
    NodeDecl d("t_bad_typed", "test", "mixes typed and untyped parameters");
    d.param_float(&P::a, "a", 0, 0, 1, "bound").param_float("b", 0, 0, 1, "not bound").output("o", types::float_, "");
    EXPECT_THROW(d.set_kernel<P>([](NodeContext&, const P&) { return true; }), std::logic_error);
    struct Q {
        float q = 0;
    };
    NodeDecl e("t_bad_typed2", "test", "two structs");
    e.param_float(&P::a, "a", 0, 0, 1, "bound");
    EXPECT_THROW(e.param_float(&Q::q, "q", 0, 0, 1, "other struct"), std::logic_error);
}

TEST(RunNode, OnePathForSingleNodesWithListsAndConnectedParams) {
    EvalResults out;
    auto rep = run_node("t_sum", {{"values", {make_float(1), make_float(2), make_float(4)}}}, {}, out);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_FLOAT_EQ(out.at("out").as<float>(), 7.f);
    rep = run_node("t_scale", {{"in", {make_float(2)}}, {"factor", {make_float(5)}}}, {{"repeat", 2}}, out);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_FLOAT_EQ(out.at("out").as<float>(), 50.f);
    rep = run_node("t_scale", {{"in", {make_float(2)}}}, {{"factor", 99}}, out);
    EXPECT_FALSE(rep.ok);
    EXPECT_TRUE(any_contains(rep.errors, "node 't_scale' (t_scale): parameter 'factor' value 99 is out of range"))
        << joined(rep.errors);
    rep = run_node("no_such_type", {}, {}, out);
    EXPECT_TRUE(any_contains(rep.errors, "unknown node type 'no_such_type'"));
}

TEST(Declarations, JsonCarriesListsRangesChoicesAndConnectionTypes) {
    const auto j = declaration_to_json(*Registry::global().find("t_scale"));
    EXPECT_EQ(j["type"], "t_scale");
    EXPECT_EQ(j["inputs"][0]["list"], false);
    bool saw_mode = false;
    for (const auto& p : j["params"]) {
        if (p["name"] == "factor") {
            EXPECT_EQ(p["min"].get<double>(), 0.0);
            EXPECT_EQ(p["max"].get<double>(), 10.0);
            EXPECT_EQ(p["connectable_as"], "float");
        }
        if (p["name"] == "mode") {
            saw_mode = true;
            EXPECT_EQ(p["connectable_as"], "string");
            EXPECT_EQ(p["choices"].size(), 2u);
        }
    }
    EXPECT_TRUE(saw_mode);
    EXPECT_EQ(declaration_to_json(*Registry::global().find("t_sum"))["inputs"][0]["list"], true);
}

// ---- the editing API -----------------------------------------------------------------------------------

TEST(Editor, EditsAreCheckedUndoableAndReportWhatTheyInvalidate) {
    GraphEditor ed;
    ASSERT_TRUE(ed.add_node("t_const", "x", {{"value", 2}}).ok);
    ASSERT_TRUE(ed.add_node("t_scale", "a").ok);
    ASSERT_TRUE(ed.add_node("t_scale", "b").ok);
    ASSERT_TRUE(ed.add_node("value.float", "k", {{"value", 3}}).ok);
    EXPECT_FALSE(ed.add_node("t_scale", "a").ok);  // exists
    EXPECT_FALSE(ed.add_node("nope", "z").ok);
    EXPECT_FALSE(ed.add_node("t_scale", "bad", {{"factor", 50}}).ok);
    ASSERT_TRUE(ed.connect("x.out", "a", "in").ok);
    ASSERT_TRUE(ed.connect("a.out", "b", "in").ok);
    auto r = ed.connect("k.value", "a", "factor");
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.invalidated, (std::vector<std::string>{"a", "b"}));
    r = ed.connect("b.out", "a", "in");  // would close a cycle
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("cycle"), std::string::npos) << r.error;
    r = ed.set_param("a", "factor", 4);  // connected
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("is connected"), std::string::npos) << r.error;
    r = ed.set_param("k", "value", 4);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.invalidated, (std::vector<std::string>{"a", "b", "k"}));
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(ed.document(), "b.out", ev), 8.f);
    ASSERT_TRUE(ed.undo().ok);
    EXPECT_FLOAT_EQ(eval_float(ed.document(), "b.out", ev), 6.f);
    ASSERT_TRUE(ed.redo().ok);
    EXPECT_FLOAT_EQ(eval_float(ed.document(), "b.out", ev), 8.f);
    ASSERT_TRUE(ed.rename_node("a", "first").ok);
    EXPECT_EQ(ed.document().nodes.at("b").source("in")->str(), "first.out");
    ASSERT_TRUE(ed.disconnect("first", "factor").ok);
    ASSERT_TRUE(ed.set_param_text("first", "factor", "1.5").ok);
    EXPECT_FLOAT_EQ(eval_float(ed.document(), "b.out", ev), 3.f);
    ASSERT_TRUE(ed.reset_param("first", "factor").ok);
    EXPECT_FALSE(ed.document().nodes.at("first").params.contains("factor"));
    r = ed.remove_node("first");
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.invalidated, (std::vector<std::string>{"b"}));
    EXPECT_FALSE(ed.document().nodes.at("b").inputs.count("in"));
    EXPECT_FALSE(validate_graph(ed.document()).empty());  // b lacks its input now
    while (ed.can_undo()) ASSERT_TRUE(ed.undo().ok);
    EXPECT_TRUE(ed.document().nodes.empty());
    EXPECT_FALSE(ed.undo().ok);
}

TEST(Editor, ANodeAddedWithExtraDataIsOneStep) {
    GraphEditor ed;
    ASSERT_TRUE(ed.add_node("t_const", "x", {{"value", 2}}, {{"ui", {{"x", 10}, {"y", 20}}}}).ok);
    EXPECT_EQ(ed.document().nodes.at("x").extra["ui"]["y"], 20);
    auto r = ed.add_node("t_const", "y", {}, {{"params", 1}});  // not extra data: refused, nothing added
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("params"), std::string::npos) << r.error;
    EXPECT_FALSE(ed.document().nodes.count("y"));
    ASSERT_TRUE(ed.undo().ok);
    EXPECT_TRUE(ed.document().nodes.empty()) << "one undo takes the node and its extra data away";
}

TEST(Editor, ListConnectionsAtAnIndexAndDisconnectOne) {
    GraphEditor ed;
    ASSERT_TRUE(ed.add_node("t_const", "a", {{"value", 1}}).ok);
    ASSERT_TRUE(ed.add_node("t_const", "b", {{"value", 10}}).ok);
    ASSERT_TRUE(ed.add_node("t_sum", "s").ok);
    ASSERT_TRUE(ed.connect("a.out", "s", "values").ok);
    ASSERT_TRUE(ed.connect("a.out", "s", "values").ok);
    ASSERT_TRUE(ed.connect("b.out", "s", "values", 1).ok);
    const auto& src = ed.document().nodes.at("s").inputs.at("values").sources;
    ASSERT_EQ(src.size(), 3u);
    EXPECT_EQ(src[1].str(), "b.out");
    ASSERT_TRUE(ed.disconnect("s", "values", 0).ok);
    Evaluator ev;
    EXPECT_FLOAT_EQ(eval_float(ed.document(), "s.out", ev), 11.f);
    EXPECT_FALSE(ed.disconnect("s", "values", 5).ok);
}

TEST(Editor, SaveKeepsOrderAndUnknownKeysAndRoundTrips) {
    test::TempDir dir;
    write_file(dir / "g.json", R"({
  // comments are accepted when reading
  "matgraph_graph": 1,
  "description": "kept",
  "nodes": {
    "zeta": {"type": "t_const", "params": {"value": 2}, "ui": {"x": 10, "y": 20}},
    "alpha": {"type": "t_scale", "inputs": {"in": "zeta.out"}, "comment": "kept too"}
  },
  "outputs": {"o": "alpha.out"}
})");
    GraphEditor ed;
    std::string error;
    ASSERT_TRUE(GraphEditor::load(dir / "g.json", ed, error)) << error;
    ASSERT_TRUE(ed.set_node_extra("alpha", "ui", {{"x", 1}}).ok);
    ASSERT_TRUE(ed.save(dir / "h.json", error)) << error;
    const std::string saved = test::read_text(dir / "h.json");
    EXPECT_LT(saved.find("\"description\""), saved.find("\"nodes\""));
    EXPECT_LT(saved.find("\"zeta\""), saved.find("\"alpha\""));  // file order, not alphabetical
    EXPECT_NE(saved.find("\"comment\": \"kept too\""), std::string::npos) << saved;
    GraphEditor again;
    ASSERT_TRUE(GraphEditor::load(dir / "h.json", again, error)) << error;
    EXPECT_EQ(graph_to_json(again.document()), graph_to_json(ed.document()));
    ASSERT_TRUE(again.save(dir / "i.json", error)) << error;
    EXPECT_EQ(test::read_text(dir / "i.json"), saved);
}

TEST(Editor, HeldImagesRunButAreNotSaved) {
    GraphEditor ed;
    auto img = std::make_shared<const OIIO::ImageBuf>(OIIO::ImageSpec(4, 4, 1, OIIO::TypeDesc::FLOAT));
    ASSERT_TRUE(ed.modify([&](GraphDocument& d, std::string&) {
                      d.add_held_image("px", img);
                      d.outputs["o"] = {"px", "image"};
                      return true;
                  }).ok);
    Evaluator ev;
    EvalResults res;
    const auto rep = ev.evaluate(ed.document(), {"o"}, res);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_EQ(res.at("o").shared<OIIO::ImageBuf>().get(), img.get());  // no copy
    test::TempDir dir;
    std::string error;
    EXPECT_FALSE(ed.save(dir / "g.json", error));
    EXPECT_NE(error.find("node 'px' holds an in-memory image"), std::string::npos) << error;
}

TEST(Strictness, DuplicateNodeKeyIsAnErrorWithItsPosition) {
    GraphDocument doc;
    std::string error;
    EXPECT_FALSE(parse_graph(R"({"matgraph_graph": 1, "nodes": {
        "a": {"type": "t_const"},
        "a": {"type": "t_text"}}})", {}, doc, error, "dup.json"));
    EXPECT_NE(error.find("dup.json: malformed JSON: line 3"), std::string::npos) << error;
    EXPECT_NE(error.find("duplicate key \"a\""), std::string::npos) << error;
}

TEST(Strictness, ValuesAsMatgraphNodesPrintsThemAreAcceptedBack) {
    const NodeDecl* d = Registry::global().find("t_scale");
    nlohmann::json v;
    std::string error;
    ASSERT_TRUE(parse_param_string(*d->find_param("tint"), "[1, 0.5, 0.2]", v, error)) << error;
    EXPECT_EQ(v, nlohmann::json::array({1, 0.5, 0.2}));
    ASSERT_TRUE(parse_param_string(*d->find_param("tint"), "1,0.5,0.2", v, error)) << error;
    ASSERT_TRUE(parse_param_string(*d->find_param("mode"), "\"div\"", v, error)) << error;
    EXPECT_EQ(v, "div");
    EXPECT_FALSE(parse_param_string(*d->find_param("tint"), "[1, 0.5]", v, error));
    EXPECT_FALSE(parse_param_string(*d->find_param("mode"), "\"pow\"", v, error));
}
