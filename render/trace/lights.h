// matgraph — render/trace/lights.h
// Light sources of the path tracer: directional lights with an angular radius, sphere and quad area lights,
// and constant or lat-long HDR environments with importance sampling.
#pragma once

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

namespace matgraph::render::trace {

/// A piecewise-constant 2-D distribution over [0,1]^2 (rows = v, row 0 at v = 0), sampled by inversion.
class Distribution2D {
public:
    Distribution2D() = default;
    /// `f` is w*h non-negative weights, row-major.
    Distribution2D(const std::vector<float>& f, int w, int h);
    /// Continuous sample in [0,1)^2; pdf with respect to area in [0,1]^2.
    glm::vec2 sample(const glm::vec2& u, float& pdf) const;
    float pdf(const glm::vec2& p) const;
    float integral() const { return integral_; }
    int width() const { return w_; }
    int height() const { return h_; }

private:
    int w_ = 0, h_ = 0;
    std::vector<float> func_;      // w*h
    std::vector<float> cond_cdf_;  // h rows of w+1
    std::vector<float> row_int_;   // h
    std::vector<float> marg_cdf_;  // h+1
    float integral_ = 0.f;
};

/// A light sampled from a shading point.
struct LightSample {
    glm::vec3 wi{0.f};        ///< direction towards the light (world, unit)
    float dist = 0.f;         ///< distance to the sampled point (infinity for distant lights)
    glm::vec3 radiance{0.f};  ///< incident radiance along -wi (for delta lights: irradiance)
    float pdf = 0.f;          ///< solid-angle pdf (for delta lights: 1)
    bool delta = false;       ///< no other strategy can find this light
};

/// One light. Radiance values are linear RGB.
struct Light {
    enum class Type { directional, sphere, quad };
    Type type = Type::directional;
    glm::vec3 radiance{1.f};  ///< emitted radiance (directional: derived from irradiance and the cone)
    // directional
    glm::vec3 direction{0, 1, 0};  ///< towards the light, unit
    float cos_max = 1.f;           ///< cos of the angular radius (1 = delta light)
    glm::vec3 irradiance{1.f};     ///< directional: irradiance on a surface facing the light
    // sphere
    glm::vec3 center{0.f};
    float radius = 0.f;
    // quad: corner + s*edge1 + t*edge2, emitting towards cross(edge1, edge2) (both sides when two_sided)
    glm::vec3 corner{0.f}, edge1{1, 0, 0}, edge2{0, 0, 1}, normal{0, -1, 0};
    float area = 1.f;
    bool two_sided = false;

    static Light make_directional(glm::vec3 towards_light, glm::vec3 irradiance, float angular_radius_deg);
    static Light make_sphere(glm::vec3 center, float radius, glm::vec3 radiance);
    static Light make_quad(glm::vec3 corner, glm::vec3 edge1, glm::vec3 edge2, glm::vec3 radiance, bool two_sided);

    /// Samples a direction from point p. False when the light cannot reach p (p inside the sphere, behind
    /// the quad). Rectangular quads are sampled uniformly in the solid angle they subtend.
    bool sample(const glm::vec3& p, const glm::vec2& u, LightSample& out) const;
    /// Ray (o, d) against the light's surface (sphere, quad); distance in `t`. Directional lights: false.
    bool intersect(const glm::vec3& o, const glm::vec3& d, float tmax, float& t) const;
    /// Radiance seen along d and the solid-angle pdf sample() gives that direction, for a ray from p that
    /// hit the light at distance t (area lights) or escaped to infinity (directional lights).
    glm::vec3 emitted(const glm::vec3& p, const glm::vec3& d, float t, float& pdf) const;
    bool is_delta() const { return type == Type::directional && cos_max >= 1.f; }
    /// A quad whose edges are orthogonal: sampled uniformly in solid angle where it subtends 0.2 sr or more
    /// (else, and for other parallelograms, uniformly in area).
    bool rectangular() const {
        return std::abs(glm::dot(edge1, edge2)) <= 1e-4f * glm::length(edge1) * glm::length(edge2);
    }
    /// Rough emitted power proxy (not physical units).
    float weight() const;
    /// How much this light may light a point p with shading normal n: the luminance of the irradiance it
    /// would give without occlusion, estimated (solid angle from the centre, cosine bounded over the
    /// corners). 0 only where the light cannot reach p's upper hemisphere at all (behind a one-sided quad,
    /// every corner below the horizon), so choosing lights in proportion to it stays unbiased.
    float selection_weight(const glm::vec3& p, const glm::vec3& n) const;
    /// The unit direction from p towards the light's centre (a directional light's own direction): where
    /// the tracer's BSDF-aware light choice evaluates the BSDF.
    glm::vec3 centre_direction(const glm::vec3& p) const {
        if (type == Type::directional) return direction;
        const glm::vec3 d = (type == Type::sphere ? center : corner + 0.5f * (edge1 + edge2)) - p;
        const float l = glm::length(d);
        return l > 0.f ? d / l : direction;
    }

