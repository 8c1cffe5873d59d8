// bench_preview: the paper's preview workload (SPEC section 8) and the POM layer count trade-off.
//   bench_preview [OUT_DIR=bench/results] [SECONDS_PER_MODE=3] [ONLY_MODE]
// ONLY_MODE (e.g. pom+shadow) runs that mode alone and skips the layer sweep: for profiling one mode.
// MATGRAPH_BENCH_MAP_SIZE=N (environment) uses N x N maps instead of 256 x 256: how the frame scales with caches.
// Workload per frame: one map changed (the height: the normal is recomputed), the ShadingMaterial rebuilt
// incrementally (ShadingMaterial::rebuild),
// one 512x512 object viewport and nine 170x170 design viewports rendered; 256x256 maps, three specular maps.
// Paper: 1450 fps on a GTX 260 (2008). Writes preview_fps.csv and preview_pom_layers.csv.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <time.h>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "graph/memory.h"
#include "render/material.h"
#include "render/preview/display.h"
#include "render/preview/preview.h"
#include "render/shading.h"

using namespace matgraph;
using namespace matgraph::render;
using clock_type = std::chrono::steady_clock;

namespace {

constexpr float kTwoPi = 6.2831853f;

ImagePtr make(int n, int c, const std::function<float(int, int, int)>& f) {
    std::vector<float> px(size_t(n) * n * c);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            for (int k = 0; k < c; ++k) px[(size_t(y) * n + x) * c + k] = f(x, y, k);
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(n, n, c, OIIO::TypeDesc::FLOAT));
    img->set_pixels(img->roi(), OIIO::TypeDesc::FLOAT, px.data());
    return img;
}

// Cobblestone-like relief: rounded cells plus ripples; `phase` moves it (the map that changes each frame).
ImagePtr height_map(int n, float phase) {
    return make(n, 1, [=](int x, int y, int) {
        const float u = (x + 0.5f) / n, v = (y + 0.5f) / n;
        const float cells = std::abs(std::sin(kTwoPi * 4 * u + phase)) * std::abs(std::sin(kTwoPi * 4 * v));
        return 0.15f + 0.7f * std::sqrt(cells) + 0.1f * std::sin(kTwoPi * 11 * (u + v) + 2 * phase);
    });
}

Material workload_material(int n) {
    Material m;
    m.height = Map(height_map(n, 0.f));
    m.diffuse = Map(make(n, 3, [=](int x, int y, int c) {
        return 0.2f + 0.5f * float((x / 32 + y / 32 + c) % 3) / 2.f;
    }));
    m.specular_mask = Map(make(n, 1, [=](int x, int y, int) { return 0.4f + 0.6f * ((x / 16 + y / 16) % 2); }));
    m.fresnel = Map(make(n, 1, [=](int x, int, int) { return 0.03f + 0.2f * float(x) / n; }));
    // Three specular maps blended by a soft index map (weights sum to 1).
    m.index = Map(make(n, 3, [=](int x, int y, int c) {
        const float a = 0.5f + 0.5f * std::sin(kTwoPi * x / n), b = 0.5f + 0.5f * std::cos(kTwoPi * y / n);
        const float w[3] = {a * b, (1 - a) * b, 1 - b};
        return w[c];
    }));
    for (int k = 0; k < 3; ++k) {
        const float sigma = 0.12f + 0.1f * k, cx = 0.15f * (k - 1);
        m.specular_maps.push_back(Map(make(n, 3, [=](int x, int y, int c) {
            const float s = 2.f * (x + 0.5f) / n - 1.f - cx, t = 1.f - 2.f * (y + 0.5f) / n;
            return std::exp(-(s * s + t * t) / (2 * sigma * sigma)) * (c == k ? 1.f : 0.6f);
        })));
    }
    m.rotation = Map(make(n, 1, [=](int x, int y, int) { return std::atan2(y - n / 2.f, x - n / 2.f) + 3.14159f; }));
    m.depth = 0.04f;
    return m;
}

struct FrameTimes {
    double build = 0, sheet = 0, object = 0;
    double cpu = 0;  // process CPU time over all threads, ms
    double best = 1e30;  // fastest frame, ms: on a shared machine the least disturbed one
    int frames = 0;
};

// CPU time of the whole process: on a shared machine, wall time measures the neighbours too.
double process_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

double ms_since(clock_type::time_point t0) {
    return std::chrono::duration<double, std::milli>(clock_type::now() - t0).count();
}

