// matgraph — tests/support/test_support.h: shared helpers for the gtest binaries.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::test {

/// True in an AddressSanitizer build, whose quarantine holds freed memory: resident sizes say
/// nothing then, and its slowdown (about 10x) bounds how much work a test can afford.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif


/// A fresh, empty folder under the system temp dir, removed when the object dies.
class TempDir {
public:
    explicit TempDir(const std::string& tag = "matgraph");
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

private:
    std::filesystem::path path_;
};

/// A float image of w x h x channels filled by f(x, y, c) (x = column, y = row, row 0 on top).
OIIO::ImageBuf make_image(int w, int h, int channels, const std::function<float(int, int, int)>& f);

/// Largest absolute difference between two images of equal size (infinity if their shapes differ).
float max_abs_diff(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b);

/// Writes raw bytes to a file (for corrupt-input tests).
void write_bytes(const std::filesystem::path& file, const std::string& bytes);

/// The whole text of a file ("" if it cannot be read).
std::string read_text(const std::filesystem::path& file);

/// Exit code and captured output of one run of the matgraph CLI (MATGRAPH_CLI).
struct CliResult {
    int code = -1;
    std::string out, err;
};
/// Runs `matgraph ARGS` through the shell (ARGS quoted by the caller), with `env` ("NAME=value ...") in front.
CliResult run_cli(const std::string& args, const std::string& env = "");

}  // namespace matgraph::test
