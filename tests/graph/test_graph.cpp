// Tests of graph/: validation (every problem, each named), incremental recompute, determinism across thread
// counts, parallel branches, errors, cancellation, plug-ins. Uses test-only nodes declared here, so the
// graph library is tested without any material code.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <OpenImageIO/imagebufalgo.h>

#include "graph/document.h"
#include "graph/evaluator.h"
#include "graph/registry.h"
#include "support/test_support.h"

using namespace matgraph;

namespace {

std::atomic<int> g_calls_const{0}, g_calls_add{0}, g_calls_scale{0};

// Test nodes: t_const (param value -> out), t_add (a + b), t_scale (in * factor), t_fail, t_wait (barrier).
const NodeRegistrar reg_const([] {
    return NodeDecl("t_const", "test", "A constant float.")
        .param_float("value", 1.0, -1e6, 1e6, "the number")
        .output("out", types::float_, "the number")
        .set_kernel([](NodeContext& ctx) {
            ++g_calls_const;
            ctx.set_output("out", make_float(float(ctx.param_float("value"))));
            return true;
        });
}());
const NodeRegistrar reg_add([] {
    return NodeDecl("t_add", "test", "a + b.")
        .input("a", types::float_, "first")
        .input("b", types::float_, "second", true)
        .output("out", types::float_, "sum")
        .set_kernel([](NodeContext& ctx) {
            ++g_calls_add;
            const float b = ctx.has_input("b") ? ctx.input("b").as<float>() : 0.f;
            ctx.set_output("out", make_float(ctx.input("a").as<float>() + b));
            return true;
        });
}());
const NodeRegistrar reg_scale([] {
    return NodeDecl("t_scale", "test", "in * factor.")
        .input("in", types::float_, "value")
        .param_float("factor", 1.0, 0.0, 10.0, "multiplier")
        .param_enum("mode", "mul", {"mul", "div"}, "operation")
        .param_int("repeat", 1, 1, 8, "times to apply")
        .param_bool("negate", false, "negate the result")
        .param_curve("curve", Curve{}, "unused curve")
        .param_color3("tint", {1, 1, 1}, "unused colour")
        .output("out", types::float_, "result")
        .set_kernel([](NodeContext& ctx) {
            ++g_calls_scale;
            float v = ctx.input("in").as<float>();
            for (int64_t i = 0; i < ctx.param_int("repeat"); ++i)
                v = ctx.param_string("mode") == "mul" ? v * float(ctx.param_float("factor"))
                                                      : v / float(ctx.param_float("factor"));
            if (ctx.param_bool("negate")) v = -v;
            ctx.set_output("out", make_float(v));
            return true;
        });
}());
const NodeRegistrar reg_fail([] {
    return NodeDecl("t_fail", "test", "Always fails.")
        .input("in", types::float_, "ignored", true)
        .output("out", types::float_, "never set")
        .set_kernel([](NodeContext& ctx) { return ctx.fail("input 'in': deliberate failure"); });
}());
const NodeRegistrar reg_text([] {
    return NodeDecl("t_text", "test", "A string output.")
        .output("out", types::string, "text")
        .set_kernel([](NodeContext& ctx) {
            ctx.set_output("out", make_string("hello"));
            return true;
        });
}());
const NodeRegistrar reg_file([] {
    return NodeDecl("t_file_size", "test", "Size of a file, as a float.")
        .param_path("file", "", "the file")
        .output("out", types::float_, "size in bytes")
        .set_kernel([](NodeContext& ctx) {
            std::error_code ec;
            const auto size = std::filesystem::file_size(ctx.param_path("file"), ec);
            if (ec) return ctx.fail("parameter 'file': cannot read " + ctx.param_path("file").string());
            ctx.set_output("out", make_float(float(size)));
            return true;
        });
}());

// t_wait: each running instance waits (bounded) until `g_wait_target` instances run at once; records the
// peak concurrency. Proves that independent branches overlap without measuring time.
std::mutex g_wait_mutex;
std::condition_variable g_wait_cv;
int g_wait_running = 0, g_wait_arrived = 0, g_wait_peak = 0, g_wait_target = 2;
const NodeRegistrar reg_wait([] {
    return NodeDecl("t_wait", "test", "Waits for a concurrent sibling.")
        .param_float("value", 0.0, -1e6, 1e6, "result")
        .output("out", types::float_, "value")
        .set_kernel([](NodeContext& ctx) {
            std::unique_lock lock(g_wait_mutex);
            ++g_wait_running;
            ++g_wait_arrived;
            g_wait_peak = std::max(g_wait_peak, g_wait_running);
            g_wait_cv.notify_all();
            g_wait_cv.wait_for(lock, std::chrono::seconds(5), [] { return g_wait_arrived >= g_wait_target; });
            --g_wait_running;
            ctx.set_output("out", make_float(float(ctx.param_float("value"))));
            return true;
        });
}());

// t_image: a size x size one-channel image filled with `value`.
const NodeRegistrar reg_image([] {
    return NodeDecl("t_image", "test", "A constant image.")
        .param_float("value", 0.0, -1e6, 1e6, "the fill")
        .param_int("size", 16, 1, 4096, "width and height")
        .output("out", types::image, "the image")
        .set_kernel([](NodeContext& ctx) {
            const int n = int(ctx.param_int("size"));
            OIIO::ImageBuf img(OIIO::ImageSpec(n, n, 1, OIIO::TypeDesc::FLOAT));
            const float v = float(ctx.param_float("value"));
            OIIO::ImageBufAlgo::fill(img, {v});
            ctx.set_output("out", make_image(std::move(img)));
            return true;
        });
}());

GraphDocument parse_ok(const std::string& text) {
    GraphDocument doc;
    std::string error;
    EXPECT_TRUE(parse_graph(text, {}, doc, error)) << error;
    return doc;
}

bool any_contains(const std::vector<std::string>& v, const std::string& needle) {
    for (const auto& s : v)
        if (s.find(needle) != std::string::npos) return true;
    return false;
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& e : v) s += e + "\n";
    return s;
}

