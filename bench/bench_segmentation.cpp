// bench_segmentation: segmentation_to_index (k-means in CIELAB) at 1024x1024: time against K, and time and
// error against max_samples, where the error is the fraction of pixels labelled differently from a run on
// every pixel (same K, same seed; classes are ordered by L*, so labels compare directly). Also times
// mask_fresnel_init, which is re-run on every slider move (goal < 20 ms at 1024^2).
//   bench_segmentation [OUT_DIR] [PHOTO]
// OUT_DIR defaults to bench/results; PHOTO (an sRGB 8-bit diffuse) defaults to
// samples/photos/rusty_metal.png. It is resized to 1024x1024 and converted to linear with the sRGB curve.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <OpenImageIO/imagebufalgo.h>
#include <tbb/info.h>

#include "core/color.h"
#include "nodes/common.h"
#include "nodes/specular/mask_fresnel.h"
#include "nodes/specular/segmentation.h"

using namespace matgraph;
using namespace matgraph::nodes;
using clock_type = std::chrono::steady_clock;

namespace {
double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double cpu_ms() {
    timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// Median wall time in ms of `repeats` runs after one warm-up; the median CPU time (all threads) goes to *cpu.
template <class F>
double time_ms(int repeats, F&& f, double* cpu = nullptr) {
    f();
    std::vector<double> t, c;
    for (int i = 0; i < repeats; ++i) {
        const double c0 = cpu_ms();
        const auto t0 = clock_type::now();
        f();
        t.push_back(std::chrono::duration<double, std::milli>(clock_type::now() - t0).count());
        c.push_back(cpu_ms() - c0);
    }
    if (cpu) *cpu = median(c);
    return median(t);
}

// Fraction of pixels labelled differently, under the class matching that agrees best (all permutations of
// K <= 8 classes): two runs that find the same regions but order two classes of equal L* differently agree.
double label_error(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b, int k) {
    const auto pa = read_pixels(a), pb = read_pixels(b);
    std::vector<double> conf(size_t(k) * k, 0.0);
    for (size_t i = 0; i < pa.size(); ++i) conf[size_t(pa[i]) * k + size_t(pb[i])] += 1.0;
    std::vector<int> perm(k);
    std::iota(perm.begin(), perm.end(), 0);
    double best = 0.0;
    do {
        double s = 0.0;
        for (int c = 0; c < k; ++c) s += conf[size_t(c) * k + perm[c]];
        best = std::max(best, s);
    } while (std::next_permutation(perm.begin(), perm.end()));
    return 1.0 - best / double(pa.size());
}

SegmentationResult run(const OIIO::ImageBuf& img, SegmentationOptions o) {
    SegmentationResult r;
    std::string error;
    if (!segmentation_to_index(img, o, r, error)) {
        std::fprintf(stderr, "bench_segmentation: %s\n", error.c_str());
        std::exit(1);
    }
    return r;
}
}  // namespace

int main(int argc, char** argv) {
    const std::filesystem::path out_dir =
        argc > 1 ? argv[1] : std::string(MATGRAPH_SOURCE_DIR) + "/bench/results";
    const std::string photo =
        argc > 2 ? argv[2] : std::string(MATGRAPH_SOURCE_DIR) + "/samples/photos/rusty_metal.png";
    std::filesystem::create_directories(out_dir);

    OIIO::ImageBuf src(photo);
    if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
        std::fprintf(stderr, "bench_segmentation: %s: %s\n", photo.c_str(), src.geterror().c_str());
        return 1;
    }
    OIIO::ImageBuf big = OIIO::ImageBufAlgo::resize(src, "", 0, OIIO::ROI(0, 1024, 0, 1024, 0, 1, 0, 3));
    std::vector<float> px = read_pixels(big);
    srgb_decode(px.data(), px.size());
    const OIIO::ImageBuf diffuse = image_from_pixels(1024, 1024, 3, px);
    std::printf("bench_segmentation: %s at 1024x1024, %d threads\n", photo.c_str(),
                tbb::info::default_concurrency());

    std::ofstream csv(out_dir / "segmentation.csv");
    csv << "image,series,k,max_samples,wall_ms,cpu_ms,error,explained,iterations\n";
    std::printf("%-9s %-13s %3s %11s %9s %9s %8s %9s %5s\n", "image", "series", "K", "max_samples", "wall_ms",
                "cpu_ms", "error", "explained", "iter");
    const char* image = "photo";
    auto row = [&](const char* series, int k, int ns, double wall, double cpu, double err,
                   const SegmentationResult& r) {
        std::printf("%-9s %-13s %3d %11d %9.1f %9.1f %8.4f %9.3f %5d\n", image, series, k, ns, wall, cpu, err,
                    r.explained, r.iterations);
        csv << image << "," << series << "," << k << "," << ns << "," << wall << "," << cpu << "," << err
            << "," << r.explained << "," << r.iterations << "\n";
    };
    const int all = 1024 * 1024;

