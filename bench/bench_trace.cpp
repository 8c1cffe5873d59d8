// matgraph — bench/bench_trace.cpp
// The Embree path tracer measured side by side in one run:
//  1. against Blender's Cycles on one matched scene (same OBJ files, camera, diffuse materials, one quad area
//     light, constant environment, no denoising, no adaptive sampling, equal spp): paths per second and the
//     relative RMSE of each against its own high-spp reference (and the two references against each other);
//  2. matgraph's rays per second against a raw rtcIntersect1 loop on random rays in the same scene and on
//     the rays matgraph traces (rtcIntersect1 + rtcOccluded1); the latter also for every --scenes scene
//     (trace_scenes.csv) and for the paper's material of 3 (OUT_DIR/trace_rays.csv);
//  3. RMSE against time for BSDF sampling only, light sampling only, MIS, and MIS with adaptive sampling on a
//     painted anisotropic material under a synthetic HDR environment;
//  4. meso-geometry: normal mapping against true displacement (time and error).
// usage: bench_trace [OUT_DIR=bench/results] [--no-cycles] [--quick] [--isolate] [--matched-only] [--scenes]
// --matched-only stops after 1 + 2. --noise: the isolating variants at 64 spp by both, each error against a
// 1024-spp matgraph reference (the references agree, see --isolate), into OUT_DIR/trace_noise.csv.
// --isolate renders only the simplified variants of the matched scene (floor only, sky only, quad only,
// direct light only) by both renderers, against closed forms where there are, into OUT_DIR/trace_isolate.csv.
// --scenes [--scene NAME]: the Cornell box, a smooth low-poly mesh on a floor under a quad and a sky,
// Veach's MIS scene (GGX plates, sphere lights), and the matched scene's objects under an HDR sky with a
// sun (hdr), by both renderers: agreement of the references (mean, 4x4
// tiles, silhouettes) and the time matgraph needs to reach Cycles' 64-spp error, into
// OUT_DIR/trace_scenes.csv and trace_equal_error.csv. matgraph is compared under Cycles' convention for
// directions below the geometric surface (dropped: RenderOptions::fold_below_surface off), and a second
// matgraph reference with its default fold says per region how much light the fold keeps that the drop
// loses. --fold (with --scenes): the comparison and the timed runs use the fold too.
// Writes OUT_DIR/trace_*.csv; bench/plot_trace.py draws docs/charts/trace_*.png. Timings of the matched
// scene are the best of 3 runs (the machine may be shared).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <nlohmann/json.hpp>

#include "core/math.h"
#include "render/shading.h"
#include "render/trace/embree_scene.h"
#include "render/trace/film.h"
#include "render/trace/integrator.h"
#include "render/trace/scene.h"

using namespace matgraph::render;
using namespace matgraph::render::trace;
namespace fs = std::filesystem;
using matgraph::kPi;

namespace {


// sqrt(mean((a - b)^2)) / mean(b) over all pixels and channels.
double rel_rmse(const std::vector<float>& a, const std::vector<float>& b) {
    double se = 0, m = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        se += double(a[i] - b[i]) * (a[i] - b[i]);
        m += b[i];
    }
    return std::sqrt(se / a.size()) / std::max(1e-12, m / a.size());
}

// Adaptive sampling aimed at `uniform_error`, uniform sampling's error at `spp`, as a user would ask for
// it: up to four times spp where the noise is, down to an eighth of it (at least 4) where there is none,
// passes of the default 8 samples. The rule's error model counts the sampler's stratification as it is at
// 4 samples (adaptive.cpp), so the error usually lands below the target.
void adaptive_options(RenderOptions& r, int spp, double uniform_error) {
    r.spp = std::min(4 * spp, 4096);
    r.min_spp = std::max(4, spp / 8);
    r.target_error = float(uniform_error);
}

double mean(const std::vector<float>& a) {
    double m = 0;
    for (float v : a) m += v;
    return m / a.size();
}

bool read_rgb(const fs::path& f, int w, int h, std::vector<float>& out) {
    OIIO::ImageBuf in(f.string());
    if (!in.read(0, 0, true, OIIO::TypeDesc::FLOAT) || in.spec().width != w || in.spec().height != h) return false;
    out.resize(size_t(w) * h * 3);
    OIIO::ROI roi = in.roi();
    roi.chbegin = 0;
    roi.chend = 3;
    return in.get_pixels(roi, OIIO::TypeDesc::FLOAT, out.data());
}

struct Matched {
    Scene scene;
    nlohmann::json blender;
    // Sphere lights the camera sees (centre, radius): their pixels are masked before comparing (both
    // renderers show them; their edges' noise from a radiance in the hundreds would swamp every error).
    std::vector<glm::vec4> visible_spheres;
    // Pixels brighter than 1.5 see an area light (Cycles hides those from camera rays): masked before
    // comparing. Off where the bright pixels are sunlit surfaces both renderers show.
    bool mask_bright = true;
};

// Which parts of the matched scene a render has (the isolating variants leave some out).
struct Parts {
    bool floor = true, sphere = true, cloth = true;
    bool light = true;
    bool environment = true;
};

// The Cycles scene: floor, sphere and cloth patch, each its own OBJ, diffuse; a quad light; constant sky.
Matched matched_scene(const fs::path& dir, int w, int h, const Parts& parts = Parts()) {
    Matched m;
    Scene& s = m.scene;
    struct Item { const char* name; TriMesh mesh; glm::vec3 albedo; };
    TriMesh sphere = make_sphere(0.6f, 64, 32), cloth = make_cloth(1.6f, 48);
    transform_mesh(sphere, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -0.8f, 0.6f, 0.f, 1));
    transform_mesh(cloth, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.9f, 0.45f, 0.3f, 1));
    std::vector<Item> items;
    if (parts.floor) items.push_back({"floor", make_plane(6.f, 1), glm::vec3(0.6f)});
    if (parts.sphere) items.push_back({"sphere", sphere, glm::vec3(0.8f, 0.3f, 0.2f)});
    if (parts.cloth) items.push_back({"cloth", cloth, glm::vec3(0.2f, 0.5f, 0.8f)});
    m.blender["objects"] = nlohmann::json::array();
    for (auto& it : items) {
        std::string err;
        const fs::path obj = dir / (std::string("trace_") + it.name + ".obj");
        save_obj(it.mesh, obj, err);
        TriMesh back;
        load_obj(obj, back, err);  // both renderers see exactly the file's geometry
        s.materials.push_back(MaterialSlot{it.name, it.albedo, nullptr, {}});
        s.objects.push_back(SceneObject{it.name, std::make_shared<const TriMesh>(std::move(back)), int(s.materials.size()) - 1});
        m.blender["objects"].push_back({{"obj", fs::absolute(obj).string()}, {"diffuse", {it.albedo.x, it.albedo.y, it.albedo.z}}});
    }
    const glm::vec3 corner(0.f, 3.f, -0.5f), e1(1, 0, 0), e2(0, 0, 1);
    const float radiance = 10.f;
    if (parts.light) s.lights.push_back(Light::make_quad(corner, e1, e2, glm::vec3(radiance), false));
    if (parts.environment) s.environment = Environment::constant(glm::vec3(0.3f));
    s.camera.position = glm::vec3(0.f, 2.2f, 4.5f);
    s.camera.look_at = glm::vec3(0.f, 0.5f, 0.f);
    s.camera.fov_y_deg = 40.f;
    s.settings.width = w;
    s.settings.height = h;
    m.blender["camera"] = {{"position", {0.f, 2.2f, 4.5f}}, {"look_at", {0.f, 0.5f, 0.f}}, {"fov", 40.f}};
    m.blender["light"] = nullptr;
    m.blender["environment"] = nullptr;
    if (parts.light)
        m.blender["light"] = {{"corner", {corner.x, corner.y, corner.z}}, {"edge1", {e1.x, e1.y, e1.z}},
                              {"edge2", {e2.x, e2.y, e2.z}}, {"radiance", radiance}};
    if (parts.environment) m.blender["environment"] = {0.3f, 0.3f, 0.3f};
    m.blender["width"] = w;
    m.blender["height"] = h;
    return m;
}

// Cycles counts bounces after the first hit (max_bounces 0 = direct light only); matgraph's max_depth counts
// the surface vertices that sample lights (1 = direct light only). `depth` is matgraph's.
bool run_cycles(nlohmann::json params, const fs::path& dir, int spp, int depth, const std::string& tag,
                std::vector<float>& img, double& seconds, int seed = 0) {
    params["spp"] = spp;
    params["max_bounces"] = std::max(0, depth - 1);
    params["seed"] = seed;
    params["threads"] = 2;
    params["output"] = fs::absolute(dir / ("trace_cycles_" + tag + ".exr")).string();
    params["timing"] = fs::absolute(dir / ("trace_cycles_" + tag + ".json")).string();
    const fs::path pfile = dir / ("trace_cycles_" + tag + "_params.json");
    std::ofstream(pfile) << params.dump(2);
    const std::string script = std::string(MATGRAPH_SOURCE_DIR) + "/bench/bench_cycles/render_cycles.py";
    const std::string cmd = "blender -b --factory-startup -noaudio -P '" + script + "' -- '" + fs::absolute(pfile).string() +
                            "' > '" + (dir / ("trace_cycles_" + tag + ".log")).string() + "' 2>&1";
    if (std::system(cmd.c_str()) != 0) return false;
    std::ifstream t(params["timing"].get<std::string>());
    if (!t) return false;
    seconds = nlohmann::json::parse(t)["seconds"].get<double>();
    return read_rgb(params["output"].get<std::string>(), params["width"], params["height"], img);
}

