// matgraph — render/shading.cpp: textures, the runtime Sobel normal, specular sampling tables, brdf_at.
#include "render/shading.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <new>

#include "render/bilinear.h"
#include "render/parabolic.h"
#include "render/tilt.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace matgraph::render {

namespace {

inline float finite_or_zero(float x) { return std::isfinite(x) ? x : 0.0f; }

inline float luminance(float r, float g, float b) {
    return 0.2126f * std::max(r, 0.0f) + 0.7152f * std::max(g, 0.0f) + 0.0722f * std::max(b, 0.0f);
}

template <bool Wrap>
inline void bilinear(const Texture& t, float u, float v, float* out) {
    const Footprint f = bilinear_footprint<Wrap>(t.width, t.height, finite_or_zero(u), finite_or_zero(v));
    bilinear_gather(t.pixels.data(), t.channels, f, out);
}

}  // namespace

void Texture::sample_wrap(float u, float v, float* out) const { bilinear<true>(*this, u, v, out); }

void Texture::sample_clamp(float u, float v, float* out) const { bilinear<false>(*this, u, v, out); }

Texture texture_from_map(const Map& map) {
    Texture t;
    if (map.image) {
        const auto& spec = map.image->spec();
        t.width = spec.width;
        t.height = spec.height;
        t.channels = spec.nchannels;
        t.pixels.resize(size_t(t.width) * t.height * t.channels);
        map.image->get_pixels(map.image->roi(), OIIO::TypeDesc::FLOAT, t.pixels.data());
    } else {
        t.width = t.height = 1;
        t.channels = std::max(1, int(map.constant.size()));
        t.pixels.assign(size_t(t.channels), 0.0f);
        std::copy(map.constant.begin(), map.constant.end(), t.pixels.begin());
    }
    for (float& p : t.pixels) p = finite_or_zero(p);
    return t;
}

Texture sobel_normal_texture(const Texture& h, float depth) {
    Texture n;
    n.width = h.width;
    n.height = h.height;
    n.channels = 3;
    n.pixels.assign(size_t(n.width) * n.height * 3, 0.0f);
    const int W = h.width, H = h.height;
    const size_t c = size_t(h.channels);
    // Wrapped neighbour columns, once: a modulo per tap made this the slowest part of a height edit.
    std::vector<int> col_left(static_cast<size_t>(W)), col_right(static_cast<size_t>(W));
    for (int x = 0; x < W; ++x) col_left[size_t(x)] = wrap_index(x - 1, W), col_right[size_t(x)] = wrap_index(x + 1, W);
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            const float* up = &h.pixels[size_t(wrap_index(y - 1, H)) * W * c];
            const float* mid = &h.pixels[size_t(y) * W * c];
            const float* down = &h.pixels[size_t(wrap_index(y + 1, H)) * W * c];
            float* o = &n.pixels[size_t(y) * W * 3];
            for (int x = 0; x < W; ++x) {
                const size_t l = size_t(col_left[size_t(x)]) * c, r = size_t(col_right[size_t(x)]) * c, m = size_t(x) * c;
                // Sobel / 8 = per-texel derivative; rows grow downwards while v grows upwards.
                const float sx = (up[r] + 2 * mid[r] + down[r]) - (up[l] + 2 * mid[l] + down[l]);
                const float sr = (down[l] + 2 * down[m] + down[r]) - (up[l] + 2 * up[m] + up[r]);
                const float dhdu = float(W) * sx / 8.0f;
                const float dhdv = -float(H) * sr / 8.0f;
                const glm::vec3 v = glm::normalize(glm::vec3(-depth * dhdu, -depth * dhdv, 1.0f));
                o[3 * x] = v.x, o[3 * x + 1] = v.y, o[3 * x + 2] = v.z;
            }
        }
    });
    return n;
}

// ---------------------------------------------------------------------------------------------------------
// SpecularMapTable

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
        lum[size_t(i)] = luminance(p[0], p[1], p[2]);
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

