// matgraph — render/meso.cpp
#include "render/meso.h"

namespace matgraph::render {

const std::vector<std::pair<std::string, MesoMode>>& meso_mode_spellings() {
    static const std::vector<std::pair<std::string, MesoMode>> names = {
        {"flat", MesoMode::flat},     {"normal", MesoMode::normal},         {"pom", MesoMode::pom},
        {"displacement", MesoMode::displacement}, {"none", MesoMode::flat}, {"normal_map", MesoMode::normal}};
    return names;
}

bool parse_meso_mode(const std::string& text, MesoMode& out) {
    for (const auto& [name, mode] : meso_mode_spellings())
        if (name == text) return (out = mode), true;
    return false;
}

const char* meso_mode_name(MesoMode m) {
    for (const auto& [name, mode] : meso_mode_spellings())
        if (mode == m) return name.c_str();
    return "?";
}

}  // namespace matgraph::render
