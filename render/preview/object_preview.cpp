// matgraph — render/preview/object_preview.cpp: a sphere, plane or mesh under one directional light.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "render/preview/preview.h"

namespace matgraph::render {

namespace {

constexpr float kFill = 0.95f;  // the object spans this fraction of the frame (sphere radius, mesh extent)

inline void put(float* p, const glm::vec3& c) {
    p[0] = c.x;
    p[1] = c.y;
    p[2] = c.z;
}

// The sphere's texture coordinates per pixel, which depend on the image size only. Computed once per size:
// an atan2 and an asin per pixel cost about as much as shading a flat material.
std::shared_ptr<const std::vector<glm::vec2>> sphere_uvs(int n) {
    static std::mutex mutex;
    static std::shared_ptr<const std::vector<glm::vec2>> cached;
    static int cached_size = 0;
    std::lock_guard<std::mutex> lock(mutex);
    if (cached && cached_size == n) return cached;
    auto uvs = std::make_shared<std::vector<glm::vec2>>(size_t(n) * size_t(n), glm::vec2(0.f));
    tbb::parallel_for(0, n, [&](int j) {
        const float sy = (1.f - 2.f * (float(j) + 0.5f) / float(n)) / kFill;
        for (int i = 0; i < n; ++i) {
            const float sx = (2.f * (float(i) + 0.5f) / float(n) - 1.f) / kFill, r2 = sx * sx + sy * sy;
            if (r2 >= 1.f) continue;
            const float phi = std::atan2(sx, std::sqrt(1.f - r2));
            (*uvs)[size_t(j) * size_t(n) + size_t(i)] =
                glm::vec2(0.5f + phi / (2.f * kPi), 0.5f + std::asin(std::clamp(sy, -1.f, 1.f)) / kPi);
        }
    });
    cached = uvs;
    cached_size = n;
    return cached;
}

// The mesh case: rasterise into a buffer of (triangle, barycentrics), then shade that buffer in parallel.
struct Fragment {
    int tri = -1;
    float b1 = 0.f, b2 = 0.f, z = -std::numeric_limits<float>::infinity();
};

bool render_mesh(const ShadingMaterial& sm, const HeightField& hf, const ObjectPreviewOptions& o,
                 const glm::vec3& light, float* px, std::string& error) {
    const PreviewMesh& m = *o.mesh;
    const size_t nv = m.positions.size();
    if (nv == 0 || m.triangles.empty()) return (error = "object preview: the mesh is empty"), false;
    if (m.normals.size() != nv || m.uvs.size() != nv || (!m.tangents.empty() && m.tangents.size() != nv))
        return (error = "object preview: mesh normals, uvs and tangents need one entry per vertex"), false;
    for (const auto& t : m.triangles)
        if (t.x >= nv || t.y >= nv || t.z >= nv)
            return (error = "object preview: a mesh triangle refers to a vertex that does not exist"), false;
    glm::vec3 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
    for (const auto& p : m.positions) {
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            return (error = "object preview: the mesh has a non-finite vertex position"), false;
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    const int n = o.size;
    const glm::vec3 centre = (lo + hi) * 0.5f;
    const float extent = std::max({hi.x - lo.x, hi.y - lo.y, 1e-12f}) * 0.5f / kFill;
    auto project = [&](const glm::vec3& p) {
        const glm::vec3 q = (p - centre) / extent;  // [-1,1] in x and y
        return glm::vec3((q.x + 1.f) * 0.5f * float(n), (1.f - q.y) * 0.5f * float(n), q.z);
    };
    std::vector<Fragment> frags(size_t(n) * n);
    for (size_t ti = 0; ti < m.triangles.size(); ++ti) {
        const auto& t = m.triangles[ti];
        const glm::vec3 a = project(m.positions[t.x]), b = project(m.positions[t.y]), c = project(m.positions[t.z]);
        const float area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if (std::abs(area) < 1e-12f) continue;
        const int x0 = std::max(0, int(std::floor(std::min({a.x, b.x, c.x}))));
        const int x1 = std::min(n - 1, int(std::ceil(std::max({a.x, b.x, c.x}))));
        const int y0 = std::max(0, int(std::floor(std::min({a.y, b.y, c.y}))));
        const int y1 = std::min(n - 1, int(std::ceil(std::max({a.y, b.y, c.y}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const float px_ = float(x) + 0.5f, py = float(y) + 0.5f;
                const float w1 = ((px_ - a.x) * (c.y - a.y) - (py - a.y) * (c.x - a.x)) / area;
                const float w2 = ((b.x - a.x) * (py - a.y) - (b.y - a.y) * (px_ - a.x)) / area;
                const float w0 = 1.f - w1 - w2;
                if (w0 < 0.f || w1 < 0.f || w2 < 0.f) continue;
                const float z = w0 * a.z + w1 * b.z + w2 * c.z;
                Fragment& f = frags[size_t(y) * n + x];
                if (z > f.z) f = {int(ti), w1, w2, z};
            }
    }
    const glm::vec3 view(0.f, 0.f, 1.f);
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 4), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y)
            for (int x = 0; x < n; ++x) {
                const Fragment& f = frags[size_t(y) * n + x];
                float* dst = px + (size_t(y) * n + x) * 3;
                if (f.tri < 0) {
                    put(dst, o.shading.background);
                    continue;
                }
                const auto& t = m.triangles[f.tri];
                const float w0 = 1.f - f.b1 - f.b2;
                glm::vec3 nn = glm::normalize(w0 * m.normals[t.x] + f.b1 * m.normals[t.y] + f.b2 * m.normals[t.z]);
                const glm::vec2 uv = w0 * m.uvs[t.x] + f.b1 * m.uvs[t.y] + f.b2 * m.uvs[t.z];
                glm::vec3 tan;
                float sign = 1.f;
                if (!m.tangents.empty()) {
                    const glm::vec4 tv = w0 * m.tangents[t.x] + f.b1 * m.tangents[t.y] + f.b2 * m.tangents[t.z];
                    tan = glm::vec3(tv);
                    sign = tv.w < 0.f ? -1.f : 1.f;
                } else {
                    // dP/du of the triangle from its uv parameterisation.
                    const glm::vec3 e1 = m.positions[t.y] - m.positions[t.x], e2 = m.positions[t.z] - m.positions[t.x];
                    const glm::vec2 d1 = m.uvs[t.y] - m.uvs[t.x], d2 = m.uvs[t.z] - m.uvs[t.x];
                    const float det = d1.x * d2.y - d2.x * d1.y;
                    if (std::abs(det) < 1e-20f) tan = glm::vec3(1.f, 0.f, 0.f);
                    else {
                        tan = (e1 * d2.y - e2 * d1.y) / det;
                        const glm::vec3 dpdv = (e2 * d1.x - e1 * d2.x) / det;
                        sign = glm::dot(glm::cross(nn, tan), dpdv) < 0.f ? -1.f : 1.f;
                    }
                }
                tan = tan - glm::dot(tan, nn) * nn;
                const float tl = glm::length(tan);
                if (!(tl > 1e-12f)) {
                    // Any tangent works where the uv mapping degenerates.
                    tan = std::abs(nn.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
                    tan = glm::normalize(tan - glm::dot(tan, nn) * nn);
                } else {
                    tan /= tl;
                }
                const glm::vec3 bit = sign * glm::cross(nn, tan);
                const glm::vec3 v_ts(glm::dot(view, tan), glm::dot(view, bit), glm::dot(view, nn));
                const glm::vec3 l_ts(glm::dot(light, tan), glm::dot(light, bit), glm::dot(light, nn));
                put(dst, shade_point(sm, hf, uv * o.uv_scale * hf.tiling, v_ts, l_ts, o.shading));
            }
    });
    return true;
}

}  // namespace

bool parse_preview_shape(const std::string& text, PreviewShape& out) {
    if (text == "sphere") out = PreviewShape::sphere;
    else if (text == "plane") out = PreviewShape::plane;
    else if (text == "mesh") out = PreviewShape::mesh;
    else return false;
    return true;
}

glm::vec3 preview_light_direction(float azimuth_deg, float elevation_deg) {
    const float az = azimuth_deg * kPi / 180.f, el = elevation_deg * kPi / 180.f;
    return glm::normalize(glm::vec3(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az)));
}

bool render_object_preview(const ShadingMaterial& sm, const ObjectPreviewOptions& o, OIIO::ImageBuf& out,
                           std::string& error) {
    if (o.size < 1 || o.size > 16384) return (error = "object preview: size must be in [1, 16384]"), false;
    if (!std::isfinite(o.light_azimuth_deg) || !std::isfinite(o.light_elevation_deg))
        return (error = "object preview: light angles must be finite"), false;
    const bool auto_scale = o.uv_scale.x == 0.f && o.uv_scale.y == 0.f;
    if (!auto_scale &&
        (!(o.uv_scale.x > 0.f) || !(o.uv_scale.y > 0.f) || !std::isfinite(o.uv_scale.x + o.uv_scale.y)))
        return (error = "object preview: uv_scale must be positive (or 0,0 for automatic)"), false;
    ObjectPreviewOptions oo = o;
    if (auto_scale) oo.uv_scale = o.shape == PreviewShape::sphere ? glm::vec2(2.f, 1.f) : glm::vec2(1.f, 1.f);
    if (o.shape == PreviewShape::mesh && !o.mesh) return (error = "object preview: shape 'mesh' needs a mesh"), false;
    const int n = o.size;
    const OIIO::ImageSpec& have = out.spec();
    if (!out.initialized() || have.width != n || have.height != n || have.nchannels != 3 ||
        have.format != OIIO::TypeDesc::FLOAT || !out.localpixels())
        out.reset(OIIO::ImageSpec(n, n, 3, OIIO::TypeDesc::FLOAT));
    float* px = static_cast<float*>(out.localpixels());
    const auto hf_shared = shared_height_field(sm);
    const HeightField& hf = *hf_shared;
    const glm::vec3 light = preview_light_direction(o.light_azimuth_deg, o.light_elevation_deg);
    const glm::vec2 scale = oo.uv_scale * hf.tiling;

    if (o.shape == PreviewShape::mesh) return render_mesh(sm, hf, oo, light, px, error);

    const float el = std::clamp(o.plane_view_elevation_deg, 5.f, 90.f) * kPi / 180.f;
    const float se = std::sin(el), ce = std::cos(el);
    const auto sphere = o.shape == PreviewShape::sphere ? sphere_uvs(n) : nullptr;
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 4), [&](const tbb::blocked_range<int>& r) {
        // The covered pixels of a row are shaded together (shade_points), then scattered back.
        ShadeBatch batch;
        batch.resize(size_t(n));
        std::vector<int> column(static_cast<size_t>(n));
        std::vector<float> rgb(static_cast<size_t>(n) * 3);
        for (int j = r.begin(); j < r.end(); ++j) {
            float* row = px + size_t(j) * n * 3;
            const float y = 1.f - 2.f * (float(j) + 0.5f) / float(n);
            // On the sphere's row, |(p.x, p.z)| = sqrt(1 - p.y^2) is the same for every pixel.
            const float ring = std::sqrt(std::max(0.f, 1.f - (y / kFill) * (y / kFill)));
            const float inv_ring = ring > 1e-7f ? 1.f / ring : 0.f;
            size_t count = 0;
            for (int i = 0; i < n; ++i) {
                const float x = 2.f * (float(i) + 0.5f) / float(n) - 1.f;
                if (o.shape == PreviewShape::sphere) {
                    // Unit sphere filling kFill of the frame, camera on +z, y up.
                    const float sx = x / kFill, sy = y / kFill, r2 = sx * sx + sy * sy;
                    if (r2 >= 1.f) {
                        put(row + 3 * i, o.shading.background);
                        continue;
                    }
                    const glm::vec3 p(sx, sy, std::sqrt(1.f - r2));
                    const glm::vec2 uv = (*sphere)[size_t(j) * size_t(n) + size_t(i)];
                    // dP/dphi = (cos phi, 0, -sin phi) = (p.z, 0, -p.x) / |(p.x, p.z)|: +u. At the poles any
                    // horizontal tangent does.
                    const glm::vec3 tan = ring > 1e-7f ? glm::vec3(p.z * inv_ring, 0.f, -p.x * inv_ring) : glm::vec3(1, 0, 0);
                    const glm::vec3 bit = glm::cross(p, tan);  // +v (north)
                    const glm::vec3 v_ts(tan.z, bit.z, p.z);   // view = +z
                    const glm::vec3 l_ts(glm::dot(light, tan), glm::dot(light, bit), glm::dot(light, p));
                    batch.set(count, uv * scale, v_ts, l_ts);
                } else {
                    // Unit square in the y = 0 plane, T = +x, B = -z (far side up), camera looking down.
                    const float pz = -y / se;
                    if (std::abs(x) > 1.f || std::abs(pz) > 1.f) {
                        put(row + 3 * i, o.shading.background);
                        continue;
                    }
                    const glm::vec2 uv((x + 1.f) * 0.5f, (1.f - pz) * 0.5f);
                    batch.set(count, uv * scale, glm::vec3(0.f, -ce, se), glm::vec3(light.x, -light.z, light.y));
                }
                column[count++] = i;
            }
            if (count == 0) continue;
            shade_points(sm, hf, batch, count, o.shading, rgb.data());
            for (size_t k = 0; k < count; ++k) std::copy_n(&rgb[3 * k], 3, row + 3 * column[k]);
        }
    });
    return true;
}

}  // namespace matgraph::render
