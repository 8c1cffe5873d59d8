// matgraph — render/trace/integrator.cpp
#include "render/trace/integrator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/math.h"
#include "render/shading.h"
#include "render/trace/bsdf.h"
#include "render/trace/sampler.h"

namespace matgraph::render::trace {

namespace {

constexpr int kCachedLights = 16;  // up to this many lights (environment included) keep their weights per vertex

float luminance(const glm::vec3& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }
bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
float power_heuristic(float a, float b) {
    const float a2 = a * a, b2 = b * b;
    return a2 + b2 > 0.f ? a2 / (a2 + b2) : 0.f;
}

const char* strategy_name(Strategy s) {
    switch (s) {
    case Strategy::mis: return "mis";
    case Strategy::bsdf: return "bsdf";
    case Strategy::light: return "light";
    }
    return "mis";
}

// ---------------------------------------------------------------------------------------------------------
// Embree scene with the meshes it was built from.
class EmbreeScene {
public:
    EmbreeScene() = default;
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
    ~EmbreeScene() {
        if (scene_) rtcReleaseScene(scene_);
        if (device_) rtcReleaseDevice(device_);
    }

    bool build(const std::vector<std::shared_ptr<const TriMesh>>& meshes, std::string& error) {
        meshes_ = meshes;
        device_ = rtcNewDevice(nullptr);
        if (!device_) {
            error = "Embree: cannot create a device (error " + std::to_string(int(rtcGetDeviceError(nullptr))) + ")";
            return false;
        }
        scene_ = rtcNewScene(device_);
        rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
        for (size_t i = 0; i < meshes_.size(); ++i) {
            const TriMesh& m = *meshes_[i];
            RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
            auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                  3 * sizeof(float), m.positions.size()));
            auto* ix = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                      3 * sizeof(uint32_t), m.triangle_count()));
            if (!v || !ix) {
                rtcReleaseGeometry(g);
                error = "Embree: cannot allocate buffers for mesh " + std::to_string(i);
                return false;
            }
            for (size_t k = 0; k < m.positions.size(); ++k) {
                v[3 * k] = m.positions[k].x;
                v[3 * k + 1] = m.positions[k].y;
                v[3 * k + 2] = m.positions[k].z;
            }
            std::copy(m.indices.begin(), m.indices.end(), ix);
            rtcCommitGeometry(g);
            rtcAttachGeometryByID(scene_, g, unsigned(i));
            rtcReleaseGeometry(g);
        }
        rtcCommitScene(scene_);
        const RTCError e = rtcGetDeviceError(device_);
        if (e != RTC_ERROR_NONE) {
            error = "Embree: scene build failed (error " + std::to_string(int(e)) + ")";
            return false;
        }
        RTCBounds b;
        rtcGetSceneBounds(scene_, &b);
        lo_ = glm::vec3(b.lower_x, b.lower_y, b.lower_z);
        hi_ = glm::vec3(b.upper_x, b.upper_y, b.upper_z);
        return true;
    }

    struct Hit {
        float t = INFINITY;
        unsigned geom = RTC_INVALID_GEOMETRY_ID;
        unsigned prim = 0;
        float u = 0.f, v = 0.f;
        bool found() const { return geom != RTC_INVALID_GEOMETRY_ID; }
    };

    Hit intersect(const glm::vec3& o, const glm::vec3& d, float tnear) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh;
        rh.ray.org_x = o.x;
        rh.ray.org_y = o.y;
        rh.ray.org_z = o.z;
        rh.ray.tnear = tnear;
        rh.ray.dir_x = d.x;
        rh.ray.dir_y = d.y;
        rh.ray.dir_z = d.z;
        rh.ray.time = 0.f;
        rh.ray.tfar = INFINITY;
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene_, &ctx, &rh);
        Hit h;
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            h.t = rh.ray.tfar;
            h.geom = rh.hit.geomID;
            h.prim = rh.hit.primID;
            h.u = rh.hit.u;
            h.v = rh.hit.v;
        }
        return h;
    }

    bool occluded(const glm::vec3& o, const glm::vec3& d, float tnear, float tfar) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay r;
        r.org_x = o.x;
        r.org_y = o.y;
        r.org_z = o.z;
        r.tnear = tnear;
        r.dir_x = d.x;
        r.dir_y = d.y;
        r.dir_z = d.z;
        r.time = 0.f;
        r.tfar = tfar;
        r.mask = 0xFFFFFFFFu;
        r.id = 0;
        r.flags = 0;
        rtcOccluded1(scene_, &ctx, &r);
        return r.tfar < 0.f;
    }

    const TriMesh& mesh(unsigned i) const { return *meshes_[i]; }
    glm::vec3 lower() const { return lo_; }
    glm::vec3 upper() const { return hi_; }

