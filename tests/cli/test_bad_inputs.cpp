// matgraph — tests/cli/test_bad_inputs.cpp: the bad-input table (tests/cli/bad_inputs.json) as one
// data-driven test. Each case writes its input files into a fresh folder, runs one matgraph command and
// checks the exit code and the words the message must hold (the culprit's name, the reason). The table in
// docs/reliability.md is generated from the same file (scripts/reliability_table.py).
#include <atomic>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace matgraph;

namespace {

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
    for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
    return s;
}

uint32_t crc32(const std::string& bytes) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

std::string be32(uint32_t v) {
    return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

// A PNG that is only a signature and an IHDR declaring w x h RGB 8-bit (plus `tail` bytes of junk data).
std::string png_header(uint32_t w, uint32_t h, size_t tail) {
    const std::string ihdr = "IHDR" + be32(w) + be32(h) + std::string{8, 2, 0, 0, 0};
    std::string s = "\x89PNG\r\n\x1a\n" + be32(13) + ihdr + be32(crc32(ihdr));
    const std::string idat = "IDAT" + std::string(tail, 'x');
    return s + be32(uint32_t(tail)) + idat + be32(crc32(idat));
}

std::string from_hex(const std::string& hex) {
    std::string out;
    for (size_t i = 0; i + 1 < hex.size(); i += 2) out += char(std::stoi(hex.substr(i, 2), nullptr, 16));
    return out;
}

struct Shared {
    fs::path material;  // a valid material folder made by `create`
    fs::path photo;     // its photo
};

void write_file(const fs::path& p, const std::string& bytes) {
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << bytes;
}

// Makes one input of a case. `spec` is the file's text, or an object naming a generator.
void make_input(const fs::path& dir, const std::string& name, const json& spec, const Shared& shared) {
    const fs::path p = dir / name;
    if (spec.is_string()) return write_file(p, spec.get<std::string>());
    if (spec.contains("lines")) {
        std::string text;
        for (const auto& l : spec["lines"]) text += l.get<std::string>() + "\n";
        return write_file(p, text);
    }
    if (spec.contains("hex")) return write_file(p, from_hex(spec["hex"]));
    if (spec.contains("png_header")) {
        const auto& a = spec["png_header"];
        return write_file(p, png_header(a[0].get<uint32_t>(), a[1].get<uint32_t>(), a[2].get<size_t>()));
    }
    if (spec.contains("folder")) return void(fs::create_directories(p));
    if (spec.contains("image")) {
        const auto& a = spec["image"];
        const int w = a[0], h = a[1], c = a[2];
        const float value = spec.value("value", -1.f);
        auto img = test::make_image(w, h, c, [&](int x, int y, int k) {
            return value >= 0.f || std::isnan(value) ? value : 0.1f + 0.8f * float((x * 7 + y * 3 + k * 5) % 17) / 16.f;
        });
        if (spec.contains("nan")) {
            std::vector<float> px(size_t(w) * h * c);
            img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
            px[0] = NAN;
            img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
        }
        fs::create_directories(p.parent_path());
        const std::string bits = spec.value("bits", "8");
        const OIIO::TypeDesc t = bits == "16" ? OIIO::TypeDesc::UINT16 : bits == "float" ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
        ASSERT_TRUE(img.write(p.string(), t)) << img.geterror();
        return;
    }
    if (spec.contains("material")) {
        fs::copy(shared.material, p, fs::copy_options::recursive);
        const fs::path mj = p / "material.json";
        if (spec["material"].is_string()) return write_file(mj, spec["material"].get<std::string>());
        json doc = json::parse(test::read_text(mj));
        doc.merge_patch(spec["material"]);
        write_file(mj, doc.dump(2));
        const json remove = spec.value("remove", json::array()), replace = spec.value("replace", json::object());
        for (const auto& f : remove) fs::remove(p / f.get<std::string>());
        for (const auto& [f, text] : replace.items()) write_file(p / f, text.get<std::string>());
        return;
    }
    FAIL() << name << ": unknown input generator " << spec.dump();
}

std::string expand(std::string s, const fs::path& dir, const Shared& shared) {
    s = replace_all(s, "{dir}", dir.string());
    s = replace_all(s, "{samples}", (fs::path(MATGRAPH_SOURCE_DIR) / "samples").string());
    s = replace_all(s, "{material}", shared.material.string());
    s = replace_all(s, "{photo}", shared.photo.string());
    s = replace_all(s, "{plugins}", MATGRAPH_TEST_PLUGIN_DIR);
    return s;
}


json table() {
    return json::parse(test::read_text(fs::path(MATGRAPH_SOURCE_DIR) / "tests/cli/bad_inputs.json"));
}

// Writes one case's files, runs its command and checks the exit code, the words and the absent files.
void run_case(const json& c, const Shared& shared) {
    const std::string id = c.at("id");
    SCOPED_TRACE(id);
    test::TempDir dir("bad-case");
    const json files = c.value("files", json::object()), words = c.value("words", json::array()),
               absent = c.value("absent", json::array());
    for (const auto& [name, spec] : files.items()) make_input(dir.path(), name, spec, shared);
    const std::string args = expand(c.at("command"), dir.path(), shared);
    const std::string env = expand(c.value("env", ""), dir.path(), shared);
    const auto r = test::run_cli(args, env);
    const std::string said = r.err + r.out;
    EXPECT_EQ(r.code, c.at("code").get<int>()) << "matgraph " << args << "\n" << said;
    for (const auto& w : words)
        EXPECT_NE(said.find(expand(w.get<std::string>(), dir.path(), shared)), std::string::npos)
            << "missing '" << w.get<std::string>() << "' in: " << said;
    EXPECT_EQ(said.find("internal error"), std::string::npos) << said;
    EXPECT_EQ(said.find("bad_alloc"), std::string::npos) << said;
    for (const auto& f : absent) EXPECT_FALSE(fs::exists(dir / f.get<std::string>())) << f << " was written";
}

}  // namespace

