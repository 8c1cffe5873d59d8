// matgraph — core/limits.cpp
#include "core/limits.h"

#include <cstdlib>

namespace matgraph::core {

namespace {

// A positive integer from the environment, else `fallback`.
std::uint64_t budget_from_env(const char* name, std::uint64_t fallback) {
    const char* env = std::getenv(name);
    if (!env || !*env) return fallback;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(env, &end, 10);
    return (*end == '\0' && v > 0) ? std::uint64_t(v) : fallback;
}

}  // namespace

std::uint64_t max_pixels() { return budget_from_env("MATGRAPH_MAX_PIXELS", std::uint64_t(1) << 28); }

std::uint64_t max_triangles() { return budget_from_env("MATGRAPH_MAX_TRIANGLES", std::uint64_t(1) << 26); }

bool check_image_header(std::int64_t width, std::int64_t height, std::int64_t channels, int bytes_per_value,
                        std::uintmax_t file_bytes, const std::string& what, std::string& error) {
    const std::string shape = std::to_string(width) + " x " + std::to_string(height) + " x " + std::to_string(channels);
    if (width <= 0 || height <= 0 || channels <= 0)
        return (error = what + " declares no pixels (" + shape + ")"), false;
    if (channels > 64) return (error = what + " declares " + std::to_string(channels) + " channels (at most 64)"), false;
    const std::uint64_t budget = max_pixels();
    // Compared without multiplying first: width and height may each be near 2^31.
    if (std::uint64_t(width) > budget / std::uint64_t(height))
        return (error = what + " declares " + std::to_string(width) + " x " + std::to_string(height) +
                        " pixels, more than the budget of " + std::to_string(budget) +
                        " (set MATGRAPH_MAX_PIXELS to allow more)"),
               false;
    if (file_bytes > 0) {
        const std::uint64_t data = std::uint64_t(width) * std::uint64_t(height) * std::uint64_t(channels) *
                                   std::uint64_t(bytes_per_value > 0 ? bytes_per_value : 1);
        constexpr std::uint64_t kMaxRatio = 16384, kSlack = 1u << 20;
        if (data > std::uint64_t(file_bytes) * kMaxRatio + kSlack)
            return (error = what + " is truncated or corrupt: its header declares " + shape + " values (" +
                            std::to_string(data) + " bytes) but the file holds " + std::to_string(file_bytes) +
                            " bytes"),
                   false;
    }
    return true;
}

bool check_count(std::uint64_t count, std::uint64_t limit, const std::string& what, const std::string& counted,
                 std::string& error) {
    if (count <= limit) return true;
    error = what + ": " + std::to_string(count) + " " + counted + " (at most " + std::to_string(limit) + ")";
    return false;
}

}  // namespace matgraph::core
