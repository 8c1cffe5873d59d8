// matgraph — render/trace/scene.h
// A path tracer scene: meshes with materials, a camera, lights and an environment, read from a versioned JSON
// file (paths relative to the file, like graph files). Knows nothing about graphs.
#pragma once

#include "render/meso.h"

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "render/material.h"
#include "render/trace/lights.h"
#include "render/trace/mesh.h"

namespace matgraph::render {
class ShadingMaterial;
}

namespace matgraph::render::trace {

/// Scene file format tag and version ("format": "matgraph.scene", "version": 1).
inline constexpr const char* kSceneFormat = "matgraph.scene";
inline constexpr int kSceneFormatVersion = 1;

/// Pinhole (aperture_radius = 0) or thin-lens camera.
struct Camera {
    glm::vec3 position{0, 1, 4};
    glm::vec3 look_at{0, 0, 0};
    glm::vec3 up{0, 1, 0};
    float fov_y_deg = 40.f;        ///< vertical field of view
    float aperture_radius = 0.f;   ///< thin lens radius (0 = pinhole)
    float focus_distance = 0.f;    ///< 0 = distance to look_at
};

/// A material slot: the paper's material (compiled for shading) or a plain Lambertian colour.
struct MaterialSlot {
    std::string name;
    glm::vec3 diffuse{0.5f};                               ///< used when `shading` is null
    std::shared_ptr<const ShadingMaterial> shading;        ///< Eq. 3 material, or null for plain diffuse
    std::filesystem::path folder;                          ///< where it was loaded from ("" = inline)
    /// Above 0 (and no `shading`): a GGX reflector of colour `diffuse` and this width (render/ggx.h; Cycles'
    /// Glossy BSDF with roughness sqrt(ggx_alpha)) instead of Lambert.
    float ggx_alpha = 0.f;
};

/// One mesh placed in the scene with a material slot.
struct SceneObject {
    std::string name;
    std::shared_ptr<const TriMesh> mesh;  ///< already transformed to world space
    int material = 0;                     ///< index into Scene::materials
};

/// How the material's height map reaches the geometry (render/meso.h): normal (shading normals from the
/// runtime Sobel normal, the default), displacement or pom (tessellate and displace by
/// depth * (h - 0.5) * texture width along the normal), flat (ignore the height map).
using render::MesoMode;

/// Rendering settings a scene file may carry (the CLI and the render node override them).
struct SceneSettings {
    int width = 256, height = 256;
    int spp = 64;
    int max_depth = 8;
    uint32_t seed = 0;
    float target_error = 0.f;  ///< adaptive sampling: the image's relative RMSE to aim at (0 = off)
    int min_spp = 16;
    MesoMode meso = MesoMode::normal;
    /// Tessellation level per triangle for displacement (0 = automatic, per object: tessellation.h).
    int displacement_level = 0;
};

/// Everything the integrator needs, in world space.
struct Scene {
    std::vector<MaterialSlot> materials;
    std::vector<SceneObject> objects;
    std::vector<Light> lights;
    Environment environment;
    Camera camera;
    SceneSettings settings;
    std::filesystem::path file;  ///< the scene file ("" when built in code)
    /// The file's bytes as load_scene() parsed them: what a render's key is made of, so a part is keyed by
    /// the scene it rendered even if the file changes on disk afterwards.
    std::string source_bytes;

    /// Every problem that makes the scene unrenderable (zero-size image, no objects, bad material index,
    /// mesh without UVs, non-finite values). Empty = valid.
    std::vector<std::string> validate() const;
};

/// Reads a scene file. Collects problems and reports them in one message naming the file and the entry
/// (e.g. "scene.json: objects[1].mesh 'cloth.obj': no such file").
bool load_scene(const std::filesystem::path& file, Scene& out, std::string& error);
/// Parses a scene from JSON; relative paths resolve against `base_dir`; `where` names the source in messages.
bool parse_scene(const nlohmann::json& j, const std::filesystem::path& base_dir, const std::string& where, Scene& out,
                 std::string& error);

/// Compiles a material for the path tracer (ShadingMaterial::build) into a slot.
bool make_material_slot(const Material& m, const std::string& name, MaterialSlot& out, std::string& error);

}  // namespace matgraph::render::trace
