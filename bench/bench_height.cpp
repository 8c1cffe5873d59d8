// bench_height: height_from_photo's methods measured the way issue 16 judges them, on artist-made texture sets.
// For every method and parameter set on a small grid, and every texture set: the height from diffuse.png, its
// Sobel normal (sobel_normal_pixels, SPEC 3, wrap) at the depth that minimises the mean angular error against
// the artist's normal.png, and the Pearson correlation of the height with the artist's height.png.
// Tuning is honest: the sets are split into two folds (alternately by name), parameters are chosen on one
// fold (lowest sum of errors / sum of flat errors) and reported on the other; each set's held-out figure comes
// from parameters that never saw it. The baseline is a flat normal (0, 0, 1); the artist's own height is the
// reference the methods cannot beat by design. Times: each method's fold-tuned parameters on a 1024^2 photo.
// Usage: bench_height [textures_dir (default /work/shared/textures)] [out_dir (default bench/results)] [--times]
// --times: only the side-by-side times (pyramid against the exact-Gaussian reference), no grid; --only METHOD:
// the times of that method's pyramid path alone (for a profiler). The allocator keeps freed memory as the
// command line, the studio and the Python module have it (graph/memory.h); MATGRAPH_KEEP_FREED_MEMORY=0
// measures without (every call then faults its planes in again: intrinsic about 3x slower).
// Prints the tables and writes height_from_photo.csv (per set) and height_from_photo_summary.csv.
#include <chrono>
#include <ctime>
#include <cstdio>
#include <functional>

#include "bench/texture_sets.h"
#include "graph/memory.h"
#include "nodes/height/height_from_photo.h"

using namespace matgraph::nodes;
using namespace bench;

