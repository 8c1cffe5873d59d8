// matgraph — render/trace/adaptive.cpp
#include "render/trace/adaptive.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render/trace/film_sums.h"

namespace matgraph::render::trace {

namespace {

// tau such that the grid's pixels, each taking adaptive_samples() bounded by min_spp and max_spp, have the
// RMSE `target`: each pixel's effective variance (sigma^2 times its stratification) over its samples. The
// error falls as tau does; found by bisection on log tau. Infinity when min_spp samples everywhere already
// reach the target, 0 (every pixel with noise to max_spp) when max_spp does not.
double threshold_for(const std::vector<double>& sigma, const std::vector<double>& cost, double target,
                     int min_spp, int max_spp) {
    auto rmse = [&](double tau) {
        double se = 0;
        for (size_t i = 0; i < sigma.size(); ++i)
            se += sigma[i] * sigma[i] /
                  std::clamp(adaptive_samples(sigma[i], cost[i], tau), double(min_spp), double(max_spp));
        return std::sqrt(se / double(std::max<size_t>(1, sigma.size())));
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

// What a grid pixel's samples say, over the three channels as the image's RMSE counts them: the mean, the
// standard deviation, the rays per path, and the mean squared difference of its two halves (0 with fewer
// than two samples).
struct GridPixel {
    double mean = 0, sigma = 0, cost = 1, halves = 0;
};

GridPixel measure(const PathResult* paths, int samples, uint64_t rays) {
    glm::dvec3 c[AdaptiveProbe::kMaxSamples], sum(0.0);
    double squares = 0;
    uint64_t rejected = 0;
    for (int i = 0; i < samples; ++i) {
        c[i] = glm::dvec3(film_radiance(paths[i], rejected));
        sum += c[i], squares += glm::dot(c[i], c[i]) / 3.0;
    }
    GridPixel px;
    const glm::dvec3 m = sum / double(samples);
    const double mean[3] = {m.x, m.y, m.z};
    px.mean = (m.x + m.y + m.z) / 3.0;
    px.cost = double(rays) / samples;
    px.sigma = std::sqrt(channel_variance(mean, squares / samples, samples));
    const int k = samples / 2;
    if (k > 0) {
        glm::dvec3 a(0.0), b(0.0);
        for (int i = 0; i < k; ++i) a += c[i], b += c[k + i];
        px.halves = glm::dot(a - b, a - b) / (3.0 * k * k);
    }
    return px;
}

// Two variance estimates of about the same light, weighted by their numbers of samples (the pool counts as
// much as one grid pixel's samples: it is a guide for a pixel's first samples, not their replacement,
// and a pixel beside a silhouette must not take its neighbours' noise for long); a pixel whose
// samples all agree on a value above 0 sees something constant (the sky, a light's inside), and its
// neighbours' noise is not its own.
double combine(double own, double own_mean, int n, double pooled, int pooled_n) {
    if (own == 0.0 && own_mean > 0.0) return 0.0;
    return (double(n) * own + double(pooled_n) * pooled) / double(std::max(1, n + pooled_n));
}

// Sums of a quantity of the grid's pixels over the square of grid pixels within `radius` of each.
template <class Of>
std::vector<double> pooled(const AdaptiveProbe& p, int radius, Of of, std::vector<int>* counts = nullptr) {
    std::vector<double> out(size_t(p.columns) * p.rows, 0.0);
    if (counts) counts->assign(out.size(), 0);
    for (int gy = 0; gy < p.rows; ++gy)
        for (int gx = 0; gx < p.columns; ++gx) {
            const size_t g = size_t(gy) * p.columns + gx;
            for (int y = std::max(0, gy - radius); y <= std::min(p.rows - 1, gy + radius); ++y)
                for (int x = std::max(0, gx - radius); x <= std::min(p.columns - 1, gx + radius); ++x) {
                    out[g] += of(size_t(y) * p.columns + x);
                    if (counts) ++(*counts)[g];
                }
        }
    return out;
}

// Each grid pixel's variance pooled with its 3 x 3 neighbours' on the grid, and what the sampler's
// stratification makes of the variance of a pixel's mean there, as a factor on that of independent samples
// (sigma^2 / n).
//
// The samples' own variance cannot show the stratification; the difference between the two halves of a
// grid pixel's samples can, since the sampler's blocks of 2^j samples are each stratified:
// E[(m1 - m2)^2] / 2 is the variance of a half's mean. One difference is a noisy measure, so the factor
// comes from the 3 x 3 grid pixels around each. It differs across an image by orders of magnitude: on the
// Cornell box it is 0.075 over the whole grid, which the light's antialiased edges decide (variance 80
// times the image's, stratified almost away), while the walls' indirect light keeps most of its variance.
// The factor goes on falling with more samples (the strategies scene: 0.63 at 4 samples, uniform renders
// 0.18 at 32 spp, 0.095 at 128). So the grid takes more samples for a render that may take many (it is
// measured at half of them), and the target lands at or below its error unless the grid's samples miss
// a scene's rare bright paths. An extrapolation from 2 and 4 samples to hundreds (phi ~ n^-0.5) took
// Veach's plates to min_spp with 3 times the error asked for. 1 with fewer than 4 samples per pixel.
void pool_neighbours(const std::vector<GridPixel>& grid, AdaptiveProbe& p) {
    const size_t n = grid.size();
    auto variance = [&](size_t g) { return grid[g].sigma * grid[g].sigma; };
    std::vector<int> count;
    const std::vector<double> var = pooled(p, 1, variance, &count);
    p.pooled_variance.resize(n);
    for (size_t g = 0; g < n; ++g) p.pooled_variance[g] = var[g] / count[g];
    p.stratification.assign(n, 1.0);
    if (p.samples < 4) return;
    const int k = p.samples / 2;
    const std::vector<double> halves = pooled(p, 1, [&](size_t g) { return grid[g].halves; });
    for (size_t g = 0; g < n; ++g)
        if (var[g] > 0) p.stratification[g] = std::clamp(0.5 * halves[g] / (var[g] / k), 0.01, 1.0);
}

}  // namespace

double AdaptiveProbe::variance_estimate(int x, int y, double own, double own_mean, int n) const {
    if (pooled_variance.empty()) return own;
    // The nearest grid pixel, step / 2 + i step, is i = floor(x / step).
    const int gx = std::clamp(x / step, 0, columns - 1), gy = std::clamp(y / step, 0, rows - 1);
    const size_t g = size_t(gy) * columns + gx;
    return stratification[g] * combine(own, own_mean, n, pooled_variance[g], samples);
}

double adaptive_samples(double sigma, double cost, double tau) {
    return sigma > 0 ? sigma / (tau * std::sqrt(std::max(1.0, cost))) : 0.0;
}

AdaptiveProbe probe_image(const Tracer& tracer, const RenderOptions& opt, tbb::task_arena& arena) {
    AdaptiveProbe p;
    const int W = opt.width, H = opt.height;
    // Every other pixel at most: the grid's pixels take at least a whole packet of samples, even where
    // min_spp is fewer (the stratification needs two halves of 4), and more for a render that may take
    // many: the stratification is measured at half the grid's samples, and it goes on falling with more.
    p.step = std::max(2, int(std::ceil(std::sqrt(double(W) * H / AdaptiveProbe::kMaxPixels))));
    p.columns = (W - p.step / 2 + p.step - 1) / p.step;
    p.rows = (H - p.step / 2 + p.step - 1) / p.step;
    p.samples = kPathLanes;
    while (p.samples < AdaptiveProbe::kMaxSamples && p.samples * 32 <= opt.spp) p.samples *= 2;
    p.samples = std::min(opt.spp, p.samples);
    const size_t n = size_t(p.columns) * p.rows;
    p.paths.resize(n * p.samples);
    p.path_rays.assign(n, 0);
    std::vector<GridPixel> grid(n);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t g = r.begin(); g < r.end(); ++g) {
                const int x = p.x_of(g), y = p.y_of(g);
                PathResult* paths = &p.paths[g * p.samples];
                for (int s0 = 0; s0 < p.samples; s0 += kPathLanes)
                    tracer.trace_paths(uint32_t(size_t(y) * W + x), uint32_t(s0),
                                       std::min(kPathLanes, p.samples - s0), x, y, paths + s0,
                                       p.path_rays[g]);
                grid[g] = measure(paths, p.samples, p.path_rays[g]);
            }
        });
    });
    pool_neighbours(grid, p);
    // Summed in order, so tau does not depend on the threads. Each grid pixel counts with the variance the
    // stopping rule will see after its first samples (a grid pixel is its own nearest one).
    double image_mean = 0;
    std::vector<double> sigma(n), cost(n);
    for (size_t g = 0; g < n; ++g) {
        image_mean += grid[g].mean, p.rays += p.path_rays[g];
        sigma[g] = std::sqrt(p.variance_estimate(p.x_of(g), p.y_of(g), grid[g].sigma * grid[g].sigma,
                                                 grid[g].mean, p.samples));
        cost[g] = grid[g].cost;
    }
    image_mean /= double(std::max<size_t>(1, n));
    p.tau = threshold_for(sigma, cost, opt.target_error * image_mean, std::max(1, opt.min_spp), opt.spp);
    return p;
}

}  // namespace matgraph::render::trace
