#include "render/version.h"

namespace matgraph::render {
const char* version_string() { return "matgraph 0.1.0"; }
}  // namespace matgraph::render