// ---------------------------------------------------------------------------------------------------------
// AlignedTexture

namespace {

// Storage of destroyed AlignedTextures, kept for the next one of the same size. An interactive session
// rebuilds the same derived textures every frame, and a fresh page costs a fault on first touch: measured,
// allocating and touching a new 4 MiB texture cost more than packing it.
class StoragePool {
public:
    float* take(size_t bytes) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            for (size_t i = 0; i < free_.size(); ++i)
                if (free_[i].first == bytes) {
                    float* p = free_[i].second;
                    held_ -= bytes;
                    free_.erase(free_.begin() + std::ptrdiff_t(i));
                    return p;
                }
        }
        return static_cast<float*>(std::aligned_alloc(64, bytes));
    }
    void give(float* p, size_t bytes) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (held_ + bytes > kMaxHeldBytes || free_.size() >= kMaxHeld) {
            std::free(p);
            return;
        }
        free_.emplace_back(bytes, p);
        held_ += bytes;
    }

private:
    static constexpr size_t kMaxHeldBytes = size_t(256) << 20, kMaxHeld = 8;
    std::mutex mutex_;
    std::vector<std::pair<size_t, float*>> free_;
    size_t held_ = 0;
};

StoragePool& storage_pool() {
    static StoragePool* pool = new StoragePool();  // never destroyed: textures may outlive static destruction
    return *pool;
}

}  // namespace

AlignedTexture::AlignedTexture(int width, int height, int channels)
    : width_(std::max(width, 1)), height_(std::max(height, 1)), channels_(std::max(channels, 1)) {
    const size_t texel_floats = size_t(width_) * size_t(height_) * size_t(channels_);
    const size_t bytes = ((texel_floats + 16) * sizeof(float) + 63) / 64 * 64;  // aligned_alloc: a multiple of 64
    data_ = std::unique_ptr<float[], Free>(storage_pool().take(bytes), Free{bytes});
    if (!data_) throw std::bad_alloc();
    std::fill(data_.get() + texel_floats, data_.get() + bytes / sizeof(float), 0.0f);
}

void AlignedTexture::Free::operator()(float* p) const { storage_pool().give(p, bytes); }

// ---------------------------------------------------------------------------------------------------------
// ShadingMaterial

namespace {

static_assert(7 + kMaxLobesPerPoint <= kSurfaceChannels, "index weights must fit the surface texel");

bool same_map(const Map& a, const Map& b) {
    if (a.image || b.image) return a.image == b.image;
    return a.constant == b.constant;
}

std::shared_ptr<const Texture> padded_normal(const Texture& height, float depth) {
    Texture n = sobel_normal_texture(height, depth);
    n.pad_for_vector_loads();
    return std::make_shared<const Texture>(std::move(n));
}

glm::ivec2 map_size(const Map& m) {
    if (!m.image) return {1, 1};
    return {m.image->spec().width, m.image->spec().height};
}

// Interleaves the Eq. 3 inputs of every texel. The spatial maps share one size or are constants (validated),
// so the surface takes the size of the first image among them.
std::shared_ptr<const Texture> pack_surface(const Material& m, bool pack_weights) {
    glm::ivec2 size(1, 1);
    for (const Map* map : {&m.diffuse, &m.specular_mask, &m.fresnel, &m.rotation, &m.index})
        if (map->image) {
            size = map_size(*map);
            break;
        }
    auto t = std::make_shared<Texture>();
    t->width = size.x, t->height = size.y, t->channels = kSurfaceChannels;
    const size_t texels = size_t(size.x) * size_t(size.y);
    t->pixels.assign(texels * kSurfaceChannels, 0.0f);
    float* out = t->pixels.data();
    // Writes channels [first, first + count) of every surface texel from a map (a constant fills them all).
    auto scatter = [&](const Map& map, int first, int count, auto&& transform) {
        const Texture src = texture_from_map(map);
        const bool constant = src.width == 1 && src.height == 1;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, texels, 4096), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                const float* p = &src.pixels[(constant ? 0 : i) * size_t(src.channels)];
                transform(p, src.channels, out + i * kSurfaceChannels + first, count);
            }
        });
    };
    auto copy = [](const float* p, int channels, float* o, int count) {
        for (int k = 0; k < count; ++k) o[k] = p[std::min(k, channels - 1)];
    };
    scatter(m.diffuse, 0, 3, copy);
    scatter(m.specular_mask, 3, 1, copy);
    scatter(m.fresnel, 4, 1, copy);
    // The rotation as (cos, sin): interpolates correctly across the 2*pi wrap.
    scatter(m.rotation, 5, 2, [](const float* p, int, float* o, int) {
        o[0] = std::cos(p[0]);
        o[1] = std::sin(p[0]);
    });
    if (pack_weights) {
        if (m.index.channels() > 0)
            scatter(m.index, 7, kMaxLobesPerPoint, [](const float* p, int channels, float* o, int count) {
                for (int k = 0; k < count; ++k) o[k] = k < channels ? p[k] : 0.0f;
            });
        else
            for (size_t i = 0; i < texels; ++i) out[i * kSurfaceChannels + 7] = 1.0f;  // K = 1, no index map
    }
    return t;
}

