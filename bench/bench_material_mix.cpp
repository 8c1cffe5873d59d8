// bench_material_mix: re-evaluating material_mix on two 256^2 materials (every map an image; 2 and 3 specular
// maps), as a weight slider drag does: the inputs are cached upstream, only the mix runs. Goal (issue 16):
// < 5 ms. Cases: uniform weight, a mask image, height-aware with a mask; through mix_materials and through
// the node's kernel (the graph adapter). Median of many runs.
// Usage: bench_material_mix [out_dir (default bench/results)] [size (default 256)]
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "graph/memory.h"
#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/material/material_mix.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {

ImagePtr image(int n, int c, float seed) {
    std::vector<float> px(size_t(n) * n * c);
    // A frequency per seed: maps of one phase relation would make the height-aware case degenerate.
    for (size_t i = 0; i < px.size(); ++i) px[i] = 0.5f + 0.45f * std::sin(seed + (0.37f + 0.013f * seed) * float(i % 977));
    return std::make_shared<const OIIO::ImageBuf>(image_from_pixels(n, n, c, px));
}

render::Material material(int n, int K, float seed) {
    render::Material m;
    m.diffuse = render::Map(image(n, 3, seed));
    m.height = render::Map(image(n, 1, seed + 1));
    m.specular_mask = render::Map(image(n, 1, seed + 2));
    m.fresnel = render::Map(image(n, 1, seed + 3));
    m.rotation = render::Map(image(n, 1, seed + 4));
    for (int k = 0; k < K; ++k) m.specular_maps.push_back(render::Map(image(64, 3, seed + 5 + k)));
    if (K > 1) m.index = render::Map(image(n, K, seed + 9));
    return m;
}

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU time of this thread: the mix is single-threaded, and on a shared machine wall time also counts the
// other processes' turns.
double thread_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Timing {
    double wall = -1, cpu = -1;
};

Timing median_ms(const std::function<bool()>& f, int runs) {
    std::vector<double> t, c;
    for (int i = 0; i < runs; ++i) {
        const double t0 = now_ms(), c0 = thread_cpu_ms();
        if (!f()) return {};
        c.push_back(thread_cpu_ms() - c0);
        t.push_back(now_ms() - t0);
    }
    std::sort(t.begin(), t.end());
    std::sort(c.begin(), c.end());
    return {t[t.size() / 2], c[c.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
    ensure_registered();
    keep_freed_memory_for_reuse();  // as the CLI and the Python module do
    const std::filesystem::path out_dir = argc > 1 ? argv[1] : "bench/results";
    const int n = argc > 2 ? std::atoi(argv[2]) : 256;
    const render::Material a = material(n, 2, 0.f), b = material(n, 3, 10.f);
    const ImagePtr mask = image(n, 1, 20.f);
    const NodeDecl* decl = Registry::global().find("material_mix");
    if (!decl) {
        std::fprintf(stderr, "bench_material_mix: node material_mix not registered\n");
        return 1;
    }
    struct Case {
        const char* name;
        MixOptions o;
    };
    std::vector<Case> cases(3);
    cases[0] = {"uniform", {}};
    cases[1] = {"mask", {}};
    cases[1].o.mask = mask;
    cases[2] = {"mask_height_aware", {}};
    cases[2].o.mask = mask;
    cases[2].o.height_aware = true;

    std::filesystem::create_directories(out_dir);
    std::ofstream csv(out_dir / "material_mix.csv");
    csv << "size,case,api,median_ms,median_cpu_ms,runs\n";
    std::printf("material_mix, %dx%d maps, K = 2 and 3, %u hardware threads; goal < 5 ms\n", n, n,
                std::thread::hardware_concurrency());
    std::printf("%-20s %10s %10s %10s %10s\n", "case", "fn_wall", "fn_cpu", "node_wall", "node_cpu");
    const int runs = 101;
    for (auto& c : cases) {
        int flip = 0;
        const Timing f_ms = median_ms(
            [&] {
                MixOptions o = c.o;
                o.weight = (flip++ % 2) ? 0.4f : 0.6f;  // a slider moving
                render::Material out;
                std::string e;
                return mix_materials(a, b, o, out, e);
            },
            runs);
        const Timing n_ms = median_ms(
            [&] {
                std::map<std::string, std::vector<Value>> in{{"a", {make_material(a)}}, {"b", {make_material(b)}}};
                if (c.o.mask) in["mask"] = {make_image(c.o.mask)};
                nlohmann::json p{{"weight", (flip++ % 2) ? 0.4 : 0.6}, {"height_aware", c.o.height_aware}};
                NodeContext ctx(*decl, "material_mix", std::move(in), std::move(p), std::filesystem::path{}, nullptr);
                return decl->kernel(ctx);
            },
            runs);
        // What was timed: the output's specular map count and whether its diffuse is a new image.
        render::Material check;
        std::string e;
        MixOptions o = c.o;
        o.weight = 0.6f;
        const bool ok = mix_materials(a, b, o, check, e);
        const bool fresh = ok && check.diffuse.image != a.diffuse.image && check.diffuse.image != b.diffuse.image;
        std::printf("%-20s %10.3f %10.3f %10.3f %10.3f   (K = %zu, %s)\n", c.name, f_ms.wall, f_ms.cpu, n_ms.wall,
                    n_ms.cpu, check.specular_maps.size(), ok ? (fresh ? "mixed" : "an input returned") : e.c_str());
        csv << n << "," << c.name << ",function," << f_ms.wall << "," << f_ms.cpu << "," << runs << "\n";
        csv << n << "," << c.name << ",node," << n_ms.wall << "," << n_ms.cpu << "," << runs << "\n";
    }
    std::printf("(median ms of %d runs; 'node' runs the kernel through a NodeContext, the input materials wrapped\n"
                " into port values in each run: their images are shared, no pixel is copied)\nwrote %s\n",
                runs, (out_dir / "material_mix.csv").string().c_str());
    return 0;
}