  private:
    // 1 - cos of the angular radius of the sphere seen from squared distance d2 (> radius^2), as
    // sin^2 / (1 + cos), which keeps its digits for small far spheres; `cos_m` gets the cosine.
    float sphere_cone_height(float d2, float& cos_m) const;
};

// Inline: the tracer tests every area light against every ray it traces.
inline bool Light::intersect(const glm::vec3& o, const glm::vec3& d, float tmax, float& t) const {
    if (type == Type::sphere) {
        // The discriminant as r^2 - (distance from the centre to the ray's line)^2, not b^2 - c: near a
        // far sphere's silhouette b^2 and c are nearly equal and their difference kept few digits.
        const glm::vec3 oc = o - center;
        const float b = glm::dot(oc, d);
        const glm::vec3 off_line = oc - b * d;
        const float disc = radius * radius - glm::dot(off_line, off_line);
        if (disc < 0.f) return false;
        const float c = glm::dot(oc, oc) - radius * radius;
        // The root away from zero directly, the other from the product of the roots (c).
        const float q = -b - std::copysign(std::sqrt(disc), b);
        float t0 = q != 0.f ? c / q : 0.f, t1 = q;
        if (t0 > t1) std::swap(t0, t1);
        float tt = t0;
        if (tt <= 1e-6f) tt = t1;
        if (tt <= 1e-6f || tt >= tmax) return false;
        t = tt;
        return true;
    }
    if (type == Type::quad) {
        const float dn = glm::dot(d, normal);
        if (std::abs(dn) < 1e-12f) return false;
        if (!two_sided && dn >= 0.f) return false;  // seen from behind: no emission, and not an occluder
        const float tt = glm::dot(corner - o, normal) / dn;
        if (tt <= 1e-6f || tt >= tmax) return false;
        const glm::vec3 q = o + tt * d - corner;
        const float l1 = glm::dot(edge1, edge1), l2 = glm::dot(edge2, edge2);
        const float a = glm::dot(q, edge1) / l1, b = glm::dot(q, edge2) / l2;
        if (a < 0.f || a > 1.f || b < 0.f || b > 1.f) return false;
        t = tt;
        return true;
    }
    return false;
}

/// Closed form for checks: the irradiance at p (unit normal n) from a quad light facing p, per unit of its
/// radiance. The quad is clipped to p's upper hemisphere, then Lambert's polygon formula
/// E / L = 1/2 |sum over edges of angle(v_k, v_k+1) n . unit(v_k x v_k+1)|. Occlusion is not considered.
double quad_irradiance_per_radiance(const glm::dvec3& p, const glm::dvec3& n, const Light& quad);

/// The environment at infinity: a constant radiance or a lat-long map, with importance sampling.
/// Lat-long convention: +y is up; u = 0.5 + atan2(d.x, -d.z) / (2 pi) (so -z is the image centre),
/// v = acos(d.y) / pi with image row 0 at the zenith.
class Environment {
public:
    Environment() = default;
    static Environment constant(glm::vec3 radiance);
    /// Loads an EXR or HDR (any OIIO format) lat-long map; `intensity` scales it; `rotation_deg` turns it
    /// around +y. False with a message naming the file.
    static bool load_latlong(const std::filesystem::path& file, float intensity, float rotation_deg, Environment& out,
                             std::string& error);
    /// A lat-long map from float RGB pixels (row 0 = zenith).
    static Environment from_pixels(std::vector<float> rgb, int width, int height, float intensity, float rotation_deg);

    bool active() const { return active_; }
    glm::vec3 eval(const glm::vec3& d) const;
    bool sample(const glm::vec2& u, glm::vec3& wi, glm::vec3& radiance, float& pdf) const;
    float pdf(const glm::vec3& d) const;
    /// Sampling from a shading point with normal n: a constant environment is sampled cosine-weighted
    /// around n (a uniform sphere would put half its samples below the surface), a map as sample().
    bool sample_at(const glm::vec3& n, const glm::vec2& u, glm::vec3& wi, glm::vec3& radiance, float& pdf) const;
    /// The solid-angle pdf sample_at(n, ...) gives direction d.
    float pdf_at(const glm::vec3& n, const glm::vec3& d) const;
    /// eval(d) and pdf_at(n, d) together, d mapped onto the map once (a BSDF ray that escaped needs both).
    glm::vec3 eval_and_pdf_at(const glm::vec3& n, const glm::vec3& d, float& pdf) const;
    float weight() const;
    /// The luminance of the irradiance it gives an unoccluded surface (for choosing among lights).
    float selection_weight() const;
    bool is_constant() const { return map_.empty(); }

private:
    glm::vec2 dir_to_uv(const glm::vec3& d) const;
    glm::vec3 uv_to_dir(const glm::vec2& uv) const;
    /// The radiance of the texel holding uv (nearest: the piecewise-constant function the sampler draws
    /// from).
    glm::vec3 texel(const glm::vec2& uv) const;
    /// The solid-angle pdf of the map's sampler for direction d at uv = dir_to_uv(d).
    float map_pdf(const glm::vec3& d, const glm::vec2& uv) const;
    bool active_ = false;
    glm::vec3 constant_{0.f};
    std::vector<float> map_;  // RGB
    int w_ = 0, h_ = 0;
    float rotation_ = 0.f;  // radians
    Distribution2D dist_;
};

/// Uniform direction on the cone around `axis` with cos of half angle cos_max.
glm::vec3 sample_cone(const glm::vec3& axis, float cos_max, const glm::vec2& u);
/// The same cone given by 1 - cos_max, which keeps its precision for a cone a few milliradians wide (a small
/// sphere light far away), where 1 - cos_max from cos_max has lost most of its digits.
glm::vec3 sample_cone_by_height(const glm::vec3& axis, float one_minus_cos_max, const glm::vec2& u);
/// An orthonormal frame (t, b) completing unit n.
void make_frame(const glm::vec3& n, glm::vec3& t, glm::vec3& b);

}  // namespace matgraph::render::trace