private:
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
    std::vector<std::shared_ptr<const TriMesh>> meshes_;
    glm::vec3 lo_{0.f}, hi_{0.f};
};

struct SurfacePoint {
    glm::vec3 p, ng;  // ng faces the incoming ray
    glm::vec2 uv;
    Bsdf bsdf;
    float offset;
};

// ---------------------------------------------------------------------------------------------------------
class Tracer {
public:
    Tracer(const Scene& scene, const RenderOptions& opt) : scene_(scene), opt_(opt) {}

    bool build(std::string& error) {
        std::vector<std::shared_ptr<const TriMesh>> meshes;
        for (const auto& o : scene_.objects) {
            const MaterialSlot& slot = scene_.materials[o.material];
            if (opt_.meso == MesoMode::displacement && slot.shading && !slot.shading->material().height.is_constant()) {
                meshes.push_back(std::make_shared<const TriMesh>(displaced(*o.mesh, *slot.shading)));
            } else {
                meshes.push_back(o.mesh);
            }
        }
        if (!embree_.build(meshes, error)) return false;
        const glm::vec3 ext = embree_.upper() - embree_.lower();
        eps_ = 1e-5f * std::max({1.f, std::abs(ext.x), std::abs(ext.y), std::abs(ext.z), glm::length(embree_.lower()),
                                 glm::length(embree_.upper())});
        light_count_ = int(scene_.lights.size()) + (scene_.environment.active() ? 1 : 0);
        setup_camera();
        return true;
    }

