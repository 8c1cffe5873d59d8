// matgraph — render/trace/bsdf.cpp
#include "render/trace/bsdf.h"

#include <algorithm>
#include <cmath>

#include "core/math.h"
#include "render/trace/lights.h"

namespace matgraph::render::trace {

namespace {

// sin and cos of |x| <= pi/4 from their Taylor series to x^9 and x^10: the first terms left out are below
// 2e-9, under float's rounding. The concentric map's angles never leave that range, and libm's sincosf
// was a sixth of the cost of a Lambert sample.
void sincos_quarter(float x, float& s, float& c) {
    const float x2 = x * x;
    s = x * (1.f + x2 * (-1.f / 6.f + x2 * (1.f / 120.f + x2 * (-1.f / 5040.f + x2 * (1.f / 362880.f)))));
    c = 1.f + x2 * (-0.5f +
                    x2 * (1.f / 24.f + x2 * (-1.f / 720.f + x2 * (1.f / 40320.f + x2 * (-1.f / 3628800.f)))));
}

}  // namespace

glm::vec3 sample_cosine_hemisphere(const glm::vec2& u) {
    const float a = 2.f * u.x - 1.f, c = 2.f * u.y - 1.f;
    float x = 0.f, y = 0.f;
    if (a == 0.f && c == 0.f) return {0.f, 0.f, 1.f};
    float s, co;
    if (std::abs(a) > std::abs(c)) {
        sincos_quarter((kPi / 4.f) * (c / a), s, co);  // phi = pi/4 c/a
        x = a * co;
        y = a * s;
    } else {
        sincos_quarter((kPi / 4.f) * (a / c), s, co);  // phi = pi/2 - pi/4 a/c: cos and sin swap
        x = c * s;
        y = c * co;
    }
    return {x, y, std::sqrt(std::max(0.f, 1.f - x * x - y * y))};
}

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
    if (kind != Kind::lambert) {
        const glm::vec3 lo = to_local(wo);
        if (lo.z <= 0.f) return false;
        const auto s = kind == Kind::eq3 ? brdf.sample(lo, u, u_lobe) : ggx.sample(lo, u);
        if (!s || !(s->pdf > 0.f) || s->wi.z <= 0.f) return false;
        wl = s->wi;
    } else {
        if (glm::dot(wo, n) <= 0.f) return false;
        wl = sample_cosine_hemisphere(u);
        if (wl.z <= 0.f) return false;
    }
    glm::vec3 wi = glm::normalize(to_world(wl));
    const float cg = glm::dot(wi, ng);
    if (cg < 0.f) {
        if (!fold) return false;
        wi = glm::normalize(mirror(wi));
    }
    if (!(std::abs(cg) > 1e-7f)) return false;  // on the geometric horizon: no light arrives there
    // Both terms of the folded BSDF for the final direction (whichever of the two was sampled).
    out.wi = wi;
    out.pdf = pdf(wo, wi);
    out.f_cos = lambert() ? diffuse * out.pdf : eval_cos(wo, wi);  // Lambert: f_cos' = albedo * pdf'
    return out.pdf > 0.f && std::isfinite(out.pdf);
}

}  // namespace matgraph::render::trace