// Runs frames for `seconds`: change the height, rebuild, render both previews.
FrameTimes run_mode(Material m, const std::vector<ImagePtr>& heights, const PreviewOptions& o, double seconds) {
    SheetLayout layout = default_sheet_layout();
    layout.labels = false;
    ObjectPreviewOptions obj;
    obj.shading = o;
    OIIO::ImageBuf sheet, object;
    FrameTimes t;
    std::string err;
    std::shared_ptr<const ShadingMaterial> prev;
    const auto start = clock_type::now();
    const double cpu0 = process_cpu_ms();
    while (std::chrono::duration<double>(clock_type::now() - start).count() < seconds || t.frames < 3) {
        m.height = Map(heights[size_t(t.frames) % heights.size()]);
        const auto frame_start = clock_type::now();
        auto t0 = frame_start;
        // Only what changed is recomputed: the height texture and its Sobel normal; tables are reused.
        auto sm = ShadingMaterial::rebuild(prev.get(), m, err);
        if (!sm) {
            std::cerr << "build failed: " << err << "\n";
            std::exit(1);
        }
        prev = sm;
        t.build += ms_since(t0);
        t0 = clock_type::now();
        render_design_sheet(*sm, layout, sheet, err, o);
        t.sheet += ms_since(t0);
        t0 = clock_type::now();
        render_object_preview(*sm, obj, object, err);
        t.object += ms_since(t0);
        t.best = std::min(t.best, ms_since(frame_start));
        ++t.frames;
    }
    t.cpu = process_cpu_ms() - cpu0;
    return t;
}

double rms_diff(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b, double& max_err) {
    const float* pa = static_cast<const float*>(a.localpixels());
    const float* pb = static_cast<const float*>(b.localpixels());
    const size_t n = size_t(a.spec().width) * a.spec().height * 3;
    double s = 0;
    max_err = 0;
    for (size_t i = 0; i < n; ++i) {
        const double d = double(pa[i]) - pb[i];
        s += d * d;
        max_err = std::max(max_err, std::abs(d));
    }
    return std::sqrt(s / double(n));
}

}  // namespace