// Cycles' reference of a scene: one render, or, with several emissive meshes, one render per emitter with
// the others' emission at 0 (still there, black and opaque), summed. Cycles 3.4 picks mesh-light
// triangles by area alone, so in one render the smallest of Veach's spheres (0.2% of the emitting area, a
// quarter of the power) gets 0.2% of the light samples and stays grainy at 4096 spp; alone it gets them
// all. Light transport is linear in the emission, so the sum is the full scene. Each pass takes
// spp / emitters samples: the same time as the single render.
bool run_cycles_reference(const nlohmann::json& params, const fs::path& dir, int spp, int depth,
                          const std::string& tag, std::vector<float>& img, double& seconds, int seed) {
    std::vector<size_t> emitters;
    for (size_t i = 0; i < params["objects"].size(); ++i)
        if (params["objects"][i].contains("emission")) emitters.push_back(i);
    if (emitters.size() < 2) return run_cycles(params, dir, spp, depth, tag, img, seconds, seed);
    img.clear();
    seconds = 0;
    const int pass_spp = std::max(1, spp / int(emitters.size()));
    for (size_t k = 0; k < emitters.size(); ++k) {
        nlohmann::json p = params;
        for (size_t j = 0; j < emitters.size(); ++j)
            if (j != k) p["objects"][emitters[j]]["emission"] = 0.0;
        std::vector<float> part;
        double s = 0;
        if (!run_cycles(p, dir, pass_spp, depth, tag + "_emitter" + std::to_string(k), part, s,
                        seed + int(k)))
            return false;
        if (img.empty()) img.assign(part.size(), 0.f);
        for (size_t i = 0; i < part.size(); ++i) img[i] += part[i];
        seconds += s;
    }
    return true;
}

// matgraph's rays per second on a render with options `o` against raw Embree (rtcIntersect1 and
// rtcOccluded1 in a bare loop) on the rays that render traces, in the same Embree scene, and with
// `random_rays` on random rays in the scene too: each the best of 3, the raw loops run between matgraph's
// repeats so that both see about the same load.
struct RayRates {
    double matgraph = 0, raw = 0;  // rays per second
    double raw_random = 0;         // raw Embree on random rays (with random_rays)
    RenderResult fastest;          // the fastest of the renders (all give the same image)
    double ratio() const { return raw > 0 ? matgraph / raw : 0.0; }
};
RayRates measure_ray_rates(const Scene& scene, const RenderOptions& o, uint64_t raw_rays,
                           bool random_rays = false) {
    RayRates out;
    std::string err;
    for (int k = 0; k < 3; ++k) {
        RenderResult r;
        if (!trace::render(scene, o, r, err) || !(r.seconds > 0)) return RayRates{};
        if (k == 0 || r.seconds < out.fastest.seconds) out.fastest = std::move(r);
        if (random_rays)
            out.raw_random =
                std::max(out.raw_random, measure_embree_rays_per_second(scene, raw_rays, o.threads));
        out.raw = std::max(out.raw, measure_embree_on_traced_rays(scene, o, raw_rays, o.threads));
    }
    out.matgraph = out.fastest.rays / out.fastest.seconds;
    return out;
}

// The direction of the camera ray through image position (fx, fy) in pixels (matgraph's pinhole camera).
glm::vec3 pixel_direction(const Camera& c, int W, int H, float fx, float fy) {
    const glm::vec3 fwd = glm::normalize(c.look_at - c.position), right = glm::normalize(glm::cross(fwd, c.up)),
                    up = glm::cross(right, fwd);
    const float th = std::tan(0.5f * c.fov_y_deg * kPi / 180.f), aspect = float(W) / H;
    const float sx = (2.f * fx / W - 1.f) * th * aspect, sy = (1.f - 2.f * fy / H) * th;
    return glm::normalize(fwd + right * sx + up * sy);
}

// What coherent packets save on camera rays: the scene's primary rays (spp jittered rays per pixel,
// pixels in scanline order) traced on one thread through rtcIntersect1 one by one and through
// EmbreeScene::intersect8 in packets of 8 samples of one pixel, as the tracer groups them; each the best
// of 3 runs, in an EmbreeScene as the tracer builds it.
struct PrimaryRayRates {
    double single = 0, packets = 0;  // rays per second
    bool same_hits = false;          // both found the same hits, bit for bit
};
PrimaryRayRates measure_primary_packets(const Scene& scene, int W, int H, int spp) {
    PrimaryRayRates out;
    if (spp % 8 != 0) return out;
    std::vector<std::shared_ptr<const TriMesh>> meshes;
    for (const auto& o : scene.objects) meshes.push_back(o.mesh);
    EmbreeScene es;
    std::string err;
    if (!es.build(meshes, err)) return out;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> jitter(0.f, 1.f);
    std::vector<glm::vec3> dirs;
    dirs.reserve(size_t(W) * H * spp);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int s = 0; s < spp; ++s)
                dirs.push_back(pixel_direction(scene.camera, W, H, x + jitter(rng), y + jitter(rng)));
    const glm::vec3 org = scene.camera.position;
    std::vector<EmbreeScene::Hit> hits1(dirs.size()), hits8(dirs.size());
    auto timed = [](auto&& trace) {
        double best = 1e30;
        for (int r = 0; r < 3; ++r) {
            const auto t0 = std::chrono::steady_clock::now();
            trace();
            best =
                std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        return best;
    };
    const double t1 = timed([&] {
        for (size_t i = 0; i < dirs.size(); ++i) hits1[i] = es.intersect(org, dirs[i], 0.f);
    });
    const double t8 = timed([&] {
        const bool valid[8] = {true, true, true, true, true, true, true, true};
        const glm::vec3 orgs[8] = {org, org, org, org, org, org, org, org};
        const float tnear[8] = {};
        for (size_t base = 0; base < dirs.size(); base += 8)
            es.intersect8(valid, 8, orgs, &dirs[base], tnear, &hits8[base]);
    });
    out.single = t1 > 0 ? dirs.size() / t1 : 0;
    out.packets = t8 > 0 ? dirs.size() / t8 : 0;
    out.same_hits = std::equal(hits1.begin(), hits1.end(), hits8.begin(), [](const auto& a, const auto& b) {
        return a.geom == b.geom && a.prim == b.prim && std::memcmp(&a.t, &b.t, sizeof(float)) == 0 &&
               std::memcmp(&a.u, &b.u, sizeof(float)) == 0 && std::memcmp(&a.v, &b.v, sizeof(float)) == 0;
    });
    return out;
}

// The closed-form image of a variant with the floor alone or the sphere alone (no interreflection, no
// shadows): albedo/pi * irradiance from the quad and/or the constant sky, the sky where camera rays miss;
// each pixel the mean of 4x4 positions (the box filter). The sphere is the exact one the mesh approximates.
std::vector<float> closed_form(const Scene& s, int W, int H, bool floor, glm::vec3 albedo, float sky) {
    std::vector<float> img(size_t(W) * H * 3, 0.f);
    const Camera& c = s.camera;
    const glm::dvec3 centre(-0.8, 0.6, 0.0);
    const double radius = 0.6;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            glm::dvec3 acc(0.0);
            for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                    const glm::dvec3 d(pixel_direction(c, W, H, x + (i + 0.5f) / 4, y + (j + 0.5f) / 4)),
                        o(c.position);
                    double t = -1;
                    glm::dvec3 n(0, 1, 0);
                    if (floor) {
                        t = d.y < 0 ? -o.y / d.y : -1;
                        const glm::dvec3 p = o + t * d;
                        if (std::abs(p.x) > 3 || std::abs(p.z) > 3) t = -1;
                    } else {
                        const glm::dvec3 oc = o - centre;
                        const double b = glm::dot(oc, d), disc = b * b - (glm::dot(oc, oc) - radius * radius);
                        if (disc >= 0) t = -b - std::sqrt(disc);
                        if (t > 0) n = glm::normalize(o + t * d - centre);
                    }
                    if (t <= 0) {
                        acc += glm::dvec3(sky);
                        continue;
                    }
                    const glm::dvec3 p = o + t * d;
                    double E = kPi * sky;
                    for (const Light& l : s.lights)
                        E += double(l.radiance.x) * quad_irradiance_per_radiance(p, n, l);
                    acc += glm::dvec3(albedo) / double(kPi) * E;
                }
            for (int k = 0; k < 3; ++k) img[(size_t(y) * W + x) * 3 + k] = float(acc[k] / 16);
        }
    return img;
}

