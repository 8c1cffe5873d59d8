// The studio's HTTP API: token, Host/Origin, the page and traversal, every route, bad input, the push channel.
#include <atomic>

#include "graph/registry.h"
#include "studio_fixture.h"

using namespace studio_test;

TEST_F(StudioTest, EveryRouteNeedsTheToken) {
    auto c = client();
    for (const char* path : {"/api/state", "/api/frame/sheet.png", "/api/frame/object.png", "/", "/api/events"}) {
        auto r = c.Get(path);
        ASSERT_TRUE(r) << path;
        EXPECT_EQ(r->status, 401) << path;
        r = c.Get(path, {{"Authorization", "Bearer wrong-token"}});
        EXPECT_EQ(r->status, 401) << path;
    }
    auto r = c.Post("/api/light", R"({"azimuth":0,"elevation":45})", "application/json");
    EXPECT_EQ(r->status, 401);
    r = c.Get(("/api/state?token=" + server_->token().substr(1)).c_str());
    EXPECT_EQ(r->status, 401);
    // The three ways in: bearer header, query (which also sets the page's cookie), that cookie.
    EXPECT_EQ(get("/api/state")->status, 200);
    r = c.Get(("/?token=" + server_->token()).c_str());
    ASSERT_EQ(r->status, 200);
    const std::string cookie = r->get_header_value("Set-Cookie");
    EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
    EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos);
    r = c.Get("/api/state", {{"Cookie", cookie.substr(0, cookie.find(';'))}});
    EXPECT_EQ(r->status, 200);
}

TEST_F(StudioTest, ForeignHostOrOriginIsForbidden) {
    auto c = client();
    const std::string port = std::to_string(server_->port());
    auto h = auth();
    h.emplace("Host", "attacker.example:" + port);  // DNS rebinding: a foreign name resolving to us
    EXPECT_EQ(c.Get("/api/state", h)->status, 403);
    h = auth();
    h.emplace("Origin", "http://attacker.example");
    EXPECT_EQ(c.Get("/api/state", h)->status, 403);
    EXPECT_EQ(c.Post("/api/light", h, R"({"azimuth":0,"elevation":45})", "application/json")->status, 403);
    h = auth();
    h.emplace("Origin", "https://127.0.0.1:" + port);  // another scheme is another origin
    EXPECT_EQ(c.Get("/api/state", h)->status, 403);
    h = auth();
    h.emplace("Origin", "http://localhost:" + port);
    EXPECT_EQ(c.Get("/api/state", h)->status, 200);
    h = auth();
    h.emplace("Host", "localhost:" + port);
    EXPECT_EQ(c.Get("/api/state", h)->status, 200);
}

TEST_F(StudioTest, ServesThePageAndNothingOutsideIt) {
    auto r = get("/");
    ASSERT_EQ(r->status, 200);
    EXPECT_NE(r->body.find("studio page"), std::string::npos);
    EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/html", 0), 0u);
    r = get("/assets/app.js");
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(r->body, "console.log('app')");
    for (const char* path : {"/../secret.txt", "/assets/../../secret.txt", "/%2e%2e/secret.txt", "/assets/%2E%2E/%2E%2E/secret.txt",
                             "/..%2fsecret.txt", "/missing.js", "/assets/", "/../mat/material.json"}) {
        r = get(path);
        ASSERT_TRUE(r) << path;
        EXPECT_EQ(r->status, 404) << path;
        EXPECT_EQ(r->body.find("outside the page"), std::string::npos) << path;
    }
}

