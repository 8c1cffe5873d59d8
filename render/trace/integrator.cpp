// matgraph — render/trace/integrator.cpp
#include "render/trace/integrator.h"
#include "core/color.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/math.h"
#include "core/parallel.h"
#include "render/trace/adaptive.h"
#include "render/trace/sampler.h"
#include "render/trace/tracer.h"

namespace matgraph::render::trace {

namespace {

float luminance(const glm::vec3& c) { return matgraph::luminance(c.x, c.y, c.z); }

const char* strategy_name(Strategy s) {
    switch (s) {
    case Strategy::mis: return "mis";
    case Strategy::bsdf: return "bsdf";
    case Strategy::light: return "light";
    }
    return "mis";
}

void add_sample(FixedSum* q, const glm::vec3& c, const PathResult& r) {
    const double l = luminance(c), rgb2 = (double(c.x) * c.x + double(c.y) * c.y + double(c.z) * c.z) / 3.0;
    const double v[kSumQuantities] = {c.x,        c.y,        c.z,        r.albedo.x, r.albedo.y,
                                      r.albedo.z, r.normal.x, r.normal.y, r.normal.z, r.depth,
                                      l,          l * l,      rgb2};
    for (int i = 0; i < kSumQuantities; ++i) q[i] += to_fixed(v[i], i);
}

}  // namespace

RenderOptions options_from_scene(const Scene& scene) {
    RenderOptions o;
    o.width = scene.settings.width;
    o.height = scene.settings.height;
    o.spp = scene.settings.spp;
    o.max_depth = scene.settings.max_depth;
    o.seed = scene.settings.seed;
    o.target_error = scene.settings.target_error;
    o.min_spp = scene.settings.min_spp;
    o.meso = scene.settings.meso;
    o.displacement_level = scene.settings.displacement_level;
    return o;
}

bool render(const Scene& scene, const RenderOptions& opt, RenderResult& out, std::string& error) {
    Scene check = scene;  // validate() reads settings; the options may override them
    check.settings.width = opt.width;
    check.settings.height = opt.height;
    check.settings.spp = opt.spp;
    check.settings.max_depth = opt.max_depth;
    auto problems = check.validate();
    if (opt.width > 0 && opt.height > 0 && size_t(opt.width) * size_t(opt.height) > (size_t(1) << 28))
        problems.push_back("image has too many pixels");
    const int tx1 = opt.tile_x1 > 0 ? opt.tile_x1 : opt.width, ty1 = opt.tile_y1 > 0 ? opt.tile_y1 : opt.height;
    if (opt.tile_x0 < 0 || opt.tile_y0 < 0 || opt.tile_x0 >= tx1 || opt.tile_y0 >= ty1 || tx1 > opt.width ||
        ty1 > opt.height)
        problems.push_back("tile " + std::to_string(opt.tile_x0) + "," + std::to_string(opt.tile_y0) + "," +
                           std::to_string(tx1) + "," + std::to_string(ty1) + " is empty or outside the " +
                           std::to_string(opt.width) + "x" + std::to_string(opt.height) + " image");
    const int s_last = opt.sample_count > 0 ? opt.sample_first + opt.sample_count : opt.spp;
    if (opt.sample_first < 0 || opt.sample_first >= s_last || s_last > opt.spp)
        problems.push_back("samples " + std::to_string(opt.sample_first) + ".." + std::to_string(s_last - 1) +
                           " are not within 0.." + std::to_string(opt.spp - 1));
    else if (opt.target_error > 0.f && (opt.sample_first > 0 || s_last < opt.spp))
        problems.push_back("a sample range cannot be rendered with adaptive sampling (target_error > 0): a pixel "
                           "stops on all its earlier samples");
    if (!problems.empty()) {
        error = "scene" + (scene.file.empty() ? std::string() : " '" + scene.file.string() + "'") + ": ";
        for (size_t i = 0; i < problems.size(); ++i) error += (i ? "; " : "") + problems[i];
        return false;
    }
    const int threads = opt.threads > 0 ? opt.threads : tbb::this_task_arena::max_concurrency();
    tbb::task_arena& arena = shared_task_arena(threads);

    const auto t0 = std::chrono::steady_clock::now();
    Tracer tracer(scene, opt);
    bool built = false;
    arena.execute([&] { built = tracer.build(error); });
    if (!built) return false;
    const auto t1 = std::chrono::steady_clock::now();

    const int W = opt.width, H = opt.height;
    const int x0 = opt.tile_x0, y0 = opt.tile_y0;
    const int x1 = opt.tile_x1 > 0 ? opt.tile_x1 : W, y1 = opt.tile_y1 > 0 ? opt.tile_y1 : H;
    const int first = opt.sample_first;
    const int last = opt.sample_count > 0 ? first + opt.sample_count : opt.spp;  // one past
    const int TW = x1 - x0, TH = y1 - y0;
    const size_t N = size_t(TW) * size_t(TH);
    out = RenderResult();
    out.x = x0;
    out.y = y0;
    out.full_width = W;
    out.full_height = H;
    out.sample_first = first;
    out.sample_count = last - first;
    out.spp_total = opt.spp;
    out.adaptive = opt.target_error > 0.f;
    out.seed = opt.seed;
    out.strategy = strategy_name(opt.strategy);
    out.build_seconds = std::chrono::duration<double>(t1 - t0).count();
    out.objects = tracer.geometry();

    FilmSums film;
    film.reset(TW, TH);
    std::vector<uint8_t> done(N, 0);
    std::atomic<uint64_t> rays{0}, rejected{0}, samples{0};
    std::atomic<bool> stop{false};
    std::mutex progress_mutex;
    const uint64_t total_target = uint64_t(N) * uint64_t(last - first);
    const bool adaptive = opt.target_error > 0.f;
    const int batch = std::max(1, opt.batch);
    auto expired = [&] {
        if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return true;
        if (opt.time_limit > 0.0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() > opt.time_limit)
            return true;
        return false;
    };
    // Adaptive: the grid's first samples, and what they left for the passes to trace.
    std::vector<uint8_t> traced(N, 0);
    std::vector<uint64_t> pixel_rays(adaptive ? N : 0);  // the rays of each pixel's paths (their cost)
    AdaptiveProbe probe;
    if (adaptive) {
        probe = probe_image(tracer, opt, arena);
        rays += probe.rays;
        uint64_t probe_rejected = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                if (!probe.on_grid(x, y)) continue;
                const size_t j = size_t(y - y0) * TW + (x - x0);
                const PathResult* paths = probe.at(x, y);
                for (int i = 0; i < probe.samples; ++i)
                    add_sample(film.pixel(j), film_radiance(paths[i], probe_rejected), paths[i]);
                film.count[j] = probe.samples;
                traced[j] = uint8_t(probe.samples);
                pixel_rays[j] = probe.rays_at(x, y);
                samples += uint64_t(probe.samples);
            }
        rejected += probe_rejected;
    }

