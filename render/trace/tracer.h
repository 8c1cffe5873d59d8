// matgraph — render/trace/tracer.h
// The path tracer's per-path work (internal to render/trace): camera rays, surface shading, light choice,
// next-event estimation with MIS, BSDF sampling and Russian roulette. render() in integrator.cpp runs it.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "render/trace/bsdf.h"
#include "render/trace/embree_scene.h"
#include "render/trace/integrator.h"
#include "render/trace/sampler.h"
#include "render/trace/scene.h"
#include "render/trace/tessellation.h"

namespace matgraph::render {
class ShadingMaterial;
}

namespace matgraph::render::trace {

/// Up to this many lights (environment included) keep their choice weights per path vertex.
inline constexpr int kCachedLights = 16;

/// Most camera paths trace_paths() advances together: the width of one Embree packet.
inline constexpr int kPathLanes = 8;

/// What one camera path brings back: its radiance and the first hit's AOVs (0 where it saw no surface).
struct PathResult {
    glm::vec3 radiance{0.f}, albedo{0.f}, normal{0.f};
    float depth = 0.f;
};

inline bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

/// A path's radiance as the film takes it: a non-finite or negative sample counts as black (and as
/// rejected), so every estimate stays finite.
inline glm::vec3 film_radiance(const PathResult& r, uint64_t& rejected) {
    const glm::vec3 c = r.radiance;
    if (finite3(c) && c.x >= 0.f && c.y >= 0.f && c.z >= 0.f) return c;
    ++rejected;
    return glm::vec3(0.f);
}

/// One ray a path traced: a closest-hit ray (tfar infinite) or a shadow ray (occlusion up to tfar).
struct TracedRay {
    glm::vec3 o, d;
    float tnear, tfar;
    bool shadow;
};

/// A shaded hit: position, geometric normal facing the incoming ray, texture coordinate, BSDF, and the
/// offset along ng that new rays start at.
struct SurfacePoint {
    glm::vec3 p, ng;  // ng faces the incoming ray
    glm::vec2 uv;
    Bsdf bsdf;
    float offset;
};

/// One scene prepared for tracing (displacement applied, Embree built, camera set up): camera paths with
/// next-event estimation and MIS. Read-only after build(), so any number of threads trace at once.
class Tracer {
public:
    Tracer(const Scene& scene, const RenderOptions& opt) : scene_(scene), opt_(opt) {}

    /// Plans each object's geometry (tessellation.h), tessellates the displaced ones, builds Embree, sets
    /// up lights and camera. False with a message.
    bool build(std::string& error);

    /// One camera path through pixel (px, py), sample `sample` (pixel = its index, for the sampler); returns
    /// radiance, writes the first-hit AOVs and adds the rays traced to `rays`.
    glm::vec3 trace_path(uint32_t pixel, uint32_t sample, int px, int py, glm::vec3& albedo, glm::vec3& normal,
                         float& depth, uint64_t& rays) const;

    /// `count` (up to kPathLanes) camera paths through pixel (px, py), samples first_sample,
    /// first_sample + 1, ...: the same results as trace_path() on each. Their camera rays and first shadow
    /// rays are traced as Embree packets.
    void trace_paths(uint32_t pixel, uint32_t first_sample, int count, int px, int py, PathResult* out,
                     uint64_t& rays) const;

    const EmbreeScene& embree() const { return embree_; }
    /// Keeps every ray trace_path() sends to Embree in `log` (null: none, the default). For measuring Embree
    /// on the rays a render traces; the log is not synchronised, so trace from one thread while it is set.
    void set_ray_log(std::vector<TracedRay>* log) { ray_log_ = log; }

    /// What each object's height map became, in scene order (after build()).
    const std::vector<ObjectGeometry>& geometry() const { return geometry_; }

  private:
    struct PathLane;
    /// What the ray of path `p` found: the light it reached (the path ends: false) or the surface, shaded,
    /// with the next-event estimate prepared up to its shadow ray. Adds that ray and the shadow ray, if
    /// any, to `rays`.
    bool begin_vertex(PathLane& p, const EmbreeScene::Hit& hit, int bounce, uint64_t& rays) const;
    /// Adds the next-event estimate unless its shadow ray was `blocked`, then samples the BSDF for the
    /// next ray. False when the path ends.
    bool end_vertex(PathLane& p, bool blocked, int bounce) const;

