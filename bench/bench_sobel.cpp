// bench_sobel: sobel_normal (SPEC section 3) at 256..2048, wrap vs clamp and default vs paper method, in one
// run. Prints a table and writes sobel.csv to the folder given as argv[1] (default bench/results).
// Usage: bench_sobel [out_dir] [max_size]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "nodes/common.h"
#include "nodes/height/height_ops.h"

using namespace matgraph::nodes;

namespace {

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

OIIO::ImageBuf test_height(int n) {
    std::vector<float> px(size_t(n) * n);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            px[size_t(y) * n + x] = float(0.5 + 0.3 * std::sin(6.2831853 * 3 * x / n) * std::cos(6.2831853 * 2 * y / n) +
                                          0.1 * std::sin(0.37 * x + 0.11 * y));
    return image_from_pixels(n, n, 1, px);
}

struct Stat {
    double median = 0, min = 0;
    int runs = 0;
};

template <class F>
Stat measure(F&& f, double budget_ms) {
    f();  // warm-up: page faults, TBB threads
    std::vector<double> t;
    const double start = now_ms();
    while (t.size() < 15 || (now_ms() - start < budget_ms && t.size() < 2000)) {
        const double a = now_ms();
        f();
        t.push_back(now_ms() - a);
    }
    std::sort(t.begin(), t.end());
    return {t[t.size() / 2], t.front(), int(t.size())};
}

}  // namespace

int main(int argc, char** argv) {
    const std::filesystem::path out_dir = argc > 1 ? argv[1] : "bench/results";
    const int max_size = argc > 2 ? std::atoi(argv[2]) : 2048;
    std::filesystem::create_directories(out_dir);
    std::ofstream csv(out_dir / "sobel.csv");
    csv << "size,border,method,api,median_ms,min_ms,runs,mpix_per_s\n";
    std::printf("sobel_normal, %u hardware threads; median of many runs\n", std::thread::hardware_concurrency());
    std::printf("%6s %6s %8s %8s %10s %10s %6s %9s\n", "size", "border", "method", "api", "median_ms", "min_ms",
                "runs", "Mpix/s");
    for (int n = 256; n <= max_size; n *= 2) {
        const OIIO::ImageBuf h = test_height(n);
        const std::vector<float> hp = read_pixels(h);
        for (Border b : {Border::wrap, Border::clamp})
            for (SobelMethod m : {SobelMethod::standard, SobelMethod::paper})
                for (int api = 0; api < 2; ++api) {
                    SobelOptions o;
                    o.border = b;
                    o.method = m;
                    OIIO::ImageBuf out;
                    std::vector<float> raw;
                    std::string err;
                    Stat s = measure(
                        [&] {
                            if (api) sobel_normal(h, out, o, err);
                            else sobel_normal_pixels(hp.data(), n, n, o, raw);
                        },
                        n <= 512 ? 400.0 : 1500.0);
                    const char* bn = b == Border::wrap ? "wrap" : "clamp";
                    const char* mn = m == SobelMethod::standard ? "default" : "paper";
                    const char* an = api ? "imagebuf" : "pixels";
                    const double mpix = double(n) * n / (s.median * 1e3);
                    std::printf("%6d %6s %8s %8s %10.4f %10.4f %6d %9.1f\n", n, bn, mn, an, s.median, s.min, s.runs,
                                mpix);
                    csv << n << "," << bn << "," << mn << "," << an << "," << s.median << "," << s.min << ","
                        << s.runs << "," << mpix << "\n";
                }
    }
    // The flow's grayscale_to_height settings (samples/graphs/single_photo.json), for the 1 s flow budget.
    std::ofstream csv2(out_dir / "grayscale_to_height.csv");
    csv2 << "size,highpass_sigma,blur,median_ms,min_ms,runs\n";
    std::printf("\ngrayscale_to_height (RGB in, high-pass sigma 24, blur 0.7)\n%6s %10s %10s %6s\n", "size",
                "median_ms", "min_ms", "runs");
    for (int n = 256; n <= std::min(max_size, 1024); n *= 4) {
        std::vector<float> rgb(size_t(n) * n * 3);
        for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = float((i * 2654435761u) % 1000u) / 999.f;
        const OIIO::ImageBuf img = image_from_pixels(n, n, 3, rgb);
        GrayToHeightOptions go;
        go.highpass = true;
        go.highpass_sigma = 24.f;
        go.blur_sigma = 0.7f;
        OIIO::ImageBuf out;
        std::string err;
        Stat s = measure([&] { grayscale_to_height(img, out, go, err); }, 1500.0);
        std::printf("%6d %10.3f %10.3f %6d\n", n, s.median, s.min, s.runs);
        csv2 << n << ",24,0.7," << s.median << "," << s.min << "," << s.runs << "\n";
    }
    std::printf("wrote %s and grayscale_to_height.csv\n", (out_dir / "sobel.csv").string().c_str());
    return 0;
}