    // One camera path; returns radiance and writes first-hit AOVs.
    glm::vec3 trace_path(uint32_t pixel, uint32_t sample, int px, int py, glm::vec3& albedo, glm::vec3& normal,
                         float& depth, uint64_t& rays) const {
        PixelSampler rng(pixel, sample, opt_.seed);
        albedo = normal = glm::vec3(0.f);
        depth = 0.f;
        glm::vec3 o, d;
        camera_ray(px, py, rng, o, d);
        glm::vec3 L(0.f), beta(1.f);
        float prev_pdf = 0.f;  // solid-angle pdf of the BSDF sample that made the current ray (0 = camera)
        glm::vec3 prev_p(0.f), prev_n(0.f, 0.f, 1.f);  // the vertex that made it and its geometric normal
        bool prev_lambert = false;                       // and whether its BSDF was Lambert
        // The light-choice weights next-event estimation computed at that vertex (when few enough lights),
        // for the MIS weights of what its BSDF ray hits.
        float wcache[kCachedLights];
        float wtotal = 0.f;
        const bool cache = light_count_ <= kCachedLights;
        auto hit_probability = [&](int i) {
            if (!cache) return light_probability(prev_p, prev_n, prev_lambert, i);
            return wtotal > 0.f ? wcache[i] / wtotal : 0.f;
        };
        const bool use_nee = opt_.strategy != Strategy::bsdf;
        const bool count_hits = opt_.strategy != Strategy::light;
        float tnear = 0.f;
        for (int bounce = 0;; ++bounce) {
            const auto hit = embree_.intersect(o, d, tnear);
            ++rays;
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
                L += beta * Le * emission_weight(bounce, prev_pdf, pdf_l, count_hits, use_nee);
                break;
            }
            if (!hit.found()) {
                if (scene_.environment.active()) {
                    const glm::vec3 Le = scene_.environment.eval(d);
                    const float pdf_e = bounce > 0 ? scene_.environment.pdf_at(prev_n, d) *
                                                         hit_probability(int(scene_.lights.size()))
                                                   : 0.f;
                    L += beta * Le * emission_weight(bounce, prev_pdf, pdf_e, count_hits, use_nee);
                }
                for (size_t i = 0; i < scene_.lights.size(); ++i) {
                    const Light& l = scene_.lights[i];
                    if (l.type != Light::Type::directional || l.is_delta()) continue;
                    float pdf_l;
                    const glm::vec3 Le = l.emitted(o, d, INFINITY, pdf_l);
                    if (bounce > 0) pdf_l *= hit_probability(int(i));
                    if (Le.x > 0.f || Le.y > 0.f || Le.z > 0.f)
                        L += beta * Le * emission_weight(bounce, prev_pdf, pdf_l, count_hits, use_nee);
                }
                break;
            }
            if (bounce >= opt_.max_depth) break;

            SurfacePoint sp;
            shade(hit, o, d, sp);
            const glm::vec3 wo = -d;
            if (bounce == 0) {
                albedo = sp.bsdf.albedo();
                normal = sp.bsdf.n;
                depth = hit.t;
            }

            // Next-event estimation: one light, chosen in proportion to its estimated unoccluded
            // contribution here (selection_weight), by the first number of the light pair, which is then
            // rescaled to sample the chosen light: each light's samples stay a stratified set.
            // Each bounce draws four 2-D pairs: (light choice + position, position), BSDF direction,
            // (unused, lobe), (roulette, unused).
            // The last two pairs are computed only where they are used (lobe: Eq. 3; roulette: from rr_depth).
            const uint32_t first = rng.dimension() >> 1;
            glm::vec2 u2, ub;
            rng.pair(first, u2.x, u2.y);
            rng.pair(first + 1, ub.x, ub.y);
            float unused, ulobe = 0.f, urr = 0.f;
            if (sp.bsdf.eq3) rng.pair(first + 2, unused, ulobe);
            if (bounce + 1 >= opt_.rr_depth) rng.pair(first + 3, urr, unused);
            rng.skip_pairs(4);
            float sel = 0.f, ux = 0.f;
            const int li = light_count_ > 0 ? choose_light(sp.p, sp.ng, !sp.bsdf.eq3, u2.x, sel, ux, cache ? wcache : nullptr, wtotal) : -1;
            if (li >= 0) {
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
                if (ok && ls.pdf > 0.f && (use_nee || ls.delta) && glm::dot(ls.wi, sp.ng) > 0.f) {
                    const glm::vec3 f = sp.bsdf.eval_cos(wo, ls.wi);
                    if (f.x > 0.f || f.y > 0.f || f.z > 0.f) {
                        const glm::vec3 orig = sp.p + sp.ng * sp.offset;
                        const float tfar = std::isfinite(ls.dist) ? ls.dist * (1.f - 1e-4f) - sp.offset : INFINITY;
                        ++rays;
                        if (tfar > 0.f && !lights_block(orig, ls.wi, tfar) && !embree_.occluded(orig, ls.wi, 0.f, tfar)) {
                            const float pl = ls.pdf * sel;
                            float w = 1.f;
                            if (!ls.delta && count_hits) w = power_heuristic(pl, sp.bsdf.pdf(wo, ls.wi));
                            L += beta * f * ls.radiance * (w / pl);
                        }
                    }
                }
            }

            // Continue the path by sampling the BSDF.
            // Directions the shading frame sends below the geometric surface come back folded (bsdf.h).
            BsdfSample bs;
            if (!sp.bsdf.sample(wo, ub, ulobe, bs)) break;
            beta *= bs.f_cos / bs.pdf;
            if (!finite3(beta)) break;
            if (bounce + 1 >= opt_.rr_depth) {
                const float q = std::min(0.95f, std::max({beta.x, beta.y, beta.z}));
                if (urr >= q) break;
                beta /= q;
            }
            prev_pdf = bs.pdf;
            prev_p = sp.p;
            prev_n = sp.ng;
            prev_lambert = !sp.bsdf.eq3;
            o = sp.p + sp.ng * sp.offset;
            d = bs.wi;
            tnear = 0.f;
        }
        return L;
    }

    const EmbreeScene& embree() const { return embree_; }

