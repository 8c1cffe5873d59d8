// matgraph — render/meso.h
// How a renderer treats the material's height map (meso-geometry). One set of modes for the previews and the
// path tracer; each renderer draws every mode, the ones it has no technique for by their nearest equivalent.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace matgraph::render {

enum class MesoMode {
    flat,          ///< ignore the height map: the geometric normal only
    normal,        ///< shading normals from the runtime Sobel normal of the height (normal mapping)
    pom,           ///< previews: parallax occlusion mapping + soft self-shadow; the path tracer displaces
    displacement,  ///< path tracer: tessellate and displace the mesh; the previews draw it with POM
};

/// Parses a mode's name: "flat", "normal", "pom", "displacement", or the path tracer's first spellings
/// "none" (flat) and "normal_map" (normal). False on anything else.
bool parse_meso_mode(const std::string& text, MesoMode& out);
/// The mode's name, as parse_meso_mode reads it.
const char* meso_mode_name(MesoMode m);
/// Every spelling parse_meso_mode reads, canonical names first (for declarations and messages).
const std::vector<std::pair<std::string, MesoMode>>& meso_mode_spellings();
/// True when the mode moves the visible surface (POM in the previews, displacement in the path tracer).
inline bool moves_surface(MesoMode m) { return m == MesoMode::pom || m == MesoMode::displacement; }

}  // namespace matgraph::render
