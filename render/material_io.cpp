// matgraph — render/material_io.cpp: the material folder (material.json + one image per map).
#include "render/material.h"

namespace matgraph::render {

bool save_material(const Material&, const std::filesystem::path& dir, std::string& error, const SaveOptions&) {
    error = "save_material: not implemented yet (" + dir.string() + ")";
    return false;
}

bool load_material(const std::filesystem::path& dir, Material&, std::string& error) {
    error = "load_material: not implemented yet (" + dir.string() + ")";
    return false;
}

}  // namespace matgraph::render