TEST_F(StudioTest, StateDescribesTheSessionAndTheDeclarations) {
    auto r = get("/api/state");
    ASSERT_EQ(r->status, 200);
    const json s = json::parse(r->body);
    EXPECT_EQ(s["source"]["kind"], "material");
    EXPECT_FLOAT_EQ(s["light"]["azimuth"].get<float>(), -35.f);
    EXPECT_GE(s["frame"].get<int>(), 1);
    EXPECT_EQ(s["specular_maps"], 2);
    EXPECT_EQ(s["sheet"]["discs"].size(), 2u);
    // The material node's parameters come from material_assemble's own declarations.
    const NodeDecl* assemble = Registry::global().find("material_assemble");
    ASSERT_NE(assemble, nullptr);
    bool found = false;
    for (const auto& n : s["nodes"])
        for (const auto& p : n["params"])
            if (n["type"] == "material" && p["name"] == "depth") {
                found = true;
                EXPECT_EQ(p["max"].get<double>(), *assemble->find_param("depth")->max);
                EXPECT_FALSE(p["doc"].get<std::string>().empty());
            }
    EXPECT_TRUE(found) << s.dump();
    EXPECT_FLOAT_EQ(s["params"]["material"]["depth"].get<float>(), 0.02f);  // from material.json
}

TEST_F(StudioTest, FramesArePngsOfThePreviewSizesWithTheirNumber) {
    auto r = get("/api/frame/sheet.png");
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
    EXPECT_GE(std::stoi(r->get_header_value("X-Matgraph-Frame")), 1);
    const auto layout = render::default_sheet_layout();
    const glm::ivec2 want = render::sheet_size(layout, 2);
    EXPECT_EQ(png_size(r->body), std::make_pair(want.x, want.y));
    r = get("/api/frame/object.png");
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(png_size(r->body), std::make_pair(96, 96));
}

TEST_F(StudioTest, LightMovesTheObjectNotTheSheet) {
    const uint64_t n0 = frame_number();
    const std::string sheet0 = get("/api/frame/sheet.png")->body, object0 = get("/api/frame/object.png")->body;
    auto r = post("/api/light", R"({"azimuth": 60, "elevation": 10})");
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    auto o = get("/api/frame/object.png");
    EXPECT_GT(std::stoull(o->get_header_value("X-Matgraph-Frame")), n0);
    EXPECT_NE(o->body, object0);
    EXPECT_EQ(get("/api/frame/sheet.png")->body, sheet0);
    const json s = json::parse(get("/api/state")->body);
    EXPECT_FLOAT_EQ(s["light"]["azimuth"].get<float>(), 60.f);
}

// A dragged light renders the object at half size (this fixture's 96 px object: the 64 px floor); the light
// let go, or an edit of the material, renders it whole again.
TEST_F(StudioTest, DraggedLightIsAHalfSizeDraftUntilLetGo) {
    // Whether, after the edit, the object comes to be `size` px with the draft flag `draft` (frames already
    // on their way may show the state before).
    const auto object_becomes = [&](const char* path, const char* body, int size, bool draft) {
        auto r = post(path, body);
        EXPECT_EQ(r->status, 200) << r->body;
        return wait_for([&] {
            const json s = json::parse(get("/api/state")->body);
            return s.value("object_draft", !draft) == draft &&
                   png_size(get("/api/frame/object.png")->body) == std::make_pair(size, size);
        });
    };
    EXPECT_TRUE(object_becomes("/api/light", R"({"azimuth": 30, "elevation": 20, "draft": true})", 64, true));
    EXPECT_TRUE(object_becomes("/api/light", R"({"azimuth": 31, "elevation": 20})", 96, false));
    EXPECT_TRUE(object_becomes("/api/light", R"({"azimuth": 32, "elevation": 20, "draft": true})", 64, true));
    EXPECT_TRUE(object_becomes("/api/param", R"({"node": "material", "param": "specular_scale", "value": 2.0})", 96,
                               false));
}

TEST_F(StudioTest, ParamChangesTheSheet) {
    const uint64_t n0 = frame_number();
    const std::string sheet0 = get("/api/frame/sheet.png")->body;
    auto r = post("/api/param", R"({"node": "material", "param": "specular_scale", "value": 4.0})");
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    EXPECT_NE(get("/api/frame/sheet.png")->body, sheet0);
    r = post("/api/param", R"({"node": "preview", "param": "meso", "value": "flat"})");
    EXPECT_EQ(r->status, 200) << r->body;
    EXPECT_EQ(json::parse(get("/api/state")->body)["params"]["preview"]["meso"], "flat");
}