// a(const 2) -> s(scale x3) -> sum(add) <- b(const 5)
const char* kChain = R"({
  "matgraph_graph": 1,
  "nodes": {
    "a":   {"type": "t_const", "params": {"value": 2}},
    "b":   {"type": "t_const", "params": {"value": 5}},
    "s":   {"type": "t_scale", "inputs": {"in": "a.out"}, "params": {"factor": 3}},
    "sum": {"type": "t_add", "inputs": {"a": "s.out", "b": "b.out"}}
  },
  "outputs": {"result": "sum.out"}
})";

}  // namespace

TEST(GraphDocument, ParsesAndRoundTrips) {
    GraphDocument doc = parse_ok(kChain);
    ASSERT_EQ(doc.nodes.size(), 4u);
    EXPECT_EQ(doc.nodes["sum"].inputs["a"].sources.front().str(), "s.out");
    EXPECT_EQ(doc.outputs["result"].str(), "sum.out");
    GraphDocument again = parse_ok(graph_to_json(doc).dump());
    EXPECT_EQ(graph_to_json(again), graph_to_json(doc));
    EXPECT_TRUE(validate_graph(doc).empty()) << joined(validate_graph(doc));
}

TEST(GraphDocument, MalformedJsonNamesTheSource) {
    GraphDocument doc;
    std::string error;
    EXPECT_FALSE(parse_graph("{\"matgraph_graph\": 1, \"nodes\": {", {}, doc, error, "broken.json"));
    EXPECT_NE(error.find("broken.json"), std::string::npos);
    EXPECT_NE(error.find("malformed JSON"), std::string::npos);
    EXPECT_FALSE(parse_graph(R"({"nodes": {}})", {}, doc, error, "nover.json"));
    EXPECT_NE(error.find("matgraph_graph"), std::string::npos);
    EXPECT_FALSE(parse_graph(R"({"matgraph_graph": 99, "nodes": {}})", {}, doc, error, "future.json"));
    EXPECT_NE(error.find("99"), std::string::npos);
    EXPECT_FALSE(parse_graph(R"({"matgraph_graph": 1, "nodes": {"x": {"inputs": {}}}})", {}, doc, error));
    EXPECT_NE(error.find("node 'x'"), std::string::npos);
    EXPECT_FALSE(read_graph("/nonexistent/graph.json", doc, error));
    EXPECT_NE(error.find("/nonexistent/graph.json"), std::string::npos);
}

