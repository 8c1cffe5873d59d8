// matgraph — render/trace/bsdf.cpp
#include "render/trace/bsdf.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/math.h"
#include "render/trace/lights.h"

namespace matgraph::render::trace {

glm::vec3 orthogonal_tangent(const glm::vec3& n, const glm::vec3& hint, float min_length) {
    glm::vec3 t = hint - n * glm::dot(n, hint);
    const float lt = glm::length(t);
    if (lt > min_length) return t / lt;
    glm::vec3 unused;
    make_frame(n, t, unused);
    return t;
}

void Bsdf::bend_normal(const glm::vec3& ns, const glm::vec3& ng_, const glm::vec3& wo) {
    ng = ng_;
    n = ns;
    bent = false;
    const float c = glm::dot(wo, n);
    if (c < kMinViewCos) {
        // The normal nearest ns with wo . n = kMinViewCos lies in the plane of wo and ns.
        glm::vec3 u = n - c * wo;
        const float lu = glm::length(u);
        glm::vec3 nb = ng;
        if (lu > 1e-6f) {
            u /= lu;
            nb = glm::normalize(kMinViewCos * wo + std::sqrt(1.f - kMinViewCos * kMinViewCos) * u);
        }
        // Only a normal on the geometric surface's side is a frame of that surface.
        n = glm::dot(nb, ng) > 0.f ? nb : ng;
        bent = true;
    }
}

void Bsdf::set_frame(const glm::vec3& ns, const glm::vec3& t_hint, const glm::vec3& b_hint,
                     const glm::vec3& ng_, const glm::vec3& wo) {
    bend_normal(ns, ng_, wo);
    const glm::vec3 tp = orthogonal_tangent(n, t_hint, 1e-6f);
    glm::vec3 bp = glm::cross(n, tp);
    if (glm::dot(bp, b_hint) < 0.f) bp = -bp;
    t = tp;
    b = bp;
}

void Bsdf::set_isotropic_frame(const glm::vec3& ns, const glm::vec3& ng_, const glm::vec3& wo) {
    bend_normal(ns, ng_, wo);
    make_frame(n, t, b);
}

glm::vec3 Bsdf::local_eval_cos(const glm::vec3& wo, const glm::vec3& wi) const {
    if (wo.z <= 0.f || wi.z <= 0.f) return glm::vec3(0.f);
    if (kind == Kind::eq3) return brdf.eval_cos(wo, wi);
    if (kind == Kind::ggx) return ggx.eval_cos(wo, wi);
    return diffuse * (std::min(wi.z, 1.f) * kInvPi);
}

float Bsdf::local_pdf(const glm::vec3& wo, const glm::vec3& wi) const {
    if (wo.z <= 0.f || wi.z <= 0.f) return 0.f;
    if (kind == Kind::eq3) return brdf.pdf(wo, wi);
    if (kind == Kind::ggx) return ggx.pdf(wo, wi);
    return std::min(wi.z, 1.f) * kInvPi;
}

// Lambert's f_cos' / albedo = pdf' (cosine sampling is exact), from the shading cosines alone: no local
// frame.
float Bsdf::lambert_pdf(const glm::vec3& wo, const glm::vec3& wi) const {
    if (glm::dot(wi, ng) <= 0.f || glm::dot(wo, n) <= 0.f) return 0.f;
    const float c = glm::dot(wi, n);
    float p = c > 0.f ? std::min(c, 1.f) : 0.f;
    if (fold) {
        const float cm = glm::dot(mirror(wi), n);
        if (cm > 0.f) p += std::min(cm, 1.f);
    }
    return p * kInvPi;
}

glm::vec3 Bsdf::eval_cos(const glm::vec3& wo, const glm::vec3& wi) const {
    if (lambert()) return diffuse * lambert_pdf(wo, wi);
    if (glm::dot(wi, ng) <= 0.f) return glm::vec3(0.f);
    const glm::vec3 lo = to_local(wo);
    glm::vec3 f = local_eval_cos(lo, to_local(wi));
    // The mirrored term is non-zero only in the wedge above ns and below ng.
    const glm::vec3 m = mirror(wi);
    if (fold && glm::dot(m, n) > 0.f) f += local_eval_cos(lo, to_local(m));
    return f;
}

float Bsdf::pdf(const glm::vec3& wo, const glm::vec3& wi) const {
    if (lambert()) return lambert_pdf(wo, wi);
    if (glm::dot(wi, ng) <= 0.f) return 0.f;
    const glm::vec3 lo = to_local(wo);
    float p = local_pdf(lo, to_local(wi));
    const glm::vec3 m = mirror(wi);
    if (fold && glm::dot(m, n) > 0.f) p += local_pdf(lo, to_local(m));
    return p;
}

bool Bsdf::sample(const glm::vec3& wo, const glm::vec2& u, float u_lobe, BsdfSample& out) const {
    glm::vec3 wl;
    std::optional<BrdfSample> s;
    if (kind != Kind::lambert) {
        const glm::vec3 lo = to_local(wo);
        if (lo.z <= 0.f) return false;
        s = kind == Kind::eq3 ? brdf.sample(lo, u, u_lobe) : ggx.sample(lo, u);
        if (!s || !(s->pdf > 0.f) || s->wi.z <= 0.f) return false;
        wl = s->wi;
    } else {
        if (glm::dot(wo, n) <= 0.f) return false;
        wl = sample_cosine_hemisphere(u);
        if (wl.z <= 0.f) return false;
    }
    glm::vec3 wi = glm::normalize(to_world(wl));
    const float cg = glm::dot(wi, ng);
    const bool mirrored = cg < 0.f;
    if (mirrored) {
        if (!fold) return false;
        wi = glm::normalize(mirror(wi));
    }
    if (!(std::abs(cg) > 1e-7f)) return false;  // on the geometric horizon: no light arrives there
    out.wi = wi;
    if (s && !mirrored && !(fold && glm::dot(mirror(wi), n) > 0.f)) {
        // Outside the wedge between the two horizons the folded BSDF is the shading-frame BRDF alone, and
        // its sampler has just evaluated both for this direction: evaluating them again cost a fifth of an
        // Eq. 3 vertex.
        out.pdf = s->pdf;
        out.f_cos = s->f_cos;
    } else {
        // Both terms of the folded BSDF for the final direction (whichever of the two was sampled).
        out.pdf = pdf(wo, wi);
        out.f_cos = lambert() ? diffuse * out.pdf : eval_cos(wo, wi);  // Lambert: f_cos' = albedo * pdf'
    }
    return out.pdf > 0.f && std::isfinite(out.pdf);
}

}  // namespace matgraph::render::trace