    for (int pass_start = first; pass_start < last && !stop.load(); pass_start += batch) {
        const int pass_end = std::min(last, pass_start + batch);
        std::atomic<size_t> active{0};
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<int>(y0, y1, 1), [&](const tbb::blocked_range<int>& rows) {
                for (int y = rows.begin(); y < rows.end(); ++y) {
                    if (stop.load(std::memory_order_relaxed) || expired()) {
                        stop.store(true);
                        return;
                    }
                    uint64_t row_rays = 0, row_rejected = 0, row_samples = 0;
                    for (int x = x0; x < x1; ++x) {
                        const size_t k = size_t(y) * W + x;               // the sampler's key: full image
                        const size_t j = size_t(y - y0) * TW + (x - x0);  // this film's pixel
                        if (done[j]) continue;
                        FixedSum* q = film.pixel(j);
                        const uint64_t rays_before = row_rays;
                        // A pixel's samples go in groups that share Embree packets; a group's results
                        // are those of its samples traced one by one.
                        for (int s = std::max(pass_start, int(traced[j])); s < pass_end; s += kPathLanes) {
                            const int n = std::min(kPathLanes, pass_end - s);
                            PathResult r[kPathLanes];
                            tracer.trace_paths(uint32_t(k), uint32_t(s), n, x, y, r, row_rays);
                            for (int i = 0; i < n; ++i)
                                add_sample(q, film_radiance(r[i], row_rejected), r[i]);
                            film.count[j] += n;
                            row_samples += uint64_t(n);
                        }
                        if (adaptive) {
                            pixel_rays[j] += row_rays - rays_before;
                            if (film.count[j] >= opt.min_spp) {
                                const int n = film.count[j];
                                const double var = probe.variance_estimate(x, y, channel_variance(q, n),
                                                                           channel_mean(q, n), n);
                                const double cost = double(pixel_rays[j]) / n;
                                if (n >= adaptive_samples(std::sqrt(var), cost, probe.tau)) done[j] = 1;
                            }
                        }
                        if (!done[j] && pass_end < last) active.fetch_add(1, std::memory_order_relaxed);
                    }
                    rays += row_rays;
                    rejected += row_rejected;
                    samples += row_samples;
                    if (opt.progress && progress_mutex.try_lock()) {
                        opt.progress(std::min(1.0, double(samples.load()) / double(std::max<uint64_t>(1, total_target))));
                        progress_mutex.unlock();
                    }
                }
            });
        });
        if (expired()) stop.store(true);
        if (adaptive && active.load() == 0 && !stop.load()) break;
    }
    const auto t2 = std::chrono::steady_clock::now();
    out.seconds = std::chrono::duration<double>(t2 - t1).count();
    out.rays = rays.load();
    out.rejected = rejected.load();
    out.samples = samples.load();
    out.stopped_early = stop.load();
    if (opt.progress) opt.progress(1.0);
    resolve_film(film, out);
    if (opt.keep_sums) out.sums = std::move(film);
    return true;
}

