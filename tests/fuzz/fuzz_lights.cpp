// Fuzz target: the photometric lights file (nodes/photometric/photometric_stereo.h read_lights_file).
#include <string>
#include <vector>

#include "nodes/photometric/photometric_stereo.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto file = matgraph::fuzz::input_file("lights.json", data, size);
    std::vector<matgraph::nodes::PhotometricLight> lights;
    std::string error;
    (void)matgraph::nodes::read_lights_file(file, lights, error);
    return 0;
}