TEST(GraphValidation, CollectsEveryProblemEachNamed) {
    GraphDocument doc = parse_ok(R"({
      "matgraph_graph": 1,
      "nodes": {
        "u":  {"type": "no_such_node"},
        "k":  {"type": "t_const", "params": {"value": "seven", "bogus": 1}},
        "r":  {"type": "t_scale", "inputs": {"in": "k.out", "extra": "k.out"}, "params": {"factor": 42, "mode": "pow", "repeat": 1.5}},
        "m":  {"type": "t_add"},
        "t":  {"type": "t_add", "inputs": {"a": "txt.out"}},
        "txt": {"type": "t_text"},
        "d":  {"type": "t_add", "inputs": {"a": "ghost.out"}},
        "p":  {"type": "t_add", "inputs": {"a": "k.nope"}},
        "c1": {"type": "t_add", "inputs": {"a": "c2.out"}},
        "c2": {"type": "t_add", "inputs": {"a": "c1.out"}}
      },
      "outputs": {"o1": "nowhere.out", "o2": "k.missing"}
    })");
    const auto problems = validate_graph(doc);
    const std::string all = joined(problems);
    EXPECT_TRUE(any_contains(problems, "node 'u': unknown node type 'no_such_node'")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'k' (t_const): parameter 'value' expects a number")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'k' (t_const): unknown parameter 'bogus'")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'r' (t_scale): parameter 'factor' value 42 is out of range")) << all;
    EXPECT_TRUE(any_contains(problems, "parameter 'mode' value 'pow' is not one of mul|div")) << all;
    EXPECT_TRUE(any_contains(problems, "parameter 'repeat' expects an integer")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'r' (t_scale): unknown input or parameter 'extra'")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'm' (t_add): missing required input 'a'")) << all;
    EXPECT_TRUE(any_contains(problems, "node 't' (t_add): input 'a' expects float but 'txt.out' is string")) << all;
    EXPECT_TRUE(any_contains(problems, "node 'd' (t_add): input 'a' connects to missing node 'ghost'")) << all;
    EXPECT_TRUE(any_contains(problems, "has no output 'nope'")) << all;
    EXPECT_TRUE(any_contains(problems, "cycle: ")) << all;
    EXPECT_TRUE(any_contains(problems, "'c1'") && any_contains(problems, "'c2'")) << all;
    EXPECT_TRUE(any_contains(problems, "output 'o1': no node 'nowhere'")) << all;
    EXPECT_TRUE(any_contains(problems, "output 'o2': node 'k' (t_const) has no output 'missing'")) << all;
    // Nothing runs on an invalid graph.
    const int before = g_calls_const;
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {}, res);
    EXPECT_FALSE(rep.ok);
    EXPECT_EQ(rep.kernel_calls, 0);
    EXPECT_EQ(g_calls_const, before);
}

TEST(GraphValidation, CycleNamesItsNodesInOrder) {
    GraphDocument doc = parse_ok(R"({"matgraph_graph": 1, "nodes": {
        "x": {"type": "t_add", "inputs": {"a": "z.out"}},
        "y": {"type": "t_add", "inputs": {"a": "x.out"}},
        "z": {"type": "t_add", "inputs": {"a": "y.out"}},
        "free": {"type": "t_const"}}})");
    const auto problems = validate_graph(doc);
    ASSERT_EQ(problems.size(), 1u) << joined(problems);
    EXPECT_NE(problems[0].find("cycle"), std::string::npos);
    for (const char* n : {"'x'", "'y'", "'z'"}) EXPECT_NE(problems[0].find(n), std::string::npos) << problems[0];
    EXPECT_EQ(problems[0].find("free"), std::string::npos);
}

TEST(GraphEvaluator, ComputesAndRecomputesOnlyDownstream) {
    GraphDocument doc = parse_ok(kChain);
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {}, res);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_FLOAT_EQ(res.at("result").as<float>(), 2.f * 3.f + 5.f);
    EXPECT_EQ(rep.kernel_calls, 4);

    // Same graph again: everything cached, no kernel runs.
    res.clear();
    rep = ev.evaluate(doc, {}, res);
    ASSERT_TRUE(rep.ok);
    EXPECT_EQ(rep.kernel_calls, 0);
    EXPECT_FLOAT_EQ(res.at("result").as<float>(), 11.f);

    // Change the scale factor: only 's' and 'sum' run again; 'a' and 'b' come from the cache.
    const int consts = g_calls_const, scales = g_calls_scale, adds = g_calls_add;
    std::string error;
    ASSERT_TRUE(set_param_from_string(doc, "s.factor=4", error)) << error;
    res.clear();
    rep = ev.evaluate(doc, {}, res);
    ASSERT_TRUE(rep.ok);
    EXPECT_FLOAT_EQ(res.at("result").as<float>(), 2.f * 4.f + 5.f);
    EXPECT_EQ(rep.kernel_calls, 2);
    EXPECT_EQ(g_calls_const - consts, 0);
    EXPECT_EQ(g_calls_scale - scales, 1);
    EXPECT_EQ(g_calls_add - adds, 1);

    // Changing a leaf that nothing downstream of the request needs runs nothing.
    GraphDocument doc2 = doc;
    doc2.add_node("lonely", "t_const").params["value"] = 9;
    res.clear();
    rep = ev.evaluate(doc2, {"sum.out"}, res);
    EXPECT_EQ(rep.kernel_calls, 0);
}

