// matgraph — render/ggx.h
// An isotropic GGX (Trowbridge-Reitz) microfacet reflector with the separable Smith shadowing term and no
// Fresnel: the BRDF of Cycles' Glossy BSDF node (distribution GGX, alpha = roughness^2), so that the path
// tracer and Cycles can render one glossy scene (bench_trace --scenes, veach). A small value type in the
// local shading frame (+z = normal), pbrt's shape: eval_cos, pdf, sample.
//
//   f(wo, wi) = color * D(h) * G1(wo) * G1(wi) / (4 cos(wo) cos(wi)),   h = normalize(wo + wi)
//
// Sampled from the distribution of visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible
// Normals"), whose pdf G1(wo) D(h) / (4 cos(wo)) leaves only G1(wi) in the sample weight.
#pragma once

#include <optional>

#include <glm/glm.hpp>

#include "render/brdf.h"

namespace matgraph::render {

struct GgxBrdf {
    /// The smallest alpha evaluated: below it D overflows float near the mirror direction.
    static constexpr float kMinAlpha = 1e-3f;

    glm::vec3 color{1.f};  ///< reflectance scale (Cycles' Color input), linear
    float alpha = 0.25f;   ///< GGX width, clamped to [kMinAlpha, 1] when used

    /// D(m): the normal distribution, normalised so that the integral of D(m) cos(m) over the hemisphere
    /// is 1.
    float distribution(const glm::vec3& m) const;
    /// G1(w): Smith's masking for direction w (w.z > 0), in (0, 1].
    float masking(const glm::vec3& w) const;
    /// f(wo, wi) * cos(wi); 0 unless both are above the surface.
    glm::vec3 eval_cos(const glm::vec3& wo, const glm::vec3& wi) const;
    /// Solid-angle density with which sample() produces wi (0 below the surface).
    float pdf(const glm::vec3& wo, const glm::vec3& wi) const;
    /// Reflects wo about a visible normal drawn from u in [0,1)^2. Empty when the reflection falls below the
    /// surface (the pdf() of the directions it can produce then integrates to less than 1).
    std::optional<BrdfSample> sample(const glm::vec3& wo, const glm::vec2& u) const;

  private:
    float width() const;
    float reflected_visible_normals(const glm::vec3& wo, const glm::vec3& wi) const;
};

}  // namespace matgraph::render
