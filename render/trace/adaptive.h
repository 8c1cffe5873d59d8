// matgraph — render/trace/adaptive.h
// Adaptive sampling's threshold (internal to render/trace; render() in integrator.cpp uses it).
// Adaptive sampling aims at the image's relative RMSE (RenderOptions::target_error). For a given time
// that error is smallest when every pixel takes samples in proportion to sigma / sqrt(cost): its standard
// deviation, stratification included, over the square root of what one of its samples costs (rays per
// path, which the sample's values decide, so the choice stays deterministic). Each pixel's last sample then
// lowers the image's squared error, sigma^2 / n^2, by the same amount per unit of cost. So a pixel stops
// once sigma / (n sqrt(cost)) <= tau, one threshold for the whole image (threshold_for). Without the cost,
// the samples the sky no longer took went to pixels whose paths cost 1.6 times as much, and adaptive
// sampling lost to uniform at equal time (docs/trace.md).
// sigma is over the three channels, as the RMSE counts them: a luminance underrates coloured noise. The
// sampler's stratification is measured per region of the image: one factor for the whole image was the
// Cornell light's antialiased edges' (0.075), and stopped the walls, whose indirect light keeps most of its
// variance, at 8 samples with 1.5 to 3.4 times the error asked for.
// tau needs the image's mean and its pixels' sigmas, so it comes from a sparse grid over the whole image,
// not from the tile being rendered: a tile's pixels stop where the whole render's do. The grid's samples
// are the first ones of its pixels, which the render keeps (AdaptiveProbe::paths).
#pragma once

#include <cstdint>
#include <vector>

#include <tbb/task_arena.h>

#include "render/trace/integrator.h"
#include "render/trace/tracer.h"

namespace matgraph::render::trace {

/// The grid of pixels the threshold comes from, with their first samples and the threshold tau.
struct AdaptiveProbe {
    static constexpr int kMaxPixels = 4096;  ///< at most this many grid pixels
    static constexpr int kMaxSamples = 64;   ///< at most this many samples per grid pixel
    int step = 1;     // grid spacing in pixels; the grid's pixels are (step/2 + i step, step/2 + j step)
    int samples = 0;  // traced per grid pixel: samples 0 .. samples - 1
    std::vector<PathResult> paths;    // samples per grid pixel, row by row
    std::vector<uint64_t> path_rays;  // their rays, per grid pixel
    int columns = 0, rows = 0;
    uint64_t rays = 0;
    double tau = 0.0;
    // Per grid pixel, the variance (over the three channels) of the samples of it and its neighbours on
    // the grid (3 x 3 of them, fewer at the borders).
    std::vector<double> pooled_variance;
    // Per grid pixel, the factor the sampler's stratification puts on the variance of a pixel's mean,
    // measured over the 3 x 3 grid pixels around it (adaptive.cpp).
    std::vector<double> stratification;

    bool on_grid(int x, int y) const { return (x - step / 2) % step == 0 && (y - step / 2) % step == 0; }
    size_t index(int x, int y) const {
        return size_t((y - step / 2) / step) * columns + (x - step / 2) / step;
    }
    int x_of(size_t g) const { return step / 2 + int(g % size_t(columns)) * step; }  // grid pixel g's image x
    int y_of(size_t g) const { return step / 2 + int(g / size_t(columns)) * step; }  // and y
    const PathResult* at(int x, int y) const { return &paths[index(x, y) * samples]; }
    uint64_t rays_at(int x, int y) const { return path_rays[index(x, y)]; }

    /// A pixel's variance as the stopping rule takes it, stratification included: its own samples' variance
    /// `own` (n samples of mean `own_mean`, both over the three channels) and the pooled variance of the
    /// nearest grid pixel and its neighbours, the pool counting as much as one grid pixel's samples, times
    /// the stratification there. A pixel's first few samples are a poor guide where the noise is
    /// heavy-tailed; its own samples take over as they grow. A pixel whose samples all agree on a value
    /// above 0 sees something constant (the sky, a light's inside) and keeps its 0.
    double variance_estimate(int x, int y, double own, double own_mean, int n) const;
};

/// The number of samples a pixel of standard deviation `sigma` (over its three channels) and cost `cost`
/// (rays per path) takes under threshold tau, before min_spp and spp bound it: it stops once it has them.
double adaptive_samples(double sigma, double cost, double tau);

/// Traces the grid (samples 0 .. samples - 1 of each of its pixels: 8, up to 64 as spp / 32 allows) on
/// `arena` and finds tau for options.target_error. Depends on the whole image's options only, never on the
/// tile.
AdaptiveProbe probe_image(const Tracer& tracer, const RenderOptions& options, tbb::task_arena& arena);

}  // namespace matgraph::render::trace
