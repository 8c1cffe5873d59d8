// matgraph — render/trace/scene.cpp
#include "render/trace/scene.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <glm/gtc/matrix_transform.hpp>

#include "core/json_strict.h"
#include "core/limits.h"
#include "core/read_file.h"
#include "render/ggx.h"
#include "render/shading.h"

namespace matgraph::render::trace {

namespace {
constexpr size_t kMaxSceneEntries = 100000;  // objects, lights or materials in one scene file
// A built-in shape's "resolution" (quads per side): at most 4096 (33.5 M triangles for a plane or cloth), and
// within core::max_triangles(). A cloth resolution the fuzzer tried made the parse itself run for minutes.
constexpr int kMaxShapeResolution = 4096;

using json = nlohmann::json;

bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Reads optional fields, collecting errors with their JSON path.
struct Reader {
    std::vector<std::string>& errors;

    bool vec3(const json& j, const char* key, const std::string& at, glm::vec3& out) {
        if (!j.contains(key)) return false;
        const json& v = j[key];
        if (v.is_number()) {
            out = glm::vec3(v.get<float>());
            return true;
        }
        if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
            errors.push_back(at + "." + key + ": expected [x, y, z]");
            return false;
        }
        out = glm::vec3(v[0].get<float>(), v[1].get<float>(), v[2].get<float>());
        if (!finite3(out)) errors.push_back(at + "." + key + ": not finite");
        return true;
    }
    bool number(const json& j, const char* key, const std::string& at, float& out) {
        if (!j.contains(key)) return false;
        if (!j[key].is_number()) {
            errors.push_back(at + "." + key + ": expected a number");
            return false;
        }
        out = j[key].get<float>();
        if (!std::isfinite(out)) errors.push_back(at + "." + key + ": not finite");
        return true;
    }
    bool integer(const json& j, const char* key, const std::string& at, int& out) {
        if (!j.contains(key)) return false;
        if (!j[key].is_number_integer()) {
            errors.push_back(at + "." + key + ": expected an integer");
            return false;
        }
        out = j[key].get<int>();
        return true;
    }
    bool string(const json& j, const char* key, const std::string& at, std::string& out) {
        if (!j.contains(key)) return false;
        if (!j[key].is_string()) {
            errors.push_back(at + "." + key + ": expected a string");
            return false;
        }
        out = j[key].get<std::string>();
        return true;
    }
};

glm::mat4 read_transform(const json& j, const std::string& at, Reader& r) {
    glm::mat4 m(1.f);
    if (!j.contains("transform")) return m;
    const json& t = j["transform"];
    if (!t.is_object()) {
        r.errors.push_back(at + ".transform: expected an object {translate, rotate, scale}");
        return m;
    }
    glm::vec3 tr(0.f), sc(1.f), rot(0.f);
    r.vec3(t, "translate", at + ".transform", tr);
    r.vec3(t, "scale", at + ".transform", sc);
    r.vec3(t, "rotate", at + ".transform", rot);  // Euler degrees, applied x then y then z
    m = glm::translate(m, tr);
    m = glm::rotate(m, glm::radians(rot.z), glm::vec3(0, 0, 1));
    m = glm::rotate(m, glm::radians(rot.y), glm::vec3(0, 1, 0));
    m = glm::rotate(m, glm::radians(rot.x), glm::vec3(1, 0, 0));
    m = glm::scale(m, sc);
    return m;
}

}  // namespace

bool make_material_slot(const Material& m, const std::string& name, MaterialSlot& out, std::string& error) {
    std::string err;
    auto sm = ShadingMaterial::build(m, err);
    if (!sm) {
        error = "material '" + name + "': " + err;
        return false;
    }
    out.name = name;
    out.shading = std::move(sm);
    return true;
}

