// matgraph — tests/core/test_atomic_file.cpp: the one atomic writer under simulated and real full disks.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/atomic_file.h"

namespace fs = std::filesystem;
using matgraph::core::WriteFault;
namespace core = matgraph::core;

namespace {

// core/ tests link core alone: the two helpers they need, without the image helpers of tests/support.
namespace test {
class TempDir {
public:
    TempDir() {
        char pattern[] = "/tmp/matgraph-core-XXXXXX";
        path_ = ::mkdtemp(pattern) ? pattern : "";
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    const fs::path& path() const { return path_; }
    fs::path operator/(const std::string& name) const { return path_ / name; }

private:
    fs::path path_;
};
std::string read_text(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace test

// Every entry of `dir` but `keep` (temporaries left behind show up here).
std::vector<std::string> others(const fs::path& dir, const std::string& keep) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename() != keep) names.push_back(e.path().filename().string());
    return names;
}

struct FaultGuard {
    explicit FaultGuard(WriteFault f) { core::set_write_fault(f); }
    ~FaultGuard() { core::set_write_fault(WriteFault::none); }
};

// The id of a process that has exited (so temporaries naming it are stale).
long dead_pid() {
    const pid_t pid = ::fork();
    if (pid == 0) ::_exit(0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return long(pid);
}

}  // namespace

TEST(AtomicFile, WritesAndReplaces) {
    test::TempDir dir;
    std::string error;
    ASSERT_TRUE(core::write_file_atomic(dir / "sub/a.txt", "first", error)) << error;
    EXPECT_EQ(test::read_text(dir / "sub/a.txt"), "first");
    ASSERT_TRUE(core::write_file_atomic(dir / "sub/a.txt", std::string(100000, 'x'), error)) << error;
    EXPECT_EQ(test::read_text(dir / "sub/a.txt"), std::string(100000, 'x'));
    EXPECT_TRUE(others(dir / "sub", "a.txt").empty());
}

TEST(AtomicFile, SimulatedFullDiskKeepsTheOldFileAtWriteAndAtClose) {
    for (WriteFault fault : {WriteFault::enospc_at_write, WriteFault::enospc_at_close}) {
        test::TempDir dir;
        std::string error;
        ASSERT_TRUE(core::write_file_atomic(dir / "a.bin", "the good one", error)) << error;
        {
            FaultGuard guard(fault);
            EXPECT_FALSE(core::write_file_atomic(dir / "a.bin", "a replacement", error));
        }
        EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
        EXPECT_NE(error.find("a.bin"), std::string::npos) << error;
        EXPECT_EQ(test::read_text(dir / "a.bin"), "the good one");
        EXPECT_TRUE(others(dir.path(), "a.bin").empty());

        // The variant whose encoder writes the temporary path itself fails the same way.
        FaultGuard guard(fault);
        EXPECT_FALSE(core::write_file_atomic_via(
            dir / "a.bin", [](const fs::path& tmp, std::string&) { return bool(std::ofstream(tmp) << "new"); }, error));
        EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
        EXPECT_EQ(test::read_text(dir / "a.bin"), "the good one");
        EXPECT_TRUE(others(dir.path(), "a.bin").empty());
    }
}

TEST(AtomicFile, FaultFromTheEnvironment) {
    ::setenv("MATGRAPH_WRITE_FAULT", "close", 1);
    EXPECT_EQ(core::write_fault(), WriteFault::enospc_at_close);
    ::setenv("MATGRAPH_WRITE_FAULT", "write", 1);
    EXPECT_EQ(core::write_fault(), WriteFault::enospc_at_write);
    ::unsetenv("MATGRAPH_WRITE_FAULT");
    EXPECT_EQ(core::write_fault(), WriteFault::none);
}

TEST(AtomicFile, EncoderFailureAndMissingFolderAreReported) {
    test::TempDir dir;
    std::string error;
    ASSERT_TRUE(core::write_file_atomic(dir / "a.txt", "old", error));
    EXPECT_FALSE(core::write_file_atomic_via(
        dir / "a.txt", [](const fs::path&, std::string& e) { return (e = "encoder refused"), false; }, error));
    EXPECT_NE(error.find("encoder refused"), std::string::npos) << error;
    EXPECT_EQ(test::read_text(dir / "a.txt"), "old");
    core::AtomicWriteOptions no_parents;
    no_parents.create_parents = false;
    EXPECT_FALSE(core::write_file_atomic(dir / "missing/a.txt", "x", error, no_parents));
    EXPECT_NE(error.find("No such file or directory"), std::string::npos) << error;
}

// A real full file system: a 256 KiB tmpfs, mounted when the test runs as root where mounting is allowed.
TEST(AtomicFile, RealFullTmpfsKeepsTheOldFile) {
    test::TempDir dir;
    const fs::path mnt = dir / "mnt";
    fs::create_directory(mnt);
    if (::geteuid() != 0 || ::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=256k") != 0)
        GTEST_SKIP() << "cannot mount a tmpfs here; the simulated full disk tests cover the path";
    std::string error;
    const bool first = core::write_file_atomic(mnt / "a.bin", std::string(64 * 1024, 'a'), error);
    const bool second = core::write_file_atomic(mnt / "a.bin", std::string(1024 * 1024, 'b'), error);
    const std::string after = test::read_text(mnt / "a.bin");
    const auto left = others(mnt, "a.bin");
    ::umount(mnt.c_str());
    ASSERT_TRUE(first);
    EXPECT_FALSE(second);
    EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
    EXPECT_EQ(after, std::string(64 * 1024, 'a'));
    EXPECT_TRUE(left.empty());
}

TEST(AtomicFolder, SwapsWholeAndKeepsTheOldOneOnFailure) {
    test::TempDir dir;
    std::string error;
    auto fill = [](const std::string& text) {
        return [text](const fs::path& tmp, std::string& e) { return core::write_file_atomic(tmp / "f.txt", text, e); };
    };
    ASSERT_TRUE(core::write_folder_atomic(dir / "m.material", fill("one"), error)) << error;
    ASSERT_TRUE(core::write_folder_atomic(dir / "m.material", fill("two"), error)) << error;
    EXPECT_EQ(test::read_text(dir / "m.material/f.txt"), "two");
    {
        FaultGuard guard(WriteFault::enospc_at_write);
        EXPECT_FALSE(core::write_folder_atomic(dir / "m.material", fill("three"), error));
    }
    EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
    EXPECT_EQ(test::read_text(dir / "m.material/f.txt"), "two");
    EXPECT_TRUE(others(dir.path(), "m.material").empty());
}

TEST(AtomicFile, StaleTemporariesOfDeadProcessesAreRemoved) {
    test::TempDir dir;
    const std::string dead = std::to_string(dead_pid());
    const std::string live = std::to_string(long(::getpid()));
    for (const std::string& name : {".m.material.tmp-" + dead + "-0", ".m.material.old-" + dead + "-3",
                                    "m.material.tmp-" + dead + "-1f-2a", ".m.material.tmp-" + live + "-9",
                                    ".other.tmp-" + dead + "-0"})
        fs::create_directories(dir / name / "inner");
    std::string error;
    ASSERT_TRUE(core::write_folder_atomic(dir / "m.material", [](const fs::path&, std::string&) { return true; }, error));
    auto left = others(dir.path(), "m.material");
    std::sort(left.begin(), left.end());
    // The live process's temporary (a save in progress) and another target's are kept.
    EXPECT_EQ(left, (std::vector<std::string>{".m.material.tmp-" + live + "-9", ".other.tmp-" + dead + "-0"}));
    EXPECT_EQ(core::remove_stale_siblings(dir / "other"), 1u);
}