    /// `pdf_light` is the solid-angle pdf with which next-event estimation at the previous vertex would have
    /// produced this direction, light choice included.
    float emission_weight(int bounce, float prev_pdf, float pdf_light, bool count_hits, bool use_nee) const;

    /// Area lights are surfaces: a shadow ray through one (from its emitting side, as camera and BSDF rays
    /// see it) is blocked, as a BSDF ray there stops on the light. Without this, the sky behind a quad
    /// leaked through it into next-event estimation. Light `sampled` (the one the ray goes to) is not tested.
    bool lights_block(const glm::vec3& o, const glm::vec3& d, float tfar, int sampled) const;

    /// Selection weight of light i at (p, n); i == lights.size() is the environment.
    /// A constant environment over a Lambertian surface is not sampled as a light under MIS: cosine-weighted
    /// BSDF sampling is exactly its ideal strategy, and a second identical strategy only split the sky
    /// between them, the light-choice part carrying the choice's variance. Its weight is 0 there, so the
    /// BSDF rays that escape take MIS weight 1.
    float light_weight(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const;

    /// Chooses a light with probability weight / total from u; `u_rest` is u rescaled to [0, 1) inside the
    /// chosen light's interval. -1 when no light can reach p's upper hemisphere.
    /// With `w` (light_count_ entries), the weights are kept there and in `total`, and not computed twice.
    /// With `bsdf` and `w` too (a glossy vertex seen from `wo`), the lights' shares follow the BSDF as
    /// RenderOptions::bsdf_light_choice says (weigh_by_bsdf).
    int choose_light(const glm::vec3& p, const glm::vec3& n, bool lambert, float u, float& prob,
                     float& u_rest, float* w_out, float& total, const Bsdf* bsdf = nullptr,
                     const glm::vec3& wo = {}) const;
    /// Moves the share RenderOptions::bsdf_light_choice of the area and directional lights' weights `w`
    /// (their sum kept, so the environment's share and the total stay) to each light's weight times the
    /// luminance of bsdf's f_cos towards the light's centre (Light::centre_direction). Nothing changes
    /// at a mostly diffuse Eq. 3 point (Eq3Brdf::specular_probability under 0.3), or
    /// where fewer than two of them can reach the vertex or the BSDF sees none of them.
    void weigh_by_bsdf(const Bsdf& bsdf, const glm::vec3& p, const glm::vec3& wo, float* w) const;

    /// The one light whose weight can be above 0 at a Lambert (or another) vertex, or -1 when there are
    /// several or none: choose_light() then takes it without computing any weight.
    int sole_light(bool lambert) const { return lambert ? sole_light_lambert_ : sole_light_other_; }

    /// The probability choose_light() picks light i at (p, n).
    float light_probability(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const;

    void setup_camera();
    /// The camera ray of a pixel sample (box filter jitter, thin lens).

    void camera_ray(int px, int py, PixelSampler& rng, glm::vec3& o, glm::vec3& d) const;

    /// The surface point and BSDF of a hit of the ray (ro, rd).
    void shade(const EmbreeScene::Hit& hit, const glm::vec3& ro, const glm::vec3& rd, SurfacePoint& sp) const;

    /// The displaced copy of a mesh, each triangle split into level^2.
    TriMesh displaced(const TriMesh& mesh, const ShadingMaterial& sm, int level) const;

    const Scene& scene_;
    const RenderOptions& opt_;
    EmbreeScene embree_;
    std::vector<ObjectGeometry> geometry_;
    std::vector<uint8_t> normal_mapped_;  // per object: the height map bends the shading normals
    std::vector<TracedRay>* ray_log_ = nullptr;
    float eps_ = 1e-4f;
    int light_count_ = 0;
    int sole_light_lambert_ = -1, sole_light_other_ = -1;
    glm::vec3 fwd_, right_, up_;
    float tan_half_ = 1.f, aspect_ = 1.f, focus_ = 1.f;
    float pixel_x_ = 0.f, pixel_y_ = 0.f;  // one pixel's extent on the image plane at distance 1 (x, y)
};

}  // namespace matgraph::render::trace