TEST(GraphEvaluator, PullsOnlyWhatTheRequestNeeds) {
    GraphDocument doc = parse_ok(kChain);
    Evaluator ev;
    EvalResults res;
    const int adds = g_calls_add;
    EvalReport rep = ev.evaluate(doc, {"s.out"}, res);
    ASSERT_TRUE(rep.ok);
    EXPECT_EQ(rep.kernel_calls, 2);  // a and s
    EXPECT_EQ(g_calls_add, adds);
    EXPECT_FLOAT_EQ(res.at("s.out").as<float>(), 6.f);
    rep = ev.evaluate(doc, {"nosuch.out"}, res);
    EXPECT_FALSE(rep.ok);
    EXPECT_TRUE(any_contains(rep.errors, "nosuch.out"));
}

TEST(GraphEvaluator, SameResultsAtOneAndManyThreads) {
    // A wide graph: 24 branches of scale chains summed pairwise.
    GraphDocument doc;
    for (int i = 0; i < 24; ++i) {
        const std::string c = "c" + std::to_string(i), s = "s" + std::to_string(i);
        doc.add_node(c, "t_const").params["value"] = 0.1 * i + 0.37;
        doc.add_node(s, "t_scale").params = {{"factor", 1.0 + 0.01 * i}, {"repeat", 1 + i % 8}};
        doc.connect(c + ".out", s, "in");
    }
    std::string prev = "s0.out";
    for (int i = 1; i < 24; ++i) {
        const std::string a = "sum" + std::to_string(i);
        doc.add_node(a, "t_add");
        doc.connect(prev, a, "a");
        doc.connect("s" + std::to_string(i) + ".out", a, "b");
        prev = a + ".out";
    }
    doc.outputs["total"] = {"sum23", "out"};
    float results[3];
    int k = 0;
    for (int threads : {1, 2, 4}) {
        Evaluator ev;
        EvalResults res;
        EvalOptions opt;
        opt.threads = threads;
        EvalReport rep = ev.evaluate(doc, {}, res, opt);
        ASSERT_TRUE(rep.ok) << joined(rep.errors);
        EXPECT_EQ(rep.kernel_calls, 24 * 2 + 23);
        results[k++] = res.at("total").as<float>();
    }
    EXPECT_EQ(results[0], results[1]);
    EXPECT_EQ(results[0], results[2]);
}

TEST(GraphEvaluator, IndependentBranchesRunConcurrently) {
    GraphDocument doc = parse_ok(R"({"matgraph_graph": 1, "nodes": {
        "w1": {"type": "t_wait", "params": {"value": 1}},
        "w2": {"type": "t_wait", "params": {"value": 2}},
        "sum": {"type": "t_add", "inputs": {"a": "w1.out", "b": "w2.out"}}},
        "outputs": {"r": "sum.out"}})");
    g_wait_peak = 0;
    g_wait_arrived = 0;
    g_wait_target = 2;
    Evaluator ev;
    EvalResults res;
    EvalOptions opt;
    opt.threads = 2;
    EvalReport rep = ev.evaluate(doc, {}, res, opt);
    ASSERT_TRUE(rep.ok);
    EXPECT_EQ(g_wait_peak, 2) << "the two branches never ran at the same time";
    EXPECT_FLOAT_EQ(res.at("r").as<float>(), 3.f);
}