    // Time against K at the default sample count (hard weights); error against a run on every pixel.
    for (int k = 1; k <= kMaxSegments; ++k) {
        SegmentationOptions o;
        o.k = k;
        SegmentationResult r;
        double cpu = 0;
        const double wall = time_ms(
            5, [&] { r = run(diffuse, o); }, &cpu);
        o.max_samples = all;
        const SegmentationResult full = run(diffuse, o);
        row("by_k", k, 65536, wall, cpu, label_error(r.labels, full.labels, k), r);
    }
    {
        SegmentationOptions o;
        o.k = 4;
        o.feather = 5.f;
        SegmentationResult r;
        double cpu = 0;
        double wall = time_ms(
            5, [&] { r = run(diffuse, o); }, &cpu);
        row("feathered", 4, 65536, wall, cpu, 0.0, r);
        o.smooth_radius = 2;
        wall = time_ms(
            5, [&] { r = run(diffuse, o); }, &cpu);
        row("feather_smth2", 4, 65536, wall, cpu, 0.0, r);
        o.smooth_radius = 0;
        o.feather = 0.f;
        o.restarts = 3;
        wall = time_ms(
            5, [&] { r = run(diffuse, o); }, &cpu);
        SegmentationOptions fo = o;
        fo.max_samples = all;
        row("restarts3", 4, 65536, wall, cpu, label_error(r.labels, run(diffuse, fo).labels, 4), r);
        SegmentationOptions a;
        a.auto_k = true;
        wall = time_ms(
            3, [&] { r = run(diffuse, a); }, &cpu);
        row("auto_k_0.9", r.k, 65536, wall, cpu, 0.0, r);
    }

    // Time and error against max_samples (error against the all-pixel run): the photo at K = 4 and 8, and a
    // synthetic image of 6 flat colours under smooth shading and noise at its own K = 6.
    const OIIO::ImageBuf synthetic = [] {
        const float colours[6][3] = {{0.35f, 0.03f, 0.03f}, {0.04f, 0.30f, 0.04f}, {0.03f, 0.05f, 0.50f},
                                     {0.80f, 0.80f, 0.80f}, {0.60f, 0.45f, 0.05f}, {0.02f, 0.02f, 0.02f}};
        std::vector<float> px(size_t(1024) * 1024 * 3);
        uint32_t h = 12345;
        for (int y = 0; y < 1024; ++y)
            for (int x = 0; x < 1024; ++x) {
                const int region = ((x / 100) + 2 * (y / 150) + (x * y / 20000)) % 6;
                const float shade = 0.9f + 0.1f * std::sin(x * 0.01f) * std::cos(y * 0.013f);
                for (int c = 0; c < 3; ++c) {
                    h = h * 1664525u + 1013904223u;
                    px[(size_t(y) * 1024 + x) * 3 + c] = std::max(
                        0.f, colours[region][c] * shade + (float(h >> 8) / 16777216.f - 0.5f) * 0.03f);
                }
            }
        return image_from_pixels(1024, 1024, 3, px);
    }();
    const std::vector<std::pair<const OIIO::ImageBuf*, int>> sample_runs{
        {&diffuse, 4}, {&diffuse, 8}, {&synthetic, 6}};
    for (const auto& [img_ptr, k] : sample_runs) {
        const OIIO::ImageBuf& diffuse = *img_ptr;
        image = img_ptr == &synthetic ? "synthetic" : "photo";
        SegmentationOptions o;
        o.k = k;
        o.max_samples = all;
        SegmentationResult full;
        double cpu_full = 0;
        const double wall_full = time_ms(
            3, [&] { full = run(diffuse, o); }, &cpu_full);
        for (int ns : {1024, 4096, 16384, 65536, 262144}) {
            o.max_samples = ns;
            SegmentationResult r;
            double cpu = 0;
            const double wall = time_ms(
                5, [&] { r = run(diffuse, o); }, &cpu);
            row("samples", k, ns, wall, cpu, label_error(r.labels, full.labels, k), r);
        }
        row("samples", k, all, wall_full, cpu_full, 0.0, full);
    }

    image = "photo";
    // mask_fresnel_init: the cheap node that is re-run on every slider move.
    OIIO::ImageBuf mask, fresnel;
    std::string error;
    double cpu = 0;
    const double wall = time_ms(
        21,
        [&] {
            mask_fresnel_init(diffuse, {0.1f, 1.5f, false}, {-0.3f, 0.8f, false}, mask, fresnel, error);
        },
        &cpu);
    std::printf("mask_fresnel_init 1024^2: wall %.2f ms, cpu %.2f ms\n", wall, cpu);
    csv << "photo,mask_fresnel,1,," << wall << "," << cpu << ",,,\n";
    std::printf("wrote %s\n", (out_dir / "segmentation.csv").c_str());
    return 0;
}