// surface (kSurfaceChannels) and normal (3) texel by texel; null when their sizes differ.
std::shared_ptr<const AlignedTexture> pack_surface_normal(const Texture& surface, const Texture& normal) {
    if (surface.width != normal.width || surface.height != normal.height || surface.channels != kSurfaceChannels ||
        normal.channels != 3)
        return nullptr;
    auto t = std::make_shared<AlignedTexture>(surface.width, surface.height, kSurfaceNormalChannels);
    const size_t texels = size_t(surface.width) * size_t(surface.height);
    float* out = t->data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, texels, 4096), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            float* o = out + i * kSurfaceNormalChannels;
            std::copy_n(&surface.pixels[i * kSurfaceChannels], kSurfaceChannels, o);
            std::copy_n(&normal.pixels[i * 3], 3, o + kSurfaceChannels);
            o[kSurfaceNormalChannels - 1] = 0.0f;
        }
    });
    return t;
}

// Every specular table's RGB texel by texel; null when there are none, too many, or their sizes differ.
std::shared_ptr<const AlignedTexture> pack_specular(const std::vector<std::shared_ptr<const SpecularMapTable>>& spec) {
    if (spec.empty() || spec.size() > size_t(kMaxLobesPerPoint)) return nullptr;
    const Texture& first = spec[0]->texture();
    for (const auto& t : spec)
        if (t->texture().width != first.width || t->texture().height != first.height || t->texture().channels != 3)
            return nullptr;
    auto t = std::make_shared<AlignedTexture>(first.width, first.height, kSpecularPackChannels);
    const size_t texels = size_t(first.width) * size_t(first.height);
    float* out = t->data();
    std::fill(out, out + texels * kSpecularPackChannels, 0.0f);  // the maps beyond K
    for (size_t k = 0; k < spec.size(); ++k) {
        const float* src = spec[k]->texture().pixels.data();
        for (size_t i = 0; i < texels; ++i) std::copy_n(src + i * 3, 3, out + i * kSpecularPackChannels + 3 * k);
    }
    return t;
}

}  // namespace

std::shared_ptr<const ShadingMaterial> ShadingMaterial::build(const Material& m, std::string& error) {
    return rebuild(nullptr, m, error);
}

