// matgraph — render/ggx.cpp
#include "render/ggx.h"

#include <algorithm>
#include <cmath>

#include "core/math.h"

namespace matgraph::render {

float GgxBrdf::width() const {
    return std::clamp(alpha, kMinAlpha, 1.f);
}

float GgxBrdf::distribution(const glm::vec3& m) const {
    if (m.z <= 0.f) return 0.f;
    const float a2 = width() * width(), c2 = m.z * m.z;
    const float d = c2 * (a2 - 1.f) + 1.f;
    return a2 / (kPi * d * d);
}

float GgxBrdf::masking(const glm::vec3& w) const {
    if (w.z <= 0.f) return 0.f;
    const float c2 = std::min(w.z * w.z, 1.f), a2 = width() * width();
    // 1 / (1 + Lambda(w)), Lambda = (sqrt(1 + a^2 tan^2) - 1) / 2, written without tan (no 0/0 at grazing).
    return 2.f * w.z / (w.z + std::sqrt(a2 * (1.f - c2) + c2));
}

// D(h) G1(wo) / (4 cos wo): the density of the visible normals reflected into wi, which is pdf() and, times
// G1(wi), f_cos. 0 unless both are above the surface.
float GgxBrdf::reflected_visible_normals(const glm::vec3& wo, const glm::vec3& wi) const {
    if (wo.z <= 0.f || wi.z <= 0.f) return 0.f;
    const glm::vec3 h = wo + wi;
    const float lh = glm::length(h);
    if (!(lh > 0.f)) return 0.f;
    const float p = distribution(h / lh) * masking(wo) / (4.f * wo.z);
    return std::isfinite(p) ? p : 0.f;
}

glm::vec3 GgxBrdf::eval_cos(const glm::vec3& wo, const glm::vec3& wi) const {
    return color * (reflected_visible_normals(wo, wi) * masking(wi));
}

float GgxBrdf::pdf(const glm::vec3& wo, const glm::vec3& wi) const { return reflected_visible_normals(wo, wi); }

std::optional<BrdfSample> GgxBrdf::sample(const glm::vec3& wo, const glm::vec2& u) const {
    if (wo.z <= 0.f) return std::nullopt;
    const float a = width();
    // The view direction in the stretched space where the microsurface is a hemisphere of radius 1.
    const glm::vec3 v = glm::normalize(glm::vec3(a * wo.x, a * wo.y, wo.z));
    const float l2 = v.x * v.x + v.y * v.y;
    const glm::vec3 t1 = l2 > 0.f ? glm::vec3(-v.y, v.x, 0.f) / std::sqrt(l2) : glm::vec3(1.f, 0.f, 0.f);
    const glm::vec3 t2 = glm::cross(v, t1);
    // A point on the disc, squeezed onto the part of the hemisphere that v sees.
    const float r = std::sqrt(u.x), phi = kTwoPi * u.y;
    const float p1 = r * std::cos(phi);
    const float s = 0.5f * (1.f + v.z);
    const float p2 = (1.f - s) * std::sqrt(std::max(0.f, 1.f - p1 * p1)) + s * r * std::sin(phi);
    const glm::vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.f, 1.f - p1 * p1 - p2 * p2)) * v;
    const glm::vec3 m = glm::normalize(glm::vec3(a * nh.x, a * nh.y, std::max(0.f, nh.z)));
    const glm::vec3 wi = 2.f * glm::dot(wo, m) * m - wo;
    if (wi.z <= 0.f) return std::nullopt;
    BrdfSample out;
    out.wi = glm::normalize(wi);
    out.pdf = pdf(wo, out.wi);
    out.f_cos = color * (out.pdf * masking(out.wi));
    out.from_specular = true;
    if (!(out.pdf > 0.f)) return std::nullopt;
    return out;
}

}  // namespace matgraph::render
