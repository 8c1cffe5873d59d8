// matgraph — tests/cli/test_full_disk.cpp: every command that writes files, on a full disk, exits non-zero,
// names the OS's reason, and leaves the previous output byte-identical. The disk is full twice over: through
// the writer's fault hook (MATGRAPH_WRITE_FAULT, at the write and at the close) and, where the test may mount
// one, a real tmpfs filled to the last byte.
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include <sys/mount.h>
#include <unistd.h>

#include "support/test_support.h"

namespace fs = std::filesystem;
using namespace matgraph;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

void write_photo(const fs::path& p) {
    auto img = test::make_image(48, 48, 3, [](int x, int y, int c) {
        return 0.2f + 0.6f * float((x / 12 + y / 12 + c) % 3) / 2.f + 0.05f * std::sin(0.7f * x + 0.3f * y);
    });
    ASSERT_TRUE(img.write(p.string(), OIIO::TypeDesc::UINT8)) << img.geterror();
}

void write_scene(const fs::path& p) {
    std::ofstream(p) << R"({"format": "matgraph.scene", "version": 1, "image": {"width": 24, "height": 16},
      "render": {"spp": 2, "max_depth": 2},
      "camera": {"position": [0, 0.8, 3], "look_at": [0, 0.4, 0], "fov": 35},
      "materials": [{"name": "m", "diffuse": [0.6, 0.6, 0.6]}],
      "objects": [{"name": "ball", "shape": "sphere", "size": 1.0, "material": "m"}],
      "lights": [{"type": "sphere", "center": [1, 2, 1], "radius": 0.3, "radiance": [20, 20, 20]}]})";
}

// The bytes of every file under `root` (relative names), to compare before and after.
std::map<std::string, std::string> snapshot(const fs::path& root) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(root))
        if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = test::read_text(e.path());
    return files;
}

struct OutputCommand {
    std::string name;
    std::function<std::string(const fs::path& in, const fs::path& out)> args;
};

// The commands that write files, each with its inputs in `in` and its outputs in `out`.
std::vector<OutputCommand> output_commands() {
    const fs::path samples = fs::path(MATGRAPH_SOURCE_DIR) / "samples";
    return {
        {"create", [](const fs::path& in, const fs::path& out) {
             return "create " + q(in / "photo.png") + " -o " + q(out / "m.material") + " --quiet";
         }},
        {"preview png", [](const fs::path& in, const fs::path& out) {
             return "preview " + q(in / "m.material") + " -o " + q(out / "sheet.png") + " --object " +
                    q(out / "object.png") + " --size 32";
         }},
        {"preview exr", [](const fs::path& in, const fs::path& out) {
             return "preview " + q(in / "m.material") + " --object " + q(out / "object.exr") + " --size 32";
         }},
        {"render exr+png", [](const fs::path& in, const fs::path& out) {
             return "render " + q(in / "scene.json") + " -o " + q(out / "r.exr") + " --png " + q(out / "r.png") +
                    " --quiet";
         }},
        {"render png", [](const fs::path& in, const fs::path& out) {
             return "render " + q(in / "scene.json") + " -o " + q(out / "r2.png") + " --quiet";
         }},
        {"ps", [samples](const fs::path&, const fs::path& out) {
             return "ps " + q(samples / "multi_photo/lights.json") + " -o " + q(out / "n.exr") + " --albedo " +
                    q(out / "a.exr") + " --height " + q(out / "h.exr");
         }},
        {"export mtlx", [](const fs::path& in, const fs::path& out) {
             return "export " + q(in / "m.material") + " -o " + q(out / "e.mtlx") + " --size 32 --fit-csv " +
                    q(out / "fit.csv");
         }},
        {"export glb", [](const fs::path& in, const fs::path& out) {
             return "export " + q(in / "m.material") + " -o " + q(out / "e.glb") + " --size 32";
         }},
        {"import", [](const fs::path& in, const fs::path& out) {
             return "import --map albedo=" + q(in / "photo.png") + " -o " + q(out / "i.material");
         }},
        {"node", [](const fs::path& in, const fs::path& out) {
             return "node grayscale_to_height --input image=" + q(in / "photo.png") + " --output height=" +
                    q(out / "height.exr");
         }},
        {"run", [](const fs::path& in, const fs::path& out) {
             return "run " + q(in / "lobe.json") + " -o " + q(out / "run") + " --quiet";
         }},
    };
}

