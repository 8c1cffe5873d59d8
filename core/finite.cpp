// matgraph — core/finite.cpp
#include "core/finite.h"

#include <cmath>

namespace matgraph {

std::size_t count_non_finite(const float* values, std::size_t count) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < count; ++i) bad += std::isfinite(values[i]) ? 0 : 1;
    return bad;
}

}  // namespace matgraph
