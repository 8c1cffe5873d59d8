// Photometric stereo and normal integration: speed at 1024 x 1024 with 8 images, integration error against
// time by method and size, photometric stereo angular error against noise and light count, with and without
// rejection. Usage: bench_photometric [OUT_DIR=bench/results] [THREADS=2]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "core/math.h"
#include "nodes/common.h"
#include "nodes/photometric/normal_integrate.h"
#include "nodes/photometric/photometric_stereo.h"

using namespace matgraph;
using namespace matgraph::nodes;

namespace {


double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// Process CPU time (all threads): on a shared, overloaded machine wall time measures the neighbours too.
double cpu_ms() {
    return 1000.0 * double(std::clock()) / CLOCKS_PER_SEC;
}
double g_last_cpu_ms = 0;

template <class F>
double median_ms(int reps, F f) {
    std::vector<double> t, c;
    for (int r = 0; r < reps; ++r) {
        const double t0 = now_ms(), c0 = cpu_ms();
        f();
        t.push_back(now_ms() - t0);
        c.push_back(cpu_ms() - c0);
    }
    std::sort(t.begin(), t.end());
    std::sort(c.begin(), c.end());
    g_last_cpu_ms = c[c.size() / 2];
    return t[t.size() / 2];
}

struct Field {
    std::vector<double> z, p, q;
};

// MATLAB's peaks on [-3, 3]^2 scaled by s texels; not periodic.
Field peaks(int n, double s) {
    Field f;
    f.z.resize(size_t(n) * n), f.p.resize(f.z.size()), f.q.resize(f.z.size());
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double u = (i + 0.5) / n * 6 - 3, v = (n - j - 0.5) / n * 6 - 3;
            const double e1 = std::exp(-u * u - (v + 1) * (v + 1)), e2 = std::exp(-u * u - v * v),
                         e3 = std::exp(-(u + 1) * (u + 1) - v * v);
            const double a = 3 * (1 - u) * (1 - u) * e1, c = -e3 / 3, m = u / 5 - u * u * u - std::pow(v, 5);
            const size_t k = size_t(j) * n + i;
            f.z[k] = s * (a - 10 * m * e2 + c);
            f.p[k] = s * 6 / n *
                     (3 * (-2 * (1 - u) - 2 * u * (1 - u) * (1 - u)) * e1 -
                      10 * ((0.2 - 3 * u * u) - 2 * u * m) * e2 + c * (-2 * (u + 1)));
            f.q[k] =
                s * 6 / n * (a * (-2 * (v + 1)) - 10 * (-5 * std::pow(v, 4) - 2 * v * m) * e2 + c * (-2 * v));
        }
    return f;
}

Field sinusoid(int n, double amp) {
    Field f;
    f.z.resize(size_t(n) * n), f.p.resize(f.z.size()), f.q.resize(f.z.size());
    const double k1 = 2 * kPiD * 3 / n, k2 = 2 * kPiD * 2 / n;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = i + 0.5, y = n - j - 0.5;
            const size_t k = size_t(j) * n + i;
            f.z[k] = amp * std::sin(k1 * x) * std::cos(k2 * y);
            f.p[k] = amp * k1 * std::cos(k1 * x) * std::cos(k2 * y);
            f.q[k] = -amp * k2 * std::sin(k1 * x) * std::sin(k2 * y);
        }
    return f;
}

double rmse_zero_mean(const std::vector<double>& a, const std::vector<double>& b) {
    double ma = 0, mb = 0;
    for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
    ma /= double(a.size()), mb /= double(a.size());
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += (a[i] - ma - b[i] + mb) * (a[i] - ma - b[i] + mb);
    return std::sqrt(s / double(a.size()));
}

struct Noise {
    uint64_t state;
    double uniform() {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return (double(state >> 11) + 0.5) / double(1ull << 53);
    }
    double gauss() { return std::sqrt(-2 * std::log(uniform())) * std::cos(2 * kPiD * uniform()); }
};