void resolve_film(const FilmSums& sums, RenderResult& out) {
    const size_t N = size_t(sums.width) * size_t(sums.height);
    out.width = sums.width;
    out.height = sums.height;
    out.beauty.assign(N * 3, 0.f);
    out.albedo.assign(N * 3, 0.f);
    out.normal.assign(N * 3, 0.f);
    out.depth.assign(N, 0.f);
    out.spp.assign(N, 0.f);
    out.variance.assign(N, 0.f);
    int max_spp = 0;
    for (size_t k = 0; k < N; ++k) {
        const int n = sums.count[k];
        const FixedSum* q = sums.pixel(k);
        max_spp = std::max(max_spp, n);
        out.spp[k] = float(n);
        if (n == 0) continue;
        const double inv = 1.0 / n;
        auto mean = [&](int i) { return from_fixed(q[i], i) * inv; };
        for (int c = 0; c < 3; ++c) {
            out.beauty[3 * k + c] = float(mean(kSumR + c));
            out.albedo[3 * k + c] = float(mean(kSumAlbedoR + c));
            out.normal[3 * k + c] = float(mean(kSumNX + c));
        }
        out.depth[k] = float(mean(kSumDepth));
        const double m = mean(kSumLum);
        const double var = sample_variance(m, mean(kSumLum2), n);
        out.variance[k] = float(var * inv);
    }
    // Float overflow of huge but finite sums is the only way left to a non-finite value.
    for (auto* v : {&out.beauty, &out.albedo, &out.normal, &out.depth, &out.variance})
        for (float& x : *v)
            if (!std::isfinite(x)) x = 0.f;
    out.max_spp = max_spp;
}

