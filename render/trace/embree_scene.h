// matgraph — render/trace/embree_scene.h
// The path tracer's Embree 3 scene: one triangle geometry per mesh, closest-hit and shadow-ray queries.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/glm.hpp>

#include "render/trace/mesh.h"

namespace matgraph::render::trace {

/// An Embree device and scene with the meshes they were built from.
class EmbreeScene {
public:
    EmbreeScene() = default;
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
    ~EmbreeScene();

    /// One triangle geometry per mesh (geometry id = index), high build quality. False with a message.
    bool build(const std::vector<std::shared_ptr<const TriMesh>>& meshes, std::string& error);

    /// A closest hit: distance, geometry (mesh index), triangle and barycentrics (Embree's u, v).
    struct Hit {
        float t = INFINITY;
        unsigned geom = RTC_INVALID_GEOMETRY_ID;
        unsigned prim = 0;
        float u = 0.f, v = 0.f;
        bool found() const { return geom != RTC_INVALID_GEOMETRY_ID; }
    };

    /// Closest hit of the ray o + t d, t in [tnear, inf).
    Hit intersect(const glm::vec3& o, const glm::vec3& d, float tnear) const;
    /// Whether anything lies on o + t d, t in [tnear, tfar].
    bool occluded(const glm::vec3& o, const glm::vec3& d, float tnear, float tfar) const;

    /// The closest hits of up to 8 coherent rays as one Embree packet (rtcIntersect8): ray i is traced
    /// where valid[i], i < count, and its hit written to out[i].
    void intersect8(const bool* valid, int count, const glm::vec3* o, const glm::vec3* d, const float* tnear,
                    Hit* out) const;
    /// occluded() of up to 8 coherent rays (t in [0, tfar[i]]) as one packet (rtcOccluded8).
    void occluded8(const bool* valid, int count, const glm::vec3* o, const glm::vec3* d, const float* tfar,
                   bool* out) const;

    const TriMesh& mesh(unsigned i) const { return *meshes_[i]; }
    glm::vec3 lower() const { return lo_; }
    glm::vec3 upper() const { return hi_; }

private:
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
    std::vector<std::shared_ptr<const TriMesh>> meshes_;
    glm::vec3 lo_{0.f}, hi_{0.f};
};

}  // namespace matgraph::render::trace