int main(int argc, char** argv) {
    // As the command line and the Python module do (graph/memory.h); MATGRAPH_KEEP_FREED_MEMORY=0 measures without.
    const bool kept = keep_freed_memory_for_reuse();
    std::printf("allocator keeps freed memory: %s\n", kept ? "yes" : "no");
    const std::filesystem::path out_dir = argc > 1 ? argv[1] : "bench/results";
    const double seconds = argc > 2 ? std::atof(argv[2]) : 3.0;
    const std::string only_mode = argc > 3 ? argv[3] : "";
    std::filesystem::create_directories(out_dir);
    const int threads = int(tbb::info::default_concurrency());
    std::cout << "bench_preview: " << threads << " threads, " << std::thread::hardware_concurrency()
              << " hardware threads\n";

    const int n = std::getenv("MATGRAPH_BENCH_MAP_SIZE") ? std::max(8, std::atoi(std::getenv("MATGRAPH_BENCH_MAP_SIZE"))) : 256;
    Material m = workload_material(n);
    std::vector<ImagePtr> heights;
    for (int i = 0; i < 8; ++i) heights.push_back(height_map(n, 0.35f * i));

    std::ofstream fps_csv(out_dir / "preview_fps.csv");
    fps_csv << "mode,frames,fps,build_ms,sheet_ms,object_ms,frame_ms,cpu_ms_per_frame,best_frame_ms,best_fps,ratio_vs_paper_1450fps\n";
    struct Mode {
        const char* name;
        MesoMode mode;
        bool shadow;
        ShadeKernel kernel;  // cap on shade_points: each kernel's speed-up, same run
    };
    const Mode modes[] = {{"pom+shadow", MesoMode::pom, true, ShadeKernel::automatic},
                          {"pom", MesoMode::pom, false, ShadeKernel::automatic},
                          {"normal", MesoMode::normal, false, ShadeKernel::automatic},
                          {"flat", MesoMode::flat, false, ShadeKernel::automatic},
                          {"pom+shadow/avx2", MesoMode::pom, true, ShadeKernel::avx2},
                          {"flat/avx2", MesoMode::flat, false, ShadeKernel::avx2},
                          {"pom+shadow/scalar", MesoMode::pom, true, ShadeKernel::scalar},
                          {"flat/scalar", MesoMode::flat, false, ShadeKernel::scalar}};
    std::string err0;
    const auto probe = ShadingMaterial::build(m, err0);
    std::printf("kernel: %s (avx2 %s, avx512 %s on this CPU)\n", shade_kernel_name(shade_points_kernel(*probe)),
                shade_kernel_available(ShadeKernel::avx2) ? "yes" : "no",
                shade_kernel_available(ShadeKernel::avx512) ? "yes" : "no");
    std::printf("%-17s %7s %8s %9s %9s %10s %9s %8s %8s %9s %12s\n", "mode", "frames", "fps", "build ms", "sheet ms",
                "object ms", "frame ms", "cpu ms", "best ms", "best fps", "vs 1450 fps");
    std::map<std::string, double> fps_of;
    for (const Mode& md : modes) {
        if (!only_mode.empty() && only_mode != md.name) continue;
        if (!shade_kernel_available(md.kernel)) continue;
        PreviewOptions o;
        o.meso.mode = md.mode;
        o.meso.self_shadow = md.shadow;
        set_shade_points_kernel(md.kernel);
        const FrameTimes t = run_mode(m, heights, o, seconds);
        set_shade_points_kernel(ShadeKernel::automatic);
        const double f = t.frames, frame_ms = (t.build + t.sheet + t.object) / f, fps = 1000.0 / frame_ms;
        std::printf("%-17s %7d %8.1f %9.2f %9.2f %10.2f %9.2f %8.2f %8.2f %9.1f %11.4fx\n", md.name, t.frames, fps,
                    t.build / f, t.sheet / f, t.object / f, frame_ms, t.cpu / f, t.best, 1000.0 / t.best, fps / 1450.0);
        fps_csv << md.name << "," << t.frames << "," << fps << "," << t.build / f << "," << t.sheet / f << ","
                << t.object / f << "," << frame_ms << "," << t.cpu / f << "," << t.best << "," << 1000.0 / t.best << ","
                << fps / 1450.0 << "\n";
        fps_of[md.name] = fps;
    }
    if (!only_mode.empty()) return fps_of.empty() ? (std::cerr << "no mode named " << only_mode << "\n", 2) : 0;
    auto ratio = [&](const char* a, const char* b) { return fps_of.count(a) && fps_of.count(b) ? fps_of[a] / fps_of[b] : 0.0; };
    std::printf("same run: automatic / avx2 %.2fx (pom+shadow), %.2fx (flat); automatic / scalar %.2fx (pom+shadow), "
                "%.2fx (flat)\n",
                ratio("pom+shadow", "pom+shadow/avx2"), ratio("flat", "flat/avx2"), ratio("pom+shadow", "pom+shadow/scalar"),
                ratio("flat", "flat/scalar"));

    // POM layer count against error (vs a 256-layer reference) and render time (no rebuild), object+sheet.
    std::string err;
    auto sm = ShadingMaterial::build(m, err);
    SheetLayout layout = default_sheet_layout();
    layout.labels = false;
    auto render_pair = [&](const PreviewOptions& o, OIIO::ImageBuf& sheet, OIIO::ImageBuf& object) {
        ObjectPreviewOptions obj;
        obj.shading = o;
        render_design_sheet(*sm, layout, sheet, err, o);
        render_object_preview(*sm, obj, object, err);
    };
    {
        // The workload's frame as images, for the docs.
        OIIO::ImageBuf s, ob;
        render_pair(PreviewOptions{}, s, ob);
        write_preview_image(s, out_dir / "preview_sheet.png", err);
        write_preview_image(ob, out_dir / "preview_object.png", err);
    }
    PreviewOptions ref;
    ref.forced_layers = 256;
    OIIO::ImageBuf ref_sheet, ref_object;
    render_pair(ref, ref_sheet, ref_object);
    std::ofstream pom_csv(out_dir / "preview_pom_layers.csv");
    pom_csv << "layers,rms_sheet,max_sheet,rms_object,max_object,render_ms\n";
    std::printf("\n%-9s %11s %11s %11s %11s %10s\n", "layers", "rms sheet", "max sheet", "rms object", "max object",
                "render ms");
    for (int layers : {0, 1, 2, 4, 8, 16, 32, 64, 128}) {
        PreviewOptions o;
        o.forced_layers = layers;  // 0 = adaptive (8..32)
        OIIO::ImageBuf s, ob;
        render_pair(o, s, ob);  // warm-up
        const int reps = 3;
        const auto t0 = clock_type::now();
        for (int r = 0; r < reps; ++r) render_pair(o, s, ob);
        const double ms = ms_since(t0) / reps;
        double ms_max = 0, mo_max = 0;
        const double rs = rms_diff(s, ref_sheet, ms_max), ro = rms_diff(ob, ref_object, mo_max);
        std::printf("%-9s %11.5f %11.5f %11.5f %11.5f %10.2f\n", layers ? std::to_string(layers).c_str() : "adaptive",
                    rs, ms_max, ro, mo_max, ms);
        pom_csv << (layers ? std::to_string(layers) : "adaptive") << "," << rs << "," << ms_max << "," << ro << ","
                << mo_max << "," << ms << "\n";
    }
    std::cout << "\nCSV: " << (out_dir / "preview_fps.csv").string() << ", "
              << (out_dir / "preview_pom_layers.csv").string() << "\n";
    return 0;
}