std::shared_ptr<const ShadingMaterial> ShadingMaterial::rebuild(const ShadingMaterial* prev, const Material& m,
                                                                std::string& error) {
    const auto problems = m.validate(prev ? &prev->material_ : nullptr);
    if (!problems.empty()) {
        error = "invalid material: ";
        for (size_t i = 0; i < problems.size(); ++i) error += (i ? "; " : "") + problems[i];
        return nullptr;
    }
    std::shared_ptr<ShadingMaterial> s(new ShadingMaterial());
    s->material_ = m;
    const Material* pm = prev ? &prev->material_ : nullptr;
    if (pm && same_map(pm->height, m.height)) {
        s->height_ = prev->height_;
        s->normal_ = (pm->depth == m.depth) ? prev->normal_ : padded_normal(*s->height_, m.depth);
    } else {
        s->height_ = std::make_shared<const Texture>(texture_from_map(m.height));
        s->normal_ = padded_normal(*s->height_, m.depth);
    }
    const int K = int(m.specular_maps.size());
    const bool pack_weights = K <= kMaxLobesPerPoint;
    const bool surface_same = pm && int(pm->specular_maps.size()) == K && same_map(pm->diffuse, m.diffuse) &&
                              same_map(pm->specular_mask, m.specular_mask) && same_map(pm->fresnel, m.fresnel) &&
                              same_map(pm->rotation, m.rotation) && same_map(pm->index, m.index);
    s->surface_ = surface_same ? prev->surface_ : pack_surface(m, pack_weights);
    if (!pack_weights)
        s->index_ = (surface_same && prev->index_) ? prev->index_ : std::make_shared<const Texture>(texture_from_map(m.index));
    for (const Map& sm : m.specular_maps) {
        std::shared_ptr<const SpecularMapTable> reuse;
        if (pm)
            for (size_t k = 0; k < pm->specular_maps.size() && !reuse; ++k)
                if (same_map(pm->specular_maps[k], sm)) reuse = prev->spec_[k];
        s->spec_.push_back(reuse ? reuse : std::make_shared<const SpecularMapTable>(sm));
    }
    if (pm && prev->tilt_ && pm->tilt.points == m.tilt.points && pm->tilt.linear == m.tilt.linear)
        s->tilt_ = prev->tilt_;  // immutable: shared
    else
        s->tilt_ = std::make_shared<const TiltLut>(m.tilt);
    if (pack_weights) {
        const bool same = prev && prev->surface_ == s->surface_ && prev->normal_ == s->normal_;
        s->surface_normal_ = same ? prev->surface_normal_ : pack_surface_normal(*s->surface_, *s->normal_);
    }
    s->spec_pack_ = (prev && prev->spec_ == s->spec_) ? prev->spec_pack_ : pack_specular(s->spec_);
    return s;
}

void ShadingMaterial::fill_brdf(const float* c, float u, float v, Eq3Brdf& f) const {
    f.diffuse = glm::vec3(std::max(c[0], 0.f), std::max(c[1], 0.f), std::max(c[2], 0.f));
    f.mask = std::max(c[3], 0.0f);
    f.r0 = std::clamp(c[4], 0.0f, 1.0f);
    // Interpolated (cos, sin) renormalised; a cancelled pair means no rotation.
    const float l2 = c[5] * c[5] + c[6] * c[6];
    if (l2 > 1e-12f) {
        const float inv = 1.0f / std::sqrt(l2);
        f.rotation_cos = c[5] * inv, f.rotation_sin = c[6] * inv;
    }
    f.specular_scale = std::max(material_.specular_scale, 0.0f);
    f.tilt = (tilt_ && !tilt_->identity()) ? tilt_.get() : nullptr;

    const int K = int(spec_.size());
    float w[kMaxSpecularMaps];
    const float* weights = c + 7;
    if (index_) {
        index_->sample_wrap(u, v, w);
        weights = w;
    }
    // Keep the kMaxLobesPerPoint largest weights (insertion into a short sorted list: K is small).
    int n = 0;
    const int channels = index_ ? std::min(K, index_->channels) : K;
    for (int k = 0; k < channels; ++k) {
        const float wk = weights[k];
        if (!(wk > 0.0f)) continue;
        int pos = n < kMaxLobesPerPoint ? n : kMaxLobesPerPoint;
        while (pos > 0 && f.weights[size_t(pos - 1)] < wk) {
            if (pos < kMaxLobesPerPoint) {
                f.weights[size_t(pos)] = f.weights[size_t(pos - 1)];
                f.maps[size_t(pos)] = f.maps[size_t(pos - 1)];
            }
            --pos;
        }
        if (pos < kMaxLobesPerPoint) {
            f.weights[size_t(pos)] = wk;
            f.maps[size_t(pos)] = spec_[size_t(k)].get();
            if (n < kMaxLobesPerPoint) ++n;
        }
    }
    f.lobe_count = n;
}

