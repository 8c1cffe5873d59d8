// Fuzz target: the scene file (strict JSON, then render/trace/scene.h's parser and validation).
#include <string>

#include "core/json_strict.h"
#include "render/trace/scene.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    nlohmann::json j;
    std::string error;
    if (!matgraph::core::parse_json_strict(std::string_view(reinterpret_cast<const char*>(data), size), j, error))
        return 0;
    matgraph::render::trace::Scene scene;
    if (matgraph::render::trace::parse_scene(j, matgraph::fuzz::scratch(), "fuzz.json", scene, error))
        (void)scene.validate();
    return 0;
}