TEST(GraphEvaluator, NodeErrorsNameTheNodeAndSkipDownstream) {
    GraphDocument doc = parse_ok(R"({"matgraph_graph": 1, "nodes": {
        "bad": {"type": "t_fail"},
        "after": {"type": "t_add", "inputs": {"a": "bad.out"}},
        "fine": {"type": "t_const"}},
        "outputs": {"r": "after.out", "f": "fine.out"}})");
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {}, res);
    EXPECT_FALSE(rep.ok);
    ASSERT_EQ(rep.errors.size(), 1u) << joined(rep.errors);
    EXPECT_NE(rep.errors[0].find("node 'bad' (t_fail): input 'in': deliberate failure"), std::string::npos);
    EXPECT_EQ(res.count("r"), 0u);
    EXPECT_EQ(res.count("f"), 1u);  // the independent branch still ran
    bool skipped = false;
    for (const auto& n : rep.nodes)
        if (n.id == "after") skipped = n.error.find("skipped") != std::string::npos && !n.ran;
    EXPECT_TRUE(skipped);
    EXPECT_NE(rep.summary().find("bad"), std::string::npos);
}

TEST(GraphEvaluator, ProgressAndCancellation) {
    GraphDocument doc = parse_ok(kChain);
    std::atomic<bool> cancel{false};
    EvalOptions opt;
    opt.threads = 1;
    opt.cancel = &cancel;
    int events = 0;
    opt.progress = [&](const ProgressEvent& ev) {
        ++events;
        EXPECT_LE(ev.done, ev.total);
        cancel = true;  // stop after the first node
    };
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {}, res, opt);
    EXPECT_FALSE(rep.ok);
    EXPECT_TRUE(rep.cancelled);
    EXPECT_EQ(rep.kernel_calls, 1);
    EXPECT_EQ(res.count("result"), 0u);
    EXPECT_EQ(events, 4);  // every node reports, ran or skipped
    // A later evaluation without the flag completes, reusing the node that did run.
    cancel = false;
    opt.progress = nullptr;
    rep = ev.evaluate(doc, {}, res, opt);
    EXPECT_TRUE(rep.ok);
    EXPECT_EQ(rep.kernel_calls, 3);
}

TEST(GraphEvaluator, PathParametersTrackTheFile) {
    test::TempDir dir;
    const auto file = dir / "data.bin";
    test::write_bytes(file, "12345");
    GraphDocument doc;
    doc.base_dir = dir.path();
    doc.add_node("f", "t_file_size").params["file"] = "data.bin";  // relative to the graph folder
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {"f.out"}, res);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_FLOAT_EQ(res.at("f.out").as<float>(), 5.f);
    rep = ev.evaluate(doc, {"f.out"}, res);
    EXPECT_EQ(rep.kernel_calls, 0);
    test::write_bytes(file, "1234567");  // an artist saved the file again
    rep = ev.evaluate(doc, {"f.out"}, res);
    EXPECT_EQ(rep.kernel_calls, 1);
    EXPECT_FLOAT_EQ(res.at("f.out").as<float>(), 7.f);
}

TEST(GraphParams, SetFromStringsAndErrors) {
    GraphDocument doc = parse_ok(kChain);
    std::string error;
    EXPECT_TRUE(set_param_from_string(doc, "s.mode=div", error)) << error;
    EXPECT_TRUE(set_param_from_string(doc, "s.negate=true", error)) << error;
    EXPECT_TRUE(set_param_from_string(doc, "s.curve=0,0;0.5,0.7;1,1", error)) << error;
    EXPECT_TRUE(set_param_from_string(doc, "s.tint=1,0.5,0", error)) << error;
    EXPECT_EQ(doc.nodes["s"].params["tint"][1].get<double>(), 0.5);
    EXPECT_TRUE(validate_graph(doc).empty()) << joined(validate_graph(doc));
    EXPECT_FALSE(set_param_from_string(doc, "nosuch.factor=1", error));
    EXPECT_NE(error.find("no node 'nosuch'"), std::string::npos);
    EXPECT_FALSE(set_param_from_string(doc, "s.bogus=1", error));
    EXPECT_NE(error.find("no parameter 'bogus'"), std::string::npos);
    EXPECT_FALSE(set_param_from_string(doc, "s.factor=abc", error));
    EXPECT_NE(error.find("factor"), std::string::npos);
    EXPECT_FALSE(set_param_from_string(doc, "s.factor=11", error));
    EXPECT_NE(error.find("out of range"), std::string::npos);
    EXPECT_FALSE(set_param_from_string(doc, "s.curve=0,0;0,1", error));  // x must increase
    EXPECT_FALSE(set_param_from_string(doc, "s.factor", error));
    EXPECT_NE(error.find("node.param=value"), std::string::npos);
}

