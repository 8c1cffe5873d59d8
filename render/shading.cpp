// matgraph — render/shading.cpp: textures, the runtime Sobel normal, specular sampling tables, brdf_at.
#include "render/shading.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "render/parabolic.h"
#include "render/tilt.h"

#include <tbb/parallel_for.h>

namespace matgraph::render {

namespace {

inline float finite_or_zero(float x) { return std::isfinite(x) ? x : 0.0f; }

inline int wrap_index(int i, int n) {
    const int r = i % n;
    return r < 0 ? r + n : r;
}

inline float luminance(float r, float g, float b) {
    return 0.2126f * std::max(r, 0.0f) + 0.7152f * std::max(g, 0.0f) + 0.0722f * std::max(b, 0.0f);
}

// Bilinear filter, wrapped (tiling) or clamped to the edge texels. Division-free: this is the inner loop of
// every lookup.
template <bool Wrap>
inline void bilinear(const Texture& t, float u, float v, float* out) {
    const int c = t.channels;
    if (t.width == 1 && t.height == 1) {
        for (int k = 0; k < c; ++k) out[k] = t.pixels[size_t(k)];
        return;
    }
    u = finite_or_zero(u), v = finite_or_zero(v);
    if constexpr (Wrap) {
        u -= std::floor(u);  // [0, 1]; 1 only by rounding, handled by the index wrap below
        v -= std::floor(v);
    } else {
        u = std::clamp(u, 0.0f, 1.0f);
        v = std::clamp(v, 0.0f, 1.0f);
    }
    // Texel centres at u = (i + 0.5) / W, v = 1 - (j + 0.5) / H (SPEC section 1).
    const float x = u * float(t.width) - 0.5f;
    const float y = (1.0f - v) * float(t.height) - 0.5f;
    const float xf = std::floor(x), yf = std::floor(y);
    const float fx = x - xf, fy = y - yf;
    int xa = int(xf), ya = int(yf), xb = xa + 1, yb = ya + 1;  // xa in [-1, W], ya in [-1, H]
    const int W = t.width, H = t.height;
    if constexpr (Wrap) {
        xa = xa < 0 ? xa + W : (xa >= W ? xa - W : xa);
        xb = xb < 0 ? xb + W : (xb >= W ? xb - W : xb);
        ya = ya < 0 ? ya + H : (ya >= H ? ya - H : ya);
        yb = yb < 0 ? yb + H : (yb >= H ? yb - H : yb);
    } else {
        xa = std::clamp(xa, 0, W - 1), xb = std::clamp(xb, 0, W - 1);
        ya = std::clamp(ya, 0, H - 1), yb = std::clamp(yb, 0, H - 1);
    }
    const float* p00 = &t.pixels[(size_t(ya) * W + xa) * c];
    const float* p10 = &t.pixels[(size_t(ya) * W + xb) * c];
    const float* p01 = &t.pixels[(size_t(yb) * W + xa) * c];
    const float* p11 = &t.pixels[(size_t(yb) * W + xb) * c];
    const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
    for (int k = 0; k < c; ++k) out[k] = w00 * p00[k] + w10 * p10[k] + w01 * p01[k] + w11 * p11[k];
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
    const int W = h.width, H = h.height, c = h.channels;
    auto at = [&](int x, int y) { return h.pixels[(size_t(wrap_index(y, H)) * W + wrap_index(x, W)) * c]; };
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            // Sobel / 8 = per-texel derivative; rows grow downwards while v grows upwards.
            const float sx = (at(x + 1, y - 1) + 2 * at(x + 1, y) + at(x + 1, y + 1)) -
                             (at(x - 1, y - 1) + 2 * at(x - 1, y) + at(x - 1, y + 1));
            const float sr = (at(x - 1, y + 1) + 2 * at(x, y + 1) + at(x + 1, y + 1)) -
                             (at(x - 1, y - 1) + 2 * at(x, y - 1) + at(x + 1, y - 1));
            const float dhdu = float(W) * sx / 8.0f;
            const float dhdv = -float(H) * sr / 8.0f;
            glm::vec3 v(-depth * dhdu, -depth * dhdv, 1.0f);
            v = glm::normalize(v);
            float* o = &n.pixels[(size_t(y) * W + x) * 3];
            o[0] = v.x, o[1] = v.y, o[2] = v.z;
        }
    }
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

glm::vec3 SpecularMapTable::lookup(const glm::vec3& h) const {
    glm::vec2 st = direction_to_disc(h);
    const float r2 = glm::dot(st, st);
    if (!(r2 <= 1.0f)) st = (r2 > 0.0f && std::isfinite(r2)) ? st / std::sqrt(r2) : glm::vec2(0.0f);
    const glm::vec2 ab = disc_to_ab(st);
    float out[3];
    tex_.sample_clamp(ab.x, ab.y, out);
    return glm::vec3(std::max(out[0], 0.0f), std::max(out[1], 0.0f), std::max(out[2], 0.0f));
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
// ShadingMaterial

namespace {
bool same_map(const Map& a, const Map& b) {
    if (a.image || b.image) return a.image == b.image;
    return a.constant == b.constant;
}
}  // namespace

std::shared_ptr<const ShadingMaterial> ShadingMaterial::build(const Material& m, std::string& error) {
    return rebuild(nullptr, m, error);
}

std::shared_ptr<const ShadingMaterial> ShadingMaterial::rebuild(const ShadingMaterial* prev, const Material& m,
                                                                std::string& error) {
    const auto problems = m.validate();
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
        s->normal_ = (pm->depth == m.depth) ? prev->normal_ : sobel_normal_texture(s->height_, m.depth);
    } else {
        s->height_ = texture_from_map(m.height);
        s->normal_ = sobel_normal_texture(s->height_, m.depth);
    }
    s->diffuse_ = (pm && same_map(pm->diffuse, m.diffuse)) ? prev->diffuse_ : texture_from_map(m.diffuse);
    s->mask_ = (pm && same_map(pm->specular_mask, m.specular_mask)) ? prev->mask_ : texture_from_map(m.specular_mask);
    s->fresnel_ = (pm && same_map(pm->fresnel, m.fresnel)) ? prev->fresnel_ : texture_from_map(m.fresnel);
    if (m.index.channels() > 0)
        s->index_ = (pm && same_map(pm->index, m.index)) ? prev->index_ : texture_from_map(m.index);
    else
        s->index_ = Texture{1, 1, 1, {1.0f}};
    if (pm && same_map(pm->rotation, m.rotation)) {
        s->rotation_cos_sin_ = prev->rotation_cos_sin_;
    } else {
        const Texture rot = texture_from_map(m.rotation);
        Texture& cs = s->rotation_cos_sin_;
        cs.width = rot.width, cs.height = rot.height, cs.channels = 2;
        cs.pixels.resize(size_t(rot.width) * rot.height * 2);
        for (size_t i = 0; i < size_t(rot.width) * rot.height; ++i) {
            const float a = rot.pixels[i * size_t(rot.channels)];
            cs.pixels[2 * i] = std::cos(a);
            cs.pixels[2 * i + 1] = std::sin(a);
        }
    }
    for (const Map& sm : m.specular_maps) {
        const SpecularMapTable* reuse = nullptr;
        if (pm)
            for (size_t k = 0; k < pm->specular_maps.size() && !reuse; ++k)
                if (same_map(pm->specular_maps[k], sm)) reuse = prev->spec_[k].get();
        s->spec_.push_back(reuse ? std::make_unique<SpecularMapTable>(*reuse) : std::make_unique<SpecularMapTable>(sm));
    }
    if (pm && prev->tilt_ && pm->tilt.points == m.tilt.points && pm->tilt.linear == m.tilt.linear)
        s->tilt_ = prev->tilt_;  // immutable: shared
    else
        s->tilt_ = std::make_shared<const TiltLut>(m.tilt);
    return s;
}

Eq3Brdf ShadingMaterial::brdf_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    Eq3Brdf f;
    float c[3];
    diffuse_.sample_wrap(u, v, c);
    f.diffuse = glm::vec3(std::max(c[0], 0.f), std::max(c[1], 0.f), std::max(c[2], 0.f));
    mask_.sample_wrap(u, v, c);
    f.mask = std::max(c[0], 0.0f);
    fresnel_.sample_wrap(u, v, c);
    f.r0 = std::clamp(c[0], 0.0f, 1.0f);
    rotation_cos_sin_.sample_wrap(u, v, c);
    // (cos, sin) interpolate correctly across the 2*pi wrap; a cancelled pair means no rotation.
    f.rotation = (c[0] * c[0] + c[1] * c[1] > 1e-12f) ? std::atan2(c[1], c[0]) : 0.0f;
    f.specular_scale = std::max(material_.specular_scale, 0.0f);
    f.tilt = (tilt_ && !tilt_->identity()) ? tilt_.get() : nullptr;

