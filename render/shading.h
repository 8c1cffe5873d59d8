// matgraph — render/shading.h
// A material compiled for shading (like an OCIO processor): float textures ready for bilinear wrapped lookup,
// the runtime Sobel normal, per-map sampling tables, the tilt LUT. Immutable and thread-safe once built;
// rebuilt only for what changed.
#pragma once

#include <memory>
#include <mutex>
#include <utility>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "render/brdf.h"
#include "render/material.h"

namespace matgraph::render {

class ShadingMaterial;

/// A plain float texture (row 0 = top, v up), channels interleaved; constant maps are 1x1.
struct Texture {
    int width = 1, height = 1, channels = 1;
    /// width * height * channels values, possibly followed by padding (see pad_for_vector_loads).
    std::vector<float> pixels;
    /// Appends zeros so that a 4-float vector load at the last texel stays inside the buffer.
    void pad_for_vector_loads() {
        pixels.resize(size_t(width) * size_t(height) * size_t(channels) + 4, 0.0f);
    }
    /// Bilinear lookup at (u, v) with wrap (tiling). Writes `channels` floats to out.
    void sample_wrap(float u, float v, float* out) const;
    /// Bilinear lookup at (u, v) clamped to the edge texels (no tiling). Writes `channels` floats to out.
    void sample_clamp(float u, float v, float* out) const;
    /// Nearest texel value, for tests.
    const float* texel(int x, int y) const { return &pixels[(size_t(y) * width + x) * channels]; }
};

/// A Eq. 3 shading point: the BRDF and the perturbed normal N' at one uv, from one bilinear footprint.
struct SurfacePoint {
    Eq3Brdf brdf;
    glm::vec3 normal{0.f, 0.f, 1.f};  ///< N' in tangent space (T=+u, B=+v, N=+z)
};

/// A specular colour map S_k over the parabolic disc, with a 2-D tabulated distribution for sampling
/// half vectors proportional to its luminance times the disc-to-solid-angle Jacobian.
class SpecularMapTable {
public:
    explicit SpecularMapTable(const Map& map);
    /// From a texture (3 channels, or 1 channel read as grey) — what the constructor above builds on.
    explicit SpecularMapTable(Texture tex);
    /// S_k at the half vector h (local frame, h.z >= 0), bilinear, clamped to the disc's edge.
    glm::vec3 lookup(const glm::vec3& h) const { return lookup_ab(disc_ab(h)); }
    /// The map's texture coordinates (a, b) of h (parabolic mapping, clamped to the disc): shared by every map.
    static glm::vec2 disc_ab(const glm::vec3& h);
    /// S_k at texture coordinates (a, b) from disc_ab, bilinear, clamped to the edge texels, never negative.
    glm::vec3 lookup_ab(const glm::vec2& ab) const;
    /// Samples a half vector; returns its solid-angle pdf in `pdf` (0 if the map is black).
    glm::vec3 sample_half(const glm::vec2& u, float& pdf) const;
    /// Solid-angle pdf of sample_half producing h.
    float pdf_half(const glm::vec3& h) const;
    /// The map as the design sheet draws it: lookup() at the centre of each pixel of a size x size square over
    /// the disc (RGB, row 0 on top; black outside the disc). Computed once per size and kept: the table is
    /// immutable, and the sheet redraws the same discs every frame.
    std::shared_ptr<const std::vector<float>> disc_image(int size) const;
    /// Integral of luminance(S_k(h)) over the hemisphere of h (for lobe selection).
    float luminance_integral() const { return integral_; }
    const Texture& texture() const { return tex_; }

private:
    void build_tables();
    Texture tex_;
    mutable std::mutex disc_mutex_;
    mutable std::vector<std::pair<int, std::shared_ptr<const std::vector<float>>>> discs_;
    // Sampling grid = texels of tex_. marginal_cdf_: grid_h_+1 entries over rows (row 0 = top, b near 1);
    // conditional_cdf_: grid_h_ rows of grid_w_+1 entries over columns.
    std::vector<float> marginal_cdf_, conditional_cdf_;
    float integral_ = 0.f;
    int grid_w_ = 0, grid_h_ = 0;
};

/// Diagnostic: the largest RGB channel of the directional albedo (directional_albedo in brdf.h) for the
/// view direction `wo` (tangent space, before the normal perturbation) at the centre of each of width x height
/// cells of one tile. Values above 1 mark where the painted material reflects more light than arrives.
/// Rows in parallel; identical results for any thread count.
Texture albedo_map(const ShadingMaterial& s, const glm::vec3& wo, int width, int height, int samples = 16);

/// The runtime normal of SPEC section 3 (3x3 Sobel / 8, per texture width, wrap borders):
/// n = normalize(-depth * W * sx / 8, +depth * H * sy_rows / 8, 1). Returns a 3-channel texture of the
/// height's size; a 1x1 (constant) height gives (0, 0, 1).
Texture sobel_normal_texture(const Texture& height, float depth);

/// A map (image or constant) as a float texture; constants become 1x1.
Texture texture_from_map(const Map& map);

/// Channels of ShadingMaterial::surface_texture(), in this order: diffuse R, G, B (linear), specular mask, r0,
/// cos and sin of the rotation, the kMaxLobesPerPoint index weights w_0.. (when the material has at most
/// that many specular maps; 0 beyond K), one unused.
inline constexpr int kSurfaceChannels = 12;

/// Channels of ShadingMaterial::surface_normal_texture(): the kSurfaceChannels of surface_texture(), then the
/// runtime normal's x, y, z, then one unused. 64 bytes: one cache line per texel.
inline constexpr int kSurfaceNormalChannels = 16;
/// Channels of ShadingMaterial::specular_pack_texture(): R, G, B of specular map k at 3k, zeros beyond K.
inline constexpr int kSpecularPackChannels = 3 * kMaxLobesPerPoint;

/// A float texture whose storage starts on a 64-byte boundary and ends with at least 16 floats of zero
/// padding, so that batched kernels may read whole vectors at any texel. Built once, never copied.
class AlignedTexture {
public:
    /// The texels' values are unspecified until written (storage is recycled: see the constructor's
    /// definition); the builder writes every channel of every texel.
    AlignedTexture(int width, int height, int channels);
    AlignedTexture(const AlignedTexture&) = delete;
    AlignedTexture& operator=(const AlignedTexture&) = delete;
    int width() const { return width_; }
    int height() const { return height_; }
    int channels() const { return channels_; }
    const float* data() const { return data_.get(); }
    float* data() { return data_.get(); }
    /// The channels of texel (x, y).
    const float* texel(int x, int y) const { return data() + (size_t(y) * size_t(width_) + size_t(x)) * size_t(channels_); }

private:
    struct Free {
        size_t bytes;  // no default initialiser: it would keep unique_ptr from default-constructing a Free here
        void operator()(float* p) const;
    };
    int width_, height_, channels_;
    std::unique_ptr<float[], Free> data_;
};

/// Everything shading needs from a Material.
class ShadingMaterial {
public:
    /// Compiles `m`. False with a message (naming the map) when the material is invalid.
    static std::shared_ptr<const ShadingMaterial> build(const Material& m, std::string& error);
    /// Like build(), but copies from `previous` (may be null) whatever did not change instead of recomputing
    /// it: a specular table whose map is the same image (pointer) or the same constant, the normal texture
    /// when height and depth are unchanged, the tilt LUT when the curve is unchanged. For interactive editing
    /// where one map changes per frame.
    static std::shared_ptr<const ShadingMaterial> rebuild(const ShadingMaterial* previous, const Material& m,
                                                          std::string& error);