private:
    // `pdf_light` is the solid-angle pdf with which next-event estimation at the previous vertex would have
    // produced this direction, light choice included.
    float emission_weight(int bounce, float prev_pdf, float pdf_light, bool count_hits, bool use_nee) const {
        if (bounce == 0) return 1.f;  // seen by the camera
        if (!count_hits) return 0.f;
        if (!use_nee) return 1.f;
        return power_heuristic(prev_pdf, pdf_light);
    }

    // Area lights are surfaces: a shadow ray through one (from its emitting side, as camera and BSDF rays
    // see it) is blocked, as a BSDF ray there stops on the light. Without this, the sky behind a quad
    // leaked through it into next-event estimation.
    bool lights_block(const glm::vec3& o, const glm::vec3& d, float tfar) const {
        for (const Light& l : scene_.lights) {
            if (l.type == Light::Type::directional) continue;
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
    float light_weight(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const {
        if (i < int(scene_.lights.size())) return scene_.lights[i].selection_weight(p, n);
        if (lambert && scene_.environment.is_constant() && opt_.strategy == Strategy::mis) return 0.f;
        return scene_.environment.selection_weight();
    }

    // Chooses a light with probability weight / total from u; `u_rest` is u rescaled to [0, 1) inside the
    // chosen light's interval. -1 when no light can reach p's upper hemisphere.
    // With `w` (light_count_ entries), the weights are kept there and in `total`, and not computed twice.
    int choose_light(const glm::vec3& p, const glm::vec3& n, bool lambert, float u, float& prob, float& u_rest,
                     float* w_out, float& total) const {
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

    // The probability choose_light() picks light i at (p, n).
    float light_probability(const glm::vec3& p, const glm::vec3& n, bool lambert, int i) const {
        float total = 0.f;
        for (int k = 0; k < light_count_; ++k) total += light_weight(p, n, lambert, k);
        return total > 0.f && std::isfinite(total) ? light_weight(p, n, lambert, i) / total : 0.f;
    }

    void setup_camera() {
        const Camera& c = scene_.camera;
        fwd_ = glm::normalize(c.look_at - c.position);
        right_ = glm::normalize(glm::cross(fwd_, c.up));
        up_ = glm::cross(right_, fwd_);
        tan_half_ = std::tan(0.5f * c.fov_y_deg * kPi / 180.f);
        aspect_ = float(opt_.width) / float(opt_.height);
        focus_ = c.focus_distance > 0.f ? c.focus_distance : glm::length(c.look_at - c.position);
    }

    void camera_ray(int px, int py, PixelSampler& rng, glm::vec3& o, glm::vec3& d) const {
        float jx, jy, lx = 0.f, ly = 0.f;
        rng.pair(0, jx, jy);
        if (scene_.camera.aperture_radius > 0.f) rng.pair(1, lx, ly);
        rng.skip_pairs(2);
        const float x = (2.f * (px + jx) / opt_.width - 1.f) * tan_half_ * aspect_;
        const float y = (1.f - 2.f * (py + jy) / opt_.height) * tan_half_;
        d = glm::normalize(fwd_ + right_ * x + up_ * y);
        o = scene_.camera.position;
        if (scene_.camera.aperture_radius > 0.f) {
            const glm::vec3 focus_point = o + d * (focus_ / glm::dot(d, fwd_));
            const float r = scene_.camera.aperture_radius * std::sqrt(lx), phi = 2.f * kPi * ly;
            o += right_ * (r * std::cos(phi)) + up_ * (r * std::sin(phi));
            d = glm::normalize(focus_point - o);
        }
    }

    void shade(const EmbreeScene::Hit& hit, const glm::vec3& ro, const glm::vec3& rd, SurfacePoint& sp) const {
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
        const glm::vec4 t4 = b0 * m.tangents[i0] + b1 * m.tangents[i1] + b2 * m.tangents[i2];
        const float hand = m.tangents[i0].w < 0.f ? -1.f : 1.f;
        glm::vec3 t = glm::vec3(t4) - ns * glm::dot(ns, glm::vec3(t4));
        const float lt = glm::length(t);
        if (lt > 1e-8f) {
            t /= lt;
        } else {
            glm::vec3 unused;
            make_frame(ns, t, unused);
        }
        glm::vec3 b = hand * glm::cross(ns, t);  // +v
        // Two-sided: face the incoming ray.
        const glm::vec3 wo = -rd;
        if (glm::dot(ng, wo) < 0.f) ng = -ng;
        if (glm::dot(ns, ng) < 0.f) ns = -ns;
        sp.ng = ng;
        Bsdf& bs = sp.bsdf;
        glm::vec3 n = ns;
        if (slot.shading) {
            bs.eq3 = true;
            bs.brdf = slot.shading->brdf_at(sp.uv);
            if (opt_.meso == MesoMode::normal_map) {
                const glm::vec3 nt = slot.shading->normal_at(sp.uv);
                const glm::vec3 np = t * nt.x + b * nt.y + ns * nt.z;
                const float lp = glm::length(np);
                // A mapped normal the viewer sees from behind is bent like any other (set_frame).
                if (lp > 0.f && std::isfinite(lp) && glm::dot(np, ng) > 0.f) n = np / lp;
            }
        } else {
            bs.eq3 = false;
            bs.diffuse = slot.diffuse;
        }
        // The one treatment of shading normals for every BSDF (bsdf.h): bent towards the viewer where it
        // sees the shading normal from behind; directions folded above ng.
        bs.set_frame(n, t, b, ng, wo);
        (void)ro;
    }

    TriMesh displaced(const TriMesh& mesh, const ShadingMaterial& sm) const {
        const Material& mat = sm.material();
        const double width = mesh.uv_scale() / std::max(1e-6f, mat.tiling_u);  // texture width in object units
        const float amount = float(mat.depth * width);
        int level = opt_.displacement_level;
        if (level <= 0) {
            // About one vertex per height texel along each triangle edge, capped at ~4M triangles.
            const int tex_w = mat.height.image ? mat.height.image->spec().width : 1;
            double max_edge_uv = 0.0;
            for (size_t k = 0; k + 2 < mesh.indices.size(); k += 3)
                for (int e = 0; e < 3; ++e) {
                    const glm::vec2 d = mesh.uvs[mesh.indices[k + e]] - mesh.uvs[mesh.indices[k + (e + 1) % 3]];
                    max_edge_uv = std::max(max_edge_uv, double(glm::length(d)) * std::max(mat.tiling_u, mat.tiling_v));
                }
            level = int(std::ceil(max_edge_uv * tex_w));
            const double cap = std::sqrt(4.0e6 / std::max<size_t>(1, mesh.triangle_count()));
            level = std::clamp(level, 1, std::max(1, int(cap)));
        }
        return tessellate_displace(mesh, level, [&](glm::vec2 uv) { return amount * (sm.height_at(uv) - 0.5f); });
    }

    const Scene& scene_;
    const RenderOptions& opt_;
    EmbreeScene embree_;
    float eps_ = 1e-4f;
    int light_count_ = 0;
    glm::vec3 fwd_, right_, up_;
    float tan_half_ = 1.f, aspect_ = 1.f, focus_ = 1.f;
};

}  // namespace

RenderOptions options_from_scene(const Scene& scene) {
    RenderOptions o;
    o.width = scene.settings.width;
    o.height = scene.settings.height;
    o.spp = scene.settings.spp;
    o.max_depth = scene.settings.max_depth;
    o.seed = scene.settings.seed;
    o.target_error = scene.settings.target_error;
    o.min_spp = scene.settings.min_spp;
    o.meso = scene.settings.meso;
    o.displacement_level = scene.settings.displacement_level;
    return o;
}

bool render(const Scene& scene, const RenderOptions& opt, RenderResult& out, std::string& error) {
    Scene check = scene;  // validate() reads settings; the options may override them
    check.settings.width = opt.width;
    check.settings.height = opt.height;
    check.settings.spp = opt.spp;
    check.settings.max_depth = opt.max_depth;
    auto problems = check.validate();
    if (opt.width > 0 && opt.height > 0 && size_t(opt.width) * size_t(opt.height) > (size_t(1) << 28))
        problems.push_back("image has too many pixels");
    if (!problems.empty()) {
        error = "scene" + (scene.file.empty() ? std::string() : " '" + scene.file.string() + "'") + ": ";
        for (size_t i = 0; i < problems.size(); ++i) error += (i ? "; " : "") + problems[i];
        return false;
    }
    const int threads = opt.threads > 0 ? opt.threads : tbb::this_task_arena::max_concurrency();
    tbb::task_arena arena(threads);

    const auto t0 = std::chrono::steady_clock::now();
    Tracer tracer(scene, opt);
    bool built = false;
    arena.execute([&] { built = tracer.build(error); });
    if (!built) return false;
    const auto t1 = std::chrono::steady_clock::now();

    const int W = opt.width, H = opt.height;
    const size_t N = size_t(W) * H;
    out = RenderResult();
    out.width = W;
    out.height = H;
    out.seed = opt.seed;
    out.strategy = strategy_name(opt.strategy);
    out.build_seconds = std::chrono::duration<double>(t1 - t0).count();

    std::vector<double> sum(N * 3, 0.0), lum(N, 0.0), lum2(N, 0.0), aov(N * 7, 0.0);
    std::vector<int> count(N, 0);
    std::vector<uint8_t> done(N, 0);
    std::atomic<uint64_t> rays{0}, rejected{0}, samples{0};
    std::atomic<bool> stop{false};
    std::mutex progress_mutex;
    const uint64_t total_target = uint64_t(N) * uint64_t(opt.spp);
    const bool adaptive = opt.target_error > 0.f;
    const int batch = std::max(1, opt.batch);
    auto expired = [&] {
        if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return true;
        if (opt.time_limit > 0.0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() > opt.time_limit)
            return true;
        return false;
    };

    for (int pass_start = 0; pass_start < opt.spp && !stop.load(); pass_start += batch) {
        const int pass_end = std::min(opt.spp, pass_start + batch);
        std::atomic<size_t> active{0};
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<int>(0, H, 1), [&](const tbb::blocked_range<int>& rows) {
                for (int y = rows.begin(); y < rows.end(); ++y) {
                    if (stop.load(std::memory_order_relaxed) || expired()) {
                        stop.store(true);
                        return;
                    }
                    uint64_t row_rays = 0, row_rejected = 0, row_samples = 0;
                    for (int x = 0; x < W; ++x) {
                        const size_t k = size_t(y) * W + x;
                        if (done[k]) continue;
                        for (int s = pass_start; s < pass_end; ++s) {
                            glm::vec3 alb, nrm;
                            float dep;
                            glm::vec3 c = tracer.trace_path(uint32_t(k), uint32_t(s), x, y, alb, nrm, dep, row_rays);
                            if (!finite3(c) || c.x < 0.f || c.y < 0.f || c.z < 0.f) {
                                c = glm::vec3(0.f);  // counted as a black sample, so the estimate stays finite
                                ++row_rejected;
                            }
                            sum[3 * k] += c.x;
                            sum[3 * k + 1] += c.y;
                            sum[3 * k + 2] += c.z;
                            const double l = luminance(c);
                            lum[k] += l;
                            lum2[k] += l * l;
                            double* a = &aov[7 * k];
                            a[0] += alb.x; a[1] += alb.y; a[2] += alb.z;
                            a[3] += nrm.x; a[4] += nrm.y; a[5] += nrm.z;
                            a[6] += dep;
                            ++count[k];
                            ++row_samples;
                        }
                        if (adaptive && count[k] >= opt.min_spp) {
                            const double n = count[k], mean = lum[k] / n;
                            const double var = std::max(0.0, (lum2[k] / n - mean * mean) * n / std::max(1.0, n - 1.0));
                            const double rel = std::sqrt(var / n) / std::max(mean, 1e-3);
                            if (rel < opt.target_error) done[k] = 1;
                        }
                        if (!done[k] && pass_end < opt.spp) active.fetch_add(1, std::memory_order_relaxed);
                    }
                    rays += row_rays;
                    rejected += row_rejected;
                    samples += row_samples;
                    if (opt.progress && progress_mutex.try_lock()) {
                        opt.progress(std::min(1.0, double(samples.load()) / double(total_target)));
                        progress_mutex.unlock();
                    }
                }
            });
        });
        if (expired()) stop.store(true);
        if (adaptive && active.load() == 0 && !stop.load()) break;
    }
    const auto t2 = std::chrono::steady_clock::now();
    out.seconds = std::chrono::duration<double>(t2 - t1).count();
    out.rays = rays.load();
    out.rejected = rejected.load();
    out.samples = samples.load();
    out.stopped_early = stop.load();
    if (opt.progress) opt.progress(1.0);

    out.beauty.assign(N * 3, 0.f);
    out.albedo.assign(N * 3, 0.f);
    out.normal.assign(N * 3, 0.f);
    out.depth.assign(N, 0.f);
    out.spp.assign(N, 0.f);
    out.variance.assign(N, 0.f);
    int max_spp = 0;
    for (size_t k = 0; k < N; ++k) {
        const int n = count[k];
        max_spp = std::max(max_spp, n);
        out.spp[k] = float(n);
        if (n == 0) continue;
        const double inv = 1.0 / n;
        for (int c = 0; c < 3; ++c) {
            out.beauty[3 * k + c] = float(sum[3 * k + c] * inv);
            out.albedo[3 * k + c] = float(aov[7 * k + c] * inv);
            out.normal[3 * k + c] = float(aov[7 * k + 3 + c] * inv);
        }
        out.depth[k] = float(aov[7 * k + 6] * inv);
        const double mean = lum[k] * inv;
        const double var = n > 1 ? std::max(0.0, (lum2[k] * inv - mean * mean) * n / (n - 1.0)) : 0.0;
        out.variance[k] = float(var * inv);
    }
    // Float overflow of huge but finite sums is the only way left to a non-finite value.
    for (auto* v : {&out.beauty, &out.albedo, &out.normal, &out.depth, &out.variance})
        for (float& x : *v)
            if (!std::isfinite(x)) x = 0.f;
    out.max_spp = max_spp;
    return true;
}