namespace {

// Builds `tracer` in `arena` (Embree's build runs on the arena's threads). False when the scene fails.
bool build_in(tbb::task_arena& arena, Tracer& tracer) {
    std::string error;
    bool ok = false;
    arena.execute([&] { ok = tracer.build(error); });
    return ok;
}

// Rays per second of `count` Embree queries on `rays` (taken in turn) on the arena's threads; only the
// queries are timed. Each is a closest hit or, for a shadow ray, an occlusion test up to its tfar.
double replay_rays(tbb::task_arena& arena, const EmbreeScene& es, const std::vector<TracedRay>& rays,
                   uint64_t count) {
    if (rays.empty() || count == 0) return 0.0;
    std::atomic<uint64_t> hits{0};
    const auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<uint64_t>(0, count, 4096),
                          [&](const tbb::blocked_range<uint64_t>& r) {
                              uint64_t h = 0;
                              for (uint64_t i = r.begin(); i < r.end(); ++i) {
                                  const TracedRay& ray = rays[size_t(i % rays.size())];
                                  if (ray.shadow ? es.occluded(ray.o, ray.d, ray.tnear, ray.tfar)
                                                 : es.intersect(ray.o, ray.d, ray.tnear).found())
                                      ++h;
                              }
                              hits += h;  // kept, so the queries are not optimised away
                          });
    });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s > 0 && hits.load() <= count ? double(count) / s : 0.0;
}

}  // namespace

double measure_embree_rays_per_second(const Scene& scene, uint64_t count, int threads) {
    RenderOptions opt = options_from_scene(scene);
    opt.meso = MesoMode::flat;
    Tracer tracer(scene, opt);
    tbb::task_arena& arena = shared_task_arena(threads);
    if (!build_in(arena, tracer)) return 0.0;
    const EmbreeScene& es = tracer.embree();
    const glm::vec3 lo = es.lower(), hi = es.upper();
    // The rays are made before the clock starts (a pool reused in turn), so only Embree is timed.
    std::vector<TracedRay> rays(size_t(std::min<uint64_t>(count, uint64_t(1) << 20)));
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<size_t>(0, rays.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
                for (size_t i = r.begin(); i < r.end(); ++i) {
                    PixelSampler rng(uint32_t(i), 0u, 12345u);
                    const glm::vec3 o = lo + (hi - lo) * glm::vec3(rng.next(), rng.next(), rng.next());
                    const float z = 1.f - 2.f * rng.next(), rr = std::sqrt(std::max(0.f, 1.f - z * z)),
                                phi = 2.f * kPi * rng.next();
                    rays[i] = {o, glm::vec3(rr * std::cos(phi), z, rr * std::sin(phi)), 0.f, INFINITY, false};
                }
            });
    });
    return replay_rays(arena, es, rays, count);
}

double measure_embree_on_traced_rays(const Scene& scene, const RenderOptions& options, uint64_t count,
                                     int threads) {
    Tracer tracer(scene, options);
    tbb::task_arena& arena = shared_task_arena(threads);
    if (!build_in(arena, tracer) || count == 0) return 0.0;
    const size_t pool = size_t(std::min<uint64_t>(count, uint64_t(1) << 20));
    std::vector<TracedRay> rays;
    rays.reserve(pool + 64);
    tracer.set_ray_log(&rays);
    const int W = options.width, H = options.height;
    for (uint32_t s = 0; rays.size() < pool && s < uint32_t(std::max(1, options.spp)); ++s)
        for (int k = 0; k < W * H && rays.size() < pool; ++k) {
            glm::vec3 alb, nrm;
            float dep;
            uint64_t n = 0;
            tracer.trace_path(uint32_t(k), s, k % W, k / W, alb, nrm, dep, n);
        }
    tracer.set_ray_log(nullptr);
    return replay_rays(arena, tracer.embree(), rays, count);
}

}  // namespace matgraph::render::trace
