// matgraph — render/trace/embree_scene.cpp
#include "render/trace/embree_scene.h"

#include <algorithm>

namespace matgraph::render::trace {

EmbreeScene::~EmbreeScene() {
    if (scene_) rtcReleaseScene(scene_);
    if (device_) rtcReleaseDevice(device_);
}

bool EmbreeScene::build(const std::vector<std::shared_ptr<const TriMesh>>& meshes, std::string& error) {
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

EmbreeScene::Hit EmbreeScene::intersect(const glm::vec3& o, const glm::vec3& d, float tnear) const {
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

bool EmbreeScene::occluded(const glm::vec3& o, const glm::vec3& d, float tnear, float tfar) const {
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

namespace {

// Fills lanes [0, count) of an Embree packet (RTCRay8 or the ray of an RTCRayHit8) and its valid mask.
template <class Ray8>
void fill_packet(Ray8& r, int* mask, const bool* valid, int count, const glm::vec3* o, const glm::vec3* d,
                 const float* tnear, const float* tfar) {
    for (int l = 0; l < 8; ++l) {
        const bool on = l < count && valid[l];
        mask[l] = on ? -1 : 0;
        const glm::vec3 ol = on ? o[l] : glm::vec3(0.f), dl = on ? d[l] : glm::vec3(0.f, 0.f, 1.f);
        r.org_x[l] = ol.x, r.org_y[l] = ol.y, r.org_z[l] = ol.z;
        r.dir_x[l] = dl.x, r.dir_y[l] = dl.y, r.dir_z[l] = dl.z;
        r.tnear[l] = on && tnear ? tnear[l] : 0.f;
        r.tfar[l] = on && tfar ? tfar[l] : INFINITY;
        r.time[l] = 0.f;
        r.mask[l] = 0xFFFFFFFFu, r.id[l] = 0, r.flags[l] = 0;
    }
}

RTCIntersectContext coherent_context() {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    return ctx;
}

}  // namespace

void EmbreeScene::intersect8(const bool* valid, int count, const glm::vec3* o, const glm::vec3* d,
                             const float* tnear, Hit* out) const {
    RTCIntersectContext ctx = coherent_context();
    alignas(32) int mask[8];
    alignas(32) RTCRayHit8 rh;
    fill_packet(rh.ray, mask, valid, count, o, d, tnear, nullptr);
    for (int l = 0; l < 8; ++l) rh.hit.geomID[l] = rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect8(mask, scene_, &ctx, &rh);
    for (int l = 0; l < count; ++l) {
        if (!mask[l]) continue;
        Hit h;
        if (rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID) {
            h.t = rh.ray.tfar[l];
            h.geom = rh.hit.geomID[l];
            h.prim = rh.hit.primID[l];
            h.u = rh.hit.u[l];
            h.v = rh.hit.v[l];
        }
        out[l] = h;
    }
}

void EmbreeScene::occluded8(const bool* valid, int count, const glm::vec3* o, const glm::vec3* d,
                            const float* tfar, bool* out) const {
    RTCIntersectContext ctx = coherent_context();
    alignas(32) int mask[8];
    alignas(32) RTCRay8 r;
    fill_packet(r, mask, valid, count, o, d, nullptr, tfar);
    rtcOccluded8(mask, scene_, &ctx, &r);
    for (int l = 0; l < count; ++l)
        if (mask[l]) out[l] = r.tfar[l] < 0.f;
}

}  // namespace matgraph::render::trace