namespace {

struct Config {
    std::string method;  // row label
    std::string params;  // for the tables
    std::function<bool(const OIIO::ImageBuf&, OIIO::ImageBuf&, std::string&)> run;
};

struct Result {
    double depth = 0, error = 0, corr = 0;
};

// The lowest mean angular error over depths (log grid, then golden-section refinement), as check_real_textures.
Result best_depth(const std::vector<float>& h, const TextureSet& t) {
    std::vector<float> n;
    auto err = [&](double depth) {
        SobelOptions o;
        o.depth = float(depth);
        sobel_normal_pixels(h.data(), t.w, t.h, o, n);
        return mean_angular_error(n, t.normals, t.mask);
    };
    const double lo0 = std::log(1e-4), hi0 = std::log(1.0);
    const int grid = 24;
    double best = lo0, best_e = 1e30;
    for (int i = 0; i <= grid; ++i) {
        const double x = lo0 + (hi0 - lo0) * i / grid, e = err(std::exp(x));
        if (e < best_e) best_e = e, best = x;
    }
    double lo = best - (hi0 - lo0) / grid, hi = best + (hi0 - lo0) / grid;
    const double g = 0.6180339887498949;
    for (int it = 0; it < 16; ++it) {
        const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
        if (err(std::exp(a)) < err(std::exp(b))) hi = b;
        else lo = a;
    }
    const double d = std::exp(0.5 * (lo + hi)), e = err(d);
    if (e < best_e) return {d, e, 0};
    return {std::exp(best), best_e, 0};
}

std::vector<Config> configs() {
    std::vector<Config> out;
    char buf[160];
    // The default flow's grayscale as it stands (samples/graphs/single_photo.json), untuned.
    {
        GrayToHeightOptions o;
        o.blur_sigma = 0.7f, o.highpass = true, o.highpass_sigma = 24.f, o.contrast = 0.2f;
        out.push_back({"flow_gray", "blur=0.7 highpass=24 contrast=0.2 (single_photo.json)",
                       [o](const OIIO::ImageBuf& in, OIIO::ImageBuf& h, std::string& e) {
                           return grayscale_to_height(in, h, o, e);
                       }});
    }
    // The paper's grayscale: the default flow's settings, then a grid of its own options.
    for (float blur : {0.f, 0.7f, 1.5f})
        for (float hp : {0.f, 16.f, 32.f, 64.f})
            for (float contrast : {0.f, 0.2f}) {
                GrayToHeightOptions o;
                o.blur_sigma = blur, o.highpass = hp > 0.f, o.highpass_sigma = hp > 0.f ? hp : 32.f;
                o.contrast = contrast;
                std::snprintf(buf, sizeof buf, "blur=%.1f highpass=%.0f contrast=%.1f", blur, hp, contrast);
                out.push_back({"grayscale", buf, [o](const OIIO::ImageBuf& in, OIIO::ImageBuf& h, std::string& e) {
                                   return grayscale_to_height(in, h, o, e);
                               }});
            }
    for (int bands : {3, 4, 5, 6, 7})
        for (float slope : {-0.25f, 0.f, 0.25f, 0.5f, 0.75f, 1.f, 1.25f})
            for (float off : {0.f, 0.05f}) {
                BandpassOptions o;
                o.bands = bands, o.slope = slope, o.log_offset = off;
                std::snprintf(buf, sizeof buf, "bands=%d slope=%.2f log_offset=%.2f", bands, slope, off);
                out.push_back({"bandpass", buf, [o](const OIIO::ImageBuf& in, OIIO::ImageBuf& h, std::string& e) {
                                   return bandpass_height(in, h, o, false, e);
                               }});
            }
    for (int bands : {4, 7})
        for (float slope : {-0.25f, 0.25f})
            for (float tol : {0.03f, 0.1f})
                for (float sigma : {1.f, 3.f}) {
                    BandpassOptions b;
                    b.bands = bands, b.slope = slope;
                    IntrinsicOptions o;
                    o.chroma_tolerance = tol, o.chroma_sigma = sigma;
                    std::snprintf(buf, sizeof buf, "bands=%d slope=%.2f chroma_tolerance=%.2f chroma_sigma=%.0f",
                                  bands, slope, tol, sigma);
                    out.push_back({"intrinsic", buf,
                                   [o, b](const OIIO::ImageBuf& in, OIIO::ImageBuf& h, std::string& e) {
                                       return intrinsic_height(in, h, o, b, false, e);
                                   }});
                }
    return out;
}

// CPU time of the whole process (all TBB threads): on a shared machine wall time also counts others' turns.
double cpu_ms() { return 1e3 * double(std::clock()) / CLOCKS_PER_SEC; }

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args;
    bool times_only = false;
    std::string only;  // --only METHOD: time that method alone (for a profiler), implies --times
    for (int i = 1; i < argc; ++i) {
        if (std::string(argv[i]) == "--times") times_only = true;
        else if (std::string(argv[i]) == "--only" && i + 1 < argc) only = argv[++i], times_only = true;
        else args.push_back(argv[i]);
    }
    const bool kept = matgraph::keep_freed_memory_for_reuse();
    const fs::path tex_dir = args.size() > 0 ? args[0] : "/work/shared/textures";
    const fs::path out_dir = args.size() > 1 ? args[1] : "bench/results";
    if (!fs::is_directory(tex_dir)) {
        std::fprintf(stderr, "bench_height: no folder %s\n", tex_dir.string().c_str());
        return 1;
    }
    const auto conventions = read_conventions(tex_dir / "README.md");
    std::vector<TextureSet> sets;
    for (const auto& dir : texture_set_dirs(tex_dir)) {
        const std::string name = dir.filename().string();
        const auto it = conventions.find(name);
        TextureSet t;
        std::string err;
        if (!load_texture_set(dir, it == conventions.end() ? "opengl" : it->second, t, err)) {
            std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
            return 1;
        }
        if (t.diffuse.spec().width != t.w || t.diffuse.spec().height != t.h) {
            std::fprintf(stderr, "%s: diffuse and height differ in size\n", name.c_str());
            return 1;
        }
        sets.push_back(std::move(t));
    }
    const size_t S = sets.size();
    if (S < 2) {
        std::fprintf(stderr, "bench_height: needs at least two texture sets\n");
        return 1;
    }
    // Folds: alternate sets by name (fixed before any result was seen).
    std::vector<int> fold(S);
    for (size_t s = 0; s < S; ++s) fold[s] = int(s % 2);

    // A 1024^2 photo for the times: the first set's diffuse, upsampled.
    OIIO::ImageBuf big;
    {
        ResizeOptions ro;
        ro.width = ro.height = 1024;
        std::string err;
        if (!resize(sets[0].diffuse, big, ro, err)) {
            std::fprintf(stderr, "resize: %s\n", err.c_str());
            return 1;
        }
    }
    struct Time {
        double wall, cpu, first;
    };
    auto time_ms = [&](const Config& c) {
        std::vector<double> t, u;
        for (int i = 0; i < 7; ++i) {
            OIIO::ImageBuf h;
            std::string err;
            const double t0 = now_ms(), c0 = cpu_ms();
            c.run(big, h, err);
            t.push_back(now_ms() - t0);
            u.push_back(cpu_ms() - c0);
        }
        const double first = t[0];
        std::sort(t.begin(), t.end());
        std::sort(u.begin(), u.end());
        return Time{t[t.size() / 2], u[u.size() / 2], first};
    };

