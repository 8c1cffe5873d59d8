// The one whole-file reader (core/read_file.h) and read_json_file_strict on top of it: every failure names
// the file and says which it is.
#include <fstream>

#include <gtest/gtest.h>

#include <unistd.h>

#include "core/json_strict.h"
#include "core/read_file.h"

namespace fs = std::filesystem;
using namespace matgraph::core;

namespace {

// A fresh folder under the system's temporary folder, removed with everything in it.
struct ScratchDir {
    fs::path path = fs::temp_directory_path() / ("matgraph-read-" + std::to_string(::getpid()));
    ScratchDir() { fs::create_directories(path); }
    ~ScratchDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

bool has(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

}  // namespace

TEST(ReadFile, ReadsEveryByteAndNamesTheFileOfEachFailure) {
    ScratchDir dir;
    const std::string bytes("line one\r\n\0binary\xff tail", 21);
    std::ofstream(dir.path / "f.bin", std::ios::binary) << bytes;
    std::string out, error;
    ASSERT_TRUE(read_file_text(dir.path / "f.bin", out, error)) << error;
    EXPECT_EQ(out, bytes);  // no newline translation, NUL kept

    EXPECT_FALSE(read_file_text(dir.path, out, error));
    EXPECT_TRUE(has(error, "'" + dir.path.string() + "': is a folder")) << error;
    EXPECT_FALSE(read_file_text(dir.path / "missing.json", out, error));
    EXPECT_TRUE(has(error, "missing.json': cannot open the file: No such file")) << error;
    EXPECT_FALSE(read_file_text(dir.path / "f.bin", out, error, 20));
    EXPECT_TRUE(has(error, "21 bytes, more than the 20-byte limit")) << error;
    EXPECT_TRUE(read_file_text(dir.path / "f.bin", out, error, 21)) << error;
}

// A file that reports no size (a pipe, a device, /proc) is still bounded: by what was read.
TEST(ReadFile, AFileWithoutASizeIsBoundedByWhatItHolds) {
    std::string out, error;
    ASSERT_TRUE(read_file_text("/proc/self/status", out, error)) << error;
    EXPECT_TRUE(has(out, "Name:")) << out.substr(0, 80);
    EXPECT_FALSE(read_file_text("/proc/self/status", out, error, 8));
    EXPECT_TRUE(has(error, "more than the 8-byte limit")) << error;
    // An endless one stops at the bound instead of filling memory.
    EXPECT_FALSE(read_file_text("/dev/zero", out, error, 1 << 20));
    EXPECT_TRUE(has(error, "'/dev/zero': more than the 1048576-byte limit")) << error;
}

TEST(ReadFile, JsonFileReaderSaysWhetherItCouldNotReadOrNotParse) {
    ScratchDir dir;
    std::ofstream(dir.path / "dup.json") << "{\"a\": 1,\n \"a\": 2}";
    nlohmann::json j;
    std::string error;
    EXPECT_FALSE(read_json_file_strict(dir.path / "dup.json", j, error));
    EXPECT_TRUE(has(error, "dup.json': line 2, column 2: duplicate key")) << error;
    EXPECT_FALSE(read_json_file_strict(dir.path, j, error));
    EXPECT_TRUE(has(error, "is a folder")) << error;
    std::ofstream(dir.path / "ok.json") << "{\"a\": [1, 2]}";
    ASSERT_TRUE(read_json_file_strict(dir.path / "ok.json", j, error)) << error;
    EXPECT_EQ(j["a"][1], 2);
}