std::vector<std::string> Scene::validate() const {
    std::vector<std::string> e;
    if (settings.width <= 0 || settings.height <= 0)
        e.push_back("image size " + std::to_string(settings.width) + "x" + std::to_string(settings.height) +
                    " is empty (width and height must be at least 1)");
    if (settings.width > 65536 || settings.height > 65536) e.push_back("image size is larger than 65536");
    else if (settings.width > 0 && settings.height > 0 &&
             uint64_t(settings.width) * uint64_t(settings.height) > core::max_pixels())
        e.push_back("image size " + std::to_string(settings.width) + "x" + std::to_string(settings.height) +
                    " is more than the pixel budget of " + std::to_string(core::max_pixels()) +
                    " (set MATGRAPH_MAX_PIXELS to allow more)");
    if (settings.spp < 1) e.push_back("spp must be at least 1");
    if (settings.max_depth < 1) e.push_back("max_depth must be at least 1");
    if (objects.empty()) e.push_back("no objects");
    for (size_t i = 0; i < objects.size(); ++i) {
        const auto& o = objects[i];
        const std::string at = "objects[" + std::to_string(i) + "]" + (o.name.empty() ? "" : " '" + o.name + "'");
        if (!o.mesh || o.mesh->indices.empty()) e.push_back(at + ": empty mesh");
        else if (o.mesh->uvs.size() != o.mesh->positions.size()) e.push_back(at + ": mesh has no texture coordinates");
        if (o.material < 0 || o.material >= int(materials.size())) e.push_back(at + ": material index out of range");
    }
    const glm::vec3 view = camera.look_at - camera.position;
    if (!(glm::length(view) > 0.f)) e.push_back("camera: position equals look_at");
    else if (glm::length(glm::cross(view, camera.up)) <= 1e-6f * glm::length(view)) e.push_back("camera: up is parallel to the view direction");
    if (!(camera.fov_y_deg > 0.f && camera.fov_y_deg < 180.f)) e.push_back("camera: fov must be in (0, 180) degrees");
    if (camera.aperture_radius < 0.f) e.push_back("camera: aperture_radius must be >= 0");
    for (size_t i = 0; i < lights.size(); ++i) {
        const Light& l = lights[i];
        const std::string at = "lights[" + std::to_string(i) + "]";
        if (l.type == Light::Type::sphere && !(l.radius > 0.f)) e.push_back(at + ": sphere radius must be > 0");
        if (l.type == Light::Type::quad && !(l.area > 0.f)) e.push_back(at + ": quad has zero area");
        if (!finite3(l.radiance) || l.radiance.x < 0.f || l.radiance.y < 0.f || l.radiance.z < 0.f)
            e.push_back(at + ": radiance must be finite and non-negative");
    }
    return e;
}