TEST(GraphRegistry, PluginAddsANode) {
    ASSERT_EQ(Registry::global().find("plugin_scale"), nullptr);
    std::vector<std::string> errors;
    ASSERT_TRUE(Registry::global().load_plugins(MATGRAPH_TEST_PLUGIN_DIR, errors)) << joined(errors);
    ASSERT_NE(Registry::global().find("plugin_scale"), nullptr);
    // Loading again is a no-op, not a duplicate registration.
    EXPECT_TRUE(Registry::global().load_plugins(MATGRAPH_TEST_PLUGIN_DIR, errors)) << joined(errors);
    GraphDocument doc = parse_ok(R"({"matgraph_graph": 1, "nodes": {
        "k": {"type": "t_const", "params": {"value": 3}},
        "p": {"type": "plugin_scale", "inputs": {"value": "k.out"}, "params": {"factor": -2}}}})");
    Evaluator ev;
    EvalResults res;
    EvalReport rep = ev.evaluate(doc, {"p.value"}, res);
    ASSERT_TRUE(rep.ok) << joined(rep.errors);
    EXPECT_FLOAT_EQ(res.at("p.value").as<float>(), -6.f);
}

TEST(GraphRegistry, BadPluginsAreClearErrors) {
    test::TempDir dir;
    test::write_bytes(dir / "broken.so", "this is not an ELF file");
    std::vector<std::string> errors;
    EXPECT_FALSE(Registry::global().load_plugins(dir.path().string() + ":/no/such/folder", errors));
    EXPECT_TRUE(any_contains(errors, "broken.so")) << joined(errors);
    EXPECT_TRUE(any_contains(errors, "/no/such/folder")) << joined(errors);
}

TEST(GraphRegistry, MisuseThrows) {
    EXPECT_THROW(Registry::global().add(NodeDecl("t_const", "x", "dup").set_kernel([](NodeContext&) { return true; })),
                 std::logic_error);
    EXPECT_THROW(Registry::global().add(NodeDecl("no_kernel", "x", "")), std::logic_error);
    EXPECT_THROW(Registry::global().add(NodeDecl("bad_default", "x", "")
                                            .param_float("f", 5.0, 0.0, 1.0, "out of its own range")
                                            .set_kernel([](NodeContext&) { return true; })),
                 std::logic_error);
    Value v = make_float(1.f);
    EXPECT_THROW(v.as<int64_t>(), std::logic_error);
    EXPECT_EQ(v.get<int64_t>(), nullptr);
}

TEST(GraphEvaluator, CacheKeepsEachNodesNewestResultsWithinItsByteBudget) {
    GraphDocument doc = parse_ok(R"({"matgraph_graph": 1, "nodes": {"img": {"type": "t_image", "params": {"size": 64}}},
                                    "outputs": {"image": "img.out"}})");
    Evaluator ev;
    EvalResults res;
    std::string error;
    // A slider drag: ten values, one result each; only the newest four stay.
    for (int i = 0; i < 10; ++i) {
        ASSERT_TRUE(set_param_from_string(doc, "img.value=" + std::to_string(i), error)) << error;
        ASSERT_TRUE(ev.evaluate(doc, {}, res).ok);
    }
    EXPECT_EQ(ev.cache_size(), 4u);
    EXPECT_EQ(ev.cache_bytes(), 4u * 64 * 64 * 4);
    ASSERT_TRUE(set_param_from_string(doc, "img.value=7", error));
    EXPECT_EQ(ev.evaluate(doc, {}, res).kernel_calls, 0);  // among the newest: cached
    ASSERT_TRUE(set_param_from_string(doc, "img.value=2", error));
    EXPECT_EQ(ev.evaluate(doc, {}, res).kernel_calls, 1);  // dropped: computed again
    float px = -1.f;
    res.at("image").as<OIIO::ImageBuf>().getpixel(3, 5, &px, 1);
    EXPECT_EQ(px, 2.f);

    // A byte budget of two images keeps two, whatever the version count allows.
    ev.set_cache_byte_capacity(2 * 64 * 64 * 4);
    for (int i = 20; i < 25; ++i) {
        ASSERT_TRUE(set_param_from_string(doc, "img.value=" + std::to_string(i), error));
        ASSERT_TRUE(ev.evaluate(doc, {}, res).ok);
        EXPECT_LE(ev.cache_bytes(), 2u * 64 * 64 * 4);
    }
    EXPECT_EQ(ev.cache_size(), 2u);
    // The result of the evaluation that evicted survives in the results.
    res.at("image").as<OIIO::ImageBuf>().getpixel(0, 0, &px, 1);
    EXPECT_EQ(px, 24.f);
}
