// matgraph — render/version.h
#pragma once

namespace matgraph::render {
/// The matgraph version string, written into material provenance and render metadata.
const char* version_string();
}  // namespace matgraph::render