// A painted anisotropic material: an elongated, off-centre two-colour lobe with a radial rotation field
// and a bumpy height map, all procedural.
Material anisotropic_material() {
    Material m;
    const int n = 128;
    OIIO::ImageBuf spec(OIIO::ImageSpec(n, n, 3, OIIO::TypeDesc::FLOAT));
    std::vector<float> px(size_t(n) * n * 3);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const float s = 2 * (x + 0.5f) / n - 1, t = 1 - 2 * (y + 0.5f) / n;
            const float a = std::exp(-0.5f * (s * s / (0.35f * 0.35f) + t * t / (0.06f * 0.06f)));
            const float b = std::exp(-0.5f * ((s - 0.3f) * (s - 0.3f) + (t + 0.2f) * (t + 0.2f)) / (0.05f * 0.05f));
            px[(y * n + x) * 3 + 0] = 1.2f * a + 0.3f * b;
            px[(y * n + x) * 3 + 1] = 0.9f * a + 0.6f * b;
            px[(y * n + x) * 3 + 2] = 0.5f * a + 1.2f * b;
        }
    spec.set_pixels(spec.roi(), OIIO::TypeDesc::FLOAT, px.data());
    m.specular_maps = {Map(std::make_shared<const OIIO::ImageBuf>(std::move(spec)))};
    const int r = 64;
    std::vector<float> rot(r * r), hgt(r * r), dif(r * r * 3);
    for (int y = 0; y < r; ++y)
        for (int x = 0; x < r; ++x) {
            const float u = (x + 0.5f) / r - 0.5f, v = 0.5f - (y + 0.5f) / r;
            rot[y * r + x] = std::atan2(v, u);  // circular brushing around the centre
            hgt[y * r + x] = 0.5f + 0.25f * std::sin(12 * kPi * u) * std::sin(12 * kPi * v);
            dif[(y * r + x) * 3 + 0] = 0.12f;
            dif[(y * r + x) * 3 + 1] = 0.08f + 0.04f * (x / 8 % 2);
            dif[(y * r + x) * 3 + 2] = 0.05f;
        }
    auto img = [&](int c, const std::vector<float>& p) {
        OIIO::ImageBuf b(OIIO::ImageSpec(r, r, c, OIIO::TypeDesc::FLOAT));
        b.set_pixels(b.roi(), OIIO::TypeDesc::FLOAT, p.data());
        return std::make_shared<const OIIO::ImageBuf>(std::move(b));
    };
    m.rotation = Map(img(1, rot));
    m.height = Map(img(1, hgt));
    m.diffuse = Map(img(3, dif));
    m.fresnel = Map(std::vector<float>{0.2f});
    m.depth = 0.01f;
    return m;
}

// A small synthetic HDR sky: a blue gradient, a warm horizon and a small sun 5000 times brighter.
Environment synthetic_sky() {
    const int w = 128, h = 64;
    std::vector<float> px(size_t(w) * h * 3);
    const glm::vec3 sun = glm::normalize(glm::vec3(0.5f, 0.6f, -0.6f));
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const float th = kPi * (j + 0.5f) / h, ph = (float(i + 0.5f) / w - 0.5f) * 2 * kPi;
            const glm::vec3 d(std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph));
            glm::vec3 c = d.y > 0 ? glm::mix(glm::vec3(0.9f, 0.7f, 0.5f), glm::vec3(0.2f, 0.35f, 0.8f), std::sqrt(d.y))
                                  : glm::vec3(0.15f, 0.12f, 0.1f);
            if (glm::dot(d, sun) > std::cos(3.f * kPi / 180)) c = glm::vec3(3000.f, 2600.f, 2000.f);
            for (int k = 0; k < 3; ++k) px[(size_t(j) * w + i) * 3 + k] = c[k];
        }
    return Environment::from_pixels(px, w, h, 1.f, 0.f);
}

// ---- --scenes: benchmark scenes the tracer was not tuned on, by both renderers ----------------------------

// A box [lo, hi] turned by `yaw` radians about +y, six faces with their own vertices (flat).
TriMesh box_mesh(glm::vec3 lo, glm::vec3 hi, float yaw) {
    TriMesh m;
    const glm::vec3 c = 0.5f * (lo + hi);
    auto put = [&](glm::vec3 p) {
        p -= c;
        const float x = std::cos(yaw) * p.x + std::sin(yaw) * p.z, z = -std::sin(yaw) * p.x + std::cos(yaw) * p.z;
        return glm::vec3(x, p.y, z) + c;
    };
    for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            glm::vec3 q[4];
            for (int k = 0; k < 4; ++k) {
                glm::vec3 p;
                p[axis] = side ? hi[axis] : lo[axis];
                p[a1] = (k == 1 || k == 2) ? hi[a1] : lo[a1];
                p[a2] = (k >= 2) ? hi[a2] : lo[a2];
                q[k] = put(p);
            }
            const uint32_t base = uint32_t(m.positions.size());
            for (int k = 0; k < 4; ++k) {
                m.positions.push_back(q[k]);
                m.uvs.push_back(glm::vec2((k == 1 || k == 2) ? 1.f : 0.f, k >= 2 ? 1.f : 0.f));
            }
            // Outward winding.
            if (side) m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
            else m.indices.insert(m.indices.end(), {base, base + 2, base + 1, base, base + 3, base + 2});
        }
    compute_normals(m);
    compute_tangents(m);
    return m;
}

// Smooth normals weighted by each face's corner angle, as Blender computes them for "shade smooth", so
// that both renderers shade a low-poly mesh with the same normals.
void angle_weighted_normals(TriMesh& m) {
    std::vector<glm::vec3> n(m.positions.size(), glm::vec3(0.f));
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            const uint32_t i = m.indices[t + k], j = m.indices[t + (k + 1) % 3], l = m.indices[t + (k + 2) % 3];
            const glm::vec3 e1 = m.positions[j] - m.positions[i], e2 = m.positions[l] - m.positions[i];
            const glm::vec3 f = glm::cross(e1, e2);
            if (glm::length(f) <= 0.f) continue;
            const float ang = std::acos(std::clamp(glm::dot(glm::normalize(e1), glm::normalize(e2)), -1.f, 1.f));
            n[i] += glm::normalize(f) * ang;
        }
    for (size_t i = 0; i < n.size(); ++i) m.normals[i] = glm::length(n[i]) > 0.f ? glm::normalize(n[i]) : m.normals[i];
    compute_tangents(m);
}

// `roughness` > 0: a GGX reflector of colour `albedo` (Cycles' Glossy BSDF, MaterialSlot::ggx_alpha).
void add_object(Matched& m, const fs::path& dir, const std::string& scene, const std::string& name,
                const TriMesh& mesh, glm::vec3 albedo, float roughness = 0.f) {
    std::string err;
    const fs::path obj = dir / ("trace_" + scene + "_" + name + ".obj");
    save_obj(mesh, obj, err);
    TriMesh back;
    load_obj(obj, back, err);  // both renderers see exactly the file's geometry
    Scene& s = m.scene;
    s.materials.push_back(MaterialSlot{name, albedo, nullptr, {}, roughness * roughness});
    s.objects.push_back(SceneObject{name, std::make_shared<const TriMesh>(std::move(back)), int(s.materials.size()) - 1});
    nlohmann::json item = {{"obj", fs::absolute(obj).string()}, {"diffuse", {albedo.x, albedo.y, albedo.z}}};
    if (roughness > 0.f) item["roughness"] = roughness;
    m.blender["objects"].push_back(item);
}

// A sphere light: matgraph's analytic one; for Cycles an emissive UV sphere (Cycles 3.4's point light of a
// radius is a disc facing the shading point, which subtends less than the sphere: 6% at a distance of 4
// radii), 128 x 64 faces, its radius scaled so that its area is the sphere's (the inscribed mesh's is 0.1%
// smaller). Emission shader strength = radiance.
void add_sphere_light(Matched& m, const fs::path& dir, const std::string& scene, const std::string& name,
                      glm::vec3 c, float radius, float radiance) {
    m.scene.lights.push_back(Light::make_sphere(c, radius, glm::vec3(radiance)));
    TriMesh mesh = make_sphere(1.f, 128, 64);
    const float r = radius * float(std::sqrt(4.0 * matgraph::kPiD / mesh.area()));
    transform_mesh(mesh, glm::mat4(r, 0, 0, 0, 0, r, 0, 0, 0, 0, r, 0, c.x, c.y, c.z, 1));
    std::string err;
    const fs::path obj = dir / ("trace_" + scene + "_" + name + ".obj");
    save_obj(mesh, obj, err);
    m.blender["objects"].push_back({{"obj", fs::absolute(obj).string()}, {"emission", radiance}});
    m.visible_spheres.push_back(glm::vec4(c, radius));
}

