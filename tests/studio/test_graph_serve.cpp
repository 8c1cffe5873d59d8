// The studio serving a graph: its state, parameter and graph edits through the GraphEditor, undo/redo, save,
// edits of the graph file and of the files it reads made elsewhere, and the errors of each.
#include <cstdlib>
#include <fstream>
#include <random>

#include "graph/document.h"
#include "studio_fixture.h"
#include "support/soak.h"

using namespace studio_test;
namespace fs = std::filesystem;

namespace {

const fs::path kSource = MATGRAPH_SOURCE_DIR;

// A 48x48 photo: a warm gradient with a darker stripe, so every step of the flow has something to find.
void write_photo(const fs::path& file, float brightness) {
    OIIO::ImageBuf img = test::make_image(48, 48, 3, [=](int x, int y, int c) {
        const float stripe = (x / 6) % 2 ? 0.6f : 1.0f;
        return brightness * stripe * (0.3f + 0.5f * float(y) / 48.f) * (c == 0 ? 1.0f : 0.7f);
    });
    ASSERT_TRUE(img.write((file.string() + ".tmp.png"), OIIO::TypeDesc::UINT8));
    fs::rename(file.string() + ".tmp.png", file);
}

class GraphStudioTest : public ::testing::Test {
protected:
    void SetUp() override {
        // The bundled single-photo flow, as a user would serve it: graphs/ beside photos/.
        fs::create_directories(dir_ / "graphs" / "flow");
        fs::create_directories(dir_ / "photos");
        for (const auto& e : fs::directory_iterator(kSource / "samples/graphs/flow"))
            fs::copy_file(e.path(), dir_ / "graphs" / "flow" / e.path().filename());
        fs::copy_file(kSource / "samples/graphs/single_photo.json", graph_file());
        write_photo(dir_ / "photos" / "rusty_metal.png", 1.0f);
        studio::SessionOptions so;
        so.graph_file = graph_file();
        so.object_size = 64;
        ASSERT_TRUE(start_serving(session_, server_, thread_, so, {}));
    }
    void TearDown() override { stop_serving(session_, server_, thread_); }
    fs::path graph_file() const { return dir_ / "graphs" / "single_photo.json"; }
    httplib::Result post(const std::string& path, const json& body) const {
        httplib::Client c("127.0.0.1", server_->port());
        c.set_read_timeout(20);
        return c.Post(path.c_str(), {{"Authorization", "Bearer " + server_->token()}}, body.dump(), "application/json");
    }
    json state() const {
        httplib::Client c("127.0.0.1", server_->port());
        auto r = c.Get("/api/state", {{"Authorization", "Bearer " + server_->token()}});
        return r && r->status == 200 ? json::parse(r->body) : json();
    }
    uint64_t frame_number() const {
        auto f = session_.newest_frame();
        return f ? f->number : 0;
    }
    template <class P>
    static bool wait_for(P pred, double seconds = 20) {
        return studio_test::wait_for(pred, seconds);
    }
    // True once a frame shows an object preview other than `old` (frames already on their way for earlier
    // edits may show the old one).
    bool object_changes_from(const std::string& old) const {
        return wait_for([&] {
            auto f = session_.newest_frame();
            return f && *f->object_png != old;
        });
    }
    // Whether the last evaluation ran node `id`'s kernel (absent: not even visited, its result cached downstream).
    static bool ran(const json& evaluation, const std::string& id) {
        const json& nodes = evaluation.at("nodes");
        return nodes.contains(id) && !nodes.at(id).at("cache_hit").get<bool>();
    }

