// matgraph — render/specular_table.cpp: a specular map over the parabolic disc and its sampling tables.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "core/color.h"
#include "render/bilinear.h"
#include "render/parabolic.h"
#include "render/shading.h"

namespace matgraph::render {

SpecularMapTable::SpecularMapTable(const Map& map) : SpecularMapTable(texture_from_map(map)) {}

SpecularMapTable::SpecularMapTable(Texture tex) : tex_(std::move(tex)) {
    if (tex_.channels != 3) {
        // Grey (or odd) maps are read through their first channel as grey RGB.
        Texture rgb;
        rgb.width = tex_.width, rgb.height = tex_.height, rgb.channels = 3;
        rgb.pixels.resize(size_t(rgb.width) * rgb.height * 3);
        for (size_t i = 0; i < size_t(rgb.width) * rgb.height; ++i)
            for (int k = 0; k < 3; ++k)
                rgb.pixels[i * 3 + k] = tex_.pixels.empty() ? 0.f : tex_.pixels[i * size_t(tex_.channels)];
        tex_ = std::move(rgb);
    }
    if (tex_.width == 1 && tex_.height == 1) {
        // A constant has one texel covering the whole square; expand it so that the sampling grid follows the
        // disc's Jacobian. Bilinear lookup of a constant is unchanged.
        Texture big;
        big.width = big.height = 32;
        big.channels = 3;
        big.pixels.resize(32 * 32 * 3);
        for (size_t i = 0; i < 32 * 32; ++i)
            for (int k = 0; k < 3; ++k) big.pixels[i * 3 + k] = tex_.pixels[size_t(k)];
        tex_ = std::move(big);
    }
    build_tables();
    tex_.pad_for_vector_loads();
}

void SpecularMapTable::build_tables() {
    const int W = tex_.width, H = tex_.height;
    grid_w_ = W, grid_h_ = H;
    // Luminance filtered by the exact cell average of the bilinear interpolant, [1/8, 3/4, 1/8] per axis
    // with clamped borders: positive wherever the looked-up map is positive anywhere in the cell, so the
    // sampler covers the whole support.
    std::vector<double> lum(size_t(W) * H), tmp(size_t(W) * H), avg(size_t(W) * H);
    for (int i = 0; i < W * H; ++i) {
        const float* p = &tex_.pixels[size_t(i) * 3];
        lum[size_t(i)] = luminance_nonnegative(p[0], p[1], p[2]);
    }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double l = lum[size_t(y) * W + std::max(x - 1, 0)], r = lum[size_t(y) * W + std::min(x + 1, W - 1)];
            tmp[size_t(y) * W + x] = 0.125 * l + 0.75 * lum[size_t(y) * W + x] + 0.125 * r;
        }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double u = tmp[size_t(std::max(y - 1, 0)) * W + x], d = tmp[size_t(std::min(y + 1, H - 1)) * W + x];
            avg[size_t(y) * W + x] = 0.125 * u + 0.75 * tmp[size_t(y) * W + x] + 0.125 * d;
        }
    // Solid angle of each cell's part inside the disc, by midpoint sub-sampling of 16/(1+r^2)^2 da db.
    const int sub = (W * H > 512 * 512) ? 2 : 4;
    const double cell_area = 1.0 / (double(W) * H);
    std::vector<double> weight(size_t(W) * H, 0.0);
    double total = 0.0;
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            const double l = avg[size_t(y) * W + x];
            if (l <= 0.0) continue;
            double omega = 0.0;
            for (int sy = 0; sy < sub; ++sy)
                for (int sx = 0; sx < sub; ++sx) {
                    const double a = (x + (sx + 0.5) / sub) / W;
                    const double b = 1.0 - (y + (sy + 0.5) / sub) / H;
                    const double s = 2 * a - 1, t = 2 * b - 1, r2 = s * s + t * t;
                    if (r2 > 1.0) continue;
                    omega += 16.0 / ((1 + r2) * (1 + r2));
                }
            omega *= cell_area / (sub * sub);
            weight[size_t(y) * W + x] = l * omega;
            total += l * omega;
        }
    }
    integral_ = float(total);
    marginal_cdf_.assign(size_t(H) + 1, 0.0f);
    conditional_cdf_.assign(size_t(H) * (W + 1), 0.0f);
    std::vector<double> row_sum(size_t(H), 0.0);
    for (int y = 0; y < H; ++y) {
        double acc = 0.0;
        for (int x = 0; x < W; ++x) acc += weight[size_t(y) * W + x];
        row_sum[size_t(y)] = acc;
        float* cdf = &conditional_cdf_[size_t(y) * (W + 1)];
        double run = 0.0;
        for (int x = 0; x < W; ++x) {
            run += weight[size_t(y) * W + x];
            cdf[x + 1] = acc > 0.0 ? float(run / acc) : float(x + 1) / float(W);
        }
        cdf[W] = 1.0f;
    }
    double run = 0.0;
    for (int y = 0; y < H; ++y) {
        run += row_sum[size_t(y)];
        marginal_cdf_[size_t(y) + 1] = total > 0.0 ? float(run / total) : float(y + 1) / float(H);
    }
    marginal_cdf_[size_t(H)] = 1.0f;
}