    fs::create_directories(out_dir);
    // Side by side, one run: each estimator at its defaults on the pyramid and on the exact-Gaussian reference.
    std::printf("allocator keeps freed memory: %s\n", kept ? "yes" : "no");
    std::printf("1024^2 photo, defaults, median of 7 (wall ms / process cpu ms), and the first call's wall ms:\n");
    {
        std::ofstream tcsv(out_dir / "height_from_photo_times.csv");
        tcsv << "method,path,ms_1024,cpu_ms_1024,first_call_ms_1024\n";
        for (const std::string m : {"grayscale", "bandpass", "intrinsic"})
            for (bool exact : {true, false}) {
                if ((m == "grayscale" && exact) || (!only.empty() && (m != only || exact))) continue;
                PhotoHeightOptions o;
                parse_photo_height_method(m, o.method);
                o.bandpass.exact = exact;
                const Config c{m, "", [o](const OIIO::ImageBuf& in, OIIO::ImageBuf& h, std::string& e) {
                                   return height_from_photo(in, h, o, e);
                               }};
                const Time t = time_ms(c);
                const char* path = m == "grayscale" ? "-" : exact ? "exact" : "pyramid";
                std::printf("  %-10s %-8s %8.1f %8.1f %8.1f\n", m.c_str(), path, t.wall, t.cpu, t.first);
                tcsv << m << "," << path << "," << t.wall << "," << t.cpu << "," << t.first << "\n";
            }
    }
    if (times_only) return 0;

    std::vector<double> flat(S), artist(S);
    for (size_t s = 0; s < S; ++s) {
        std::vector<float> n;
        SobelOptions o;
        o.depth = 0.f;
        sobel_normal_pixels(sets[s].heights.data(), sets[s].w, sets[s].h, o, n);
        flat[s] = mean_angular_error(n, sets[s].normals, sets[s].mask);
        artist[s] = best_depth(sets[s].heights, sets[s]).error;
    }

    const std::vector<Config> cfg = configs();
    std::vector<std::vector<Result>> res(cfg.size(), std::vector<Result>(S));
    for (size_t c = 0; c < cfg.size(); ++c)
        for (size_t s = 0; s < S; ++s) {
            OIIO::ImageBuf hb;
            std::string err;
            if (!cfg[c].run(sets[s].diffuse, hb, err)) {
                std::fprintf(stderr, "%s %s on %s: %s\n", cfg[c].method.c_str(), cfg[c].params.c_str(),
                             sets[s].name.c_str(), err.c_str());
                return 1;
            }
            const std::vector<float> h = read_pixels(hb);
            res[c][s] = best_depth(h, sets[s]);
            res[c][s].corr = pearson_correlation(h, sets[s].heights);
        }

    // Per method: the configuration with the lowest sum(error) / sum(flat) over the sets in `use`.
    auto choose = [&](const std::string& method, const std::function<bool(size_t)>& use) {
        size_t best = cfg.size();
        double best_r = 1e30;
        for (size_t c = 0; c < cfg.size(); ++c) {
            if (cfg[c].method != method) continue;
            double e = 0, f = 0;
            for (size_t s = 0; s < S; ++s)
                if (use(s)) e += res[c][s].error, f += flat[s];
            if (e / f < best_r) best_r = e / f, best = c;
        }
        return best;
    };

    std::ofstream csv(out_dir / "height_from_photo.csv");
    csv << "method,set,fold,tuned_on,params,best_depth,mean_deg,flat_deg,ratio,corr\n";
    std::ofstream sum(out_dir / "height_from_photo_summary.csv");
    sum << "method,heldout_mean_deg,flat_mean_deg,heldout_ratio,heldout_ratio_fold0,heldout_ratio_fold1,"
           "insample_ratio,mean_corr,ms_1024,cpu_ms_1024,params_fold0,params_fold1,params_all\n";