bool parse_scene(const json& j, const std::filesystem::path& base_dir, const std::string& where, Scene& out,
                 std::string& error) {
    std::vector<std::string> errors;
    Reader r{errors};
    auto finish = [&]() {
        if (errors.empty()) return true;
        error = where + ": ";
        for (size_t i = 0; i < errors.size(); ++i) error += (i ? "; " : "") + errors[i];
        return false;
    };
    if (!j.is_object()) {
        errors.push_back("expected a JSON object");
        return finish();
    }
    if (j.contains("format") && j["format"] != kSceneFormat)
        errors.push_back("format is not '" + std::string(kSceneFormat) + "'");
    if (!j.contains("version") || !j["version"].is_number_integer()) {
        errors.push_back("missing integer 'version'");
    } else if (j["version"].get<int>() > kSceneFormatVersion) {
        errors.push_back("version " + std::to_string(j["version"].get<int>()) + " is newer than this matgraph reads (" +
                         std::to_string(kSceneFormatVersion) + ")");
    }
    out = Scene();
    // Bounded before any mesh or texture is loaded.
    for (const char* list : {"objects", "lights", "materials"})
        if (j.contains(list) && j[list].is_array() && j[list].size() > kMaxSceneEntries) {
            errors.push_back(std::string(list) + ": " + std::to_string(j[list].size()) + " entries (at most " +
                             std::to_string(kMaxSceneEntries) + ")");
            return finish();
        }
    auto resolve = [&](const std::string& p) {
        std::filesystem::path fp(p);
        return fp.is_absolute() ? fp : base_dir / fp;
    };

    // Image and render settings.
    if (j.contains("image")) {
        const json& im = j["image"];
        r.integer(im, "width", "image", out.settings.width);
        r.integer(im, "height", "image", out.settings.height);
    }
    if (j.contains("render")) {
        const json& rs = j["render"];
        r.integer(rs, "spp", "render", out.settings.spp);
        r.integer(rs, "max_depth", "render", out.settings.max_depth);
        int seed = 0;
        if (r.integer(rs, "seed", "render", seed)) out.settings.seed = uint32_t(seed);
        r.number(rs, "target_error", "render", out.settings.target_error);
        r.integer(rs, "min_spp", "render", out.settings.min_spp);
        r.integer(rs, "displacement_level", "render", out.settings.displacement_level);
        std::string meso;
        if (r.string(rs, "meso", "render", meso)) {
            if (!parse_meso_mode(meso, out.settings.meso))
                errors.push_back("render.meso: '" + meso + "' is not one of normal, displacement, flat, pom");
        }
    }

    // Camera.
    if (j.contains("camera")) {
        const json& c = j["camera"];
        r.vec3(c, "position", "camera", out.camera.position);
        r.vec3(c, "look_at", "camera", out.camera.look_at);
        r.vec3(c, "up", "camera", out.camera.up);
        r.number(c, "fov", "camera", out.camera.fov_y_deg);
        r.number(c, "aperture_radius", "camera", out.camera.aperture_radius);
        r.number(c, "focus_distance", "camera", out.camera.focus_distance);
        std::string type = "pinhole";
        r.string(c, "type", "camera", type);
        if (type == "pinhole") out.camera.aperture_radius = 0.f;
        else if (type != "thin_lens") errors.push_back("camera.type: '" + type + "' is not pinhole or thin_lens");
    }

    // Materials: an array of {name, folder} or {name, diffuse}.
    std::map<std::string, int> by_name;
    if (j.contains("materials")) {
        if (!j["materials"].is_array()) errors.push_back("materials: expected an array");
        else
            for (size_t i = 0; i < j["materials"].size(); ++i) {
                const json& m = j["materials"][i];
                const std::string at = "materials[" + std::to_string(i) + "]";
                MaterialSlot slot;
                if (!r.string(m, "name", at, slot.name)) slot.name = "material" + std::to_string(i);
                std::string folder;
                if (r.string(m, "folder", at, folder)) {
                    slot.folder = resolve(folder);
                    Material mat;
                    std::string err;
                    if (!load_material(slot.folder, mat, err)) {
                        errors.push_back(at + " '" + slot.name + "': " + err);
                    } else {
                        MaterialSlot built;
                        if (!make_material_slot(mat, slot.name, built, err)) errors.push_back(at + ": " + err);
                        slot.shading = built.shading;
                    }
                } else if (r.vec3(m, "glossy", at, slot.diffuse)) {
                    // GGX, roughness as Blender's (alpha = roughness^2).
                    float roughness = 0.5f;
                    r.number(m, "roughness", at, roughness);
                    if (!(roughness > 0.f && roughness <= 1.f))
                        errors.push_back(at + ".roughness: " + std::to_string(roughness) +
                                         " is not in (0, 1]");
                    slot.ggx_alpha = std::max(roughness * roughness, GgxBrdf::kMinAlpha);
                } else if (!r.vec3(m, "diffuse", at, slot.diffuse)) {
                    errors.push_back(
                        at +
                        ": needs 'folder' (a material folder), 'diffuse' ([r, g, b]) or 'glossy' "
                        "([r, g, b] with 'roughness')");
                }
                if (by_name.count(slot.name)) errors.push_back(at + ": duplicate material name '" + slot.name + "'");
                by_name[slot.name] = int(out.materials.size());
                out.materials.push_back(std::move(slot));
            }
    }

    // Objects.
    if (!j.contains("objects") || !j["objects"].is_array()) {
        errors.push_back("objects: expected an array of meshes");
    } else {
        for (size_t i = 0; i < j["objects"].size(); ++i) {
            const json& o = j["objects"][i];
            const std::string at = "objects[" + std::to_string(i) + "]";
            SceneObject obj;
            r.string(o, "name", at, obj.name);
            TriMesh mesh;
            bool ok = true;
            if (o.contains("mesh") && o["mesh"].is_string()) {
                std::string err;
                ok = load_obj(resolve(o["mesh"].get<std::string>()), mesh, err);
                if (!ok) errors.push_back(at + ".mesh: " + err);
            } else if (o.contains("shape") && o["shape"].is_string()) {
                const std::string shape = o["shape"];
                float size = 1.f;
                int res = 0;
                r.number(o, "size", at, size);
                r.integer(o, "resolution", at, res);
                std::string limit_error;
                if (res < 0 || res > kMaxShapeResolution) {
                    errors.push_back(at + ".resolution: " + std::to_string(res) + " is outside 1.." +
                                     std::to_string(kMaxShapeResolution));
                    res = 0;
                    ok = false;
                } else if (!core::check_count(2 * uint64_t(res) * uint64_t(shape == "sphere" ? res / 2 + 2 : res),
                                              core::max_triangles(), at, "triangles", limit_error)) {
                    errors.push_back(limit_error + "; set MATGRAPH_MAX_TRIANGLES to allow more");
                    res = 0;
                    ok = false;
                }
                if (shape == "plane") mesh = make_plane(size, res > 0 ? res : 1);
                else if (shape == "sphere") mesh = make_sphere(0.5f * size, res > 0 ? res : 64, res > 0 ? res / 2 + 2 : 32);
                else if (shape == "cloth") mesh = make_cloth(size, res > 0 ? res : 96);
                else {
                    errors.push_back(at + ".shape: '" + shape + "' is not plane, sphere or cloth");
                    ok = false;
                }
            } else {
                errors.push_back(at + ": needs 'mesh' (an OBJ path) or 'shape' (plane, sphere, cloth)");
                ok = false;
            }
            if (ok) transform_mesh(mesh, read_transform(o, at, r));
            obj.mesh = std::make_shared<const TriMesh>(std::move(mesh));
            if (o.contains("material")) {
                const json& mj = o["material"];
                if (mj.is_string()) {
                    auto it = by_name.find(mj.get<std::string>());
                    if (it == by_name.end()) errors.push_back(at + ".material: unknown material '" + mj.get<std::string>() + "'");
                    else obj.material = it->second;
                } else if (mj.is_array()) {
                    MaterialSlot slot;
                    slot.name = at + ".material";
                    r.vec3(o, "material", at, slot.diffuse);
                    obj.material = int(out.materials.size());
                    out.materials.push_back(slot);
                } else {
                    errors.push_back(at + ".material: expected a material name or a diffuse colour [r, g, b]");
                }
            } else {
                if (out.materials.empty()) out.materials.push_back(MaterialSlot{"default", glm::vec3(0.5f), nullptr, {}});
                obj.material = 0;
            }
            out.objects.push_back(std::move(obj));
        }
    }

    // Lights.
    if (j.contains("lights")) {
        if (!j["lights"].is_array()) errors.push_back("lights: expected an array");
        else
            for (size_t i = 0; i < j["lights"].size(); ++i) {
                const json& l = j["lights"][i];
                const std::string at = "lights[" + std::to_string(i) + "]";
                std::string type;
                r.string(l, "type", at, type);
                glm::vec3 rad(1.f);
                if (type == "directional") {
                    glm::vec3 dir(0, 1, 0), irr(1.f);
                    float ang = 0.f;
                    r.vec3(l, "direction", at, dir);
                    r.vec3(l, "irradiance", at, irr);
                    r.number(l, "angular_radius", at, ang);
                    if (!(glm::length(dir) > 0.f)) errors.push_back(at + ".direction: zero vector");
                    else out.lights.push_back(Light::make_directional(dir, irr, ang));
                } else if (type == "sphere") {
                    glm::vec3 c(0.f);
                    float radius = 0.f;
                    r.vec3(l, "center", at, c);
                    r.number(l, "radius", at, radius);
                    r.vec3(l, "radiance", at, rad);
                    out.lights.push_back(Light::make_sphere(c, radius, rad));
                } else if (type == "quad") {
                    glm::vec3 c(0.f), e1(1, 0, 0), e2(0, 0, 1);
                    bool two = l.value("two_sided", false);
                    r.vec3(l, "corner", at, c);
                    r.vec3(l, "edge1", at, e1);
                    r.vec3(l, "edge2", at, e2);
                    r.vec3(l, "radiance", at, rad);
                    out.lights.push_back(Light::make_quad(c, e1, e2, rad, two));
                } else {
                    errors.push_back(at + ".type: '" + type + "' is not directional, sphere or quad");
                }
            }
    }

    // Environment.
    if (j.contains("environment")) {
        const json& e = j["environment"];
        std::string type = "constant";
        r.string(e, "type", "environment", type);
        if (type == "constant") {
            glm::vec3 rad(1.f);
            r.vec3(e, "radiance", "environment", rad);
            out.environment = Environment::constant(rad);
        } else if (type == "latlong") {
            std::string file;
            float intensity = 1.f, rot = 0.f;
            r.number(e, "intensity", "environment", intensity);
            r.number(e, "rotation", "environment", rot);
            if (!r.string(e, "file", "environment", file)) errors.push_back("environment.file: missing");
            else {
                std::string err;
                if (!Environment::load_latlong(resolve(file), intensity, rot, out.environment, err))
                    errors.push_back("environment.file: " + err);
            }
        } else {
            errors.push_back("environment.type: '" + type + "' is not constant or latlong");
        }
    }

    if (errors.empty())
        for (auto& e : out.validate()) errors.push_back(e);
    return finish();
}

bool load_scene(const std::filesystem::path& file, Scene& out, std::string& error) {
    std::string text, why;
    if (!core::read_file_text(file, text, why)) {
        error = "scene " + why;
        return false;
    }
    json j;
    // Strict: a duplicated key is an error with its line and column, not silently the last value.
    if (!core::parse_json_strict(text, j, why)) {
        error = "scene '" + file.string() + "': invalid JSON: " + why;
        return false;
    }
    if (!parse_scene(j, file.parent_path(), file.string(), out, error)) return false;
    out.file = file;
    out.source_bytes = std::move(text);
    return true;
}

}  // namespace matgraph::render::trace
