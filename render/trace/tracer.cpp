// matgraph — render/trace/tracer.cpp
#include "render/trace/tracer.h"

#include <algorithm>
#include <new>
#include <type_traits>

#include "core/color.h"
#include "core/math.h"
#include "render/shading.h"

namespace matgraph::render::trace {

namespace {

// The lanes' stages are called from one place each: inlined there, a path's state stays in registers.
#if defined(__GNUC__)
#define MG_ALWAYS_INLINE [[gnu::always_inline]] inline
#else
#define MG_ALWAYS_INLINE inline
#endif

float power_heuristic(float a, float b) {
    const float a2 = a * a, b2 = b * b;
    return a2 + b2 > 0.f ? a2 / (a2 + b2) : 0.f;
}

}  // namespace

bool Tracer::build(std::string& error) {
    std::vector<std::shared_ptr<const TriMesh>> meshes;
    geometry_.clear();
    normal_mapped_.clear();
    for (const auto& o : scene_.objects) {
        const MaterialSlot& slot = scene_.materials[o.material];
        // A plain colour slot has no material: it is planned as one without a height map.
        static const Material kNoHeightMap;
        ObjectGeometry g =
            plan_object_geometry(o.name, *o.mesh, slot.shading ? slot.shading->material() : kNoHeightMap,
                                 scene_.camera, opt_.width, opt_.height, opt_.meso, opt_.displacement_level);
        if (g.meso == MesoMode::displacement) {
            meshes.push_back(std::make_shared<const TriMesh>(displaced(*o.mesh, *slot.shading, g.level)));
            g.triangles = meshes.back()->triangle_count();
        } else {
            meshes.push_back(o.mesh);
        }
        normal_mapped_.push_back(g.meso == MesoMode::normal ? 1 : 0);
        geometry_.push_back(std::move(g));
    }
    if (!embree_.build(meshes, error)) return false;
    const glm::vec3 ext = embree_.upper() - embree_.lower();
    eps_ = 1e-5f * std::max({1.f, std::abs(ext.x), std::abs(ext.y), std::abs(ext.z), glm::length(embree_.lower()),
                             glm::length(embree_.upper())});
    light_count_ = int(scene_.lights.size()) + (scene_.environment.active() ? 1 : 0);
    // With one candidate, its probability is 1 wherever its weight is above 0; where the weight is 0 (a
    // quad wholly below the horizon or seen from behind) its sample is refused further on and no BSDF ray
    // can reach it, so taking it there too changes no estimate and saves the weights at every vertex.
    const int n_lights = int(scene_.lights.size());  // also the environment's index
    const bool env_for_lambert =
        scene_.environment.active() && light_weight(glm::vec3(0.f), glm::vec3(0, 0, 1), true, n_lights) > 0.f;
    auto sole = [&](bool with_env) {
        if (n_lights + (with_env ? 1 : 0) != 1) return -1;
        return n_lights == 1 ? 0 : n_lights;
    };
    sole_light_lambert_ = sole(env_for_lambert);
    sole_light_other_ = sole(scene_.environment.active());
    setup_camera();
    return true;
}

// One camera path between the stages of trace_paths(): where it is, what it carries, and the shadow ray
// its current vertex asked for.
struct Tracer::PathLane {
    PixelSampler rng;
    glm::vec3 o{0.f}, d{0.f};
    float tnear = 0.f;
    glm::vec3 L{0.f}, beta{1.f};
    float prev_pdf = 0.f;  // solid-angle pdf of the BSDF sample that made the current ray (0 = camera)
    glm::vec3 prev_p{0.f}, prev_n{0.f, 0.f, 1.f};    // the vertex that made it and its geometric normal
    bool prev_lambert = false;                       // and whether its BSDF was Lambert
    // The light-choice weights next-event estimation computed at that vertex (when few enough lights),
    // for the MIS weights of what its BSDF ray hits.
    float wcache[kCachedLights];
    float wtotal = 0.f;
    PathResult* out = nullptr;
    // The vertex being shaded: its point, the numbers drawn for its BSDF sample and roulette, and the
    // next-event contribution that arrives unless the shadow ray (so, sd, stfar) is blocked.
    SurfacePoint sp;
    glm::vec2 ub{0.f};
    float ulobe = 0.f, urr = 0.f;
    bool shadow = false;
    glm::vec3 so{0.f}, sd{0.f}, nee{0.f};
    float stfar = 0.f;