    double flat_mean = 0, artist_mean = 0;
    for (size_t s = 0; s < S; ++s) flat_mean += flat[s] / S, artist_mean += artist[s] / S;
    std::printf("%zu sets; folds by name: ", S);
    for (size_t s = 0; s < S; ++s) std::printf("%s=%d ", sets[s].name.c_str(), fold[s]);
    std::printf("\n\nheld-out mean angular error (degrees) at the best depth per set; params tuned on the other fold\n");
    std::printf("%-12s", "method");
    for (const auto& t : sets) std::printf(" %13s", t.name.c_str());
    std::printf(" %8s %7s %7s %7s %8s %7s %9s %9s\n", "mean", "ratio", "fold0", "fold1", "in-smpl", "corr", "ms@1024",
                "cpu_ms");
    std::printf("%-12s", "flat");
    for (size_t s = 0; s < S; ++s) std::printf(" %13.2f", flat[s]);
    std::printf(" %8.2f %7.2f\n", flat_mean, 1.0);
    std::printf("%-12s", "artist");
    for (size_t s = 0; s < S; ++s) std::printf(" %13.2f", artist[s]);
    std::printf(" %8.2f %7.2f   (the artist's own height.png: the floor)\n", artist_mean, artist_mean / flat_mean);

    std::vector<std::string> lines;
    for (const std::string method : {"flow_gray", "grayscale", "bandpass", "intrinsic"}) {
        const size_t c0 = choose(method, [&](size_t s) { return fold[s] == 0; });
        const size_t c1 = choose(method, [&](size_t s) { return fold[s] == 1; });
        const size_t call = choose(method, [](size_t) { return true; });
        double e = 0, corr = 0, ef[2] = {0, 0}, ff[2] = {0, 0}, ein = 0;
        std::printf("%-12s", method.c_str());
        for (size_t s = 0; s < S; ++s) {
            const size_t c = fold[s] == 0 ? c1 : c0;  // tuned on the other fold
            const Result& r = res[c][s];
            e += r.error / S, corr += r.corr / S, ef[fold[s]] += r.error, ff[fold[s]] += flat[s];
            ein += res[call][s].error / S;
            std::printf(" %13.2f", r.error);
            csv << method << "," << sets[s].name << "," << fold[s] << "," << (1 - fold[s]) << ",\"" << cfg[c].params
                << "\"," << r.depth << "," << r.error << "," << flat[s] << "," << r.error / flat[s] << "," << r.corr
                << "\n";
            const Result& ra = res[call][s];
            csv << method << "," << sets[s].name << "," << fold[s] << ",all,\"" << cfg[call].params << "\","
                << ra.depth << "," << ra.error << "," << flat[s] << "," << ra.error / flat[s] << "," << ra.corr
                << "\n";
        }
        const Time ms = time_ms(cfg[c0]);
        std::printf(" %8.2f %7.2f %7.2f %7.2f %8.2f %7.3f %9.1f %9.1f\n", e, e / flat_mean, ef[0] / ff[0],
                    ef[1] / ff[1], ein / flat_mean, corr, ms.wall, ms.cpu);
        sum << method << "," << e << "," << flat_mean << "," << e / flat_mean << "," << ef[0] / ff[0] << ","
            << ef[1] / ff[1] << "," << ein / flat_mean << "," << corr << "," << ms.wall << "," << ms.cpu << ",\""
            << cfg[c0].params
            << "\",\"" << cfg[c1].params << "\",\"" << cfg[call].params << "\"\n";
        lines.push_back(method + ": fold0 -> " + cfg[c0].params + " | fold1 -> " + cfg[c1].params + " | all -> " +
                        cfg[call].params);
    }
    sum << "flat," << flat_mean << "," << flat_mean << ",1,1,1,1,0,0,0,,,\n";
    sum << "artist," << artist_mean << "," << flat_mean << "," << artist_mean / flat_mean << ",,,,1,0,0,,,\n";
    std::printf("\nratio = mean error / mean flat error over the sets (held out); fold0/fold1 = the same over the "
                "sets of one fold, with parameters tuned on the other; in-smpl = tuned on all sets (optimistic); "
                "corr = mean Pearson correlation with height.png; ms@1024 = median wall ms of 7 runs, fold-0 parameters;\n"
                "cpu_ms = the same runs' process CPU ms (all threads); flow_gray = single_photo.json's grayscale, untuned\n"
                "chosen parameters:\n");
    for (const auto& l : lines) std::printf("  %s\n", l.c_str());
    std::printf("wrote %s and %s\n", (out_dir / "height_from_photo.csv").string().c_str(),
                (out_dir / "height_from_photo_summary.csv").string().c_str());
    return 0;
}
