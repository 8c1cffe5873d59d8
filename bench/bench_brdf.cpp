// bench_brdf: cost of the shading inner loop (brdf_at + eval_cos), of sampling, and of compiling a
// material (ShadingMaterial::build / rebuild). Usage: bench_brdf [OUT_DIR (default bench/results)]
// Prints figures and writes OUT_DIR/brdf.csv. Single thread (the callers parallelise over pixels), timed in
// thread CPU time.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "render/shading.h"

using namespace matgraph::render;
#include <time.h>

// Thread CPU time, not wall time: the benchmark machine is shared, and a single-threaded loop should be
// charged only for the cycles it got.
struct Clock {
    using time_point = double;
    static double now() {
        timespec ts;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
    }
};

namespace {

ImagePtr image(int w, int h, int c, float (*f)(int, int, int)) {
    std::vector<float> px(size_t(w) * h * c);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < c; ++k) px[(size_t(y) * w + x) * c + k] = f(x, y, k);
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT));
    img->set_pixels(img->roi(), OIIO::TypeDesc::FLOAT, px.data());
    return img;
}

Material material(int n, int spec_n) {
    Material m;
    m.height = Map(image(n, n, 1, [](int x, int y, int) { return 0.5f + 0.2f * std::sin(x * 0.1f) * std::cos(y * 0.13f); }));
    m.diffuse = Map(image(n, n, 3, [](int x, int y, int c) { return 0.2f + 0.1f * c + 0.001f * ((x + y) % 100); }));
    m.specular_mask = Map(image(n, n, 1, [](int x, int, int) { return (x % 64) / 64.f; }));
    m.fresnel = Map(std::vector<float>{0.04f});
    m.index = Map(image(n, n, 2, [](int x, int y, int c) { return ((x / 32 + y / 32) % 2 == c) ? 1.f : 0.f; }));
    m.rotation = Map(image(n, n, 1, [](int x, int y, int) { return std::atan2(float(y) - 128, float(x) - 128); }));
    for (int k = 0; k < 2; ++k) {
        std::vector<float> px(size_t(spec_n) * spec_n * 3);
        const float sigma = k ? 0.08f : 0.25f;
        for (int y = 0; y < spec_n; ++y)
            for (int x = 0; x < spec_n; ++x) {
                const float s = 2 * (x + 0.5f) / spec_n - 1, t = 1 - 2 * (y + 0.5f) / spec_n;
                for (int c = 0; c < 3; ++c)
                    px[(size_t(y) * spec_n + x) * 3 + c] = std::exp(-0.5f * (s * s + t * t) / (sigma * sigma));
            }
        auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(spec_n, spec_n, 3, OIIO::TypeDesc::FLOAT));
        img->set_pixels(img->roi(), OIIO::TypeDesc::FLOAT, px.data());
        m.specular_maps.push_back(Map(ImagePtr(img)));
    }
    m.tilt.points = {{0, 0}, {0.4f, 0.55f}, {1, 1}};
    return m;
}

double ms_since(double t0) { return Clock::now() - t0; }

}  // namespace

int main(int argc, char** argv) {
    const std::filesystem::path out_dir = argc > 1 ? argv[1] : "bench/results";
    std::filesystem::create_directories(out_dir);
    std::ofstream csv(out_dir / "brdf.csv");
    csv << "measure,size,value,unit\n";

    for (int n : {256, 1024}) {
        const Material m = material(n, 256);
        std::string err;
        auto t0 = Clock::now();
        auto s = ShadingMaterial::build(m, err);
        const double build_ms = ms_since(t0);
        if (!s) {
            std::fprintf(stderr, "build failed: %s\n", err.c_str());
            return 1;
        }
        Material m2 = m;
        m2.specular_mask = Map(std::vector<float>{0.7f});  // one map changes, as in an editing session
        t0 = Clock::now();
        auto s2 = ShadingMaterial::rebuild(s.get(), m2, err);
        const double rebuild_ms = ms_since(t0);
        std::printf("maps %4d^2 (2 specular maps 256^2, tilt): build %.1f ms, rebuild after one map %.1f ms\n", n,
                    build_ms, rebuild_ms);
        csv << "build_ms," << n << "," << build_ms << ",ms\n" << "rebuild_one_map_ms," << n << "," << rebuild_ms << ",ms\n";

        std::mt19937 rng(1);
        std::uniform_real_distribution<float> U(0.f, 1.f);
        const int N = 2000000;
        std::vector<glm::vec3> wo(4096), wi(4096);
        std::vector<glm::vec2> uv(4096);
        for (int i = 0; i < 4096; ++i) {
            auto hemi = [&] {
                const float z = U(rng), p = 6.2831853f * U(rng), r = std::sqrt(1 - z * z);
                return glm::vec3(r * std::cos(p), r * std::sin(p), z);
            };
            wo[i] = hemi(), wi[i] = hemi(), uv[i] = glm::vec2(U(rng), U(rng));
        }
        glm::vec3 acc(0.f);
        t0 = Clock::now();
        for (int i = 0; i < N; ++i) {
            const int j = i & 4095;
            acc += s->brdf_at(uv[j]).eval_cos(wo[j], wi[(j * 7) & 4095]);
        }
        const double eval_ns = ms_since(t0) * 1e6 / N;
        // Coherent access, as a preview or a tile renderer walks the texture: scanlines over a 512^2 grid.
        t0 = Clock::now();
        for (int i = 0; i < N; ++i) {
            const int j = i & 4095;
            const glm::vec2 p(float(i % 512) / 512.f, float((i / 512) % 512) / 512.f);
            acc += s->brdf_at(p).eval_cos(wo[j], wi[(j * 7) & 4095]);
        }
        const double coherent_ns = ms_since(t0) * 1e6 / N;
        const Eq3Brdf f = s->brdf_at({0.3f, 0.6f});
        t0 = Clock::now();
        for (int i = 0; i < N; ++i) acc += f.eval_cos(wo[i & 4095], wi[(i * 7) & 4095]);
        const double eval_only_ns = ms_since(t0) * 1e6 / N;
        float pdf_acc = 0.f;
        t0 = Clock::now();
        for (int i = 0; i < N; ++i) {
            const int j = i & 4095;
            if (auto smp = f.sample(wo[j], uv[(j * 3) & 4095], U(rng))) pdf_acc += smp->pdf;
        }
        const double sample_ns = ms_since(t0) * 1e6 / N;
        std::printf("  brdf_at + eval_cos: random uv %.0f ns, scanline uv %.0f ns; eval_cos alone %.0f ns, sample (incl. pdf + eval) %.0f ns "
                    "per call, 1 thread  [checksum %g]\n",
                    eval_ns, coherent_ns, eval_only_ns, sample_ns, double(acc.x + acc.y + acc.z + pdf_acc));
        csv << "brdf_at_eval_cos_ns," << n << "," << eval_ns << ",ns\n"
            << "brdf_at_eval_cos_scanline_ns," << n << "," << coherent_ns << ",ns\n"
            << "eval_cos_ns," << n << "," << eval_only_ns << ",ns\n"
            << "sample_ns," << n << "," << sample_ns << ",ns\n";
    }
    std::printf("wrote %s\n", (out_dir / "brdf.csv").string().c_str());
    return 0;
}