    PathLane(uint32_t pixel, uint32_t sample, uint32_t seed) : rng(pixel, sample, seed) {}
};

// What the ray of `p` found: light it reached (the path ends there) or the surface, shaded, with the
// next-event estimate prepared up to its shadow ray. False when the path ends.
MG_ALWAYS_INLINE bool Tracer::begin_vertex(PathLane& p, const EmbreeScene::Hit& hit, int bounce,
                                           uint64_t& rays) const {
    const glm::vec3& o = p.o;
    const glm::vec3& d = p.d;
    p.shadow = false;
    ++rays;  // the ray that found `hit`
    if (ray_log_) ray_log_->push_back({o, d, p.tnear, INFINITY, false});
    const bool cache = light_count_ <= kCachedLights;
    auto hit_probability = [&](int i) {
        if (!cache) return light_probability(p.prev_p, p.prev_n, p.prev_lambert, i);
        return p.wtotal > 0.f ? p.wcache[i] / p.wtotal : 0.f;
    };
    const bool use_nee = opt_.strategy != Strategy::bsdf;
    const bool count_hits = opt_.strategy != Strategy::light;
    // Area lights closer than the surface.
    int light_hit = -1;
    float t_light = hit.t;
    for (size_t i = 0; i < scene_.lights.size(); ++i) {
        float t;
        if (scene_.lights[i].intersect(o, d, t_light, t)) {
            t_light = t;
            light_hit = int(i);
        }
    }
    if (light_hit >= 0) {
        float pdf_l;
        const glm::vec3 Le = scene_.lights[light_hit].emitted(o, d, t_light, pdf_l);
        if (bounce > 0) pdf_l *= hit_probability(light_hit);
        p.L += p.beta * Le * emission_weight(bounce, p.prev_pdf, pdf_l, count_hits, use_nee);
        return false;
    }
    if (!hit.found()) {
        if (scene_.environment.active()) {
            float pdf_e = 0.f;
            glm::vec3 Le;
            if (bounce > 0) {
                Le = scene_.environment.eval_and_pdf_at(p.prev_n, d, pdf_e);
                pdf_e *= hit_probability(int(scene_.lights.size()));
            } else {
                Le = scene_.environment.eval(d);
            }
            p.L += p.beta * Le * emission_weight(bounce, p.prev_pdf, pdf_e, count_hits, use_nee);
        }
        for (size_t i = 0; i < scene_.lights.size(); ++i) {
            const Light& l = scene_.lights[i];
            if (l.type != Light::Type::directional || l.is_delta()) continue;
            float pdf_l;
            const glm::vec3 Le = l.emitted(o, d, INFINITY, pdf_l);
            if (bounce > 0) pdf_l *= hit_probability(int(i));
            if (Le.x > 0.f || Le.y > 0.f || Le.z > 0.f)
                p.L += p.beta * Le * emission_weight(bounce, p.prev_pdf, pdf_l, count_hits, use_nee);
        }
        return false;
    }
    if (bounce >= opt_.max_depth) return false;

    SurfacePoint& sp = p.sp;
    shade(hit, o, d, sp);
    const glm::vec3 wo = -d;
    if (bounce == 0) {
        p.out->albedo = sp.bsdf.albedo();
        p.out->normal = sp.bsdf.n;
        p.out->depth = hit.t;
    }

    // Next-event estimation: one light, chosen in proportion to its estimated unoccluded
    // contribution here (selection_weight), by the first number of the light pair, which is then
    // rescaled to sample the chosen light: each light's samples stay a stratified set.
    // Each bounce draws four 2-D pairs: (light choice + position, position), BSDF direction,
    // (unused, lobe), (roulette, unused).
    // The last two pairs are computed only where they are used (lobe: Eq. 3; roulette: from rr_depth).
    PixelSampler& rng = p.rng;
    const uint32_t first = rng.dimension() >> 1;
    glm::vec2 u2;
    rng.pair(first, u2.x, u2.y);
    rng.pair(first + 1, p.ub.x, p.ub.y);
    float unused;
    p.ulobe = p.urr = 0.f;
    if (sp.bsdf.kind == Bsdf::Kind::eq3) rng.pair(first + 2, unused, p.ulobe);
    if (bounce + 1 >= opt_.rr_depth) rng.pair(first + 3, p.urr, unused);
    rng.skip_pairs(4);
    float sel = 0.f, ux = 0.f;
    const int li = light_count_ > 0 ? choose_light(sp.p, sp.ng, sp.bsdf.lambert(), u2.x, sel, ux,
                                                   cache ? p.wcache : nullptr, p.wtotal, &sp.bsdf, wo)
                                    : -1;
    if (li < 0) return true;
    const glm::vec2 ul2(ux, u2.y);
    LightSample ls;
    bool ok = false;
    if (li < int(scene_.lights.size())) {
        ok = scene_.lights[li].sample(sp.p, ul2, ls);
    } else {
        ok = scene_.environment.sample_at(sp.ng, ul2, ls.wi, ls.radiance, ls.pdf);
        ls.dist = INFINITY;
        ls.delta = false;
    }
    if (!ok || !(ls.pdf > 0.f) || !(use_nee || ls.delta) || !(glm::dot(ls.wi, sp.ng) > 0.f)) return true;
    const glm::vec3 f = sp.bsdf.eval_cos(wo, ls.wi);
    if (!(f.x > 0.f || f.y > 0.f || f.z > 0.f)) return true;
    const glm::vec3 orig = sp.p + sp.ng * sp.offset;
    const float tfar = std::isfinite(ls.dist) ? ls.dist * (1.f - 1e-4f) - sp.offset : INFINITY;
    ++rays;
    if (!(tfar > 0.f)) return true;
    if (ray_log_) ray_log_->push_back({orig, ls.wi, 0.f, tfar, true});
    if (lights_block(orig, ls.wi, tfar, li)) return true;
    const float pl = ls.pdf * sel;
    float w = 1.f;
    if (!ls.delta && count_hits) w = power_heuristic(pl, sp.bsdf.pdf(wo, ls.wi));
    p.nee = p.beta * f * ls.radiance * (w / pl);  // this order of products keeps renders as they were
    p.so = orig;
    p.sd = ls.wi;
    p.stfar = tfar;
    p.shadow = true;
    return true;
}

// Adds the next-event estimate unless its shadow ray was blocked, then continues the path by sampling the
// BSDF. False when the path ends.
MG_ALWAYS_INLINE bool Tracer::end_vertex(PathLane& p, bool blocked, int bounce) const {
    if (p.shadow && !blocked) p.L += p.nee;
    const SurfacePoint& sp = p.sp;
    const glm::vec3 wo = -p.d;
    // Directions the shading frame sends below the geometric surface come back folded (bsdf.h).
    BsdfSample bs;
    if (!sp.bsdf.sample(wo, p.ub, p.ulobe, bs)) return false;
    p.beta *= bs.f_cos * (1.f / bs.pdf);  // one division, not one per channel
    if (!finite3(p.beta)) return false;
    if (bounce + 1 >= opt_.rr_depth) {
        // Survival probability = the largest throughput channel, up to 1: a path that still carries all
        // its energy is never cut (a cap at 0.95 cut 5% of those at every bounce).
        const float q = std::min(1.f, std::max({p.beta.x, p.beta.y, p.beta.z}));
        if (p.urr >= q) return false;
        p.beta /= q;
    }
    p.prev_pdf = bs.pdf;
    p.prev_p = sp.p;
    p.prev_n = sp.ng;
    p.prev_lambert = sp.bsdf.lambert();
    p.o = sp.p + sp.ng * sp.offset;
    p.d = bs.wi;
    p.tnear = 0.f;
    return true;
}

glm::vec3 Tracer::trace_path(uint32_t pixel, uint32_t sample, int px, int py, glm::vec3& albedo,
                             glm::vec3& normal, float& depth, uint64_t& rays) const {
    PathResult r;
    trace_paths(pixel, sample, 1, px, py, &r, rays);
    albedo = r.albedo;
    normal = r.normal;
    depth = r.depth;
    return r.radiance;
}

// The first kLockstepBounces vertices of the paths advance in lockstep: the samples of one pixel start
// close together, so their camera rays and first shadow rays go to Embree as one packet each. Then each
// path goes on alone, its rays one by one.
// One vertex, as measured on the matched scene of bench_trace: packets for the second vertex too made a
// 64-spp render 13% slower (0.346 s against 0.306 s), for the third 24%; packets for only the second
// vertex's shadow rays, 2.5% slower (0.634-0.638 s against 0.617-0.622 s, loaded machine). Rays that have
// scattered once are faster one by one.
static constexpr int kLockstepBounces = 1;
void Tracer::trace_paths(uint32_t pixel, uint32_t first_sample, int count, int px, int py, PathResult* out,
                         uint64_t& rays) const {
    count = std::clamp(count, 0, kPathLanes);
    // Raw storage: only `count` lanes are constructed (zeroing all eight cost more than a packet saves).
    alignas(PathLane) unsigned char storage[kPathLanes][sizeof(PathLane)];
    PathLane* lane[kPathLanes];
    for (int i = 0; i < count; ++i) {
        lane[i] = new (storage[i]) PathLane(pixel, first_sample + uint32_t(i), opt_.seed);
        lane[i]->out = &out[i];
        out[i] = PathResult();
        camera_ray(px, py, lane[i]->rng, lane[i]->o, lane[i]->d);
    }
    bool alive[kPathLanes] = {}, wants[kPathLanes] = {}, blocked[kPathLanes] = {};
    std::fill(alive, alive + count, true);
    EmbreeScene::Hit hits[kPathLanes];
    const int lockstep = count > 1 ? kLockstepBounces : 0;
    for (int bounce = 0; bounce < lockstep; ++bounce) {
        glm::vec3 o[kPathLanes], d[kPathLanes];
        float t[kPathLanes];
        for (int i = 0; i < count; ++i) o[i] = lane[i]->o, d[i] = lane[i]->d, t[i] = lane[i]->tnear;
        embree_.intersect8(alive, count, o, d, t, hits);
        int shadows = 0;
        for (int i = 0; i < count; ++i) {
            wants[i] = false;
            if (!alive[i]) continue;
            alive[i] = begin_vertex(*lane[i], hits[i], bounce, rays);
            wants[i] = alive[i] && lane[i]->shadow;
            shadows += wants[i];
            o[i] = lane[i]->so, d[i] = lane[i]->sd, t[i] = lane[i]->stfar;
        }
        if (shadows > 0) embree_.occluded8(wants, count, o, d, t, blocked);
        for (int i = 0; i < count; ++i)
            if (alive[i]) alive[i] = end_vertex(*lane[i], wants[i] && blocked[i], bounce);
    }
    // The rest of each path alone: its rays have scattered, and one path's state stays in registers.
    for (int i = 0; i < count; ++i) {
        PathLane& p = *lane[i];
        for (int bounce = lockstep; alive[i]; ++bounce) {
            if (!begin_vertex(p, embree_.intersect(p.o, p.d, p.tnear), bounce, rays)) break;
            alive[i] = end_vertex(p, p.shadow && embree_.occluded(p.so, p.sd, 0.f, p.stfar), bounce);
        }
    }
    for (int i = 0; i < count; ++i) out[i].radiance = lane[i]->L;
    static_assert(std::is_trivially_destructible_v<PathLane>, "lanes are never destroyed");
}

// `pdf_light` is the solid-angle pdf with which next-event estimation at the previous vertex would have
// produced this direction, light choice included.
float Tracer::emission_weight(int bounce, float prev_pdf, float pdf_light, bool count_hits, bool use_nee) const {
    if (bounce == 0) return 1.f;  // seen by the camera
    if (!count_hits) return 0.f;
    if (!use_nee) return 1.f;
    return power_heuristic(prev_pdf, pdf_light);
}

// Area lights are surfaces: a shadow ray through one (from its emitting side, as camera and BSDF rays
// see it) is blocked, as a BSDF ray there stops on the light. Without this, the sky behind a quad
// leaked through it into next-event estimation.
// The light that was sampled (`sampled`) is not tested: the ray ends on its near side by construction,
// and near its silhouette a second intersection from the offset origin finds that side closer than the
// first (the quadratic loses its digits at grazing hits), which blocked 8% of a near sphere's samples
// and made it light a floor 3% too dark there.
bool Tracer::lights_block(const glm::vec3& o, const glm::vec3& d, float tfar, int sampled) const {
    for (size_t i = 0; i < scene_.lights.size(); ++i) {
        const Light& l = scene_.lights[i];
        if (l.type == Light::Type::directional || int(i) == sampled) continue;
        float t;
        if (l.intersect(o, d, tfar, t)) return true;
    }
    return false;
}

// Selection weight of light i at (p, n); i == lights.size() is the environment.
// A constant environment over a Lambertian surface is not sampled as a light under MIS: cosine-weighted
// BSDF sampling is exactly its ideal strategy, and a second identical strategy only split the sky
// between them, the light-choice part carrying the choice's variance. Its weight is 0 there, so the
// BSDF rays that escape take MIS weight 1.
float Tracer::light_weight(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const {
    if (i < int(scene_.lights.size())) return scene_.lights[i].selection_weight(p, n);
    if (lambert && scene_.environment.is_constant() && opt_.strategy == Strategy::mis) return 0.f;
    return scene_.environment.selection_weight();
}

// Chooses a light with probability weight / total from u; `u_rest` is u rescaled to [0, 1) inside the
// chosen light's interval. -1 when no light can reach p's upper hemisphere.
// With `w` (light_count_ entries), the weights are kept there and in `total`, and not computed twice.
int Tracer::choose_light(const glm::vec3& p, const glm::vec3& n, bool lambert, float u, float& prob,
                         float& u_rest, float* w_out, float& total, const Bsdf* bsdf,
                         const glm::vec3& wo) const {
    if (const int only = sole_light(lambert); only >= 0) {
        if (w_out) {
            std::fill(w_out, w_out + light_count_, 0.f);
            w_out[only] = 1.f;
        }
        total = 1.f;
        prob = 1.f;
        u_rest = std::min(u, 0.99999994f);
        return only;
    }
    total = 0.f;
    for (int i = 0; i < light_count_; ++i) {
        const float w = light_weight(p, n, lambert, i);
        if (w_out) w_out[i] = w;
        total += w;
    }
    if (!(total > 0.f) || !std::isfinite(total)) {
        total = 0.f;
        return -1;
    }
    if (w_out && bsdf && !lambert && opt_.bsdf_light_choice > 0.f) weigh_by_bsdf(*bsdf, p, wo, w_out);
    const float target = u * total;
    float acc = 0.f;
    int last = -1;
    for (int i = 0; i < light_count_; ++i) {
        const float w = w_out ? w_out[i] : light_weight(p, n, lambert, i);
        if (w <= 0.f) continue;
        last = i;
        if (target < acc + w || i == light_count_ - 1) {
            prob = w / total;
            u_rest = std::clamp((target - acc) / w, 0.f, 0.99999994f);
            return i;
        }
        acc += w;
    }
    // Rounding left the target past the last interval: the last light with a weight takes it.
    if (last >= 0) {
        const float w = w_out ? w_out[last] : light_weight(p, n, lambert, last);
        prob = w / total;
        u_rest = 0.99999994f;
    }
    return last;
}

// A glossy lobe points at one or two of the lights a vertex sees; geometry alone gave each its share of
// the irradiance, so a plate reflecting a small sphere sent most of its samples to the others, which its
// lobe scarcely sees. The geometric share that stays keeps every light that can contribute above 0 (the
// lobe's value at one direction can miss where a light meets its tail) and bounds what a poor guess costs.
// The BSDF is looked at towards each light's centre, not towards its point nearest the mirror direction:
// a painted Eq. 3 highlight need not lie about the mirror direction (on TraceIntegrator's painted plate
// the nearest point left 0.54 of the geometric choice's variance, the centre 0.48), and on bench_trace's
// Veach scene both gave the same error (0.1821 and 0.1820 at 64 spp).
void Tracer::weigh_by_bsdf(const Bsdf& bsdf, const glm::vec3& p, const glm::vec3& wo, float* w) const {
    const int n = int(scene_.lights.size());
    int reaching = 0;
    for (int i = 0; i < n; ++i) reaching += w[i] > 0.f;
    if (reaching < 2) return;
    // A mostly diffuse Eq. 3 point (most of the demo's rusty metal) is nearly the same towards every light:
    // weighing it cost 7.5% of that scene's time for 1.1% of its error (docs/trace.md).
    constexpr float kMinSpecularShare = 0.3f;
    if (bsdf.kind == Bsdf::Kind::eq3 && bsdf.brdf.specular_probability(bsdf.to_local(wo)) < kMinSpecularShare)
        return;
    float by_bsdf[kCachedLights];
    float geometric = 0.f, seen = 0.f;
    for (int i = 0; i < n; ++i) {
        by_bsdf[i] = 0.f;
        if (!(w[i] > 0.f)) continue;
        const glm::vec3 f = bsdf.eval_cos(wo, scene_.lights[i].centre_direction(p));
        by_bsdf[i] = w[i] * std::max(0.f, matgraph::luminance(f.x, f.y, f.z));  // a weight, never below 0
        geometric += w[i];
        seen += by_bsdf[i];
    }
    if (!(seen > 0.f) || !std::isfinite(seen)) return;
    const float a = std::min(0.99f, opt_.bsdf_light_choice);  // 1 would drop lights the centre misses
    for (int i = 0; i < n; ++i)
        if (w[i] > 0.f) w[i] = (1.f - a) * w[i] + a * geometric * (by_bsdf[i] / seen);
}

// The probability choose_light() picks light i at (p, n).
float Tracer::light_probability(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const {
    if (const int only = sole_light(lambert); only >= 0) return i == only ? 1.f : 0.f;
    float total = 0.f;
    for (int k = 0; k < light_count_; ++k) total += light_weight(p, n, lambert, k);
    return total > 0.f && std::isfinite(total) ? light_weight(p, n, lambert, i) / total : 0.f;
}

void Tracer::setup_camera() {
    const Camera& c = scene_.camera;
    fwd_ = glm::normalize(c.look_at - c.position);
    right_ = glm::normalize(glm::cross(fwd_, c.up));
    up_ = glm::cross(right_, fwd_);
    tan_half_ = std::tan(0.5f * c.fov_y_deg * kPi / 180.f);
    aspect_ = float(opt_.width) / float(opt_.height);
    pixel_x_ = 2.f * tan_half_ * aspect_ / float(opt_.width);
    pixel_y_ = 2.f * tan_half_ / float(opt_.height);
    focus_ = c.focus_distance > 0.f ? c.focus_distance : glm::length(c.look_at - c.position);
}

void Tracer::camera_ray(int px, int py, PixelSampler& rng, glm::vec3& o, glm::vec3& d) const {
    float jx, jy, lx = 0.f, ly = 0.f;
    rng.pair(0, jx, jy);
    if (scene_.camera.aperture_radius > 0.f) rng.pair(1, lx, ly);
    rng.skip_pairs(2);
    const float x = (px + jx) * pixel_x_ - tan_half_ * aspect_;
    const float y = tan_half_ - (py + jy) * pixel_y_;
    d = glm::normalize(fwd_ + right_ * x + up_ * y);
    o = scene_.camera.position;
    if (scene_.camera.aperture_radius > 0.f) {
        const glm::vec3 focus_point = o + d * (focus_ / glm::dot(d, fwd_));
        const float r = scene_.camera.aperture_radius * std::sqrt(lx), phi = 2.f * kPi * ly;
        o += right_ * (r * std::cos(phi)) + up_ * (r * std::sin(phi));
        d = glm::normalize(focus_point - o);
    }
}

void Tracer::shade(const EmbreeScene::Hit& hit, const glm::vec3& ro, const glm::vec3& rd, SurfacePoint& sp) const {
    const TriMesh& m = embree_.mesh(hit.geom);
    const SceneObject& obj = scene_.objects[hit.geom];
    const MaterialSlot& slot = scene_.materials[obj.material];
    const uint32_t i0 = m.indices[3 * hit.prim], i1 = m.indices[3 * hit.prim + 1], i2 = m.indices[3 * hit.prim + 2];
    const float b1 = hit.u, b2 = hit.v, b0 = 1.f - b1 - b2;
    sp.p = b0 * m.positions[i0] + b1 * m.positions[i1] + b2 * m.positions[i2];
    sp.offset = eps_;
    glm::vec3 ng = glm::cross(m.positions[i1] - m.positions[i0], m.positions[i2] - m.positions[i0]);
    const float lng = glm::length(ng);
    ng = lng > 0.f ? ng / lng : -rd;
    glm::vec3 ns = b0 * m.normals[i0] + b1 * m.normals[i1] + b2 * m.normals[i2];
    const float lns = glm::length(ns);
    ns = lns > 0.f ? ns / lns : ng;
    sp.uv = b0 * m.uvs[i0] + b1 * m.uvs[i1] + b2 * m.uvs[i2];
    const glm::vec3 ns_mesh = ns;  // +v is the mesh's, on whichever side the viewer is
    // Two-sided: face the incoming ray.
    const glm::vec3 wo = -rd;
    if (glm::dot(ng, wo) < 0.f) ng = -ng;
    if (glm::dot(ns, ng) < 0.f) ns = -ns;
    sp.ng = ng;
    Bsdf& bs = sp.bsdf;
    if (!slot.shading) {
        if (slot.ggx_alpha > 0.f) {
            bs.kind = Bsdf::Kind::ggx;
            bs.ggx.color = slot.diffuse;
            bs.ggx.alpha = slot.ggx_alpha;
        } else {
            bs.kind = Bsdf::Kind::lambert;
            bs.diffuse = slot.diffuse;
        }
        // The one treatment of shading normals for every BSDF (bsdf.h): bent towards the viewer where it
        // sees the shading normal from behind; directions folded above ng.
        bs.set_isotropic_frame(ns, ng, wo);
    } else {
        // Eq. 3's rotation map and the normal map live in the tangent frame of the uv mapping.
        const glm::vec4 t4 = b0 * m.tangents[i0] + b1 * m.tangents[i1] + b2 * m.tangents[i2];
        const float hand = m.tangents[i0].w < 0.f ? -1.f : 1.f;
        const glm::vec3 t = orthogonal_tangent(ns, glm::vec3(t4), 1e-8f);
        const glm::vec3 b = hand * glm::cross(ns_mesh, t);  // +v
        bs.kind = Bsdf::Kind::eq3;
        glm::vec3 n = ns;
        if (!normal_mapped_[hit.geom]) {
            bs.brdf = slot.shading->brdf_at(sp.uv);
        } else {
            // Both maps at once: one texel footprint where they share a grid.
            const render::SurfacePoint texels = slot.shading->surface_at(sp.uv);
            bs.brdf = texels.brdf;
            const glm::vec3 nt = texels.normal;
            const glm::vec3 np = t * nt.x + b * nt.y + ns * nt.z;
            const float lp = glm::length(np);
            // A mapped normal the viewer sees from behind is bent like any other (set_frame).
            if (lp > 0.f && std::isfinite(lp) && glm::dot(np, ng) > 0.f) n = np / lp;
        }
        bs.set_frame(n, t, b, ng, wo);
    }
    bs.fold = opt_.fold_below_surface;
    (void)ro;
}

TriMesh Tracer::displaced(const TriMesh& mesh, const ShadingMaterial& sm, int level) const {
    const float amount = float(displacement_amount(mesh, sm.material()));
    return tessellate_displace(mesh, level, [&](glm::vec2 uv) { return amount * (sm.height_at(uv) - 0.5f); });
}

}  // namespace matgraph::render::trace
