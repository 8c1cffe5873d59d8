// bench_flow: the whole default single-photo flow (samples/graphs/single_photo.json) on a 1024x1024 photo,
// cold (fresh cache), and the re-evaluation after one parameter of mask_fresnel_init changes.
// Goals (issue 2): whole flow < 1 s, re-evaluation < 20 ms, on this 2-core machine.
//   bench_flow [PHOTO] [OUT_DIR]   (PHOTO defaults to samples/photos/rusty_metal.png, resized to 1024^2)
#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include <OpenImageIO/imagebufalgo.h>

#include "graph/memory.h"
#include "graph/evaluator.h"
#include "nodes/common.h"

using namespace matgraph;
using clock_type = std::chrono::steady_clock;

static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

int main(int argc, char** argv) {
    // As the command line and the Python module do (graph/memory.h); MATGRAPH_KEEP_FREED_MEMORY=0 measures without.
    const bool kept = keep_freed_memory_for_reuse();
    std::printf("allocator keeps freed memory: %s\n", kept ? "yes" : "no");
    nodes::ensure_registered();
    const std::string src_photo = argc > 1 ? argv[1] : std::string(MATGRAPH_SOURCE_DIR) + "/samples/photos/rusty_metal.png";
    const std::filesystem::path out_dir = argc > 2 ? argv[2] : std::string(MATGRAPH_SOURCE_DIR) + "/bench/results";
    std::filesystem::create_directories(out_dir);

    // A 1024x1024 8-bit photo, as an artist would hand it over.
    OIIO::ImageBuf src(src_photo);
    if (!src.read()) {
        std::fprintf(stderr, "bench_flow: %s: %s\n", src_photo.c_str(), src.geterror().c_str());
        return 1;
    }
    OIIO::ImageBuf big = OIIO::ImageBufAlgo::resize(src, "", 0, OIIO::ROI(0, 1024, 0, 1024, 0, 1, 0, 3));
    const auto photo = std::filesystem::temp_directory_path() / "matgraph_bench_photo_1024.png";
    if (!big.write(photo.string(), OIIO::TypeDesc::UINT8)) return 1;

    GraphDocument doc;
    std::string error;
    // MATGRAPH_BENCH_FLOW_GRAPH runs another flow (e.g. a flat version of the default, to compare evaluators).
    const char* graph_env = std::getenv("MATGRAPH_BENCH_FLOW_GRAPH");
    const auto graph_file = graph_env && *graph_env
                                ? std::filesystem::path(graph_env)
                                : std::filesystem::path(MATGRAPH_SOURCE_DIR) / "samples/graphs/single_photo.json";
    if (!read_graph(graph_file, doc, error)) {
        std::fprintf(stderr, "bench_flow: %s\n", error.c_str());
        return 1;
    }
    doc.nodes["photo"].params["file"] = photo.string();
    // Everything but the save: the benchmark measures the flow, not the disk.
    std::vector<std::string> wanted{"material.material"};

    std::vector<double> cold;
    std::map<std::string, std::vector<double>> per_node;
    for (int run = 0; run < 5; ++run) {
        Evaluator ev;
        EvalResults res;
        const auto t0 = clock_type::now();
        EvalReport rep = ev.evaluate(doc, wanted, res);
        cold.push_back(std::chrono::duration<double>(clock_type::now() - t0).count());
        if (!rep.ok) {
            for (const auto& e : rep.errors) std::fprintf(stderr, "bench_flow: %s\n", e.c_str());
            return 1;
        }
        for (const auto& n : rep.nodes) per_node[n.id + " (" + n.type + ")"].push_back(n.seconds);
    }

    // Re-evaluation after one edit of mask_fresnel_init: its first float parameter, or, where the flow wraps it
    // in a sub-graph (samples/graphs/flow/specular.json), the interface parameter that drives it.
    std::string mf_id, mf_param;
    const ParamDecl* pd = nullptr;
    for (const auto& [id, n] : doc.nodes) {
        const NodeDecl* d = doc.find_decl(n.type);
        if (n.type == "mask_fresnel_init") {
            for (const auto& p : d->params)
                if (p.type == params::float_ && !pd) pd = &p;
        } else if (d && d->subgraph && d->find_param("mask_contrast")) {
            pd = d->find_param("mask_contrast");
        }
        if (pd && mf_id.empty()) mf_id = id;
    }
    if (pd) mf_param = pd->name;
    std::vector<double> warm;
    int warm_calls = 0;
    if (!mf_id.empty() && !mf_param.empty()) {
        Evaluator ev;
        EvalResults res;
        ev.evaluate(doc, wanted, res);
        const double lo = pd->min.value_or(0.0), hi = pd->max.value_or(1.0);
        for (int i = 0; i < 21; ++i) {
            doc.nodes[mf_id].params[mf_param] = lo + (hi - lo) * (0.2 + 0.6 * i / 21.0);  // a new value each time
            const auto t0 = clock_type::now();
            EvalReport rep = ev.evaluate(doc, wanted, res);
            warm.push_back(std::chrono::duration<double>(clock_type::now() - t0).count());
            warm_calls = rep.kernel_calls;
            if (i == 20)
                for (const auto& n : rep.nodes)
                    if (n.ran) std::printf("    re-ran %-30s %8.2f ms\n", n.id.c_str(), n.seconds * 1e3);
        }
    }

    std::printf("whole flow, 1024x1024, cold: median %.1f ms (goal < 1000 ms)\n", median(cold) * 1e3);
    for (const auto& [name, t] : per_node) std::printf("    %-44s %8.2f ms\n", name.c_str(), median(t) * 1e3);
    if (!warm.empty())
        std::printf("re-evaluation after %s.%s changes: median %.2f ms, %d node(s) re-ran (goal < 20 ms)\n",
                    mf_id.c_str(), mf_param.c_str(), median(warm) * 1e3, warm_calls);
    std::ofstream csv(out_dir / "bench_flow.csv");
    csv << "measure,median_ms\n";
    csv << "whole_flow_1024_cold," << median(cold) * 1e3 << "\n";
    if (!warm.empty()) csv << "reeval_mask_fresnel_1024," << median(warm) * 1e3 << "\n";
    for (const auto& [name, t] : per_node) csv << "node " << name << "," << median(t) * 1e3 << "\n";
    std::printf("wrote %s\n", (out_dir / "bench_flow.csv").c_str());
    return 0;
}
