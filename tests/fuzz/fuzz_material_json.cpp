// Fuzz target: a material folder's material.json (render/material.h load_material).
#include <string>

#include "render/material.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto dir = matgraph::fuzz::scratch() / "m.material";
    std::filesystem::create_directories(dir);
    matgraph::fuzz::input_file("m.material/material.json", data, size);
    matgraph::render::Material m;
    std::string error;
    if (matgraph::render::load_material(dir, m, error)) (void)m.validate();
    return 0;
}
