// Fuzz target: OBJ meshes (render/trace/mesh.h load_obj, tinyobjloader underneath).
#include <string>

#include "render/trace/mesh.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto file = matgraph::fuzz::input_file("mesh.obj", data, size);
    matgraph::render::trace::TriMesh mesh;
    std::string error;
    (void)matgraph::render::trace::load_obj(file, mesh, error);
    return 0;
}
