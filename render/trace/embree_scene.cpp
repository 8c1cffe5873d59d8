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

}  // namespace matgraph::render::trace