glm::vec2 SpecularMapTable::disc_ab(const glm::vec3& h) {
    glm::vec2 st = direction_to_disc(h);
    const float r2 = glm::dot(st, st);
    if (!(r2 <= 1.0f)) st = (r2 > 0.0f && std::isfinite(r2)) ? st / std::sqrt(r2) : glm::vec2(0.0f);
    return disc_to_ab(st);
}

glm::vec3 SpecularMapTable::lookup_ab(const glm::vec2& ab) const {
    const Footprint f = bilinear_footprint<false>(tex_.width, tex_.height, finite_or_zero(ab.x), finite_or_zero(ab.y));
    float out[3];
    bilinear_gather<3>(tex_.pixels.data(), f, out);
    return glm::vec3(std::max(out[0], 0.0f), std::max(out[1], 0.0f), std::max(out[2], 0.0f));
}

std::shared_ptr<const std::vector<float>> SpecularMapTable::disc_image(int size) const {
    size = std::max(size, 1);
    std::lock_guard<std::mutex> lock(disc_mutex_);
    for (const auto& [s, img] : discs_)
        if (s == size) return img;
    auto img = std::make_shared<std::vector<float>>(size_t(size) * size_t(size) * 3, 0.0f);
    tbb::parallel_for(0, size, [&](int j) {
        const float b = 1.f - (float(j) + 0.5f) / float(size);
        for (int i = 0; i < size; ++i) {
            const glm::vec2 st = ab_to_disc({(float(i) + 0.5f) / float(size), b});
            if (glm::dot(st, st) > 1.f) continue;
            const glm::vec3 c = lookup(disc_to_direction(st));
            float* o = &(*img)[(size_t(j) * size_t(size) + size_t(i)) * 3];
            o[0] = c.x, o[1] = c.y, o[2] = c.z;
        }
    });
    if (discs_.size() >= 4) discs_.erase(discs_.begin());  // a few sizes at most (sheet, tests)
    discs_.emplace_back(size, img);
    return img;
}

namespace {
// Index i with cdf[i] <= u < cdf[i+1] (cdf has n+1 entries, cdf[0] = 0, cdf[n] = 1), skipping empty bins.
inline int find_interval(const float* cdf, int n, float u) {
    const float* it = std::upper_bound(cdf, cdf + n + 1, u);
    int i = int(it - cdf) - 1;
    return std::clamp(i, 0, n - 1);
}
}  // namespace

glm::vec3 SpecularMapTable::sample_half(const glm::vec2& u, float& pdf) const {
    pdf = 0.0f;
    if (!(integral_ > 0.0f)) return glm::vec3(0, 0, 1);
    const int W = grid_w_, H = grid_h_;
    const float uy = std::clamp(finite_or_zero(u.y), 0.0f, 0.99999994f);
    const float ux = std::clamp(finite_or_zero(u.x), 0.0f, 0.99999994f);
    const int row = find_interval(marginal_cdf_.data(), H, uy);
    const float pr = marginal_cdf_[size_t(row) + 1] - marginal_cdf_[size_t(row)];
    if (!(pr > 0.0f)) return glm::vec3(0, 0, 1);
    const float fy = std::clamp((uy - marginal_cdf_[size_t(row)]) / pr, 0.0f, 1.0f);
    const float* cdf = &conditional_cdf_[size_t(row) * (W + 1)];
    const int col = find_interval(cdf, W, ux);
    const float pc = cdf[col + 1] - cdf[col];
    if (!(pc > 0.0f)) return glm::vec3(0, 0, 1);
    const float fx = std::clamp((ux - cdf[col]) / pc, 0.0f, 1.0f);
    const float a = (float(col) + fx) / float(W);
    const float b = 1.0f - (float(row) + fy) / float(H);
    const glm::vec2 st = ab_to_disc(glm::vec2(a, b));
    if (glm::dot(st, st) > 1.0f) return glm::vec3(0, 0, 1);  // the part of a rim cell outside the disc
    pdf = pr * pc * float(W) * float(H) / disc_jacobian_ab(st);
    return disc_to_direction(st);
}

float SpecularMapTable::pdf_half(const glm::vec3& h) const {
    if (!(integral_ > 0.0f) || !(h.z >= 0.0f)) return 0.0f;
    const glm::vec2 st = direction_to_disc(h);
    if (!(glm::dot(st, st) <= 1.0f)) return 0.0f;
    const glm::vec2 ab = disc_to_ab(st);
    const int W = grid_w_, H = grid_h_;
    const int col = std::clamp(int(ab.x * float(W)), 0, W - 1);
    const int row = std::clamp(int((1.0f - ab.y) * float(H)), 0, H - 1);
    const float pr = marginal_cdf_[size_t(row) + 1] - marginal_cdf_[size_t(row)];
    const float* cdf = &conditional_cdf_[size_t(row) * (W + 1)];
    const float pc = cdf[col + 1] - cdf[col];
    return pr * pc * float(W) * float(H) / disc_jacobian_ab(st);
}
}  // namespace matgraph::render
