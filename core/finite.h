// matgraph — core/finite.h
// Counting NaN / Inf values: every library boundary refuses them with a message that says how many.
#pragma once

#include <cstddef>

namespace matgraph {

/// How many of the `count` values at `values` are NaN or infinite.
std::size_t count_non_finite(const float* values, std::size_t count);

}  // namespace matgraph