void set_camera(Matched& m, glm::vec3 pos, glm::vec3 look, float fov, int w, int h) {
    Scene& s = m.scene;
    s.camera.position = pos;
    s.camera.look_at = look;
    s.camera.fov_y_deg = fov;
    s.settings.width = w;
    s.settings.height = h;
    m.blender["camera"] = {{"position", {pos.x, pos.y, pos.z}}, {"look_at", {look.x, look.y, look.z}}, {"fov", fov}};
    m.blender["light"] = nullptr;
    m.blender["environment"] = nullptr;
    m.blender["width"] = w;
    m.blender["height"] = h;
}

void set_camera_light(Matched& m, glm::vec3 pos, glm::vec3 look, float fov, glm::vec3 corner, glm::vec3 e1,
                      glm::vec3 e2, float radiance, float sky, int w, int h) {
    Scene& s = m.scene;
    set_camera(m, pos, look, fov, w, h);
    s.lights.push_back(Light::make_quad(corner, e1, e2, glm::vec3(radiance), false));
    m.blender["light"] = {{"corner", {corner.x, corner.y, corner.z}},
                          {"edge1", {e1.x, e1.y, e1.z}},
                          {"edge2", {e2.x, e2.y, e2.z}},
                          {"radiance", radiance}};
    if (sky > 0.f) {
        s.environment = Environment::constant(glm::vec3(sky));
        m.blender["environment"] = {sky, sky, sky};
    }
}

// The Cornell box (after the Cornell data: white, red and green walls, two boxes, a ceiling light), 2 units.
Matched cornell_scene(const fs::path& dir, int w, int h) {
    Matched m;
    m.blender["objects"] = nlohmann::json::array();
    const glm::vec3 white(0.73f), red(0.63f, 0.065f, 0.05f), green(0.14f, 0.45f, 0.09f);
    auto wall = [&](const char* name, glm::mat4 t, glm::vec3 c) {
        TriMesh p = make_plane(2.f, 1);
        transform_mesh(p, t);
        add_object(m, dir, "cornell", name, p, c);
    };
    const float hp = 0.5f * kPi;
    wall("floor", glm::mat4(1.f), white);
    wall("ceiling", glm::mat4(1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0, 0, 2, 0, 1), white);
    wall("back", glm::mat4(1, 0, 0, 0, 0, std::cos(hp), std::sin(hp), 0, 0, -std::sin(hp), std::cos(hp), 0, 0, 1, -1, 1), white);
    wall("left", glm::mat4(0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, -1, 1, 0, 1), red);
    wall("right", glm::mat4(0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 1, 1, 0, 1), green);
    add_object(m, dir, "cornell", "tall", box_mesh({-0.7f, 0.f, -0.6f}, {-0.1f, 1.2f, 0.f}, 0.3f), white);
    add_object(m, dir, "cornell", "short", box_mesh({0.1f, 0.f, -0.1f}, {0.7f, 0.6f, 0.5f}, -0.3f), white);
    set_camera_light(m, {0.f, 1.f, 3.9f}, {0.f, 1.f, 0.f}, 39.f, {-0.25f, 1.98f, -0.2f}, {0.5f, 0.f, 0.f},
                     {0.f, 0.f, 0.4f}, 17.f, 0.f, w, h);
    return m;
}

// A smooth-shaded low-poly head-like ellipsoid (12 x 6 faces) on a floor under a quad light and a sky.
Matched lowpoly_scene(const fs::path& dir, int w, int h) {
    Matched m;
    m.blender["objects"] = nlohmann::json::array();
    add_object(m, dir, "lowpoly", "floor", make_plane(6.f, 1), glm::vec3(0.6f));
    TriMesh head = make_sphere(1.f, 12, 6);
    transform_mesh(head, glm::mat4(0.55f, 0, 0, 0, 0, 0.7f, 0, 0, 0, 0, 0.6f, 0, 0.f, 0.7f, 0.f, 1));
    angle_weighted_normals(head);
    add_object(m, dir, "lowpoly", "head", head, glm::vec3(0.8f, 0.6f, 0.45f));
    set_camera_light(m, {0.f, 1.5f, 3.6f}, {0.f, 0.6f, 0.f}, 38.f, {0.6f, 2.8f, -0.2f}, {0.8f, 0.f, 0.f},
                     {0.f, 0.f, 0.8f}, 8.f, 0.3f, w, h);
    return m;
}

// A lat-long HDR sky for the "hdr" scene (row 0 = zenith, matgraph's mapping): warmer towards +x and
// cooler towards -x, so that the sky the camera sees differs with azimuth as well as with height, a ground
// colour below the horizon, and a sun of 5 degrees radius.
std::vector<float> hdr_sky_pixels(int w, int h) {
    std::vector<float> px(size_t(w) * h * 3);
    const glm::vec3 sun = glm::normalize(glm::vec3(-0.7f, 0.55f, -0.45f));
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const float th = kPi * (j + 0.5f) / h, ph = (float(i + 0.5f) / w - 0.5f) * 2 * kPi;
            const glm::vec3 d(std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph));
            const float warm = 0.5f + 0.5f * d.x;
            glm::vec3 c = d.y > 0
                              ? glm::mix(glm::vec3(0.9f, 0.75f, 0.55f) * (0.6f + warm),
                                         glm::vec3(0.25f, 0.4f, 0.9f) * (1.4f - 0.6f * warm), std::sqrt(d.y))
                              : glm::vec3(0.2f, 0.16f, 0.12f) * (0.7f + 0.6f * warm);
            if (glm::dot(d, sun) > std::cos(5.f * kPi / 180)) c = glm::vec3(520.f, 480.f, 420.f);
            for (int k = 0; k < 3; ++k) px[(size_t(j) * w + i) * 3 + k] = c[k];
        }
    return px;
}

// The matched scene's floor, ball and cloth patch, diffuse, under an HDR sky with a sun and no other light:
// the environment's importance sampling and MIS against Cycles' (the map written as EXR for Blender, looked
// up at the nearest texel by both). The paper's material has no Cycles counterpart, so the cloth is diffuse.
Matched hdr_scene(const fs::path& dir, int w, int h) {
    Matched m;
    m.mask_bright = false;
    m.blender["objects"] = nlohmann::json::array();
    add_object(m, dir, "hdr", "floor", make_plane(6.f, 1), glm::vec3(0.6f));
    TriMesh ball = make_sphere(0.6f, 64, 32), cloth = make_cloth(1.6f, 48);
    transform_mesh(ball, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -0.8f, 0.6f, 0.f, 1));
    transform_mesh(cloth, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.9f, 0.45f, 0.3f, 1));
    add_object(m, dir, "hdr", "ball", ball, glm::vec3(0.8f, 0.3f, 0.2f));
    add_object(m, dir, "hdr", "cloth", cloth, glm::vec3(0.2f, 0.5f, 0.8f));
    set_camera(m, {0.f, 1.3f, 4.4f}, {0.f, 0.7f, 0.f}, 40.f, w, h);
    const int sw = 256, sh = 128;
    std::vector<float> px = hdr_sky_pixels(sw, sh);
    const fs::path exr = dir / "trace_hdr_sky.exr";
    OIIO::ImageBuf sky(OIIO::ImageSpec(sw, sh, 3, OIIO::TypeDesc::FLOAT));
    sky.set_pixels(sky.roi(), OIIO::TypeDesc::FLOAT, px.data());
    if (!sky.write(exr.string()))
        std::fprintf(stderr, "bench_trace: cannot write %s\n", exr.string().c_str());
    m.blender["environment_map"] = fs::absolute(exr).string();
    m.scene.environment = Environment::from_pixels(std::move(px), sw, sh, 1.f, 0.f);
    return m;
}

// After Veach's MIS scene (thesis, fig. 9.2): four glossy plates from nearly mirror-like to rough, tilted so
// that the camera sees the lights' reflections across them, and four sphere lights of one power whose radii
// span 20x, over a diffuse floor and back wall. Each plate is best sampled by a different strategy: BSDF
// sampling for the sharp plates and big lights, light sampling for the rough plates and small lights.
Matched veach_scene(const fs::path& dir, int w, int h) {
    Matched m;
    m.blender["objects"] = nlohmann::json::array();
    add_object(m, dir, "veach", "floor", make_plane(12.f, 1), glm::vec3(0.4f));
    TriMesh wall = make_plane(12.f, 1);
    transform_mesh(wall, glm::mat4(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 3, -3.5f, 1));  // +y normal -> +z
    add_object(m, dir, "veach", "wall", wall, glm::vec3(0.4f));
    const glm::vec3 cam(0.f, 2.f, 4.5f), lights_mid(0.f, 2.6f, -2.2f);
    const float roughness[4] = {0.1f, 0.2f, 0.35f, 0.55f};
    for (int i = 0; i < 4; ++i) {
        const glm::vec3 c(0.f, 0.35f + 0.3f * i, 1.2f - 0.75f * i);
        const glm::vec3 n = glm::normalize(glm::normalize(cam - c) + glm::normalize(lights_mid - c));
        const glm::vec3 x(1, 0, 0), z = glm::cross(x, n);  // the plane's +y goes to n
        TriMesh plate = make_plane(1.f, 1);
        const glm::vec3 X = x * 3.6f, Z = z * 0.6f;
        transform_mesh(plate,
                       glm::mat4(X.x, X.y, X.z, 0, n.x, n.y, n.z, 0, Z.x, Z.y, Z.z, 0, c.x, c.y, c.z, 1));
        add_object(m, dir, "veach", "plate" + std::to_string(i), plate, glm::vec3(0.7f), roughness[i]);
    }
    const float radii[4] = {0.03f, 0.1f, 0.25f, 0.6f};
    for (int i = 0; i < 4; ++i)
        add_sphere_light(m, dir, "veach", "light" + std::to_string(i),
                         lights_mid + glm::vec3(-1.65f + 1.1f * i, 0, 0), radii[i],
                         0.5f / (radii[i] * radii[i]));  // one power for all
    set_camera(m, cam, {0.f, 1.1f, 0.f}, 40.f, w, h);
    return m;
}