    const int K = int(spec_.size());
    if (K == 1 && index_.width == 1 && index_.height == 1 && index_.channels == 1 && index_.pixels[0] == 1.0f) {
        f.lobe_count = 1;
        f.weights[0] = 1.0f;
        f.maps[0] = spec_[0].get();
        return f;
    }
    float w[kMaxSpecularMaps];
    index_.sample_wrap(u, v, w);
    // Keep the kMaxLobesPerPoint largest weights (insertion into a short sorted list: K is small).
    int n = 0;
    for (int k = 0; k < std::min(K, index_.channels); ++k) {
        const float wk = w[k];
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
    return f;
}

glm::vec3 ShadingMaterial::normal_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    float c[3];
    normal_.sample_wrap(u, v, c);
    glm::vec3 n(c[0], c[1], c[2]);
    const float l2 = glm::dot(n, n);
    if (!(l2 > 1e-12f) || !(n.z > 0.0f)) return glm::vec3(0, 0, 1);
    return n / std::sqrt(l2);
}

float ShadingMaterial::height_at(const glm::vec2& uv) const {
    const float u = finite_or_zero(uv.x) * material_.tiling_u, v = finite_or_zero(uv.y) * material_.tiling_v;
    float c[1];
    height_.sample_wrap(u, v, c);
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
