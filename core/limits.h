// matgraph — core/limits.h
// Sizes checked before anything is allocated: a file's header is believed only as far as these budgets,
// so a hostile or corrupt header gives a clear message instead of std::bad_alloc or a 30-second stall.
#pragma once

#include <cstdint>
#include <string>

namespace matgraph::core {

/// The largest image (width x height, per subimage) matgraph reads or allocates: $MATGRAPH_MAX_PIXELS when
/// set to a positive integer, else 2^28 (16384 x 16384).
std::uint64_t max_pixels();

/// The most triangles one mesh may have, read from an OBJ file or built from a scene's shape:
/// $MATGRAPH_MAX_TRIANGLES when set to a positive integer, else 2^26 (64 M; memory runs out first beyond).
std::uint64_t max_triangles();

/// Checks an image header before its pixels are read: width, height and channels positive, width x height
/// within max_pixels(), at most 64 channels, and the pixel data it declares (`bytes_per_value` per channel
/// value) plausible for a file of `file_bytes` bytes (no codec matgraph reads compresses beyond 16384:1;
/// 0 skips this check). False with `error` saying what `what` declares and which limit it passes.
bool check_image_header(std::int64_t width, std::int64_t height, std::int64_t channels, int bytes_per_value,
                        std::uintmax_t file_bytes, const std::string& what, std::string& error);

/// Checks a count read from a file (objects, lights, vertices, ...) against `limit`: false with
/// "`what`: N COUNTED (at most LIMIT)" otherwise.
bool check_count(std::uint64_t count, std::uint64_t limit, const std::string& what, const std::string& counted,
                 std::string& error);

}  // namespace matgraph::core