class FullDisk : public ::testing::Test {
protected:
    void SetUp() override {
        write_photo(in_ / "photo.png");
        write_scene(in_ / "scene.json");
        std::ofstream(in_ / "lobe.json") << R"({"matgraph_graph": 1,
          "nodes": {"lobe": {"type": "specular_lobe", "params": {"size": 16}}}, "outputs": {"map": "lobe.map"}})";
        const auto r = test::run_cli("create " + q(in_ / "photo.png") + " -o " + q(in_ / "m.material") + " --quiet");
        ASSERT_EQ(r.code, 0) << r.err;
    }
    test::TempDir in_{"fulldisk-in"};
};

}  // namespace

TEST_F(FullDisk, FaultHookAtWriteAndCloseKeepsEveryPreviousOutput) {
    for (const OutputCommand& cmd : output_commands()) {
        test::TempDir out("fulldisk-out");
        const std::string args = cmd.args(in_.path(), out.path());
        const auto first = test::run_cli(args);
        ASSERT_EQ(first.code, 0) << cmd.name << ": " << first.err;
        const auto before = snapshot(out.path());
        ASSERT_FALSE(before.empty()) << cmd.name;
        for (const char* fault : {"write", "close"}) {
            const auto r = test::run_cli(args, std::string("MATGRAPH_WRITE_FAULT=") + fault);
            EXPECT_NE(r.code, 0) << cmd.name << " (" << fault << ")";
            EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << cmd.name << ": " << r.err;
            EXPECT_EQ(r.out.find("rendered"), std::string::npos) << cmd.name << ": claims success: " << r.out;
            EXPECT_EQ(snapshot(out.path()), before) << cmd.name << " (" << fault << "): an output changed or a "
                                                    << "temporary was left";
        }
    }
}

// A real full file system. Needs root and a kernel that lets this process mount (CI containers as root do).
TEST_F(FullDisk, RealFullTmpfsKeepsEveryPreviousOutput) {
    test::TempDir holder("fulldisk-tmpfs");
    const fs::path mnt = holder / "mnt";
    fs::create_directory(mnt);
    if (::geteuid() != 0 || ::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=4m") != 0)
        GTEST_SKIP() << "cannot mount a tmpfs here; FaultHookAtWriteAndCloseKeepsEveryPreviousOutput covers it";
    struct Unmount {
        fs::path p;
        ~Unmount() { ::umount2(p.c_str(), MNT_DETACH); }
    } unmount{mnt};
    const auto commands = output_commands();
    for (const OutputCommand& cmd : commands) {
        const auto r = test::run_cli(cmd.args(in_.path(), mnt));
        ASSERT_EQ(r.code, 0) << cmd.name << ": " << r.err;
    }
    // Fill what is left, to the last byte.
    {
        std::ofstream filler(mnt / "filler", std::ios::binary);
        const std::string block(4096, 'f');
        while (filler.write(block.data(), std::streamsize(block.size()))) {
        }
    }
    {
        std::ofstream tail(mnt / "filler2", std::ios::binary);
        while (tail.put('f')) tail.flush();
    }
    const auto before = snapshot(mnt);
    for (const OutputCommand& cmd : commands) {
        const auto r = test::run_cli(cmd.args(in_.path(), mnt));
        EXPECT_NE(r.code, 0) << cmd.name;
        EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << cmd.name << ": " << r.err;
        EXPECT_EQ(snapshot(mnt), before) << cmd.name << ": an output changed or a temporary was left";
    }
}