    test::TempDir dir_{"studio-graph"};
    studio::Session session_;
    std::unique_ptr<studio::StudioServer> server_;
    std::thread thread_;
};

TEST_F(GraphStudioTest, StateDescribesTheGraphAndItsTypes) {
    const json s = state();
    ASSERT_TRUE(s.is_object());
    EXPECT_EQ(s["source"]["kind"], "graph");
    const json& g = s["graph"];
    EXPECT_EQ(g["material_output"], "material");
    EXPECT_TRUE(g["document"]["nodes"].contains("depth"));
    EXPECT_EQ(g["document"]["nodes"]["height"]["inputs"]["depth"], "depth.value");
    EXPECT_TRUE(g["problems"].empty()) << g["problems"];
    bool value_float = false, height_graph = false;
    for (const auto& t : g["types"]) {
        value_float |= t["type"] == "value.float";
        height_graph |= t["type"] == "graph:flow/height.json" && !t["outputs"].empty();
    }
    EXPECT_TRUE(value_float);
    EXPECT_TRUE(height_graph) << "the sub-graph types the document uses are declared for the page";
    EXPECT_FALSE(g["can_undo"].get<bool>());
    // Only the preview's own settings remain studio nodes; the material's come from the graph.
    ASSERT_EQ(s["nodes"].size(), 1u);
    EXPECT_EQ(s["nodes"][0]["type"], "preview");
    EXPECT_GT(g["evaluation"]["kernel_calls"].get<int>(), 3);
}

TEST_F(GraphStudioTest, ParameterEditsRunOnlyWhatDependsOnThem) {
    const std::string old_object = *session_.newest_frame()->object_png;
    auto r = post("/api/param", {{"node", "depth"}, {"param", "value"}, {"value", 0.08}});
    ASSERT_EQ(r->status, 200) << r->body;
    EXPECT_TRUE(object_changes_from(old_object)) << "a deeper height shows on the object";
    ASSERT_TRUE(wait_for([&] { return state()["graph"]["evaluation"]["nodes"].contains("depth"); }));
    const json eval = state()["graph"]["evaluation"];
    // The photo and the diffuse levels do not depend on depth: cache hits, not runs.
    EXPECT_FALSE(ran(eval, "photo")) << eval.dump(1);
    EXPECT_FALSE(ran(eval, "diffuse")) << eval.dump(1);
    EXPECT_FALSE(ran(eval, "specular/index")) << eval.dump(1);
    EXPECT_TRUE(ran(eval, "depth")) << eval.dump(1);
    EXPECT_TRUE(ran(eval, "material/material")) << eval.dump(1);
    // Out of range: refused with the CLI's message, the graph untouched.
    r = post("/api/param", {{"node", "depth"}, {"param", "value"}, {"value", "deep"}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("depth"), std::string::npos) << r->body;
    EXPECT_EQ(state()["graph"]["document"]["nodes"]["depth"]["params"]["value"], 0.08);
}

// The page keeps the newest of answers that arrive out of order by "revision": every accepted edit raises it
// (a layout move, an undo too), a refused one leaves it.
TEST_F(GraphStudioTest, EveryAcceptedEditRaisesTheRevision) {
    auto revision = [](const httplib::Result& r) {
        return json::parse(r->body)["graph"]["revision"].get<uint64_t>();
    };
    const uint64_t r0 = state()["graph"]["revision"].get<uint64_t>();
    const auto moved =
        post("/api/graph", {{"op", "set_ui"}, {"id", "depth"}, {"ui", {{"x", 40}, {"y", 300}}}});
    ASSERT_EQ(moved->status, 200) << moved->body;
    const uint64_t r1 = revision(moved);
    EXPECT_GT(r1, r0) << "a layout move renders nothing but is a newer document";
    EXPECT_EQ(post("/api/graph", {{"op", "remove_node"}, {"id", "no_such_node"}})->status, 400);
    EXPECT_EQ(state()["graph"]["revision"].get<uint64_t>(), r1) << "a refused edit changes nothing";
    const auto undone = post("/api/graph", {{"op", "undo"}});
    ASSERT_EQ(undone->status, 200) << undone->body;
    EXPECT_GT(revision(undone), r1) << "an undo is a newer document too";
    const uint64_t r_redo = revision(post("/api/graph", {{"op", "redo"}}));
    EXPECT_GT(r_redo, revision(undone));
    // A parameter edit answers with the revision that holds it: the page shows its value until that one.
    const auto param = post("/api/param", {{"node", "depth"}, {"param", "value"}, {"value", 0.05}});
    ASSERT_EQ(param->status, 200) << param->body;
    const uint64_t r_param = json::parse(param->body)["revision"].get<uint64_t>();
    EXPECT_GT(r_param, r_redo);
    const json now = state()["graph"];
    EXPECT_GE(now["revision"].get<uint64_t>(), r_param);
    EXPECT_EQ(now["document"]["nodes"]["depth"]["params"]["value"], 0.05);
}

TEST_F(GraphStudioTest, GraphEditsUndoRedoAndSave) {
    auto r = post("/api/graph", {{"op", "add_node"}, {"type", "value.float"}, {"params", {{"value", 0.01}}}});
    ASSERT_EQ(r->status, 200) << r->body;
    json g = json::parse(r->body)["graph"];
    ASSERT_TRUE(g["document"]["nodes"].contains("value_float")) << g["document"].dump();
    EXPECT_TRUE(g["can_undo"].get<bool>());
    const std::string old_object = *session_.newest_frame()->object_png;
    r = post("/api/graph", {{"op", "connect"}, {"from", "value_float.value"}, {"node", "material"}, {"input", "depth"}});
    ASSERT_EQ(r->status, 200) << r->body;
    const auto invalidated = json::parse(r->body)["invalidated"];
    EXPECT_NE(std::find(invalidated.begin(), invalidated.end(), "material"), invalidated.end()) << invalidated;
    EXPECT_TRUE(object_changes_from(old_object));
    // Refused edits name what is wrong and change nothing.
    r = post("/api/graph", {{"op", "connect"}, {"from", "photo.image"}, {"node", "height"}, {"input", "depth"}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("depth"), std::string::npos) << r->body;
    r = post("/api/graph", {{"op", "add_node"}, {"type", "no_such_type"}, {"id", "x"}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("no_such_type"), std::string::npos) << r->body;
    r = post("/api/graph", {{"op", "explode"}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("explode"), std::string::npos);
    r = post("/api/graph", {{"op", "remove_node"}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("\\\"id\\\""), std::string::npos) << r->body;
    // A layout move is kept in the file and renders nothing.
    ASSERT_EQ(post("/api/graph", {{"op", "set_ui"}, {"id", "depth"}, {"ui", {{"x", 40}, {"y", 300}}}})->status, 200);

    r = post("/api/graph", {{"op", "undo"}});  // the layout move
    ASSERT_EQ(r->status, 200);
    r = post("/api/graph", {{"op", "undo"}});  // the connection
    ASSERT_EQ(r->status, 200);
    g = json::parse(r->body)["graph"];
    EXPECT_EQ(g["document"]["nodes"]["material"]["inputs"]["depth"], "depth.value");
    EXPECT_TRUE(g["can_redo"].get<bool>());
    r = post("/api/graph", {{"op", "redo"}});
    g = json::parse(r->body)["graph"];
    EXPECT_EQ(g["document"]["nodes"]["material"]["inputs"]["depth"], "value_float.value");

    ASSERT_EQ(post("/api/save", json::object())->status, 200);
    GraphDocument saved;
    std::string err;
    ASSERT_TRUE(read_graph(graph_file(), saved, err)) << err;
    EXPECT_TRUE(saved.nodes.count("value_float"));
    EXPECT_EQ(saved.nodes.at("material").source("depth")->str(), "value_float.value");
    EXPECT_EQ(saved.extra.value("description", ""), "The single-photo creation flow of SPEC section 7, from three "
              "sub-graphs (flow/height.json, flow/specular.json, flow/assemble.json) and one depth slider driving "
              "the normal and the material. `matgraph create PHOTO -o OUT` sets photo.file and save.dir.")
        << "keys matgraph does not interpret survive the save";
    // A node added with its position is one step: one undo takes it away.
    ASSERT_EQ(post("/api/graph", {{"op", "add_node"}, {"type", "value.int"}, {"id", "n"}, {"ui", {{"x", 5}, {"y", 9}}}})->status, 200);
    EXPECT_EQ(state()["graph"]["document"]["nodes"]["n"]["ui"]["y"], 9);
    ASSERT_EQ(post("/api/graph", {{"op", "undo"}})->status, 200);
    EXPECT_FALSE(state()["graph"]["document"]["nodes"].contains("n"));
    // Our own save is not taken for an outside edit: the history stays.
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    EXPECT_TRUE(state()["graph"]["can_undo"].get<bool>());
}

TEST_F(GraphStudioTest, OutsideEditsOfTheGraphAndItsInputsShow) {
    // The photo repainted: a new frame, the photo node run again. Its temporary file and its rename may
    // come as two evaluations, the second finding the photo cached: ask when it last ran, not whether the
    // last evaluation ran it.
    const uint64_t evaluations_before = state()["graph"]["evaluation"]["number"].get<uint64_t>();
    const std::string old_object = *session_.newest_frame()->object_png;
    write_photo(dir_ / "photos" / "rusty_metal.png", 0.5f);
    EXPECT_TRUE(object_changes_from(old_object));
    ASSERT_TRUE(wait_for([&] {
        const json e = state()["graph"]["evaluation"];
        return e["nodes"].contains("photo") && e["nodes"]["photo"]["last_run"].get<uint64_t>() > evaluations_before;
    })) << state()["graph"]["evaluation"].dump();
    // The graph file rewritten in a text editor: taken as one undoable step.
    json doc = json::parse(test::read_text(graph_file()));
    doc["nodes"]["depth"]["params"]["value"] = 0.05;
    test::write_bytes(graph_file(), doc.dump(2));
    ASSERT_TRUE(wait_for([&] { return state()["graph"]["document"]["nodes"]["depth"]["params"]["value"] == 0.05; }));
    EXPECT_TRUE(state()["graph"]["can_undo"].get<bool>());
    // A half-written graph file leaves the last good document, and says why.
    const uint64_t before = frame_number();
    test::write_bytes(graph_file(), "{\"matgraph_graph\": 1, \"nodes\": {");
    ASSERT_TRUE(wait_for([&] { return !state()["error"].is_null(); })) << state().dump();
    EXPECT_NE(state()["error"].get<std::string>().find("single_photo.json"), std::string::npos);
    EXPECT_EQ(state()["graph"]["document"]["nodes"]["depth"]["params"]["value"], 0.05);
    EXPECT_EQ(post("/api/light", {{"azimuth", 10}, {"elevation", 40}})->status, 200);
    EXPECT_TRUE(wait_for([&] { return frame_number() > before; })) << "the studio keeps rendering";
}

// A path parameter pointed at a folder the graph did not read when the studio started: that folder is watched
// from then on, and the one no longer read is dropped.
TEST_F(GraphStudioTest, AFolderAPathParameterMovesToIsWatchedFromThen) {
    const fs::path elsewhere = fs::absolute(dir_ / "elsewhere").lexically_normal();
    const auto watching = [&](const fs::path& f) {
        const json s = state();
        for (const auto& w : s["watching"])
            if (w.get<std::string>() == f.string()) return true;
        return false;
    };
    ASSERT_TRUE(wait_for([&] { return watching(fs::absolute(dir_ / "photos").lexically_normal()); }))
        << state()["watching"].dump();
    fs::create_directories(elsewhere);
    write_photo(elsewhere / "tiles.png", 0.8f);
    const auto photo_last_run = [&] {
        const json e = state()["graph"]["evaluation"];
        return e["nodes"].contains("photo") ? e["nodes"]["photo"]["last_run"].get<uint64_t>() : uint64_t(0);
    };
    const uint64_t before_edit = state()["graph"]["evaluation"]["number"].get<uint64_t>();
    auto r = post("/api/param", {{"node", "photo"}, {"param", "file"}, {"value", (elsewhere / "tiles.png").string()}});
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_TRUE(wait_for([&] { return watching(elsewhere); })) << state()["watching"].dump();
    EXPECT_FALSE(watching(fs::absolute(dir_ / "photos").lexically_normal())) << state()["watching"].dump();
    // The edit's own evaluation reads the new photo; after it, only a change of the file runs the node again.
    ASSERT_TRUE(wait_for([&] { return photo_last_run() > before_edit; })) << state()["graph"]["evaluation"].dump();
    const uint64_t edit_run = photo_last_run();
    write_photo(elsewhere / "tiles.png", 0.3f);
    EXPECT_TRUE(wait_for([&] { return photo_last_run() > edit_run; })) << state()["graph"]["evaluation"].dump();
}

TEST_F(GraphStudioTest, PaintIsRefusedAndNodeErrorsAreShown) {
    auto r = post("/api/paint", {{"map", 0}, {"points", {{0.5, 0.5}}}, {"radius", 0.1}, {"opacity", 1.0}, {"color", {1, 1, 1}}});
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(r->body.find("serves a graph"), std::string::npos) << r->body;
    // A node that fails (its file gone): the error names it, the last frame stays.
    r = post("/api/param", {{"node", "photo"}, {"param", "file"}, {"value", "../photos/missing.png"}});
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_TRUE(wait_for([&] { return !state()["error"].is_null(); }));
    const std::string error = state()["error"];
    EXPECT_NE(error.find("photo"), std::string::npos) << error;
    EXPECT_NE(error.find("missing.png"), std::string::npos) << error;
    ASSERT_NE(session_.newest_frame(), nullptr);
}

TEST(GraphStudioStart, GraphsThatCannotBeServedSayWhy) {
    test::TempDir dir("studio-graph-bad");
    studio::Session s;
    studio::SessionOptions so;
    std::string err;
    so.graph_file = dir / "missing.json";
    EXPECT_FALSE(s.start(so, err));
    EXPECT_NE(err.find("missing.json"), std::string::npos) << err;
    so.graph_file = dir / "no_material.json";
    test::write_bytes(so.graph_file, R"({"matgraph_graph": 1, "nodes": {"v": {"type": "value.float"}}})");
    err.clear();
    EXPECT_FALSE(s.start(so, err));
    EXPECT_NE(err.find("no material"), std::string::npos) << err;
    so.graph_file = dir / "broken.json";
    test::write_bytes(so.graph_file, R"({"matgraph_graph": 1, "nodes": {"m": {"type": "material_assemble", "inputs": {"diffuse": "nowhere.image"}}}})");
    err.clear();
    EXPECT_FALSE(s.start(so, err));
    EXPECT_NE(err.find("nowhere"), std::string::npos) << err;
}

}  // namespace

// Load test through the API (issue 13): many random parameter edits, each answered and rendered, with the
// server's resident memory flat once its caches are full. MATGRAPH_SOAK_EDITS overrides the count
// (docs/reliability.md quotes a 10,000 run).
TEST_F(GraphStudioTest, ManyRandomEditsKeepMemoryFlat) {
    GraphDocument original;
    std::string error;
    ASSERT_TRUE(read_graph(graph_file(), original, error)) << error;
    const char* env = std::getenv("MATGRAPH_SOAK_EDITS");
    const int total = env && std::atoi(env) > 0 ? std::atoi(env) : 1200;
    // The server's caches fill over the first few hundred edits (RSS after 150 edits rose 3-6 MB more by
    // edit 600, which made a quarter too short a warm-up, and under 1 MB from 600 to 2400), so the growth
    // is measured over the second half. A leak of 10 KB per edit still shows as 6 MB.
    const int warm_up = total / 2;
    std::mt19937 rng(29);
    test::ResidentGrowth rss_growth(warm_up);
    for (int i = 0; i < total; ++i) {
        test::ParamEdit edit;
        ASSERT_TRUE(test::random_param_edit(original, rng, edit));
        const uint64_t before = frame_number();
        auto r = post("/api/param", {{"node", edit.node}, {"param", edit.param}, {"value", edit.value}});
        ASSERT_TRUE(r) << "edit " << i << ": no answer";
        ASSERT_EQ(r->status, 200) << "edit " << i << " " << edit.node << "." << edit.param << ": " << r->body;
        // Every tenth edit waits for its frame, so renders keep up instead of being dropped for newer ones.
        if (i % 10 == 9) {
            ASSERT_TRUE(wait_for([&] { return frame_number() > before; })) << "edit " << i;
        }
        rss_growth.sample(i);
    }
    const double growth_mb = rss_growth.growth_mb();
    rss_growth.print("studio soak (edits)", total);
    EXPECT_TRUE(state()["graph"].contains("document")) << "the server still answers";
    if (!test::kAddressSanitizer) {
        EXPECT_LT(growth_mb, 6.0) << "resident memory kept growing after the warm-up";
    }
}
