// check_real_textures: the single-image flow against artist-made texture sets.
//  1. angular error between sobel_normal(height.png) and the artist's normal.png (decoded with the set's Y
//     convention from the folder's README.md), at the depth that minimises the mean error;
//  2. which convention normal_convention_detect finds (it should match the README);
//  3. Pearson correlation of grayscale_to_height(diffuse.png) with height.png, without and with high-pass.
// Usage: check_real_textures [textures_dir (default /work/shared/textures)] [out_dir (default bench/results)]
// Prints a table and writes real_textures.csv.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "nodes/common.h"
#include "nodes/height/height_ops.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"

using namespace matgraph::nodes;
namespace fs = std::filesystem;

namespace {

// folder name -> "opengl" / "directx", from the README's table rows "| folder | ... | convention | ... |".
std::map<std::string, std::string> read_conventions(const fs::path& readme) {
    std::map<std::string, std::string> out;
    std::ifstream in(readme);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("|", 0) != 0) continue;
        std::vector<std::string> cells;
        std::stringstream ss(line.substr(1));
        std::string cell;
        while (std::getline(ss, cell, '|')) {
            cell.erase(0, cell.find_first_not_of(' '));
            cell.erase(cell.find_last_not_of(' ') + 1);
            cells.push_back(cell);
        }
        for (const auto& c : cells)
            if (cells.size() >= 2 && (c == "opengl" || c == "directx")) out[cells[0]] = c;
    }
    return out;
}

struct Errors {
    double mean = 0, median = 0;
};

// Angles between two normal fields over the pixels where `mask` is set.
Errors angular_errors(const std::vector<float>& a, const std::vector<float>& b, const std::vector<char>& mask) {
    std::vector<double> e;
    e.reserve(mask.size());
    double sum = 0;
    for (size_t i = 0; i < mask.size(); ++i) {
        if (!mask[i]) continue;
        double c = a[3 * i] * b[3 * i] + a[3 * i + 1] * b[3 * i + 1] + a[3 * i + 2] * b[3 * i + 2];
        c = std::min(1.0, std::max(-1.0, c));
        e.push_back(std::acos(c) * 180.0 / 3.14159265358979323846);
        sum += e.back();
    }
    if (e.empty()) return {};
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    return {sum / double(e.size()), e[e.size() / 2]};
}

// Per pixel, the scale s for which the encoded value e = s * (n * 0.5 + 0.5) holds a unit n: the larger root
// of 4|e|^2 k^2 - 4 sum(e) k + 2 = 0 with k = 1/s. 0 where there is none (black or impossible pixels).
std::vector<float> encoding_scale(const std::vector<float>& enc, int nc) {
    std::vector<float> s(enc.size() / nc, 0.f);
    for (size_t i = 0; i < s.size(); ++i) {
        const float* e = &enc[i * nc];
        const double e2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2], sum = e[0] + e[1] + e[2];
        const double disc = 16 * sum * sum - 32 * e2;
        if (e2 < 1e-6 || disc < 0) continue;
        s[i] = float(8 * e2 / (4 * sum + std::sqrt(disc)));
    }
    return s;
}

bool one_channel(const OIIO::ImageBuf& img, OIIO::ImageBuf& out, std::string& err) {
    if (img.spec().nchannels == 1) {
        out = img;
        return true;
    }
    return luminance(img, out, err);
}

}  // namespace

int main(int argc, char** argv) {
    const fs::path tex_dir = argc > 1 ? argv[1] : "/work/shared/textures";
    const fs::path out_dir = argc > 2 ? argv[2] : "bench/results";
    if (!fs::is_directory(tex_dir)) {
        std::fprintf(stderr, "check_real_textures: no folder %s\n", tex_dir.string().c_str());
        return 1;
    }
    const auto conventions = read_conventions(tex_dir / "README.md");
    std::vector<fs::path> sets;
    for (auto& e : fs::directory_iterator(tex_dir))
        if (e.is_directory() && fs::exists(e.path() / "height.png")) sets.push_back(e.path());
    std::sort(sets.begin(), sets.end());
    fs::create_directories(out_dir);
    std::ofstream csv(out_dir / "real_textures.csv");
    csv << "set,convention,premultiplied,used_pixels,detected,corr_y,best_depth,mean_deg,median_deg,mean_deg_clamp,flat_mean_deg,"
           "corr_plain,corr_hp16,corr_hp32,corr_hp64\n";
    std::printf("%-14s %-8s %3s %-8s %6s %8s %8s %8s %8s %8s | %7s %7s %7s %7s\n", "set", "conv", "pm", "detect", "corr_y",
                "depth", "mean", "median", "clamp", "flat", "r_plain", "r_hp16", "r_hp32", "r_hp64");
    for (const auto& dir : sets) {
        const std::string name = dir.filename().string();
        std::string err;
        LoadOptions data;
        data.kind = ImageKind::data;
        OIIO::ImageBuf h_raw, h, n_file, n_ref, diffuse;
        if (!load_image(dir / "height.png", h_raw, data, err) || !one_channel(h_raw, h, err) ||
            !load_image(dir / "normal.png", n_file, data, err) ||
            !load_image(dir / "diffuse.png", diffuse, LoadOptions{}, err)) {
            std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
            continue;
        }
        const auto it = conventions.find(name);
        const std::string conv = it == conventions.end() ? "opengl" : it->second;
        NormalConvention nc = conv == "directx" ? NormalConvention::directx : NormalConvention::opengl;
        const auto hp = read_pixels(h);
        const int W = h.spec().width, H = h.spec().height;
        if (W != n_file.spec().width || H != n_file.spec().height) {
            std::fprintf(stderr, "%s: height and normal differ in size\n", name.c_str());
            continue;
        }
        // Some sets' normal.png were premultiplied by an alpha channel that held the height (a TGA normal map
        // with height in alpha, converted with premultiplication): the encoded vectors are then shorter by a
        // factor that tracks the height. Detect that and divide it back out where the height is not tiny.
        const int enc_c = n_file.spec().nchannels;
        std::vector<float> enc = read_pixels(n_file);
        const std::vector<float> scale = encoding_scale(enc, enc_c);
        const double corr_scale = pearson_correlation(scale, hp);
        const bool premultiplied = corr_scale > 0.9;
        std::vector<char> mask(size_t(W) * H, 1);
        if (premultiplied) {
            for (size_t i = 0; i < mask.size(); ++i) {
                if (hp[i] < 0.1f) {
                    mask[i] = 0;
                    continue;
                }
                for (int c = 0; c < 3; ++c) enc[i * enc_c + c] = std::min(1.f, enc[i * enc_c + c] / hp[i]);
            }
            n_file = image_from_pixels(W, H, enc_c, enc);
        }
        if (!normal_decode(n_file, n_ref, nc, err)) {
            std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
            continue;
        }
        ConventionGuess guess;
        normal_convention_detect(n_file, h, guess, err);

        const auto ref = read_pixels(n_ref);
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
