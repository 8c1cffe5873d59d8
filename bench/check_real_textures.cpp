// check_real_textures: the single-image flow against artist-made texture sets.
//  1. angular error between sobel_normal(height.png) and the artist's normal.png (decoded with the set's Y
//     convention from the folder's README.md), at the depth that minimises the mean error;
//  2. which convention normal_convention_detect finds (it should match the README);
//  3. Pearson correlation of grayscale_to_height(diffuse.png) with height.png, without and with high-pass.
// Usage: check_real_textures [textures_dir (default /work/shared/textures)] [out_dir (default bench/results)]
// Prints a table and writes real_textures.csv.
#include <cstdio>
#include <fstream>

#include "bench/texture_sets.h"

using namespace matgraph::nodes;
using namespace bench;

int main(int argc, char** argv) {
    const fs::path tex_dir = argc > 1 ? argv[1] : "/work/shared/textures";
    const fs::path out_dir = argc > 2 ? argv[2] : "bench/results";
    if (!fs::is_directory(tex_dir)) {
        std::fprintf(stderr, "check_real_textures: no folder %s\n", tex_dir.string().c_str());
        return 1;
    }
    const auto conventions = read_conventions(tex_dir / "README.md");
    const std::vector<fs::path> sets = texture_set_dirs(tex_dir);
    fs::create_directories(out_dir);
    std::ofstream csv(out_dir / "real_textures.csv");
    csv << "set,convention,premultiplied,used_pixels,detected,corr_y,best_depth,mean_deg,median_deg,mean_deg_clamp,flat_mean_deg,"
           "corr_plain,corr_hp16,corr_hp32,corr_hp64\n";
    std::printf("%-14s %-8s %3s %-8s %6s %8s %8s %8s %8s %8s | %7s %7s %7s %7s\n", "set", "conv", "pm", "detect", "corr_y",
                "depth", "mean", "median", "clamp", "flat", "r_plain", "r_hp16", "r_hp32", "r_hp64");
    for (const auto& dir : sets) {
        const std::string name = dir.filename().string();
        std::string err;
        const auto it = conventions.find(name);
        const std::string conv = it == conventions.end() ? "opengl" : it->second;
        TextureSet set;
        if (!load_texture_set(dir, conv, set, err)) {
            std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
            continue;
        }
        const OIIO::ImageBuf& h = set.height;
        const OIIO::ImageBuf& n_file = set.normal_file;
        const OIIO::ImageBuf& diffuse = set.diffuse;
        const std::vector<float>& hp = set.heights;
        const std::vector<char>& mask = set.mask;
        const bool premultiplied = set.premultiplied;
        const int W = set.w, H = set.h;
        ConventionGuess guess;
        normal_convention_detect(n_file, h, guess, err);

        const auto& ref = set.normals;
        std::vector<float> n;
        auto mean_at = [&](double depth, Border b) {
            SobelOptions o;
            o.depth = float(depth);
            o.border = b;
            sobel_normal_pixels(hp.data(), W, H, o, n);
            return angular_errors(n, ref, mask);
        };
        // Coarse log grid, then golden-section refinement around the best grid point.
        double best_d = 1e-3, best_e = 1e30;
        for (int i = 0; i <= 40; ++i) {
            const double d = 1e-3 * std::pow(1000.0, i / 40.0);
            const double e = mean_at(d, Border::wrap).mean;
            if (e < best_e) best_e = e, best_d = d;
        }
        double lo = std::log(best_d) - std::log(1000.0) / 40, hi = std::log(best_d) + std::log(1000.0) / 40;
        const double g = 0.6180339887498949;
        for (int it2 = 0; it2 < 30; ++it2) {
            const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
            if (mean_at(std::exp(a), Border::wrap).mean < mean_at(std::exp(b), Border::wrap).mean) hi = b;
            else lo = a;
        }
        best_d = std::exp(0.5 * (lo + hi));
        const Errors e = mean_at(best_d, Border::wrap);
        const Errors ec = mean_at(best_d, Border::clamp);
        const Errors flat = mean_at(0.0, Border::wrap);  // baseline: every normal (0, 0, 1)

        double r[4];
        const float sig[4] = {0.f, 16.f, 32.f, 64.f};
        for (int k = 0; k < 4; ++k) {
            GrayToHeightOptions go;
            go.highpass = sig[k] > 0.f;
            go.highpass_sigma = sig[k] > 0.f ? sig[k] : 32.f;
            OIIO::ImageBuf gh;
            if (!grayscale_to_height(diffuse, gh, go, err)) {
                std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
                r[k] = 0;
                continue;
            }
            if (gh.spec().width != W || gh.spec().height != H) {
                ResizeOptions ro;
                ro.width = W;
                ro.height = H;
                OIIO::ImageBuf tmp;
                resize(gh, tmp, ro, err);
                gh = tmp;
            }
            r[k] = pearson_correlation(read_pixels(gh), hp);
        }
        const char* det = guess.convention == NormalConvention::opengl ? "opengl" : "directx";
        const size_t used = size_t(std::count(mask.begin(), mask.end(), 1));
        std::printf("%-14s %-8s %3s %-8s %6.2f %8.4f %8.2f %8.2f %8.2f %8.2f | %7.3f %7.3f %7.3f %7.3f\n", name.c_str(),
                    conv.c_str(), premultiplied ? "yes" : "no", det, guess.correlation_y, best_d, e.mean, e.median, ec.mean, flat.mean, r[0], r[1],
                    r[2], r[3]);
        csv << name << "," << conv << "," << premultiplied << "," << used << "," << det << "," << guess.correlation_y << "," << best_d << "," << e.mean
            << "," << e.median << "," << ec.mean << "," << flat.mean << "," << r[0] << "," << r[1] << "," << r[2]
            << "," << r[3] << "\n";
    }
    std::printf("(angles in degrees at the best depth, in texture widths; 'flat' = error of n = (0,0,1); pm = normal.png\n"
                " was premultiplied by the height (divided back out; pixels with height < 0.1 left out);\n"
                " r_* = Pearson correlation of grayscale_to_height(diffuse) with height.png, hpN = high-pass "
                "sigma N px)\nwrote %s\n",
                (out_dir / "real_textures.csv").string().c_str());
    return 0;
}
