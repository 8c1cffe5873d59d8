// bench/texture_sets.h: reading the artist-made texture sets of ../shared/textures (see its README.md), shared
// by check_real_textures and bench_height. Header-only: every .cpp in bench/ is its own executable.
#pragma once

#include <algorithm>
#include <cmath>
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

namespace bench {

namespace fs = std::filesystem;
using namespace matgraph::nodes;

// folder name -> "opengl" / "directx", from the README's table rows "| folder | ... | convention | ... |".
inline std::map<std::string, std::string> read_conventions(const fs::path& readme) {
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

// Angles (degrees) between two unit normal fields over the pixels where `mask` is set.
inline Errors angular_errors(const std::vector<float>& a, const std::vector<float>& b, const std::vector<char>& mask) {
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

// The mean of angular_errors only (no sort: the depth searches call it many times).
inline double mean_angular_error(const std::vector<float>& a, const std::vector<float>& b,
                                 const std::vector<char>& mask) {
    double sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < mask.size(); ++i) {
        if (!mask[i]) continue;
        const double c = a[3 * i] * b[3 * i] + a[3 * i + 1] * b[3 * i + 1] + a[3 * i + 2] * b[3 * i + 2];
        sum += std::acos(std::min(1.0, std::max(-1.0, c)));
        ++n;
    }
    return n ? sum / double(n) * 180.0 / 3.14159265358979323846 : 0.0;
}

// Per pixel, the scale s for which the encoded value e = s * (n * 0.5 + 0.5) holds a unit n: the larger root
// of 4|e|^2 k^2 - 4 sum(e) k + 2 = 0 with k = 1/s. 0 where there is none (black or impossible pixels).
inline std::vector<float> encoding_scale(const std::vector<float>& enc, int nc) {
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

inline bool one_channel(const OIIO::ImageBuf& img, OIIO::ImageBuf& out, std::string& err) {
    if (img.spec().nchannels == 1) {
        out = img;
        return true;
    }
    return luminance(img, out, err);
}

// One texture set, ready to compare against.
struct TextureSet {
    std::string name, convention;
    int w = 0, h = 0;
    OIIO::ImageBuf diffuse;          // linear RGB
    OIIO::ImageBuf height;           // the artist's, 1 channel
    OIIO::ImageBuf normal_file;      // encoded, premultiplication divided out
    std::vector<float> heights;      // the artist's, row-major
    std::vector<float> normals;      // the artist's, unit vectors in the OpenGL frame
    std::vector<char> mask;          // pixels compared
    bool premultiplied = false;
};

// Loads dir/{diffuse,height,normal}.png. Some sets' normal.png were premultiplied by an alpha channel that
// held the height (a TGA normal map with height in alpha, converted with premultiplication): the encoded
// vectors are then shorter by a factor that tracks the height. That is detected and divided back out where
// the height is not tiny (pixels with height < 0.1 are left out).
inline bool load_texture_set(const fs::path& dir, const std::string& convention, TextureSet& t, std::string& err) {
    t.name = dir.filename().string();
    t.convention = convention;
    LoadOptions data;
    data.kind = ImageKind::data;
    OIIO::ImageBuf h_raw;
    if (!load_image(dir / "height.png", h_raw, data, err) || !one_channel(h_raw, t.height, err) ||
        !load_image(dir / "normal.png", t.normal_file, data, err) ||
        !load_image(dir / "diffuse.png", t.diffuse, LoadOptions{}, err))
        return false;
    t.heights = read_pixels(t.height);
    t.w = t.height.spec().width, t.h = t.height.spec().height;
    if (t.w != t.normal_file.spec().width || t.h != t.normal_file.spec().height)
        return err = "height and normal differ in size", false;
    const int enc_c = t.normal_file.spec().nchannels;
    std::vector<float> enc = read_pixels(t.normal_file);
    t.premultiplied = pearson_correlation(encoding_scale(enc, enc_c), t.heights) > 0.9;
    t.mask.assign(size_t(t.w) * t.h, 1);
    if (t.premultiplied) {
        for (size_t i = 0; i < t.mask.size(); ++i) {
            if (t.heights[i] < 0.1f) {
                t.mask[i] = 0;
                continue;
            }
            for (int c = 0; c < 3; ++c) enc[i * enc_c + c] = std::min(1.f, enc[i * enc_c + c] / t.heights[i]);
        }
        t.normal_file = image_from_pixels(t.w, t.h, enc_c, enc);
    }
    OIIO::ImageBuf n_ref;
    const NormalConvention nc = convention == "directx" ? NormalConvention::directx : NormalConvention::opengl;
    if (!normal_decode(t.normal_file, n_ref, nc, err)) return false;
    t.normals = read_pixels(n_ref);
    return true;
}

// The sets under `dir` (folders with a height.png), sorted by name.
inline std::vector<fs::path> texture_set_dirs(const fs::path& dir) {
    std::vector<fs::path> sets;
    for (auto& e : fs::directory_iterator(dir))
        if (e.is_directory() && fs::exists(e.path() / "height.png")) sets.push_back(e.path());
    std::sort(sets.begin(), sets.end());
    return sets;
}

}  // namespace bench