// Unit normals of a sphere cap of radius r (texels) on a flat plate, n x n.
std::vector<float> sphere_normals(int n, double r) {
    std::vector<float> out(size_t(n) * n * 3);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double dx = i + 0.5 - n / 2.0, dy = n / 2.0 - j - 0.5, rr = dx * dx + dy * dy;
            double p = 0, q = 0;
            if (rr < 0.9 * 0.9 * r * r) {
                const double z = std::sqrt(r * r - rr);
                p = -dx / z, q = -dy / z;
            }
            const double l = std::sqrt(p * p + q * q + 1);
            float* o = &out[(size_t(j) * n + i) * 3];
            o[0] = float(-p / l), o[1] = float(-q / l), o[2] = float(1 / l);
        }
    return out;
}

std::vector<PhotometricLight> ring(int count, double elevation_deg) {
    std::vector<PhotometricLight> l(count);
    // Two rings for many lights, so that every pixel keeps well-spread samples.
    for (int k = 0; k < count; ++k) {
        const double el = (elevation_deg + (k % 2 ? 20.0 : 0.0)) * kPiD / 180, az = 0.3 + 2 * kPiD * k / count;
        l[k].direction = {float(std::cos(el) * std::cos(az)), float(std::cos(el) * std::sin(az)),
                          float(std::sin(el))};
    }
    return l;
}

std::vector<OIIO::ImageBuf> render_lambert(const std::vector<float>& nrm, int n,
                                           const std::vector<PhotometricLight>& lights, int channels,
                                           double noise, uint64_t seed) {
    Noise rng{seed};
    std::vector<OIIO::ImageBuf> out;
    for (const auto& L : lights) {
        std::vector<float> px(size_t(n) * n * channels);
        for (size_t i = 0; i < size_t(n) * n; ++i) {
            const double d =
                std::max(0.0, double(nrm[i * 3]) * L.direction[0] + nrm[i * 3 + 1] * L.direction[1] +
                                  nrm[i * 3 + 2] * L.direction[2]);
            for (int c = 0; c < channels; ++c)
                px[i * channels + c] = float((0.5 + 0.1 * c) * d + noise * rng.gauss());
        }
        out.push_back(image_from_pixels(n, n, channels, px));
    }
    return out;
}

double mean_angle_deg(const PhotometricResult& r, const std::vector<float>& truth, size_t& counted) {
    const auto n = read_pixels(r.normal), v = read_pixels(r.valid);
    double s = 0;
    counted = 0;
    for (size_t i = 0; i < v.size(); ++i) {
        if (v[i] < 0.5f) continue;
        const double a0 = n[i * 3], a1 = n[i * 3 + 1], a2 = n[i * 3 + 2];
        const double b0 = truth[i * 3], b1 = truth[i * 3 + 1], b2 = truth[i * 3 + 2];
        const double cx = a1 * b2 - a2 * b1, cy = a2 * b0 - a0 * b2, cz = a0 * b1 - a1 * b0;
        s += std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), a0 * b0 + a1 * b1 + a2 * b2);
        ++counted;
    }
    return counted ? s / double(counted) * 180 / kPiD : 0.0;
}

std::vector<const OIIO::ImageBuf*> ptrs(const std::vector<OIIO::ImageBuf>& v) {
    std::vector<const OIIO::ImageBuf*> p;
    for (const auto& i : v) p.push_back(&i);
    return p;
}

}  // namespace

