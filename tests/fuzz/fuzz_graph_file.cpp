// Fuzz target: the graph file parser and validator (graph/document.h).
#include <string>

#include "graph/document.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    matgraph::GraphDocument doc;
    std::string error;
    const std::string text(reinterpret_cast<const char*>(data), size);
    if (matgraph::parse_graph(text, matgraph::fuzz::scratch(), doc, error, "fuzz.json")) {
        (void)matgraph::validate_graph(doc);
        (void)matgraph::graph_to_json(doc).dump();
    }
    return 0;
}