// The pixels whose box (5 x 5 positions over it, edges included) sees one of `spheres` straight from the
// camera.
std::vector<uint8_t> sphere_pixels(const Scene& s, const std::vector<glm::vec4>& spheres, int W, int H) {
    std::vector<uint8_t> seen(size_t(W) * H, 0);
    const Camera& c = s.camera;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int j = 0; j < 5 && !seen[size_t(y) * W + x]; ++j)
                for (int i = 0; i < 5; ++i) {
                    const glm::vec3 d = pixel_direction(c, W, H, x + i / 4.f, y + j / 4.f);
                    for (const glm::vec4& sp : spheres) {
                        const glm::vec3 oc = glm::vec3(sp) - c.position;
                        const float along = glm::dot(oc, d), r = 1.05f * sp.w;
                        if (along > 0.f && glm::dot(oc, oc) - along * along < r * r)
                            seen[size_t(y) * W + x] = 1;
                    }
                }
    return seen;
}

// Mean of the region `px` (pixel indices) of an RGB image.
double region_mean(const std::vector<float>& img, const std::vector<int>& px) {
    double s = 0;
    for (int k : px) s += img[3 * size_t(k)] + img[3 * size_t(k) + 1] + img[3 * size_t(k) + 2];
    return px.empty() ? 0.0 : s / (3.0 * px.size());
}

// Regions compared between the references: a 4 x 4 grid of tiles and the silhouettes (pixels with a depth
// jump of more than 5% to a neighbour, from matgraph's depth AOV).
std::vector<std::pair<std::string, std::vector<int>>> bench_regions(const RenderResult& ref) {
    const int W = ref.width, H = ref.height;
    std::vector<std::pair<std::string, std::vector<int>>> out;
    for (int ty = 0; ty < 4; ++ty)
        for (int tx = 0; tx < 4; ++tx) {
            std::vector<int> px;
            for (int y = ty * H / 4; y < (ty + 1) * H / 4; ++y)
                for (int x = tx * W / 4; x < (tx + 1) * W / 4; ++x) px.push_back(y * W + x);
            out.push_back({"tile" + std::to_string(ty) + std::to_string(tx), px});
        }
    std::vector<int> sil;
    for (int y = 1; y + 1 < H; ++y)
        for (int x = 1; x + 1 < W; ++x) {
            const float d = ref.depth[size_t(y) * W + x];
            bool edge = false;
            for (int k : {-1, 1, -W, W}) {
                const float e = ref.depth[size_t(y) * W + x + k];
                if (std::abs(e - d) > 0.05f * std::max(d, e)) edge = true;
            }
            if (edge) sil.push_back(y * W + x);
        }
    out.push_back({"silhouettes", sil});
    return out;
}

// The time at which an error curve (seconds, error; error falling) reaches `target`, log-log interpolated,
// extrapolated with error ~ 1/sqrt(time) beyond its ends.
double time_to_error(const std::vector<std::pair<double, double>>& curve, double target) {
    if (curve.empty()) return 0.0;
    if (target >= curve.front().second) return curve.front().first * std::pow(curve.front().second / target, 2.0);
    for (size_t i = 0; i + 1 < curve.size(); ++i) {
        const auto [t0, e0] = curve[i];
        const auto [t1, e1] = curve[i + 1];
        if (target <= e0 && target >= e1 && e0 > e1) {
            const double a = std::log(e0 / target) / std::log(e0 / e1);
            return std::exp(std::log(t0) + a * std::log(t1 / t0));
        }
    }
    return curve.back().first * std::pow(curve.back().second / target, 2.0);
}

// The largest deviation from 1 of region mean ratios a / b over the tiles, and the silhouettes' ratio.
struct RegionAgreement {
    double worst_tile = 0, silhouettes = 0;
};
RegionAgreement compare_regions(const RenderResult& regions_of, const std::vector<float>& a,
                                const std::vector<float>& b) {
    RegionAgreement r;
    for (const auto& [rname, px] : bench_regions(regions_of)) {
        const double ma = region_mean(a, px), mb = region_mean(b, px);
        if (mb <= 0) continue;
        if (rname == "silhouettes")
            r.silhouettes = ma / mb;
        else
            r.worst_tile = std::max(r.worst_tile, std::abs(ma / mb - 1.0));
    }
    return r;
}