int main(int argc, char** argv) {
    const std::filesystem::path out_dir = argc > 1 ? argv[1] : "bench/results";
    const int threads = argc > 2 ? std::max(1, std::atoi(argv[2])) : 2;
    std::filesystem::create_directories(out_dir);
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    std::printf("bench_photometric: %d thread(s), CSV in %s\n", threads, out_dir.string().c_str());
    std::string err;

    // 1. Speed at 1024 x 1024 with 8 images.
    {
        const int n = 1024;
        const auto truth = sphere_normals(n, 400.0);
        const auto lights = ring(8, 40);
        std::ofstream csv(out_dir / "photometric_speed.csv");
        csv << "stage,channels,size,images,wall_ms,cpu_ms\n";
        PhotometricResult res;
        for (int channels : {1, 3}) {
            const auto imgs = render_lambert(truth, n, lights, channels, 0.005, 3);
            const double ms = median_ms(5, [&] { photometric_stereo(ptrs(imgs), lights, {}, res, err); });
            std::printf(
                "photometric_stereo 1024x1024, 8 images, %d channel(s): %.1f ms wall, %.1f ms CPU "
                "(goal < 200 ms)\n",
                channels, ms, g_last_cpu_ms);
            csv << "photometric_stereo," << channels << "," << n << ",8," << ms << "," << g_last_cpu_ms
                << "\n";
        }
        for (const char* m : {"dct", "fc"}) {
            IntegrateOptions opt;
            parse_integrator(m, opt.method);
            IntegrateResult ir;
            const double ms = median_ms(5, [&] { normal_integrate(res.normal, opt, ir, err); });
            std::printf(
                "normal_integrate %s 1024x1024 (from a normal map): %.1f ms wall, %.1f ms CPU "
                "(goal < 150 ms)\n",
                m, ms, g_last_cpu_ms);
            csv << "normal_integrate_" << m << ",3," << n << ",0," << ms << "," << g_last_cpu_ms << "\n";
        }
    }

    // 2. Integration: height error against time, by method and size.
    {
        std::ofstream csv(out_dir / "integrate_error_time.csv");
        csv << "method,surface,size,ms,cpu_ms,rmse_texels\n";
        for (int n : {64, 128, 256, 512, 1024}) {
            for (const char* surface : {"peaks", "sinusoid"}) {
                const Field f =
                    std::string(surface) == "peaks" ? peaks(n, 4.0 * n / 256) : sinusoid(n, 0.02 * n);
                for (const char* m : {"dct", "fc"}) {
                    Integrator method;
                    parse_integrator(m, method);
                    std::vector<double> z;
                    const double ms =
                        median_ms(5, [&] { integrate_gradients(f.p, f.q, n, n, method, z, err); });
                    const double e = rmse_zero_mean(z, f.z);
                    std::printf("integrate %-3s %-8s %4d: %8.2f ms wall %8.2f ms CPU  rmse %.4g texels\n", m,
                                surface, n, ms, g_last_cpu_ms, e);
                    csv << m << "," << surface << "," << n << "," << ms << "," << g_last_cpu_ms << "," << e
                        << "\n";
                }
            }
        }
    }

    // 3. Photometric stereo accuracy against noise and light count, with and without rejection.
    {
        const int n = 128;
        const auto truth = sphere_normals(n, 60.0);
        std::ofstream csv(out_dir / "photometric_accuracy.csv");
        csv << "lights,noise,rejection,mean_deg,solved_fraction\n";
        for (int count : {4, 6, 8, 12, 16}) {
            const auto lights = ring(count, 30);
            for (double noise : {0.0, 0.0025, 0.005, 0.01, 0.02, 0.05}) {
                const auto imgs = render_lambert(truth, n, lights, 1, noise, 11 + count);
                for (int rej = 1; rej >= 0; --rej) {
                    PhotometricOptions opt;
                    if (!rej) opt.shadow_threshold = 0.f, opt.highlight_reject = 0;
                    PhotometricResult r;
                    if (!photometric_stereo(ptrs(imgs), lights, opt, r, err)) {
                        std::printf("  %d lights noise %.4f: %s\n", count, noise, err.c_str());
                        continue;
                    }
                    size_t counted = 0;
                    const double e = mean_angle_deg(r, truth, counted);
                    std::printf("ps %2d lights noise %.4f rejection %-3s: mean %.3f deg, solved %.3f\n",
                                count, noise, rej ? "on" : "off", e, double(counted) / (n * n));
                    csv << count << "," << noise << "," << (rej ? "on" : "off") << "," << e << ","
                        << double(counted) / (n * n) << "\n";
                }
            }
        }
    }
    return 0;
}
