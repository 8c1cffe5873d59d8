// matgraph — render/trace/bsdf.h
// The BSDF at one shading point of the path tracer (Eq. 3 for the paper's materials, Lambert for plain
// colours, GGX for glossy ones) and its treatment of shading normals.
//
// An interpolated or mapped shading normal ns differs from the true (geometric) normal ng, so the shading
// hemisphere (where the BRDF is defined) and the geometric one (where light can come from, for a surface
// seen from outside) disagree in two wedges. Two rules make that consistent for every BSDF:
//
// 1. The viewer is kept above the shading horizon: where wo . ns < kMinViewCos (a silhouette of a smooth
//    low-poly mesh, a strong normal map), ns is bent towards wo, to the nearest normal with
//    wo . ns = kMinViewCos (the idea of Cycles' ensure_valid_reflection and pbrt's two-sided frames). Without
//    it those first hits reflect nothing and silhouettes come out dark.
// 2. Directions are folded into the geometric hemisphere: light only arrives from above ng, and a direction
//    w the shading-frame BRDF would send below ng is mirrored in the geometric tangent plane,
//    m(w) = w - 2 (w . ng) ng. The BSDF used by the tracer is, for wi above ng,
//        f_cos'(wo, wi) = f_cos(wo, wi) + f_cos(wo, m(wi)),   pdf'(wo, wi) = pdf(wo, wi) + pdf(wo, m(wi)),
//    with f_cos = f * max(0, wi . ns) (the shading cosine: Veach's shading-normal BSDF for radiance
//    transport). A sample below ng is mirrored instead of dropped, so the folded BSDF reflects exactly what
//    the shading-frame BRDF does: a Lambert surface under a uniform sky returns albedo * sky at every pixel,
//    silhouettes included. Next-event estimation and BSDF sampling use the same f_cos' and pdf', so MIS
//    stays consistent. Veach's adjoint correction (|wo . ns| / |wo . ng|) belongs to importance transport
//    (light tracing); this tracer only transports radiance from the camera, where it does not apply.
#pragma once

#include <glm/glm.hpp>

#include "render/brdf.h"
#include "render/ggx.h"

namespace matgraph::render::trace {

/// A sampled direction of the folded BSDF (world space).
struct BsdfSample {
    glm::vec3 wi{0.f};     ///< unit, above the geometric surface
    glm::vec3 f_cos{0.f};  ///< f_cos'(wo, wi)
    float pdf = 0.f;       ///< pdf'(wo, wi), solid angle
};

/// The BSDF at one point: a shading frame (t, b, n), the geometric normal ng on the viewer's side, and
/// Eq. 3, Lambert or GGX. All directions are world space and point away from the surface.
struct Bsdf {
    enum class Kind { lambert, eq3, ggx };
    /// The smallest cosine between the viewer and the shading normal (rule 1 above).
    static constexpr float kMinViewCos = 0.02f;

    glm::vec3 t{1, 0, 0}, b{0, 1, 0}, n{0, 0, 1};  ///< shading frame (n bent towards the viewer if needed)
    glm::vec3 ng{0, 0, 1};                         ///< geometric normal, wo . ng > 0
    Kind kind = Kind::lambert;
    Eq3Brdf brdf;            ///< when kind == eq3
    glm::vec3 diffuse{0.f};  ///< Lambert albedo (when kind == lambert)
    GgxBrdf ggx;             ///< when kind == ggx
    bool bent = false;       ///< n was bent towards the viewer
    /// Rule 2 on (the tracer's default). Off: a direction below ng is dropped (sample() fails, the mirrored
    /// terms are left out), as renderers without the fold do; RenderOptions::fold_below_surface.
    bool fold = true;

    /// Sets the frame from a shading normal `ns` (on ng's side), a tangent hint (projected onto the final
    /// normal; `b` follows `b_hint`'s side, so phi grows from +u to +v whatever the handedness), the
    /// geometric normal `ng_` and the viewer direction `wo` (wo . ng_ > 0). Applies rule 1.
    void set_frame(const glm::vec3& ns, const glm::vec3& t_hint, const glm::vec3& b_hint,
                   const glm::vec3& ng_, const glm::vec3& wo);
    /// The same for a BSDF that does not turn about n (Lambert, isotropic GGX): any tangent will do, so
    /// none is interpolated; t and b are an orthonormal basis about the final normal.
    void set_isotropic_frame(const glm::vec3& ns, const glm::vec3& ng_, const glm::vec3& wo);

    /// f_cos'(wo, wi); 0 when wi is not above the geometric surface.
    glm::vec3 eval_cos(const glm::vec3& wo, const glm::vec3& wi) const;
    /// pdf'(wo, wi), the solid-angle density with which sample() produces wi.
    float pdf(const glm::vec3& wo, const glm::vec3& wi) const;
    /// Samples wi from the shading-frame BRDF and folds it above ng. False when the BRDF sampler fails.
    bool sample(const glm::vec3& wo, const glm::vec2& u, float u_lobe, BsdfSample& out) const;

    /// The mirror image of w in the geometric tangent plane.
    glm::vec3 mirror(const glm::vec3& w) const { return w - 2.f * glm::dot(w, ng) * ng; }
    glm::vec3 to_local(const glm::vec3& w) const { return {glm::dot(w, t), glm::dot(w, b), glm::dot(w, n)}; }
    glm::vec3 to_world(const glm::vec3& w) const { return t * w.x + b * w.y + n * w.z; }
    /// The first-hit albedo AOV.
    glm::vec3 albedo() const {
        return kind == Kind::eq3 ? brdf.diffuse : kind == Kind::ggx ? ggx.color : diffuse;
    }
    bool lambert() const { return kind == Kind::lambert; }

    /// The shading-frame BRDF times max(0, cos) and its sampling pdf (local directions; 0 below either
    /// shading horizon), before folding.
    glm::vec3 local_eval_cos(const glm::vec3& wo, const glm::vec3& wi) const;
    float local_pdf(const glm::vec3& wo, const glm::vec3& wi) const;

  private:
    void bend_normal(const glm::vec3& ns, const glm::vec3& ng_, const glm::vec3& wo);  ///< rule 1
    float lambert_pdf(const glm::vec3& wo, const glm::vec3& wi) const;
};

/// `hint` made orthogonal to the unit vector n and normalised; where it is within `min_length` of parallel
/// to n, any unit vector orthogonal to n.
glm::vec3 orthogonal_tangent(const glm::vec3& n, const glm::vec3& hint, float min_length);

/// The cosine-weighted sampler every BSDF here uses (render/brdf.h).
using matgraph::render::sample_cosine_hemisphere;

}  // namespace matgraph::render::trace