int run_scenes(const fs::path& out_dir, bool cycles, bool quick, bool fold, const std::string& only,
               bool rays_only) {
    const int W = quick ? 96 : 160, H = quick ? 72 : 120, depth = 8, ref_spp = quick ? 256 : 4096;
    const bool have_blender = cycles && std::system("command -v blender > /dev/null 2>&1") == 0;
    std::ofstream curves, summary;
    if (!rays_only) {
        curves.open(out_dir / "trace_equal_error.csv");
        summary.open(out_dir / "trace_scenes.csv");
    }
    curves << "scene,renderer,spp,seconds,rel_rmse\n";
    summary << "scene,mean_ratio,max_region_dev,silhouette_ratio,cycles_err64,cycles_seconds64,"
               "matgraph_seconds_at_err,time_ratio,fold_mean_ratio,fold_max_region_dev,fold_silhouette_ratio,"
               "matgraph_rays_per_s,embree_same_rays_per_s,rays_ratio\n";
    std::string err;
    for (const std::string name : {"cornell", "lowpoly", "veach", "hdr"}) {
        if (!only.empty() && only != name) continue;  // before the scene writes its OBJ files
        Matched m = name == "cornell"   ? cornell_scene(out_dir, W, H)
                    : name == "lowpoly" ? lowpoly_scene(out_dir, W, H)
                    : name == "veach"   ? veach_scene(out_dir, W, H)
                                        : hdr_scene(out_dir, W, H);
        RenderOptions o = options_from_scene(m.scene);
        o.threads = 2;
        o.max_depth = depth;
        o.rr_depth = 1000;  // the default (8) is off at depth 8 too; explicit, as in the other comparisons
        o.fold_below_surface = fold;
        if (rays_only) {
            // The rays/s figure alone (no reference, no curves, no CSV): for trying out the tracer's speed.
            o.spp = 64;
            o.seed = 1;
            const RayRates rates = measure_ray_rates(m.scene, o, quick ? 2000000 : 8000000);
            std::printf("%s: matgraph %.3g rays/s, raw Embree on its rays %.3g rays/s: matgraph/raw = %.2f\n",
                        name.c_str(), rates.matgraph, rates.raw, rates.ratio());
            continue;
        }
        o.spp = ref_spp;
        o.seed = 99;
        RenderResult ref;
        if (!trace::render(m.scene, o, ref, err)) {
            std::fprintf(stderr, "bench_trace: %s\n", err.c_str());
            return 1;
        }
        write_exr(ref, out_dir / ("trace_" + name + "_matgraph_ref.exr"), err);
        // The renderer's default (the fold) against the convention compared with Cycles, same seed.
        RenderResult fold_ref;
        if (!fold) {
            RenderOptions of = o;
            of.fold_below_surface = true;
            if (!trace::render(m.scene, of, fold_ref, err)) {
                std::fprintf(stderr, "bench_trace: %s\n", err.c_str());
                return 1;
            }
        }
        std::vector<float> cy_ref, cy_1, cy_img;
        double s_ref = 0, s_1 = 0;
        const bool have =
            have_blender &&
            run_cycles_reference(m.blender, out_dir, ref_spp, depth, name + "_ref", cy_ref, s_ref, 99) &&
            run_cycles(m.blender, out_dir, 1, depth, name + "_1spp", cy_1, s_1, 5);
        if (have_blender && !have)
            std::fprintf(stderr,
                         "bench_trace: %s: Cycles failed, see %s/trace_cycles_%s_*.log; matgraph only\n",
                         name.c_str(), out_dir.string().c_str(), name.c_str());
        // Cycles 3.4 does not show area lights to camera rays; matgraph does. Pixels that see the light
        // (radiance above 1.5, nothing else in the quad-lit scenes comes near) and their neighbours are set
        // to 0 in every image before comparing; with sphere lights, the pixels that see them (the plates'
        // highlights are brighter than 1.5 and are what that scene is about).
        std::vector<uint8_t> sees_light(size_t(W) * H, 0), masked(sees_light.size(), 0);
        if (!m.visible_spheres.empty()) sees_light = sphere_pixels(m.scene, m.visible_spheres, W, H);
        else if (m.mask_bright)
            for (size_t k = 0; k < sees_light.size(); ++k) sees_light[k] = ref.beauty[3 * k] > 1.5f;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if (sees_light[size_t(y) * W + x])
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx)
                            if (x + dx >= 0 && x + dx < W && y + dy >= 0 && y + dy < H) masked[size_t(y + dy) * W + x + dx] = 1;
        auto mask = [&](std::vector<float>& img) {
            for (size_t k = 0; k < masked.size(); ++k)
                if (masked[k]) img[3 * k] = img[3 * k + 1] = img[3 * k + 2] = 0.f;
        };
        mask(ref.beauty);
        if (!fold) mask(fold_ref.beauty);
        if (have) mask(cy_ref);
        std::vector<float> both = ref.beauty;
        if (have)
            for (size_t i = 0; i < both.size(); ++i) both[i] = 0.5f * (ref.beauty[i] + cy_ref[i]);
        // matgraph's error against time at 4-256 spp, each point a row of the curves CSV under `renderer`.
        const int curve_spp[] = {4, 16, 64, 256};
        // With `targets` (a uniform curve), adaptive sampling aimed at each of its errors.
        using Curve = std::vector<std::pair<double, double>>;
        auto render_curve = [&](RenderOptions c, const char* renderer, const Curve* targets = nullptr) {
            Curve curve;
            for (int spp : curve_spp) {
                c.spp = spp;
                if (targets) adaptive_options(c, spp, (*targets)[curve.size()].second);
                RenderResult r;
                trace::render(m.scene, c, r, err);
                mask(r.beauty);
                curve.push_back({r.seconds, rel_rmse(r.beauty, both)});
                curves << name << "," << renderer << "," << spp << "," << r.seconds << ","
                       << curve.back().second << "\n";
            }
            return curve;
        };
        o.seed = 1;
        const Curve mg_curve = render_curve(o, "matgraph");
        // With several lights: the same curve with the light choice by geometry alone, the BSDF-aware
        // choice's baseline (RenderOptions::bsdf_light_choice), side by side in one run.
        if (m.scene.lights.size() >= 2) {
            RenderOptions g = o;
            g.bsdf_light_choice = 0.f;
            const Curve geo_curve = render_curve(g, "matgraph_geometric_choice");
            for (size_t k = 0; k < geo_curve.size(); ++k)
                std::printf(
                    "%s: %d spp, rel RMSE %.4f in %.3f s with the BSDF-aware light choice, %.4f in "
                    "%.3f s by geometry alone\n",
                    name.c_str(), curve_spp[k], mg_curve[k].second, mg_curve[k].first, geo_curve[k].second,
                    geo_curve[k].first);
        }
        // Adaptive sampling against uniform, side by side in one run (RenderOptions::target_error).
        const Curve ad_curve = render_curve(o, "matgraph_adaptive", &mg_curve);
        for (size_t k = 0; k < ad_curve.size(); ++k)
            std::printf("%s: uniform %d spp rel RMSE %.4f in %.3f s; adaptive aimed at it %.4f in %.3f s\n",
                        name.c_str(), curve_spp[k], mg_curve[k].second, mg_curve[k].first, ad_curve[k].second,
                        ad_curve[k].first);
        o.spp = 64;
        const RayRates rates = measure_ray_rates(m.scene, o, quick ? 2000000 : 8000000);
        std::printf("%s: matgraph %.3g rays/s, raw Embree on its rays %.3g rays/s: matgraph/raw = %.2f\n",
                    name.c_str(), rates.matgraph, rates.raw, rates.ratio());
        double e64 = 0, t64 = 0;
        if (have) {
            for (int spp : {16, 64}) {
                double s = 0;
                if (!run_cycles(m.blender, out_dir, spp, depth, name + "_run", cy_img, s, 1)) break;
                mask(cy_img);
                const double t = std::max(1e-3, s - s_1);  // sampling only: sync and BVH build measured at 1 spp
                const double e = rel_rmse(cy_img, both);
                curves << name << ",cycles," << spp << "," << t << "," << e << "\n";
                if (spp == 64) e64 = e, t64 = t;
            }
        }
        const RegionAgreement agree = have ? compare_regions(ref, ref.beauty, cy_ref) : RegionAgreement{};
        const double dev = agree.worst_tile, sil = agree.silhouettes;
        const double mr = have ? mean(ref.beauty) / mean(cy_ref) : 0.0;
        RegionAgreement by_fold;
        double fold_mr = 0;
        if (!fold) {
            by_fold = compare_regions(ref, fold_ref.beauty, ref.beauty);
            fold_mr = mean(fold_ref.beauty) / mean(ref.beauty);
        }
        const double t_mg = have ? time_to_error(mg_curve, e64) : 0.0;
        std::printf(
            "%s: %dx%d, references %d spp%s: mean matgraph/cycles %.4f, worst tile %.4f, silhouettes %.4f\n",
            name.c_str(), W, H, ref_spp, fold ? " (matgraph folding)" : "", mr, dev, sil);
        if (!fold)
            std::printf("%s: matgraph's fold / drop: mean %.4f, worst tile %.4f, silhouettes %.4f\n",
                        name.c_str(), fold_mr, by_fold.worst_tile, by_fold.silhouettes);
        std::printf("%s: cycles 64 spp rel RMSE %.4f in %.3f s (sampling); matgraph reaches it in %.3f s = %.2fx\n",
                    name.c_str(), e64, t64, t_mg, t64 > 0 ? t_mg / t64 : 0.0);
        summary << name << "," << mr << "," << dev << "," << sil << "," << e64 << "," << t64 << "," << t_mg
                << "," << (t64 > 0 ? t_mg / t64 : 0.0) << "," << fold_mr << "," << by_fold.worst_tile << ","
                << by_fold.silhouettes << "," << rates.matgraph << "," << rates.raw << "," << rates.ratio()
                << "\n";
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    fs::path out_dir = "bench/results";
    bool cycles = true, quick = false, isolate = false, matched_only = false, noise = false, scenes = false;
    bool fold = false;  // --scenes: Cycles' convention unless --fold
    bool rays_only = false;
    std::string only_scene;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--no-cycles") cycles = false;
        else if (a == "--quick") quick = true;
        else if (a == "--isolate") isolate = true;
        else if (a == "--matched-only") matched_only = true;
        else if (a == "--noise") isolate = noise = true;
        else if (a == "--scenes") scenes = true;
        else if (a == "--fold")
            fold = true;
        else if (a == "--rays-only")
            rays_only = true;
        else if (a == "--scene" && i + 1 < argc)
            only_scene = argv[++i];
        else if (!a.empty() && a[0] == '-') {
            // An unknown flag is not an output folder: say so instead of benchmarking into "./--help".
            const bool help = a == "--help" || a == "-h";
            std::fprintf(help ? stdout : stderr,
                         "usage: bench_trace [OUT_DIR] [--no-cycles] [--quick] [--isolate | --noise | "
                         "--matched-only]\n"
                         "       bench_trace [OUT_DIR] --scenes [--scene cornell|lowpoly|veach|hdr] "
                         "[--fold]\n"
                         "                   [--no-cycles] [--quick] [--rays-only]\n"
                         "OUT_DIR defaults to bench/results.%s\n",
                         help ? "" : ("\nbench_trace: unknown option " + a).c_str());
            return help ? 0 : 2;
        } else
            out_dir = a;
    }
    if (!only_scene.empty() && only_scene != "cornell" && only_scene != "lowpoly" && only_scene != "veach" &&
        only_scene != "hdr") {
        std::fprintf(stderr, "bench_trace: unknown scene '%s' (--scene cornell, lowpoly, veach or hdr)\n",
                     only_scene.c_str());
        return 2;
    }
    fs::create_directories(out_dir);
    std::string err;
    const int threads = 2;
    if (scenes) return run_scenes(out_dir, cycles, quick, fold, only_scene, rays_only);

    // ---- 0 (--isolate): simplified variants of the matched scene, rendered by both --------------------
    if (isolate) {
        struct Variant { const char* name; Parts parts; int depth; };
        // Parts: floor, sphere, cloth, quad light, sky.
        const std::vector<Variant> variants = {
            {"floor_sky_direct", {true, false, false, false, true}, 1},
            {"floor_quad_direct", {true, false, false, true, false}, 1},
            {"sphere_sky_direct", {false, true, false, false, true}, 1},
            {"sphere_quad_direct", {false, true, false, true, false}, 1},
            {"all_sky_direct", {true, true, true, false, true}, 1},
            {"all_quad_direct", {true, true, true, true, false}, 1},
            {"all_both_direct", {true, true, true, true, true}, 1},
            {"all_sky_depth8", {true, true, true, false, true}, 8},
            {"all_quad_depth8", {true, true, true, true, false}, 8},
            {"all_both_depth8", {true, true, true, true, true}, 8}};
        const int W = 160, H = 120, spp = noise ? 64 : quick ? 64 : 256;
        std::ofstream csv(out_dir / (noise ? "trace_noise.csv" : "trace_isolate.csv"));
        if (noise) csv << "variant,depth,spp,rel_rmse_matgraph,rel_rmse_cycles,seconds_matgraph,seconds_cycles\n";
        if (!noise)
            csv << "variant,depth,spp,mean_matgraph,mean_cycles,matgraph_over_cycles,rel_rmse_between,mean_closed_form,"
                   "matgraph_over_closed_form,cycles_over_closed_form\n";
        for (const Variant& v : variants) {
            if (noise && std::string(v.name).rfind("all_", 0) != 0) continue;
            Matched m = matched_scene(out_dir, W, H, v.parts);
            RenderOptions o = options_from_scene(m.scene);
            o.threads = threads;
            o.max_depth = v.depth;
            o.rr_depth = 1000;
            o.spp = spp;
            o.seed = noise ? 1 : 3;
            RenderResult r;
            if (!trace::render(m.scene, o, r, err)) {
                std::fprintf(stderr, "bench_trace: %s\n", err.c_str());
                return 1;
            }
            if (noise) {
                RenderOptions ro = o;
                ro.spp = 1024;
                ro.seed = 99;
                RenderResult ref;
                trace::render(m.scene, ro, ref, err);
                std::vector<float> cy;
                double cy_s = 0;
                const bool have = cycles && run_cycles(m.blender, out_dir, spp, v.depth, std::string("noise_") + v.name, cy, cy_s, 1);
                const double em = rel_rmse(r.beauty, ref.beauty), ec = have ? rel_rmse(cy, ref.beauty) : 0.0;
                std::printf("noise %-18s depth %d %d spp: rel RMSE matgraph %.4f  cycles %.4f  (variance ratio %.2f)  %.3f s vs %.3f s\n",
                            v.name, v.depth, spp, em, ec, ec > 0 ? em * em / (ec * ec) : 0.0, r.seconds, cy_s);
                csv << v.name << "," << v.depth << "," << spp << "," << em << "," << ec << "," << r.seconds << "," << cy_s << "\n";
                continue;
            }
            write_exr(r, out_dir / (std::string("trace_iso_") + v.name + "_matgraph.exr"), err);
            std::vector<float> cy;
            double cy_s = 0;
            const bool have = cycles && run_cycles(m.blender, out_dir, spp, v.depth, std::string("iso_") + v.name, cy, cy_s, 3);
            double cf = 0;
            if (!v.parts.cloth && v.parts.floor != v.parts.sphere)
                cf = mean(closed_form(m.scene, W, H, v.parts.floor,
                                      v.parts.floor ? glm::vec3(0.6f) : glm::vec3(0.8f, 0.3f, 0.2f),
                                      v.parts.environment ? 0.3f : 0.f));
            const double mm = mean(r.beauty), mc = have ? mean(cy) : 0.0;
            std::printf("isolate %-18s depth %d: matgraph %.5f  cycles %.5f  ratio %.4f  rel RMSE between %.4f", v.name,
                        v.depth, mm, mc, have ? mm / mc : 0.0, have ? rel_rmse(r.beauty, cy) : 0.0);
            if (cf > 0) std::printf("  closed form %.5f (matgraph %.4f, cycles %.4f)", cf, mm / cf, have ? mc / cf : 0.0);
            std::printf("\n");
            csv << v.name << "," << v.depth << "," << spp << "," << mm << "," << mc << "," << (have ? mm / mc : 0.0) << ","
                << (have ? rel_rmse(r.beauty, cy) : 0.0) << "," << cf << "," << (cf > 0 ? mm / cf : 0.0) << ","
                << (cf > 0 && have ? mc / cf : 0.0) << "\n";
        }
        return 0;
    }

    // ---- 1 + 2: matched scene, matgraph vs Cycles; rays/s vs raw Embree --------------------------------
    {
        const int W = quick ? 96 : 160, H = quick ? 72 : 120;
        const int spp = quick ? 16 : 64, ref_spp = quick ? 256 : 1024, depth = 8;
        Matched m = matched_scene(out_dir, W, H);
        RenderOptions o = options_from_scene(m.scene);
        o.threads = threads;
        o.max_depth = depth;
        o.rr_depth = 1000;  // Cycles (without light tree) also traces to max_bounces unless throughput is tiny
        o.spp = ref_spp;
        o.seed = 99;
        RenderResult ref, run;
        if (!trace::render(m.scene, o, ref, err)) {
            std::fprintf(stderr, "bench_trace: %s\n", err.c_str());
            return 1;
        }
        write_exr(ref, out_dir / "trace_matgraph_ref.exr", err);
        o.spp = spp;
        o.seed = 1;
        // The machine is shared: each timing is the best of 3 runs (the images are identical).
        const int repeats = 3;
        RayRates rates = measure_ray_rates(m.scene, o, quick ? 2000000 : 8000000, true);
        if (!(rates.fastest.seconds > 0)) {
            std::fprintf(stderr, "bench_trace: the matched scene failed to render\n");
            return 1;
        }
        run = std::move(rates.fastest);
        const double embree = rates.raw_random, embree_same = rates.raw;
        write_exr(run, out_dir / "trace_matgraph.exr", err);
        const double mg_pps = run.samples / run.seconds;
        const double mg_rays = run.rays / run.seconds;
        const double mg_err = rel_rmse(run.beauty, ref.beauty);

        std::printf("matgraph: %dx%d %d spp  %.3f s  %.3g paths/s  %.3g rays/s  rel RMSE %.4f (ref %d spp)\n", W, H, spp,
                    run.seconds, mg_pps, mg_rays, mg_err, ref_spp);
        std::printf("raw Embree rtcIntersect1, random rays, %d threads: %.3g rays/s; matgraph/raw = %.2f\n", threads, embree,
                    mg_rays / embree);
        std::printf(
            "raw Embree on matgraph's own rays (rtcIntersect1 + rtcOccluded1), %d threads: %.3g rays/s; "
            "matgraph/raw = %.2f\n",
            threads, embree_same, mg_rays / embree_same);
        const PrimaryRayRates primary = measure_primary_packets(m.scene, W, H, spp);
        std::printf(
            "raw Embree on %dx%d x %d spp camera rays, 1 thread: rtcIntersect1 %.3g rays/s, rtcIntersect8 "
            "(8 samples of one pixel) %.3g rays/s = %.2fx%s\n",
            W, H, spp, primary.single, primary.packets,
            primary.single > 0 ? primary.packets / primary.single : 0.0,
            primary.same_hits ? ", the same hits bit for bit" : " (HITS DIFFER)");
        std::vector<float> cy, cy_ref, cy_1;
        double cy_s = 0, cy_ref_s = 0, cy_1_s = 0;
        const bool have_blender = cycles && std::system("command -v blender > /dev/null 2>&1") == 0;
        // Seeds as matgraph's: a reference must not share the run's samples (with one seed, a 1024-spp
        // reference holds the 64-spp run's samples, which lowers the run's measured error).
        bool have_cycles = have_blender;
        for (int k = 0; k < repeats && have_cycles; ++k) {
            double s1 = 0, sr = 0;
            have_cycles = run_cycles(m.blender, out_dir, 1, depth, "1spp", cy_1, s1) &&
                          run_cycles(m.blender, out_dir, spp, depth, "run", cy, sr, 1);
            cy_1_s = k == 0 ? s1 : std::min(cy_1_s, s1);
            cy_s = k == 0 ? sr : std::min(cy_s, sr);
        }
        have_cycles = have_cycles && run_cycles(m.blender, out_dir, ref_spp, depth, "ref", cy_ref, cy_ref_s, 99);
        // Errors: sqrt(mean squared error over pixels and channels) / mean of the reference, against each
        // renderer's own reference and against both references averaged (2 x ref_spp, usable once they agree
        // within noise); the plain RMSE too.
        std::vector<float> both = ref.beauty;
        if (have_cycles)
            for (size_t i = 0; i < both.size(); ++i) both[i] = 0.5f * (ref.beauty[i] + cy_ref[i]);
        auto rmse = [](const std::vector<float>& x, const std::vector<float>& y) { return rel_rmse(x, y) * mean(y); };
        std::ofstream csv(out_dir / "trace_cycles.csv");
        csv << "renderer,width,height,spp,seconds,paths_per_s,rays_per_s,rel_rmse_vs_own_ref,mean,rmse_vs_own_ref,"
               "rel_rmse_vs_both_refs\n";
        csv << "matgraph," << W << "," << H << "," << spp << "," << run.seconds << "," << mg_pps << "," << mg_rays << ","
            << mg_err << "," << mean(run.beauty) << "," << rmse(run.beauty, ref.beauty) << ","
            << (have_cycles ? rel_rmse(run.beauty, both) : 0.0) << "\n";
        csv << "embree_raw,,,,,," << embree << ",,,,\n";
        csv << "embree_raw_same_rays,,,,,," << embree_same << ",,,,\n";
        if (have_cycles) {
            // Blender's render call includes scene sync and BVH build; the 1-spp run measures that overhead.
            const double cy_sampling = std::max(1e-6, cy_s - cy_1_s);
            const double cy_pps = double(W) * H * spp / cy_s, cy_pps_net = double(W) * H * (spp - 1) / cy_sampling;
            const double cy_err = rel_rmse(cy, cy_ref);
            const double agree = rel_rmse(ref.beauty, cy_ref);
            std::printf("cycles:   %dx%d %d spp  %.3f s (%.3f s at 1 spp)  %.3g paths/s (%.3g without sync/build)  rel RMSE %.4f\n",
                        W, H, spp, cy_s, cy_1_s, cy_pps, cy_pps_net, cy_err);
            std::printf("matgraph/cycles paths per second: %.2f (%.2f against Cycles without sync/build)\n", mg_pps / cy_pps,
                        mg_pps / cy_pps_net);
            std::printf("rel RMSE against both references averaged: matgraph %.4f, cycles %.4f; plain RMSE vs own ref: "
                        "matgraph %.5f, cycles %.5f\n",
                        rel_rmse(run.beauty, both), rel_rmse(cy, both), rmse(run.beauty, ref.beauty), rmse(cy, cy_ref));
            std::printf("references: mean matgraph %.4f, cycles %.4f (ratio %.4f), rel RMSE between them %.4f\n",
                        mean(ref.beauty), mean(cy_ref), mean(ref.beauty) / mean(cy_ref), agree);
            csv << "cycles," << W << "," << H << "," << spp << "," << cy_s << "," << cy_pps << ",," << cy_err << "," << mean(cy)
                << "," << rmse(cy, cy_ref) << "," << rel_rmse(cy, both) << "\n";
            csv << "cycles_sampling_only," << W << "," << H << "," << spp - 1 << "," << cy_sampling << "," << cy_pps_net
                << ",,,,,\n";
            csv << "references_agreement,,,,,,," << agree << "," << mean(ref.beauty) / mean(cy_ref) << ",,\n";
        } else {
            std::printf("cycles: skipped (%s)\n", have_blender ? "blender failed, see trace_cycles_*.log" : "no blender or --no-cycles");
        }
    }

    if (matched_only) return 0;

    // ---- 3: strategies, RMSE against time --------------------------------------------------------------
    {
        Material mat = anisotropic_material();
        MaterialSlot slot;
        if (!make_material_slot(mat, "anisotropic", slot, err)) {
            std::fprintf(stderr, "bench_trace: %s\n", err.c_str());
            return 1;
        }
        Scene s;
        s.materials.push_back(slot);
        s.materials.push_back(MaterialSlot{"floor", glm::vec3(0.4f), nullptr, {}});
        TriMesh cloth = make_cloth(2.f, 64);
        s.objects.push_back(SceneObject{"cloth", std::make_shared<const TriMesh>(cloth), 0});
        TriMesh ball = make_sphere(0.35f, 48, 24);
        transform_mesh(ball, glm::mat4(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.4f, 0.35f, 0.2f, 1));
        s.objects.push_back(SceneObject{"ball", std::make_shared<const TriMesh>(ball), 0});
        s.environment = synthetic_sky();
        s.camera.position = glm::vec3(0.f, 1.6f, 2.4f);
        s.camera.look_at = glm::vec3(0.f, 0.1f, 0.f);
        s.camera.fov_y_deg = 45.f;
        const int W = quick ? 64 : 128, H = quick ? 48 : 96;
        RenderOptions o;
        o.width = W;
        o.height = H;
        o.threads = threads;
        o.max_depth = 4;
        o.seed = 1234;
        o.spp = quick ? 256 : 1024;
        RenderResult ref;
        trace::render(s, o, ref, err);
        write_exr(ref, out_dir / "trace_strategies_ref.exr", err);
        std::ofstream csv(out_dir / "trace_strategies.csv");
        csv << "strategy,spp,seconds,rel_rmse,mean_spp\n";
        const std::vector<int> spps = quick ? std::vector<int>{4, 16, 64} : std::vector<int>{4, 8, 16, 32, 64, 128};
        std::map<int, double> mis_error;  // uniform MIS's error at each spp: the adaptive runs' targets
        for (const char* name : {"bsdf", "light", "mis", "mis_adaptive"}) {
            for (int spp : spps) {
                RenderOptions r = o;
                r.seed = 7;
                r.spp = spp;
                const std::string n = name;
                r.strategy = n == "bsdf" ? Strategy::bsdf : n == "light" ? Strategy::light : Strategy::mis;
                if (n == "mis_adaptive") adaptive_options(r, spp, mis_error[spp]);
                RenderResult res;
                trace::render(s, r, res, err);
                double mean_spp = 0;
                for (float v : res.spp) mean_spp += v;
                mean_spp /= res.spp.size();
                const double e = rel_rmse(res.beauty, ref.beauty);
                if (n == "mis") mis_error[spp] = e;
                csv << name << "," << r.spp << "," << res.seconds << "," << e << "," << mean_spp << "\n";
                std::printf("%-13s spp %4d  %.3f s  rel RMSE %.4f  mean spp %.1f  rays/path %.2f\n", name,
                            r.spp, res.seconds, e, mean_spp,
                            double(res.rays) / double(std::max<uint64_t>(1, res.samples)));
            }
        }

        // Rays per second against raw Embree on the paper's material: as planned (normal-mapped at this
        // size) and displaced at one vertex per height texel (millions of triangles: Embree's share grows).
        {
            std::ofstream rcsv(out_dir / "trace_rays.csv");
            rcsv << "scene,geometry,triangles,matgraph_rays_per_s,embree_same_rays_per_s,rays_ratio\n";
            RenderOptions r = o;
            r.seed = 7;
            r.spp = quick ? 16 : 64;
            for (const bool displaced : {false, true}) {
                r.meso = displaced ? MesoMode::displacement : o.meso;
                r.displacement_level = displaced ? plan_object_geometry("cloth", cloth, mat, s.camera, W, H,
                                                                        MesoMode::displacement, 0)
                                                       .texel_level
                                                 : o.displacement_level;
                RenderResult probe;
                RenderOptions one = r;
                one.spp = 1;
                trace::render(s, one, probe, err);
                size_t tris = 0;
                for (const ObjectGeometry& g : probe.objects) tris += g.triangles;
                const RayRates rates = measure_ray_rates(s, r, quick ? 2000000 : 8000000);
                const char* geo = displaced ? "displaced" : "as planned";
                std::printf(
                    "paper's material, %s (%zu triangles): matgraph %.3g rays/s, raw Embree on its rays "
                    "%.3g rays/s: matgraph/raw = %.2f\n",
                    geo, tris, rates.matgraph, rates.raw, rates.ratio());
                rcsv << "paper_material," << geo << "," << tris << "," << rates.matgraph << "," << rates.raw
                     << "," << rates.ratio() << "\n";
            }
        }

        // ---- 4: meso-geometry ---------------------------------------------------------------------------
        std::ofstream mcsv(out_dir / "trace_meso.csv");
        mcsv << "mode,spp,build_seconds,seconds,rel_rmse_vs_displaced_ref\n";
        // The reference is truly displaced at one vertex per height texel (a forced level, as the automatic
        // level was before it followed each object's size on screen); "displacement" below is the automatic
        // plan, which normal-maps objects whose relief is below a pixel (tessellation.h).
        RenderOptions d = o;
        d.meso = MesoMode::displacement;
        d.spp = quick ? 128 : 512;
        d.displacement_level =
            plan_object_geometry("cloth", cloth, mat, s.camera, W, H, MesoMode::displacement, 0).texel_level;
        RenderResult dref;
        trace::render(s, d, dref, err);
        write_exr(dref, out_dir / "trace_meso_displaced_ref.exr", err);
        for (MesoMode mode : {MesoMode::flat, MesoMode::normal, MesoMode::displacement}) {
            RenderOptions r = o;
            r.meso = mode;
            r.seed = 5;
            r.spp = quick ? 16 : 64;
            RenderResult res;
            trace::render(s, r, res, err);
            const char* name = matgraph::render::meso_mode_name(mode);
            const double e = rel_rmse(res.beauty, dref.beauty);
            mcsv << name << "," << r.spp << "," << res.build_seconds << "," << res.seconds << "," << e << "\n";
            std::printf("meso %-12s spp %d  build %.3f s  render %.3f s  rel RMSE vs displaced ref %.4f\n", name, r.spp,
                        res.build_seconds, res.seconds, e);
            for (const ObjectGeometry& g : res.objects)
                if (g.meso != MesoMode::flat) std::printf("  %s\n", describe(g).c_str());
            if (mode == MesoMode::normal) write_exr(res, out_dir / "trace_meso_normal_map.exr", err);
        }
    }
    return 0;
}