namespace {
inline glm::vec3 unit_normal(const float* c) {
    const glm::vec3 n(c[0], c[1], c[2]);
    const float l2 = glm::dot(n, n);
    if (!(l2 > 1e-12f) || !(n.z > 0.0f)) return glm::vec3(0, 0, 1);
    return n / std::sqrt(l2);
}
}  // namespace

Eq3Brdf ShadingMaterial::brdf_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    float c[kSurfaceChannels];
    bilinear_gather<kSurfaceChannels>(surface_->pixels.data(),
                                      bilinear_footprint<true>(surface_->width, surface_->height, u, v), c);
    Eq3Brdf f;
    fill_brdf(c, u, v, f);
    return f;
}

SurfacePoint ShadingMaterial::surface_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    const Footprint fs = bilinear_footprint<true>(surface_->width, surface_->height, u, v);
    float c[kSurfaceChannels];
    bilinear_gather<kSurfaceChannels>(surface_->pixels.data(), fs, c);
    SurfacePoint p;
    fill_brdf(c, u, v, p.brdf);
    const bool same_grid = normal_->width == surface_->width && normal_->height == surface_->height;
    float n[3];
    bilinear_gather<3>(normal_->pixels.data(),
                       same_grid ? fs : bilinear_footprint<true>(normal_->width, normal_->height, u, v), n);
    p.normal = unit_normal(n);
    return p;
}

glm::vec3 ShadingMaterial::normal_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    float c[3];
    bilinear_gather<3>(normal_->pixels.data(), bilinear_footprint<true>(normal_->width, normal_->height, u, v), c);
    return unit_normal(c);
}

float ShadingMaterial::height_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    float c[1];
    height_->sample_wrap(u, v, c);
    return c[0];
}

}  // namespace matgraph::render

namespace matgraph::render {

Texture albedo_map(const ShadingMaterial& s, const glm::vec3& wo_tangent, int width, int height, int samples) {
    Texture out;
    out.width = std::max(width, 1), out.height = std::max(height, 1), out.channels = 1;
    out.pixels.assign(size_t(out.width) * out.height, 0.0f);
    tbb::parallel_for(0, out.height, [&](int y) {
        for (int x = 0; x < out.width; ++x) {
            // The cell centre in one tile of the texture (tiling undone).
            const glm::vec2 uv((x + 0.5f) / out.width / s.material().tiling_u,
                               (1.0f - (y + 0.5f) / out.height) / s.material().tiling_v);
            const glm::vec3 n = s.normal_at(uv);
            // Shading frame of the perturbed normal: T' = normalize(T - (T.N')N'), B' = N' x T'.
            const glm::vec3 t = glm::normalize(glm::vec3(1, 0, 0) - n.x * n);
            const glm::vec3 b = glm::cross(n, t);
            const glm::vec3 wo(glm::dot(wo_tangent, t), glm::dot(wo_tangent, b), glm::dot(wo_tangent, n));
            const glm::vec3 a = directional_albedo(s.brdf_at(uv), wo, samples);
            out.pixels[size_t(y) * out.width + x] = std::max({a.x, a.y, a.z});
        }
    });
    return out;
}

}  // namespace matgraph::render
