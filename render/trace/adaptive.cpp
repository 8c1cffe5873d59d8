// matgraph — render/trace/adaptive.cpp
#include "render/trace/adaptive.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/color.h"
#include "render/trace/film_sums.h"

namespace matgraph::render::trace {

namespace {

// tau such that the grid's pixels, each taking adaptive_samples() bounded by min_spp and max_spp, have the
// RMSE `target`: the variance of n independent samples, sigma^2 / n, times `stratification`. The error
// falls as tau does; found by bisection on log tau. Infinity when min_spp samples everywhere already
// reach the target, 0 (every pixel with noise to max_spp) when max_spp does not.
double threshold_for(const std::vector<double>& sigma, const std::vector<double>& cost, double target,
                     double stratification, int min_spp, int max_spp) {
    auto rmse = [&](double tau) {
        double se = 0;
        for (size_t i = 0; i < sigma.size(); ++i)
            se += sigma[i] * sigma[i] /
                  std::clamp(adaptive_samples(sigma[i], cost[i], tau), double(min_spp), double(max_spp));
        return std::sqrt(stratification * se / double(std::max<size_t>(1, sigma.size())));
    };
    double lo = 1e-12, hi = 1e12;
    if (rmse(hi) <= target) return INFINITY;
    if (rmse(lo) > target) return 0.0;
    for (int i = 0; i < 80; ++i) {
        const double mid = std::sqrt(lo * hi);
        (rmse(mid) > target ? hi : lo) = mid;
    }
    return lo;
}

// What a grid pixel's samples say: the luminance's mean and standard deviation, the rays per path, and
// the mean squared difference of its two halves (0 with fewer than two samples).
struct GridPixel {
    double mean = 0, sigma = 0, cost = 1, halves = 0;
};

GridPixel measure(const PathResult* paths, int samples, uint64_t rays) {
    double lum[kPathLanes], s = 0, s2 = 0;
    uint64_t rejected = 0;
    for (int i = 0; i < samples; ++i) {
        const glm::vec3 c = film_radiance(paths[i], rejected);
        lum[i] = matgraph::luminance(c.x, c.y, c.z);
        s += lum[i], s2 += lum[i] * lum[i];
    }
    GridPixel px;
    px.mean = s / samples;
    px.cost = double(rays) / samples;
    px.sigma = std::sqrt(sample_variance(px.mean, s2 / samples, samples));
    const int k = samples / 2;
    if (k > 0) {
        double a = 0, b = 0;
        for (int i = 0; i < k; ++i) a += lum[i], b += lum[k + i];
        px.halves = (a - b) * (a - b) / (double(k) * k);
    }
    return px;
}

// What the sampler's stratification makes of the variance of a pixel's mean, as a factor on that of
// independent samples (sigma^2 / n). The samples' own variance cannot show it; the difference between the
// two halves of a grid pixel's samples can, since the sampler's blocks of 2^j samples are each
// stratified: E[(m1 - m2)^2] / 2 is the variance of a half's mean. On bench_trace's strategies scene, 0.63
// at 4 samples; it goes on falling with more samples (uniform renders there: 0.18 at 32 spp, 0.095 at
// 128), which is not counted, so a target lands at or below its error unless the grid's few samples miss
// a scene's rare bright paths. An extrapolation from 2 and 4 samples to hundreds (phi ~ n^-0.5) took
// Veach's plates to min_spp with 3 times the error asked for. 1 with fewer than 4 samples per pixel.
double stratification_of(const std::vector<GridPixel>& grid, int samples) {
    if (samples < 4) return 1.0;
    const int k = samples / 2;
    double var = 0, halves = 0;
    for (const GridPixel& g : grid) var += g.sigma * g.sigma, halves += g.halves;
    return var > 0 ? std::clamp(0.5 * halves / (var / k), 0.01, 1.0) : 1.0;
}

}  // namespace

double adaptive_samples(double sigma, double cost, double tau) {
    return sigma > 0 ? sigma / (tau * std::sqrt(std::max(1.0, cost))) : 0.0;
}

AdaptiveProbe probe_image(const Tracer& tracer, const RenderOptions& opt, tbb::task_arena& arena) {
    AdaptiveProbe p;
    const int W = opt.width, H = opt.height;
    // Every other pixel at most: the grid's pixels take a whole packet of samples, even where min_spp is
    // fewer (the stratification needs two halves of 4).
    p.step = std::max(2, int(std::ceil(std::sqrt(double(W) * H / AdaptiveProbe::kMaxPixels))));
    p.columns = (W - p.step / 2 + p.step - 1) / p.step;
    p.rows = (H - p.step / 2 + p.step - 1) / p.step;
    p.samples = std::min(opt.spp, kPathLanes);
    const size_t n = size_t(p.columns) * p.rows;
    p.paths.resize(n * p.samples);
    p.path_rays.assign(n, 0);
    std::vector<GridPixel> grid(n);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t g = r.begin(); g < r.end(); ++g) {
                const int x = p.step / 2 + int(g % p.columns) * p.step,
                          y = p.step / 2 + int(g / p.columns) * p.step;
                PathResult* paths = &p.paths[g * p.samples];
                tracer.trace_paths(uint32_t(size_t(y) * W + x), 0u, p.samples, x, y, paths, p.path_rays[g]);
                grid[g] = measure(paths, p.samples, p.path_rays[g]);
            }
        });
    });
    // Summed in order, so tau does not depend on the threads.
    double image_mean = 0;
    std::vector<double> sigma(n), cost(n);
    for (size_t g = 0; g < n; ++g) {
        image_mean += grid[g].mean, p.rays += p.path_rays[g];
        sigma[g] = grid[g].sigma, cost[g] = grid[g].cost;
    }
    image_mean /= double(std::max<size_t>(1, n));
    p.tau = threshold_for(sigma, cost, opt.target_error * image_mean, stratification_of(grid, p.samples),
                          std::max(1, opt.min_spp), opt.spp);
    return p;
}

}  // namespace matgraph::render::trace