    /// Eq. 3 at texture coordinate uv (tiling applied). The BRDF points into this object's tables, so it must
    /// not outlive it.
    Eq3Brdf brdf_at(const glm::vec2& uv) const;
    /// brdf_at(uv) and normal_at(uv) together, sharing the texel footprint (what every shading loop wants).
    SurfacePoint surface_at(const glm::vec2& uv) const;
    /// Perturbed normal N' (tangent space: T=+u, B=+v, N=+z) from the runtime Sobel normal.
    glm::vec3 normal_at(const glm::vec2& uv) const;
    /// Height in 0..1 at uv.
    float height_at(const glm::vec2& uv) const;

    const Material& material() const { return material_; }
    const Texture& normal_texture() const { return *normal_; }
    /// The per-texel Eq. 3 inputs interleaved (layout at kSurfaceChannels), for batched shading kernels.
    const Texture& surface_texture() const { return *surface_; }
    /// True when surface_texture() carries the index weights (K <= kMaxLobesPerPoint).
    bool surface_has_weights() const { return index_ == nullptr; }
    const TiltLut* tilt() const { return tilt_.get(); }
    const std::vector<std::shared_ptr<const SpecularMapTable>>& specular_tables() const { return spec_; }
    /// surface_texture() and normal_texture() interleaved (kSurfaceNormalChannels), for batched kernels that read
    /// both at one footprint. Null when the two differ in size (a height map of another size than the other
    /// maps, or constant where they are not) or when the surface carries no index weights.
    const AlignedTexture* surface_normal_texture() const { return surface_normal_.get(); }
    /// The specular tables' textures interleaved (kSpecularPackChannels), for batched kernels that look up
    /// every map at one footprint. Null when K is 0 or above kMaxLobesPerPoint, or the maps differ in size.
    const AlignedTexture* specular_pack_texture() const { return spec_pack_.get(); }

private:
    ShadingMaterial() = default;
    void fill_brdf(const float* surface, float u, float v, Eq3Brdf& f) const;
    Material material_;
    // Immutable once built, so rebuild() shares rather than copies whatever did not change.
    std::shared_ptr<const Texture> height_, normal_;
    // The per-texel inputs of Eq. 3 interleaved (kSurfaceChannels floats: diffuse RGB, mask, r0, cos and sin
    // of the rotation, up to kMaxLobesPerPoint index weights) so that one bilinear footprint reads them all.
    std::shared_ptr<const Texture> surface_;
    std::shared_ptr<const Texture> index_;  // only when K > kMaxLobesPerPoint (weights do not fit the surface)
    std::vector<std::shared_ptr<const SpecularMapTable>> spec_;
    std::shared_ptr<const TiltLut> tilt_;
    // Derived from the above for batched kernels; rebuilt only when what they interleave changes.
    std::shared_ptr<const AlignedTexture> surface_normal_, spec_pack_;
};

}  // namespace matgraph::render