// A material folder's parameters have a revision as a graph has: /api/param answers with the one that holds
// the edit, and a state at least that new holds it (the page keeps a moved slider until then).
TEST_F(StudioTest, EveryAcceptedParamRaisesTheParamsRevision) {
    auto state = [&] { return json::parse(get("/api/state")->body); };
    auto revision_of = [](const httplib::Result& r) {
        return json::parse(r->body)["revision"].get<uint64_t>();
    };
    const uint64_t r0 = state()["params_revision"].get<uint64_t>();
    auto r = post("/api/param", R"({"node": "material", "param": "depth", "value": 0.04})");
    ASSERT_EQ(r->status, 200) << r->body;
    const uint64_t r1 = revision_of(r);
    EXPECT_GT(r1, r0);
    EXPECT_EQ(post("/api/param", R"({"node": "material", "param": "depth", "value": -5})")->status, 400);
    EXPECT_EQ(state()["params_revision"].get<uint64_t>(), r1) << "a refused value changes nothing";
    r = post("/api/param", R"({"node": "preview", "param": "meso", "value": "flat"})");
    ASSERT_EQ(r->status, 200) << r->body;
    const uint64_t r2 = revision_of(r);
    EXPECT_GT(r2, r1) << "the preview's parameters share the revision";
    const json now = state();
    EXPECT_GE(now["params_revision"].get<uint64_t>(), r2);
    EXPECT_EQ(now["params"]["material"]["depth"], 0.04);
    EXPECT_EQ(now["params"]["preview"]["meso"], "flat");
}

TEST_F(StudioTest, BadInputIs400WithTheMessageAndTheServerGoesOn) {
    struct Case {
        const char* path;
        const char* body;
        const char* message;
    };
    const Case cases[] = {
        {"/api/light", "{not json", "not a JSON object"},
        {"/api/light", "[1, 2]", "not a JSON object"},
        {"/api/light", R"({"azimuth": 10})", "elevation"},
        {"/api/light", R"({"azimuth": 10, "elevation": 120})", "elevation must be in [-90, 90]"},
        {"/api/light", R"({"azimuth": 1e9, "elevation": 10})", "azimuth must be in"},
        {"/api/light", R"({"azimuth": "east", "elevation": 10})", "expected"},
        {"/api/light", R"({"azimuth": 10, "elevation": 10, "draft": 1})", "draft"},
        {"/api/param", R"({"node": "material", "param": "depth", "value": -1})", "material.depth"},
        {"/api/param", R"({"node": "material", "param": "depth", "value": "deep"})", "material.depth"},
        {"/api/param", R"({"node": "nope", "param": "depth", "value": 1})", "unknown node 'nope'"},
        {"/api/param", R"({"node": "preview", "param": "meso", "value": "glossy"})", "preview.meso"},
        {"/api/param", R"({"node": "preview", "param": "colour", "value": 1})", "no parameter 'colour'"},
        {"/api/param", R"({"node": "preview"})", "expected"},
        {"/api/paint", R"({"map": 7, "points": [[0.5, 0.5]]})", "no map 7"},
        {"/api/paint", R"({"map": 0, "points": []})", "points"},
        {"/api/paint", R"({"map": 0, "points": [[0.5, 0.5]], "opacity": 2})", "opacity"},
        {"/api/paint", R"({"map": 0, "points": [[0.5, 0.5]], "color": "red"})", "color"},
    };
    const json before = json::parse(get("/api/state")->body);
    for (const auto& c : cases) {
        auto r = post(c.path, c.body);
        ASSERT_TRUE(r) << c.body;
        EXPECT_EQ(r->status, 400) << c.path << " " << c.body;
        EXPECT_NE(json::parse(r->body)["error"].get<std::string>().find(c.message), std::string::npos)
            << c.body << " -> " << r->body;
    }
    const json after = json::parse(get("/api/state")->body);
    EXPECT_EQ(after["light"], before["light"]);
    EXPECT_EQ(after["params"], before["params"]);
    EXPECT_EQ(post("/api/light", R"({"azimuth": 5, "elevation": 5})")->status, 200);
}

