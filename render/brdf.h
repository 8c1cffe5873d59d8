// matgraph — render/brdf.h
// The paper's Eq. 3 (SPEC section 4) as a small value type in the local shading frame (pbrt's shape):
// z = perturbed normal N', x = tangent T', y = bitangent B'. Directions point away from the surface.
// Built per shading point by ShadingMaterial::brdf_at(uv); one implementation serves the previews and the
// path tracer.
#pragma once

#include <array>
#include <optional>

#include <glm/glm.hpp>

namespace matgraph::render {

class SpecularMapTable;  // a specular colour map ready for lookup and importance sampling (shading.h)
class TiltLut;           // the tilt curve as a LUT with its inverse (tilt.h)

/// Most specular colour maps one shading point blends (index weights beyond are dropped, largest kept).
inline constexpr int kMaxLobesPerPoint = 4;

/// One sampled direction.
struct BrdfSample {
    glm::vec3 wi{0.f};       ///< sampled incident (light) direction, local frame
    glm::vec3 f_cos{0.f};    ///< f(wo, wi) * max(cos(wi), 0)
    float pdf = 0.f;         ///< solid-angle pdf of wi under the full mixture (diffuse + specular)
    bool from_specular = false;
};

/// Eq. 3 at one surface point.
struct Eq3Brdf {
    glm::vec3 diffuse{0.f};      ///< C_d, linear
    float mask = 0.f;            ///< C_mask
    float r0 = 0.f;              ///< Fresnel at normal incidence
    float rotation_cos = 1.f;    ///< cos(delta_phi): the rotation is kept as a unit (cos, sin) pair
    float rotation_sin = 0.f;    ///< sin(delta_phi)
    float specular_scale = 1.f;
    int lobe_count = 0;
    std::array<float, kMaxLobesPerPoint> weights{};              ///< w_k (sum <= 1)
    std::array<const SpecularMapTable*, kMaxLobesPerPoint> maps{};  ///< S_k
    const TiltLut* tilt = nullptr;  ///< nullptr = identity

    /// Sets delta_phi (radians).
    void set_rotation(float radians);
    /// delta_phi in (-pi, pi].
    float rotation() const;

    /// f(wo, wi) (RGB). 0 below either horizon for the specular term; never NaN.
    glm::vec3 eval(const glm::vec3& wo, const glm::vec3& wi) const;
    /// f(wo, wi) * max(wi.z, 0), computed without dividing 0 by 0 (f*a is bounded: a/(a+b-ab) <= 1).
    glm::vec3 eval_cos(const glm::vec3& wo, const glm::vec3& wi) const;
    /// Samples wi: lobe chosen by estimated albedo; diffuse by cosine; specular by the tabulated distribution
    /// of the chosen S_k over the disc, through rotation and tilt, then reflected. `u` are uniform in [0,1).
    std::optional<BrdfSample> sample(const glm::vec3& wo, const glm::vec2& u, float u_lobe) const;
    /// Solid-angle pdf of sample() producing wi.
    float pdf(const glm::vec3& wo, const glm::vec3& wi) const;
    /// The probability sample() takes the specular branch from wo: the specular term's estimated share of
    /// the albedo, clamped to [0.05, 0.95] where both terms are present.
    float specular_probability(const glm::vec3& wo) const;

    /// The specular term only (everything after C_d/pi), times cos(wi); for tests and diagnostics.
    glm::vec3 specular_cos(const glm::vec3& wo, const glm::vec3& wi) const;
};

/// Directional albedo: the integral of eval_cos(wo, wi) over the hemisphere of wi, estimated with n x n
/// stratified, deterministic samples of sample() (a radical inverse picks the lobe). A diagnostic for
/// "albedo > 1": energy is not normalised (SPEC 4), so a painted material may reflect more than arrives.
glm::vec3 directional_albedo(const Eq3Brdf& f, const glm::vec3& wo, int n = 32);

/// A cosine-weighted direction about +z from u in [0,1)^2 (Shirley-Chiu concentric disc, lifted to the
/// hemisphere); pdf = z / pi. The diffuse sampler of every BSDF (Eq. 3's diffuse term, Lambert).
glm::vec3 sample_cosine_hemisphere(const glm::vec2& u);

}  // namespace matgraph::render
