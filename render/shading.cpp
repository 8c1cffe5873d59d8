// matgraph — render/shading.cpp: ShadingMaterial (build, incremental rebuild, per-point lookups). Its parts:
// texture.cpp, sobel_normal.cpp, specular_table.cpp, aligned_texture.cpp, shading_pack.cpp, albedo_map.cpp.
#include "render/shading.h"

#include <algorithm>
#include <cmath>

#include "render/bilinear.h"
#include "render/parabolic.h"
#include "render/shading_pack.h"
#include "render/tilt.h"

namespace matgraph::render {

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
    s->surface_ = surface_same ? prev->surface_ : pack::pack_surface(m, pack_weights);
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
        s->surface_normal_ = same ? prev->surface_normal_ : pack::pack_surface_normal(*s->surface_, *s->normal_);
    }
    s->spec_pack_ = (prev && prev->spec_ == s->spec_) ? prev->spec_pack_ : pack::pack_specular(s->spec_);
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
