// matgraph — render/trace/integrator.h
// Unidirectional path tracing with next-event estimation and multiple importance sampling (power heuristic),
// Russian roulette, a maximum depth, adaptive sampling, on Embree 3 with TBB threads. Deterministic: every
// random number is keyed on (pixel, sample, dimension), so an image does not depend on the thread count.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "render/trace/film_sums.h"
#include "render/trace/scene.h"
#include "render/trace/tessellation.h"

namespace matgraph::render::trace {

/// Which strategies estimate direct light.
enum class Strategy {
    mis,    ///< light sampling and BSDF sampling combined by the power heuristic (default)
    bsdf,   ///< BSDF sampling only (emitters counted when hit)
    light,  ///< light sampling only (emitters hit by BSDF rays ignored after the camera ray)
};

/// How one render runs. Settings default from the scene (SceneSettings) through options_from_scene().
struct RenderOptions {
    int width = 256, height = 256;
    int spp = 64;                ///< samples per pixel (the maximum when adaptive)
    int min_spp = 16;            ///< adaptive: samples before a pixel may stop
    /// Adaptive sampling (0 = off): the relative RMSE of the whole image to aim at. Pixels take samples in
    /// proportion to their noise (standard deviation over the three channels, stratification included)
    /// over the square root of their rays per path, between min_spp and spp, which for a given time
    /// gives the image its smallest error (adaptive.h). The sampler's stratification is measured per
    /// region on a sparse grid at half its samples (4, up to 32 for a large spp), and it improves with
    /// more. The error can still land above the target where a region's factor is partly that of a
    /// brighter neighbour (the edges of a light) or the grid misses a scene's rare bright paths. Tiles
    /// stop where the whole render does.
    float target_error = 0.f;
    int batch = 8;               ///< samples per pixel per pass (passes are where time limits and cancel act)
    int max_depth = 8;           ///< maximum number of bounces (1 = direct lighting only)
    /// Russian roulette from this bounce on. Off within the default depth: on the benchmark scenes
    /// (docs/trace.md) roulette from bounce 3 or 5 saved less time than the variance it added.
    int rr_depth = 8;
    Strategy strategy = Strategy::mis;
    MesoMode meso = MesoMode::normal;
    int displacement_level = 0;  ///< 0 = automatic per object: its projected size (tessellation.h)
    /// Directions the shading-frame BSDF sends below the geometric surface are folded above it (bsdf.h,
    /// rule 2; energy kept). false drops them, as Cycles does: only for comparisons with such renderers
    /// (bench_trace --scenes compares under that convention), since it darkens smooth low-poly meshes.
    bool fold_below_surface = true;
    /// At a glossy vertex (Eq. 3, GGX) with two or more area or directional lights that can reach it,
    /// this share of the next-event light choice follows what the BSDF makes of each light (its value
    /// towards the light's centre times the light's geometric weight). The rest (at least 0.01) stays
    /// geometric, so every light that can contribute keeps a probability above 0. 0 = geometric only
    /// (`matgraph render --light-choice geometric`). Up to kCachedLights lights: the weights are kept for
    /// the MIS of the BSDF ray. Not affected: Lambert vertices, Eq. 3 points whose specular branch takes
    /// under 30% of the BSDF samples (nearly the same towards every light), the environment's share.
    float bsdf_light_choice = 0.9f;
    uint32_t seed = 0;
    int threads = 0;             ///< 0 = all cores
    double time_limit = 0.0;     ///< seconds; 0 = none. Stops between rows; pixels keep what they have.
    const std::atomic<bool>* cancel = nullptr;   ///< set (e.g. from SIGINT) to stop early, keeping the image
    std::function<void(double fraction)> progress;  ///< called from one thread at a time
    /// Pixels rendered: tile_x0 <= x < tile_x1, tile_y0 <= y < tile_y1 of the full width x height image
    /// (tile_x1 <= 0: the whole image). Samples are keyed on the full image's pixel index, so a tile's pixels
    /// are the whole render's.
    int tile_x0 = 0, tile_y0 = 0, tile_x1 = 0, tile_y1 = 0;
    /// Sample indices rendered: sample_first .. sample_first + sample_count - 1 of 0 .. spp - 1
    /// (sample_count <= 0: up to spp). Not with adaptive sampling, whose stopping needs every earlier sample.
    int sample_first = 0, sample_count = 0;
    bool keep_sums = false;  ///< keep the fixed-point sums in RenderResult::sums (parts of a split render)
};

/// Options from the scene's settings.
RenderOptions options_from_scene(const Scene& scene);

/// The film: beauty and AOVs, row 0 at the top, interleaved channels.
struct RenderResult {
    int width = 0, height = 0;
    std::vector<float> beauty;    ///< RGB, linear
    std::vector<float> albedo;    ///< RGB, first-hit diffuse albedo
    std::vector<float> normal;    ///< XYZ, first-hit shading normal (world), 0 where the ray escaped
    std::vector<float> depth;     ///< distance from the camera to the first hit, 0 where the ray escaped
    std::vector<float> spp;       ///< samples taken per pixel
    std::vector<float> variance;  ///< variance of the pixel mean (luminance)
    double seconds = 0.0;         ///< wall time of the sampling (scene build excluded)
    double build_seconds = 0.0;   ///< Embree build and displacement
    uint64_t samples = 0;         ///< camera paths traced
    uint64_t rays = 0;            ///< rays traced (closest hit + shadow)
    uint64_t rejected = 0;        ///< path samples dropped because they were not finite
    uint32_t seed = 0;
    int max_spp = 0;
    int x = 0, y = 0;                       ///< where this tile's top-left pixel lies in the full image
    int full_width = 0, full_height = 0;    ///< the full image (equal to width, height unless a tile)
    int sample_first = 0, sample_count = 0; ///< the sample indices rendered
    int spp_total = 0;                      ///< the render's samples per pixel (of which this is a range)
    FilmSums sums;                          ///< the per-pixel sums, when RenderOptions::keep_sums
    bool adaptive = false;                  ///< rendered with adaptive sampling (pixels may hold fewer samples)
    std::string render_key;                 ///< identifies scene + settings; parts merge only with equal keys
    bool stopped_early = false;   ///< cancelled or out of time
    std::string strategy;
    std::vector<ObjectGeometry> objects;  ///< what each object's height map became (tessellation.h)
};

/// Renders. False with a message when the scene is invalid or Embree fails. Never writes NaN or Inf.
bool render(const Scene& scene, const RenderOptions& options, RenderResult& out, std::string& error);

/// Fills `out`'s width, height, beauty, AOVs, spp, variance and max_spp from `sums` (means of the summed
/// samples). The one place a pixel's value is computed from its samples: the integrator and
/// merge_render_parts both end here, so equal sums give bit-identical images. Never writes NaN or Inf.
void resolve_film(const FilmSums& sums, RenderResult& out);

/// Raw Embree speed in the scene's geometry: `count` incoherent rays (random origins inside the scene's
/// bounds, random directions, made before the clock starts) through rtcIntersect1 on `threads` threads.
/// Returns rays per second.
double measure_embree_rays_per_second(const Scene& scene, uint64_t count, int threads);

/// Raw Embree speed on the rays a render traces: the closest-hit and shadow rays of the camera paths of
/// `options` (pixels in order, samples 0, 1, ...), recorded from one thread until there are min(count, 2^20),
/// then `count` of them replayed (in turn) through rtcIntersect1 and rtcOccluded1 on `threads` threads, timed
/// alone. Returns rays per second: what the render's rays/s would be if tracing them were all it did.
double measure_embree_on_traced_rays(const Scene& scene, const RenderOptions& options, uint64_t count,
                                     int threads);

}  // namespace matgraph::render::trace
