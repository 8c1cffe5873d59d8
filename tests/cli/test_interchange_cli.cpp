// Tests of `matgraph import` and `matgraph export`: roles from file names, the Y convention in provenance,
// the round trip PBR set -> material -> glTF, Khronos' glTF-Validator on exports of the sample materials,
// and MaterialX documents that parse and reference only files that exist.
#include <algorithm>
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/math.h"
#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "nodes/image/image_io.h"
#include "support/test_support.h"

using namespace matgraph;
using namespace matgraph::nodes;
namespace fs = std::filesystem;

namespace {

const fs::path kSource = MATGRAPH_SOURCE_DIR;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

void save8(const fs::path& file, const OIIO::ImageBuf& img, ImageKind kind) {
    SaveOptions so;
    so.kind = kind;
    so.bits = SaveBits::u8;
    std::string err;
    ASSERT_TRUE(save_image(file, img, so, err)) << err;
}

// A PBR texture set of 64x64 maps named like a texture library's, normal map in DirectX convention.
void write_pbr_set(const fs::path& dir) {
    const int n = 64;
    fs::create_directories(dir);
    const auto h = test::make_image(n, n, 1, [&](int x, int y, int) {
        const double u = (x + 0.5) / n, v = 1.0 - (y + 0.5) / n;
        return float(0.5 + 0.2 * std::sin(2 * kPiD * 2 * u) * std::cos(2 * kPiD * 3 * v) + 0.1 * std::sin(2 * kPiD * (u + 2 * v)));
    });
    SobelOptions so;
    so.depth = 0.05f;
    so.convention = NormalConvention::directx;
    OIIO::ImageBuf nrm, enc;
    std::string err;
    ASSERT_TRUE(sobel_normal(h, nrm, so, err)) << err;
    ASSERT_TRUE(normal_encode(nrm, enc, err)) << err;
    save8(dir / "Rock_Normal.png", enc, ImageKind::data);
    save8(dir / "Rock_BaseColor.png", test::make_image(n, n, 3, [&](int x, int y, int c) {
              return float(0.15 + 0.6 * ((x / 16 + y / 16) % 2) * (c == 0 ? 1.0 : 0.7) + 0.002 * x);
          }), ImageKind::color);
    save8(dir / "Rock_Roughness.png", test::make_image(n, n, 1, [&](int x, int y, int) {
              return float(0.2 + 0.6 * x / (n - 1.0) + 0.05 * std::sin(0.3 * y));
          }), ImageKind::data);
    save8(dir / "Rock_AO.png", test::make_image(n, n, 1, [](int, int, int) { return 1.f; }), ImageKind::data);
    save8(dir / "notes_thumbnail.png", test::make_image(8, 8, 3, [](int, int, int) { return 0.5f; }), ImageKind::color);
}

OIIO::ImageBuf load_data(const fs::path& file) {
    LoadOptions lo;
    lo.kind = ImageKind::data;
    OIIO::ImageBuf img;
    std::string err;
    EXPECT_TRUE(load_image(file, img, lo, err)) << err;
    return img;
}

// Runs Khronos' glTF-Validator (tests/interchange, installed by scripts/setup-deps.sh) on `files`.
test::CliResult validate_gltf(const std::vector<fs::path>& files) {
    std::string cmd = "node " + q(kSource / "tests/interchange/validate.js");
    for (const auto& f : files) cmd += " " + q(f);
    const auto tmp = fs::temp_directory_path() / ("mg-validate-" + std::to_string(::getpid()));
    test::CliResult r;
    r.code = std::system((cmd + " >" + q(tmp) + " 2>&1").c_str());
    r.out = test::read_text(tmp);
    fs::remove(tmp);
    return r;
}

// Parses a MaterialX document with Python's XML parser; prints "ok" when it is well-formed, every filename
// input names an existing file beside it and every nodename names a node of the document.
test::CliResult check_mtlx(const fs::path& file) {
    const std::string script =
        "import sys, os, xml.etree.ElementTree as ET\n"
        "f = sys.argv[1]; root = ET.parse(f).getroot()\n"
        "assert root.tag == 'materialx', root.tag\n"
        "names = {e.get('name') for e in root}\n"
        "bad = []\n"
        "for e in root.iter('input'):\n"
        "    if e.get('type') == 'filename' and not os.path.isfile(os.path.join(os.path.dirname(f), e.get('value'))):\n"
        "        bad.append('missing file ' + e.get('value'))\n"
        "    if e.get('nodename') and e.get('nodename') not in names: bad.append('unknown node ' + e.get('nodename'))\n"
        "mats = [e for e in root if e.get('type') == 'material']\n"
        "if not mats: bad.append('no material')\n"
        "print('\\n'.join(bad) if bad else 'ok')\n";
    const auto py = fs::temp_directory_path() / ("mg-mtlx-" + std::to_string(::getpid()) + ".py");
    std::ofstream(py) << script;
    const auto out = fs::temp_directory_path() / ("mg-mtlx-" + std::to_string(::getpid()) + ".txt");
    test::CliResult r;
    r.code = std::system(("/usr/bin/python3 " + q(py) + " " + q(file) + " >" + q(out) + " 2>&1").c_str());
    r.out = test::read_text(out);
    fs::remove(py);
    fs::remove(out);
    return r;
}

}  // namespace

