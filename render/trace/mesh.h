// matgraph — render/trace/mesh.h
// Triangle meshes for the path tracer: OBJ loading (tinyobjloader), built-in shapes, tangent frames from UVs
// and true displacement by a height map.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace matgraph::render::trace {

/// An indexed triangle mesh. Every vertex has a position, a normal, a texture coordinate and a tangent
/// (xyz = T along +u, w = handedness: B = w * cross(N, T) points along +v).
struct TriMesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec2> uvs;
    std::vector<glm::vec4> tangents;
    std::vector<uint32_t> indices;  ///< 3 per triangle

    size_t triangle_count() const { return indices.size() / 3; }
    /// Total surface area (object units squared).
    double area() const;
    /// Object-space length of one unit of u (texture width at tiling 1): sqrt(world area / uv area).
    double uv_scale() const;
};

/// Loads an OBJ file. Faces are triangulated. Fails with a message naming the file when it cannot be read,
/// has no triangles, or has no texture coordinates (the material needs UVs). Missing normals are computed
/// (area-weighted); tangents always are.
bool load_obj(const std::filesystem::path& file, TriMesh& out, std::string& error);
/// Writes a mesh as OBJ (v, vt, vn, f) — the same geometry for matgraph and other renderers.
bool save_obj(const TriMesh& mesh, const std::filesystem::path& file, std::string& error);

/// A square in the xz-plane (y = 0, normal +y), side `size`, centred at the origin, `n` x `n` quads;
/// u runs along +x, v along -z.
TriMesh make_plane(float size, int n = 1);
/// A UV sphere (u = longitude, v = latitude from the south pole).
TriMesh make_sphere(float radius, int segments = 64, int rings = 32);
/// A draped, cloth-like patch: a square of side `size` in the xz-plane bent in soft folds (deterministic),
/// `n` x `n` quads, for samples.
TriMesh make_cloth(float size, int n = 96);

/// Area-weighted smooth vertex normals from the triangles.
void compute_normals(TriMesh& mesh);
/// Per-vertex tangents from the UV parametrisation (T along dP/du orthogonalised against N; handedness from
/// dP/dv). Degenerate UV triangles fall back to any vector orthogonal to N.
void compute_tangents(TriMesh& mesh);

/// Applies an affine transform (positions by M, normals by its inverse transpose) in place.
void transform_mesh(TriMesh& mesh, const glm::mat4& m);

/// True displacement: splits every triangle into `level`^2 triangles, then moves each vertex along its
/// normal by `displace(uv)` (object units), then recomputes normals and tangents.
TriMesh tessellate_displace(const TriMesh& mesh, int level, const std::function<float(glm::vec2)>& displace);

}  // namespace matgraph::render::trace
