// The folder watch (core/watch.h) and the studio's answer to files changing under it: renamed into place,
// truncated and rewritten, half-written (torn), the whole folder swapped.
#include <fcntl.h>
#include <unistd.h>

#include "core/watch.h"
#include "studio_fixture.h"

using namespace studio_test;

namespace {

bool has(const std::vector<FolderEvent>& ev, const std::string& name, bool complete) {
    for (const auto& e : ev)
        if (e.path == name && e.complete == complete) return true;
    return false;
}

// Collects events for up to `ms`.
std::vector<FolderEvent> collect(FolderWatcher& w, int ms) {
    std::vector<FolderEvent> ev;
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (std::chrono::steady_clock::now() < end) w.wait(10, ev);
    return ev;
}

// Writes `bytes` in place: truncate, then write in two parts with a pause, as some paint programs save.
void truncate_and_write(const std::filesystem::path& f, const std::string& bytes, int pause_ms, size_t first_part) {
    const int fd = ::open(f.c_str(), O_WRONLY | O_TRUNC);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::write(fd, bytes.data(), first_part), ssize_t(first_part));
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms));
    ASSERT_EQ(::write(fd, bytes.data() + first_part, bytes.size() - first_part), ssize_t(bytes.size() - first_part));
    ::close(fd);
}

std::string red_map_png() {
    return png_of(test::make_image(32, 32, 3, [](int, int, int c) { return c == 0 ? 1.f : 0.f; }));
}

}  // namespace

TEST(FolderWatcher, ReportsWritesRenamesSubfoldersAndTheFolderSwapped) {
    test::TempDir dir("watch");
    const auto d = dir / "m";
    std::filesystem::create_directories(d);
    FolderWatcher w;
    std::string err;
    ASSERT_TRUE(w.open(d, err)) << err;
    EXPECT_TRUE(collect(w, 30).empty());
    test::write_bytes(d / "a.png", "x");
    auto ev = collect(w, 100);
    EXPECT_TRUE(has(ev, "a.png", true));  // closed after writing
    test::write_bytes(d / ".tmp", "y");
    std::filesystem::rename(d / ".tmp", d / "b.png");
    ev = collect(w, 100);
    EXPECT_TRUE(has(ev, "b.png", true));  // renamed into place
    std::filesystem::create_directories(d / "sub");
    collect(w, 50);
    test::write_bytes(d / "sub" / "c.png", "z");
    EXPECT_TRUE(has(collect(w, 100), "sub/c.png", true));  // a folder made after open() is watched too
    // The whole folder replaced by a sibling (what save_material does): the new one is watched.
    std::filesystem::create_directories(dir / "m.new");
    std::filesystem::rename(d, dir / "m.old");
    std::filesystem::rename(dir / "m.new", d);
    ev = collect(w, 100);
    EXPECT_TRUE(has(ev, "", true));
    test::write_bytes(d / "d.png", "w");
    EXPECT_TRUE(has(collect(w, 100), "d.png", true));
    EXPECT_FALSE(w.open(dir / "missing", err));
    EXPECT_NE(err.find("missing"), std::string::npos);
}

TEST_F(StudioTest, MapRenamedIntoPlaceGivesANewSheet) {
    const uint64_t n0 = frame_number();
    const std::string sheet0 = get("/api/frame/sheet.png")->body;
    const auto f = spec_file(0);
    test::write_bytes(f.parent_path() / ".incoming.png", red_map_png());
    std::filesystem::rename(f.parent_path() / ".incoming.png", f);
    // A newer frame alone is not enough: one already on its way when the test began (a fresh root's first
    // frames) also counts up. The sheet itself must change.
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    EXPECT_TRUE(wait_for([&] { return get("/api/frame/sheet.png")->body != sheet0; }))
        << "the renamed map never showed in the sheet";
    EXPECT_TRUE(json::parse(get("/api/state")->body)["error"].is_null());
}

TEST_F(StudioTest, TornWriteKeepsTheLastGoodMapThenShowsTheFinishedOne) {
    const auto f = spec_file(0);
    const std::string full = red_map_png();
    // Half a PNG, left there: the studio keeps the last good material, says why, and stays up.
    const uint64_t n0 = frame_number();
    const std::string sheet0 = get("/api/frame/sheet.png")->body;
    test::write_bytes(f, full.substr(0, full.size() / 2));
    ASSERT_TRUE(wait_for([&] { return !json::parse(get("/api/state")->body)["error"].is_null(); }, 5));
    const json s = json::parse(get("/api/state")->body);
    EXPECT_NE(s["error"].get<std::string>().find(f.filename().string()), std::string::npos) << s["error"];
    EXPECT_EQ(frame_number(), n0);  // no frame from the torn map
    EXPECT_EQ(get("/api/frame/sheet.png")->body, sheet0);
    EXPECT_EQ(post("/api/light", R"({"azimuth": 0, "elevation": 60})")->status, 200);  // still serving
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    EXPECT_EQ(get("/api/frame/sheet.png")->body, sheet0);  // the light frame used the last good map
    // The finished file arrives: the next read succeeds and the error clears.
    const uint64_t n1 = frame_number();
    test::write_bytes(f, full);
    ASSERT_TRUE(wait_for([&] { return frame_number() > n1; }));
    EXPECT_TRUE(wait_for([&] { return json::parse(get("/api/state")->body)["error"].is_null(); }));
    EXPECT_NE(get("/api/frame/sheet.png")->body, sheet0);
}

TEST_F(StudioTest, TruncateThenSlowWriteShowsNoTornFrame) {
    const auto f = spec_file(0);
    const std::string full = red_map_png();
    const uint64_t n0 = frame_number();
    // Truncated, half written, a pause longer than the retry period, then the rest: every frame the
    // studio makes shows either the old map or the whole new one.
    truncate_and_write(f, full, 150, full.size() / 2);
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const uint64_t n1 = frame_number();
    EXPECT_LE(n1, n0 + 2) << "one frame per finished save (two if a retry raced the writer)";
    render::Material m;
    std::string err;
    ASSERT_TRUE(render::load_material(mat_, m, err)) << err;
    float px[3];
    m.specular_maps[0].image->getpixel(0, 0, px, 3);
    EXPECT_GT(px[0], 0.9f);
    EXPECT_TRUE(json::parse(get("/api/state")->body)["error"].is_null());
}

TEST_F(StudioTest, WholeFolderSavedAgainIsPickedUp) {
    const uint64_t n0 = frame_number();
    const std::string sheet0 = get("/api/frame/sheet.png")->body;
    std::string err;
    ASSERT_TRUE(render::save_material(test_material(0.2f), mat_, err)) << err;  // swaps the folder
    ASSERT_TRUE(wait_for([&] { return frame_number() > n0; }));
    EXPECT_NE(get("/api/frame/sheet.png")->body, sheet0);
    // And the new folder is watched in turn.
    const uint64_t n1 = frame_number();
    const auto f = spec_file(1);
    test::write_bytes(f.parent_path() / ".x.png", red_map_png());
    std::filesystem::rename(f.parent_path() / ".x.png", f);
    EXPECT_TRUE(wait_for([&] { return frame_number() > n1; }));
}