TEST(InterchangeCli, ImportFindsRolesAndTheNormalConvention) {
    test::TempDir dir("import");
    write_pbr_set(dir / "set");
    auto r = test::run_cli("import " + q(dir / "set") + " -o " + q(dir / "rock.material"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("metallic: not found"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("(no role)"), std::string::npos) << r.out;
    const auto j = nlohmann::json::parse(test::read_text(dir / "rock.material/material.json"));
    const auto& p = j["provenance"];
    EXPECT_TRUE(p["roles"].contains("albedo"));
    EXPECT_TRUE(p["roles"].contains("roughness"));
    EXPECT_TRUE(p["roles"].contains("ao"));
    EXPECT_EQ(p["normal_y"], "directx");
    EXPECT_GT(p["normal_y_confidence"].get<double>(), 0.5);
    EXPECT_EQ(p["height_source"], "normal_integrate");
    EXPECT_NE(std::find(p["missing"].begin(), p["missing"].end(), "metallic"), p["missing"].end());
    ASSERT_TRUE(p["specular_fit"]["levels"].is_array());
    EXPECT_GE(p["specular_fit"]["levels"].size(), 2u);
    // Eq. 3 follows wide GGX lobes better than sharp ones (docs/interchange.md): the error falls with roughness.
    const auto& levels = p["specular_fit"]["levels"];
    double prev = 1e9;
    for (const auto& lv : levels) {
        const double e = lv["relative_rmse"].get<double>();
        EXPECT_TRUE(e > 0.0 && e < 1.5) << lv.dump();
        EXPECT_LT(e, prev) << lv.dump();
        prev = e;
    }

    // --normal-y and --map override detection and names.
    r = test::run_cli("import " + q(dir / "set/Rock_BaseColor.png") + " --map normal=" + q(dir / "set/Rock_Normal.png") +
                      " --normal-y opengl -o " + q(dir / "forced.material"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    const auto f = nlohmann::json::parse(test::read_text(dir / "forced.material/material.json"));
    EXPECT_EQ(f["provenance"]["normal_y"], "opengl");
    EXPECT_EQ(f["provenance"]["normal_y_detected"], "directx");

    r = test::run_cli("import " + q(dir / "set") + " --map shininess=x.png -o " + q(dir / "bad.material"));
    EXPECT_NE(r.code, 0);
    r = test::run_cli("import " + q(dir / "set") + " --map albedo=" + q(dir / "none.png") + " -o " + q(dir / "bad.material"));
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("none.png"), std::string::npos) << r.err;
    r = test::run_cli("import " + q(dir / "set") + " --normal-y up -o " + q(dir / "bad.material"));
    EXPECT_EQ(r.code, 2);
}

TEST(InterchangeCli, RoundTripThroughGltfKeepsRoughnessAndAlbedo) {
    test::TempDir dir("roundtrip");
    write_pbr_set(dir / "set");
    ASSERT_EQ(test::run_cli("import " + q(dir / "set") + " -o " + q(dir / "rock.material")).code, 0);
    auto r = test::run_cli("export " + q(dir / "rock.material") + " -o " + q(dir / "out/rock.gltf"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    const auto g = nlohmann::json::parse(test::read_text(dir / "out/rock.gltf"));
    ASSERT_EQ(g["images"].size(), g["textures"].size());
    fs::path base, mr;
    for (const auto& im : g["images"]) {
        if (im["name"] == "basecolor") base = dir / "out" / im["uri"].get<std::string>();
        if (im["name"] == "metallic_roughness") mr = dir / "out" / im["uri"].get<std::string>();
    }
    ASSERT_FALSE(base.empty());
    ASSERT_FALSE(mr.empty());
    // Both files are 8-bit: the material in between holds 16-bit data, so the codes come back within one.
    const auto in_albedo = read_pixels(load_data(dir / "set/Rock_BaseColor.png"));
    const auto out_albedo = read_pixels(load_data(base));
    ASSERT_EQ(in_albedo.size(), out_albedo.size());
    float worst = 0.f;
    for (size_t i = 0; i < in_albedo.size(); ++i) worst = std::max(worst, std::abs(in_albedo[i] - out_albedo[i]));
    EXPECT_LE(worst, 1.01f / 255.f);
    const auto in_rough = read_pixels(load_data(dir / "set/Rock_Roughness.png"));
    const auto out_mr = read_pixels(load_data(mr));
    ASSERT_EQ(in_rough.size() * 3, out_mr.size());
    worst = 0.f;
    float metal = 0.f;
    for (size_t i = 0; i < in_rough.size(); ++i) {
        worst = std::max(worst, std::abs(in_rough[i] - out_mr[i * 3 + 1]));
        metal = std::max(metal, out_mr[i * 3 + 2]);
    }
    EXPECT_LE(worst, 1.01f / 255.f);
    EXPECT_EQ(metal, 0.f);  // a dielectric set stays dielectric
}

TEST(InterchangeCli, ExportsOfTheSampleMaterialsAreValid) {
    test::TempDir dir("exports");
    // The sample materials: the single-photo flow on the bundled photo, every material of the effect graphs
    // (saved through a copy of each graph without its preview nodes), and an imported PBR set.
    std::vector<fs::path> materials;
    auto r = test::run_cli("create " + q(kSource / "samples/photos/rusty_metal.png") + " -o " + q(dir / "rusty_metal.material"));
    ASSERT_EQ(r.code, 0) << r.err;
    materials.push_back(dir / "rusty_metal.material");
    for (const auto& e : fs::directory_iterator(kSource / "samples/effects")) {
        if (e.path().extension() != ".json") continue;
        auto g = nlohmann::json::parse(test::read_text(e.path()));
        nlohmann::json outputs = nlohmann::json::object();
        std::vector<std::string> drop, mats;
        for (auto& [id, node] : g["nodes"].items()) {
            const std::string type = node["type"];
            if (type == "preview_sheet" || type == "object_preview") drop.push_back(id);
            if (type == "material_assemble") mats.push_back(id);
        }
        for (const auto& id : drop) g["nodes"].erase(id);
        for (const auto& id : mats) {
            const fs::path out = dir / (e.path().stem().string() + "_" + id + ".material");
            g["nodes"]["save_" + id] = {{"type", "save_material"},
                                        {"inputs", {{"material", id + ".material"}}},
                                        {"params", {{"dir", out.string()}}}};
            outputs["save_" + id] = "save_" + id + ".dir";
            materials.push_back(out);
        }
        g["outputs"] = outputs;
        const fs::path graph = dir / e.path().filename();
        std::ofstream(graph) << g.dump(2);
        r = test::run_cli("run " + q(graph) + " --quiet");
        ASSERT_EQ(r.code, 0) << e.path() << r.err;
    }
    write_pbr_set(dir / "set");
    ASSERT_EQ(test::run_cli("import " + q(dir / "set") + " -o " + q(dir / "rock.material")).code, 0);
    materials.push_back(dir / "rock.material");
    ASSERT_GE(materials.size(), 10u);

    // Every material in the text glTF and the lossless MaterialX; the binary glTF and the plain MaterialX
    // (the same writers with another container or fewer nodes) for the first three: each export fits the
    // lobes again, and this test is the longest of the suite.
    // Under AddressSanitizer (about 10x slower: this test took 330 s of the CI's sanitizer stage) the first
    // four materials only; the Release run exports them all.
    const size_t count = test::kAddressSanitizer ? std::min<size_t>(materials.size(), 4) : materials.size();
    std::vector<fs::path> gltfs;
    for (size_t k = 0; k < count; ++k) {
        const fs::path& m = materials[k];
        ASSERT_TRUE(fs::exists(m / "material.json")) << m;
        const std::string stem = m.stem().string();
        const bool all = k < 3;
        for (const char* ext : {".gltf", ".glb"}) {
            if (!all && std::string(ext) == ".glb") continue;
            const fs::path out = dir / "gltf" / (stem + ext);
            r = test::run_cli("export " + q(m) + " -o " + q(out) + " --size 32");
            ASSERT_EQ(r.code, 0) << m << r.err;
            gltfs.push_back(out);
        }
        for (const bool lossless : {false, true}) {
            if (!all && !lossless) continue;
            const fs::path out = dir / "mtlx" / (stem + (lossless ? "_lossless" : "") + ".mtlx");
            r = test::run_cli("export " + q(m) + " -o " + q(out) + (lossless ? " --lossless" : ""));
            ASSERT_EQ(r.code, 0) << m << r.err;
            const auto c = check_mtlx(out);
            EXPECT_EQ(c.code, 0) << out << c.out;
            EXPECT_EQ(c.out, "ok\n") << out;
        }
    }
    const auto v = validate_gltf(gltfs);
    EXPECT_EQ(v.code, 0) << v.out;
    size_t reports = 0;
    for (size_t pos = 0; (pos = v.out.find("\"errors\":0", pos)) != std::string::npos; ++pos) ++reports;
    EXPECT_EQ(reports, gltfs.size()) << v.out;
}

TEST(InterchangeCli, ExportErrorsNameTheCulprit) {
    test::TempDir dir("export-bad");
    auto r = test::run_cli("export " + q(dir / "missing.material") + " -o " + q(dir / "x.gltf"));
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("missing.material"), std::string::npos) << r.err;
    r = test::run_cli("export " + q(dir / "missing.material") + " -o " + q(dir / "x.fbx"));
    EXPECT_EQ(r.code, 2);
    r = test::run_cli("export " + q(dir / "missing.material") + " -o " + q(dir / "x.gltf") + " --lossless");
    EXPECT_EQ(r.code, 2);
    r = test::run_cli("export " + q(dir / "missing.material") + " -o " + q(dir / "x.gltf") + " --size 0");
    EXPECT_EQ(r.code, 2);
}

// --fit-csv appends: the header once, each export's rows after the rows already there (a last line
// without its newline keeps its own line), the file rewritten whole so a failed write leaves it as it was.
TEST(InterchangeCli, FitCsvAppendsRowsAfterThoseAlreadyThere) {
    test::TempDir dir("fit-csv");
    write_pbr_set(dir / "set");
    ASSERT_EQ(test::run_cli("import " + q(dir / "set") + " -o " + q(dir / "rock.material")).code, 0);
    const fs::path csv = dir / "fits.csv";
    const std::string args =
        "export " + q(dir / "rock.material") + " -o " + q(dir / "rock.mtlx") + " --fit-csv ";
    auto r = test::run_cli(args + q(csv));
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string once = test::read_text(csv);
    ASSERT_EQ(once.rfind("material,class,share,", 0), 0u) << once;
    const size_t rows = size_t(std::count(once.begin(), once.end(), '\n')) - 1;
    ASSERT_GE(rows, 1u);
    std::ofstream(csv, std::ios::app) << "hand,written";  // no newline
    r = test::run_cli(args + q(csv));
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string twice = test::read_text(csv);
    EXPECT_EQ(twice, once + "hand,written\n" + once.substr(once.find('\n') + 1));
    // A failed write keeps the file and its rows.
    r = test::run_cli(args + q(csv), "MATGRAPH_WRITE_FAULT=write");
    EXPECT_NE(r.code, 0);
    EXPECT_EQ(test::read_text(csv), twice);
}
