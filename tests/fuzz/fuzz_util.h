// matgraph — tests/fuzz/fuzz_util.h: what the libFuzzer targets share.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace matgraph::fuzz {

/// A private scratch folder for this fuzzing process (in /dev/shm when there is one: the readers under
/// test take paths, so every input is written to a file first).
inline const std::filesystem::path& scratch() {
    static const std::filesystem::path dir = [] {
        const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
        auto d = base / ("matgraph-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        // Budgets small enough that no input makes the fuzzer itself run out of memory.
        ::setenv("MATGRAPH_MAX_PIXELS", "65536", 1);  // 256^2: a few-byte header declaring the
        // budget otherwise costs a 64 MB clear per run, 7 runs a second
        ::setenv("MATGRAPH_MAX_TRIANGLES", "200000", 1);  // a scene's cloth or an OBJ of 64 M triangles
        // would take minutes under ASan: a timeout, not a bug
        return d;
    }();
    return dir;
}

/// Writes the input to `name` in the scratch folder and returns its path.
inline std::filesystem::path input_file(const std::string& name, const uint8_t* data, size_t size) {
    const auto p = scratch() / name;
    std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return p;
}

}  // namespace matgraph::fuzz