TEST_F(StudioTest, EventStreamAnnouncesEachNewFrame) {
    std::atomic<int> events{0};
    std::atomic<uint64_t> last{0};
    std::atomic<bool> done{false};
    std::string buffer;
    std::thread reader([&] {
        auto c = client();
        c.Get("/api/events", auth(), [&](const char* data, size_t n) {
            buffer.append(data, n);
            size_t at;
            while ((at = buffer.find("\n\n")) != std::string::npos) {
                const std::string msg = buffer.substr(0, at);
                buffer.erase(0, at + 2);
                const size_t d = msg.find("data: ");
                if (msg.rfind("event: frame", 0) == 0 && d != std::string::npos) {
                    last = json::parse(msg.substr(d + 6))["frame"].get<uint64_t>();
                    ++events;
                }
            }
            return !done;
        });
    });
    ASSERT_TRUE(wait_for([&] { return events >= 1; }));  // the current frame at once
    const uint64_t first = last;
    ASSERT_EQ(post("/api/light", R"({"azimuth": 20, "elevation": 50})")->status, 200);
    EXPECT_TRUE(wait_for([&] { return last > first; }));
    done = true;
    ASSERT_EQ(post("/api/light", R"({"azimuth": 25, "elevation": 50})")->status, 200);  // wakes the reader
    reader.join();
}

TEST_F(StudioTest, PaintedStrokeIsSavedToTheMapFile) {
    const auto file = spec_file(0);
    const uint64_t n0 = frame_number();
    auto r = post("/api/paint",
                  R"({"map": 0, "points": [[0.1, 0.1], [0.3, 0.1]], "color": "#ff0000", "radius": 0.06, "opacity": 1})");
    ASSERT_EQ(r->status, 200) << r->body;
    render::Material m;
    std::string err;
    ASSERT_TRUE(render::load_material(mat_, m, err)) << err;
    auto at = [&](int x, int y, int c) {
        float px[3];
        m.specular_maps[0].image->getpixel(x, y, px, 3);
        return px[c];
    };
    EXPECT_GT(at(6, 3, 0), 0.9f);  // on the stroke: red
    EXPECT_LT(at(6, 3, 1), 0.05f);
    EXPECT_LT(at(6, 20, 0), 0.1f);  // off the stroke: untouched
    EXPECT_TRUE(wait_for([&] { return frame_number() > n0; }));
    // Atomic: no temporary left beside the map.
    for (const auto& e : std::filesystem::directory_iterator(mat_))
        EXPECT_EQ(e.path().filename().string().find(".studio-"), std::string::npos) << e.path();
    // The eraser paints "no reflection".
    r = post("/api/paint", R"({"map": 0, "points": [[0.5, 0.5]], "radius": 0.1, "erase": true})");
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_TRUE(render::load_material(mat_, m, err)) << err;
    EXPECT_LT(at(16, 16, 0), 0.01f);
    EXPECT_TRUE(std::filesystem::exists(file));
}

TEST_F(StudioTest, SaveWritesTheScalarsIntoMaterialJson) {
    ASSERT_EQ(post("/api/param", R"({"node": "material", "param": "depth", "value": 0.05})")->status, 200);
    ASSERT_EQ(post("/api/save", "{}")->status, 200);
    render::Material m;
    std::string err;
    ASSERT_TRUE(render::load_material(mat_, m, err)) << err;
    EXPECT_FLOAT_EQ(m.depth, 0.05f);
}