TEST(BadInputTable, HoldsAtLeast150CasesInKnownAreas) {
    const json cases = table();
    EXPECT_GE(cases.size(), 150u);
    const std::set<std::string> areas = {"cli",   "outputs",  "options", "scene", "obj",
                                         "image", "material", "lights",  "graph", "plugin"};
    std::set<std::string> ids;
    for (const json& c : cases) {
        EXPECT_TRUE(areas.count(c.at("area").get<std::string>())) << c.at("id");
        EXPECT_TRUE(ids.insert(c.at("id").get<std::string>()).second) << "duplicate case id " << c.at("id");
        EXPECT_TRUE(c.contains("command") && c.contains("code") && c.contains("words")) << c.at("id");
    }
}

// One test per area, so that ctest runs them side by side.
class BadInputArea : public ::testing::TestWithParam<std::string> {};

TEST_P(BadInputArea, EveryCaseGivesItsExitCodeAndMessage) {
    json cases = json::array();
    for (const json& c : table())
        if (c.at("area") == GetParam()) cases.push_back(c);
    ASSERT_FALSE(cases.empty());

    test::TempDir shared_dir("bad-shared");
    Shared shared{shared_dir / "ok.material", shared_dir / "photo.png"};
    make_input(shared_dir.path(), "photo.png", json{{"image", {48, 48, 3}}}, shared);
    const auto made = test::run_cli("create '" + shared.photo.string() + "' -o '" + shared.material.string() + "' --quiet");
    ASSERT_EQ(made.code, 0) << made.err;

    // The cases are independent processes: run a few at a time (gtest's assertions are thread-safe).
    std::atomic<size_t> next{0};
    auto worker = [&] {
        for (size_t k = next++; k < cases.size(); k = next++) run_case(cases[k], shared);
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < 4; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
}

INSTANTIATE_TEST_SUITE_P(Table, BadInputArea,
                         ::testing::Values("cli", "outputs", "options", "scene", "obj", "image", "material", "lights",
                                           "graph", "plugin"),
                         [](const auto& info) { return info.param; });