double measure_embree_rays_per_second(const Scene& scene, uint64_t count, int threads) {
    RenderOptions opt = options_from_scene(scene);
    opt.meso = MesoMode::none;
    Tracer tracer(scene, opt);
    std::string error;
    tbb::task_arena arena(std::max(1, threads));
    bool ok = false;
    arena.execute([&] { ok = tracer.build(error); });
    if (!ok) return 0.0;
    const EmbreeScene& es = tracer.embree();
    const glm::vec3 lo = es.lower(), hi = es.upper();
    // The rays are made before the clock starts (a pool reused in turn), so only Embree is timed.
    const size_t pool = size_t(std::min<uint64_t>(count, uint64_t(1) << 20));
    std::vector<glm::vec3> org(pool), dir(pool);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, pool, 4096), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                PixelSampler rng(uint32_t(i), 0u, 12345u);
                org[i] = lo + (hi - lo) * glm::vec3(rng.next(), rng.next(), rng.next());
                const float z = 1.f - 2.f * rng.next(), rr = std::sqrt(std::max(0.f, 1.f - z * z)), phi = 2.f * kPi * rng.next();
                dir[i] = glm::vec3(rr * std::cos(phi), z, rr * std::sin(phi));
            }
        });
    });
    std::atomic<uint64_t> hits{0};
    const auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<uint64_t>(0, count, 4096), [&](const tbb::blocked_range<uint64_t>& r) {
            uint64_t h = 0;
            for (uint64_t i = r.begin(); i < r.end(); ++i) {
                const size_t k = size_t(i % pool);
                if (es.intersect(org[k], dir[k], 0.f).found()) ++h;
            }
            hits += h;
        });
    });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s > 0 ? double(count) / s : 0.0;
}

}  // namespace matgraph::render::trace
