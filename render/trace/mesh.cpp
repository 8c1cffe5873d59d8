// matgraph — render/trace/mesh.cpp
#include "render/trace/mesh.h"
#include "core/math.h"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

#include <tiny_obj_loader.h>

#include "core/atomic_file.h"
#include "core/limits.h"

namespace matgraph::render::trace {

namespace {

glm::vec3 any_orthogonal(const glm::vec3& n) {
    const glm::vec3 a = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    return glm::normalize(glm::cross(a, n));
}
}  // namespace

double TriMesh::area() const {
    double a = 0.0;
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const glm::vec3 &p0 = positions[indices[t]], &p1 = positions[indices[t + 1]], &p2 = positions[indices[t + 2]];
        a += 0.5 * double(glm::length(glm::cross(p1 - p0, p2 - p0)));
    }
    return a;
}

double TriMesh::uv_scale() const {
    double a = 0.0, auv = 0.0;
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const uint32_t i0 = indices[t], i1 = indices[t + 1], i2 = indices[t + 2];
        a += 0.5 * double(glm::length(glm::cross(positions[i1] - positions[i0], positions[i2] - positions[i0])));
        const glm::vec2 d1 = uvs[i1] - uvs[i0], d2 = uvs[i2] - uvs[i0];
        auv += 0.5 * std::abs(double(d1.x) * d2.y - double(d1.y) * d2.x);
    }
    return auv > 0.0 ? std::sqrt(a / auv) : 1.0;
}

void compute_normals(TriMesh& mesh) {
    mesh.normals.assign(mesh.positions.size(), glm::vec3(0.f));
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const uint32_t i0 = mesh.indices[t], i1 = mesh.indices[t + 1], i2 = mesh.indices[t + 2];
        // The unnormalised cross product weights each face by its area.
        const glm::vec3 n = glm::cross(mesh.positions[i1] - mesh.positions[i0], mesh.positions[i2] - mesh.positions[i0]);
        mesh.normals[i0] += n;
        mesh.normals[i1] += n;
        mesh.normals[i2] += n;
    }
    for (auto& n : mesh.normals) {
        const float l = glm::length(n);
        n = l > 0.f ? n / l : glm::vec3(0, 0, 1);
    }
}

void compute_tangents(TriMesh& mesh) {
    const size_t nv = mesh.positions.size();
    std::vector<glm::vec3> tu(nv, glm::vec3(0.f)), tv(nv, glm::vec3(0.f));
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const uint32_t i[3] = {mesh.indices[t], mesh.indices[t + 1], mesh.indices[t + 2]};
        const glm::vec3 e1 = mesh.positions[i[1]] - mesh.positions[i[0]];
        const glm::vec3 e2 = mesh.positions[i[2]] - mesh.positions[i[0]];
        const glm::vec2 d1 = mesh.uvs[i[1]] - mesh.uvs[i[0]];
        const glm::vec2 d2 = mesh.uvs[i[2]] - mesh.uvs[i[0]];
        const float det = d1.x * d2.y - d1.y * d2.x;
        if (std::abs(det) < 1e-20f) continue;
        // dP/du and dP/dv, weighted by the triangle's world area through |det| cancelling.
        const float s = std::copysign(1.0f, det);
        const glm::vec3 dpdu = (e1 * d2.y - e2 * d1.y) * s;
        const glm::vec3 dpdv = (e2 * d1.x - e1 * d2.x) * s;
        for (uint32_t k : i) {
            tu[k] += dpdu;
            tv[k] += dpdv;
        }
    }
    mesh.tangents.resize(nv);
    for (size_t k = 0; k < nv; ++k) {
        const glm::vec3 n = mesh.normals[k];
        glm::vec3 t = tu[k] - n * glm::dot(n, tu[k]);
        const float l = glm::length(t);
        t = l > 1e-12f ? t / l : any_orthogonal(n);
        const float w = glm::dot(glm::cross(n, t), tv[k]) < 0.f ? -1.f : 1.f;
        mesh.tangents[k] = glm::vec4(t, w);
    }
}

void transform_mesh(TriMesh& mesh, const glm::mat4& m) {
    const glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(m)));
    for (auto& p : mesh.positions) p = glm::vec3(m * glm::vec4(p, 1.f));
    for (auto& n : mesh.normals) n = glm::normalize(nm * n);
    compute_tangents(mesh);
}

bool load_obj(const std::filesystem::path& file, TriMesh& out, std::string& error) {
    tinyobj::attrib_t attrib;
    std::vector<tinyobj::shape_t> shapes;
    std::vector<tinyobj::material_t> materials;
    std::string warn, err;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) {
        error = "mesh '" + file.string() + "': no such file";
        return false;
    }
    const std::string base = file.parent_path().string() + "/";
    if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, file.string().c_str(), base.c_str(), true)) {
        error = "mesh '" + file.string() + "': cannot read OBJ: " + err;
        return false;
    }
    size_t corners = 0;
    for (const auto& shape : shapes) corners += shape.mesh.indices.size();
    if (!core::check_count(corners / 3, core::max_triangles(), "mesh '" + file.string() + "'", "triangles", error)) return false;
    if (attrib.texcoords.empty()) {
        error = "mesh '" + file.string() + "' has no texture coordinates (vt); the material needs UVs";
        return false;
    }
    out = TriMesh();
    bool need_normals = attrib.normals.empty();
    // One output vertex per distinct (position, uv, normal) triple.
    std::map<std::tuple<int, int, int>, uint32_t> remap;
    for (const auto& shape : shapes) {
        const auto& idx = shape.mesh.indices;
        for (size_t f = 0; f + 2 < idx.size(); f += 3) {
            for (int c = 0; c < 3; ++c) {
                const tinyobj::index_t& ix = idx[f + c];
                if (ix.texcoord_index < 0) {
                    error = "mesh '" + file.string() + "': a face of shape '" + shape.name +
                            "' has no texture coordinates; the material needs UVs";
                    return false;
                }
                if (ix.normal_index < 0) need_normals = true;
                // Every index is checked against the arrays it reads: one past the end used to read garbage.
                const auto bad = [&](const char* kind, int i, size_t n) {
                    error = "mesh '" + file.string() + "': face " + std::to_string(f / 3 + 1) + " of shape '" +
                            shape.name + "' uses " + kind + " " + std::to_string(i + 1) + " but the file has " +
                            std::to_string(n);
                    return false;
                };
                if (ix.vertex_index < 0 || size_t(ix.vertex_index) >= attrib.vertices.size() / 3)
                    return bad("vertex", ix.vertex_index, attrib.vertices.size() / 3);
                if (size_t(ix.texcoord_index) >= attrib.texcoords.size() / 2)
                    return bad("texture coordinate", ix.texcoord_index, attrib.texcoords.size() / 2);
                if (ix.normal_index >= 0 && size_t(ix.normal_index) >= attrib.normals.size() / 3)
                    return bad("normal", ix.normal_index, attrib.normals.size() / 3);
                const auto key = std::make_tuple(ix.vertex_index, ix.texcoord_index, ix.normal_index);
                auto it = remap.find(key);
                if (it == remap.end()) {
                    const uint32_t id = uint32_t(out.positions.size());
                    out.positions.emplace_back(attrib.vertices[3 * ix.vertex_index], attrib.vertices[3 * ix.vertex_index + 1],
                                               attrib.vertices[3 * ix.vertex_index + 2]);
                    out.uvs.emplace_back(attrib.texcoords[2 * ix.texcoord_index], attrib.texcoords[2 * ix.texcoord_index + 1]);
                    if (ix.normal_index >= 0)
                        out.normals.emplace_back(attrib.normals[3 * ix.normal_index], attrib.normals[3 * ix.normal_index + 1],
                                                 attrib.normals[3 * ix.normal_index + 2]);
                    else
                        out.normals.emplace_back(0.f);
                    it = remap.emplace(key, id).first;
                }
                out.indices.push_back(it->second);
            }
        }
    }
    if (out.indices.empty()) {
        error = "mesh '" + file.string() + "' has no triangles";
        return false;
    }
    for (const auto& p : out.positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
            error = "mesh '" + file.string() + "' has a non-finite vertex position";
            return false;
        }
    if (need_normals) {
        compute_normals(out);
    } else {
        for (auto& n : out.normals) {
            const float l = glm::length(n);
            n = (l > 0.f && std::isfinite(l)) ? n / l : glm::vec3(0, 0, 1);
        }
    }
    compute_tangents(out);
    return true;
}

bool save_obj(const TriMesh& mesh, const std::filesystem::path& file, std::string& error) {
    std::ostringstream f;  // written whole through the one atomic writer below
    f.precision(7);
    f << "# matgraph mesh\n";
    for (const auto& p : mesh.positions) f << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
    for (const auto& t : mesh.uvs) f << "vt " << t.x << ' ' << t.y << '\n';
    for (const auto& n : mesh.normals) f << "vn " << n.x << ' ' << n.y << ' ' << n.z << '\n';
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        f << 'f';
        for (int c = 0; c < 3; ++c) {
            const uint32_t i = mesh.indices[t + c] + 1;
            f << ' ' << i << '/' << i << '/' << i;
        }
        f << '\n';
    }
    return core::write_file_atomic(file, f.str(), error);
}

namespace {
// A grid of (n+1)^2 vertices over (s, t) in [0,1]^2 placed by `place`, two triangles per cell.
TriMesh make_grid(int nu, int nv, const std::function<glm::vec3(float, float)>& place, bool flip_winding = false) {
    TriMesh m;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i <= nu; ++i) {
            const float s = float(i) / nu, t = float(j) / nv;
            m.positions.push_back(place(s, t));
            m.uvs.emplace_back(s, t);
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const uint32_t a = j * (nu + 1) + i, b = a + 1, c = a + (nu + 1), d = c + 1;
            if (!flip_winding) {
                m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
            } else {
                m.indices.insert(m.indices.end(), {a, d, b, a, c, d});
            }
        }
    return m;
}
}  // namespace

TriMesh make_plane(float size, int n) {
    n = std::max(n, 1);
    // u along +x, v along -z, so the normal dP/du x dP/dv is +y.
    TriMesh m = make_grid(n, n, [&](float s, float t) { return glm::vec3((s - 0.5f) * size, 0.f, (0.5f - t) * size); });
    m.normals.assign(m.positions.size(), glm::vec3(0, 1, 0));
    compute_tangents(m);
    return m;
}

TriMesh make_sphere(float radius, int segments, int rings) {
    segments = std::max(segments, 3);
    rings = std::max(rings, 2);
    // u = longitude growing towards +x from -z... chosen so that dP/du x dP/dv points outwards.
    TriMesh m = make_grid(segments, rings, [&](float s, float t) {
        const float phi = 2.f * kPi * s, theta = kPi * (1.f - t);  // theta from +y
        return radius * glm::vec3(-std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
    });
    m.normals.resize(m.positions.size());
    for (size_t k = 0; k < m.positions.size(); ++k) m.normals[k] = glm::normalize(m.positions[k]);
    // Drop the degenerate triangles at the poles (they have zero area and confuse nothing but waste rays).
    std::vector<uint32_t> kept;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const glm::vec3 &p0 = m.positions[m.indices[t]], &p1 = m.positions[m.indices[t + 1]], &p2 = m.positions[m.indices[t + 2]];
        if (glm::length(glm::cross(p1 - p0, p2 - p0)) > 1e-6f * radius * radius)
            kept.insert(kept.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
    }
    m.indices = std::move(kept);
    compute_tangents(m);
    return m;
}

TriMesh make_cloth(float size, int n) {
    n = std::max(n, 2);
    TriMesh m = make_grid(n, n, [&](float s, float t) {
        // Soft folds: two crossing sine waves and a sag towards the free corner, like fabric over a form.
        const float x = (s - 0.5f) * size, z = (0.5f - t) * size;
        const float y = size * (0.06f * std::sin(3.1f * kPi * s + 0.7f) * (0.4f + 0.6f * t) +
                                0.035f * std::sin(2.3f * kPi * t + 1.3f * std::sin(kPi * s)) - 0.12f * s * s * (1.f - t));
        return glm::vec3(x, y, z);
    });
    compute_normals(m);
    compute_tangents(m);
    return m;
}

TriMesh tessellate_displace(const TriMesh& mesh, int level, const std::function<float(glm::vec2)>& displace) {
    level = std::max(level, 1);
    TriMesh out;
    // Vertices on the original edges are shared between neighbouring triangles (keyed by the edge's vertex
    // pair and the step along it), so the displaced surface has no cracks.
    std::unordered_map<uint64_t, uint32_t> edge_vertex;
    std::vector<uint32_t> corner(mesh.positions.size(), UINT32_MAX);
    auto emit = [&](glm::vec3 p, glm::vec3 n, glm::vec2 uv) {
        const float l = glm::length(n);
        n = l > 0.f ? n / l : glm::vec3(0, 0, 1);
        out.positions.push_back(p + n * displace(uv));
        out.normals.push_back(n);
        out.uvs.push_back(uv);
        return uint32_t(out.positions.size() - 1);
    };
    std::vector<uint32_t> local;
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const uint32_t v[3] = {mesh.indices[t], mesh.indices[t + 1], mesh.indices[t + 2]};
        local.assign(size_t(level + 1) * (level + 2) / 2, 0);
        auto at = [&](int i, int j) -> uint32_t& { return local[size_t(j) * (level + 1) - size_t(j) * (j - 1) / 2 + i]; };
        for (int j = 0; j <= level; ++j)
            for (int i = 0; i + j <= level; ++i) {
                const int k = level - i - j;  // barycentric weights (k, i, j) / level for v0, v1, v2
                const float b0 = float(k) / level, b1 = float(i) / level, b2 = float(j) / level;
                auto make = [&] {
                    return emit(b0 * mesh.positions[v[0]] + b1 * mesh.positions[v[1]] + b2 * mesh.positions[v[2]],
                                b0 * mesh.normals[v[0]] + b1 * mesh.normals[v[1]] + b2 * mesh.normals[v[2]],
                                b0 * mesh.uvs[v[0]] + b1 * mesh.uvs[v[1]] + b2 * mesh.uvs[v[2]]);
                };
                int corner_id = -1, ea = -1, eb = -1, step = 0;
                if (i == 0 && j == 0) corner_id = 0;
                else if (k == 0 && j == 0) corner_id = 1;
                else if (k == 0 && i == 0) corner_id = 2;
                else if (j == 0) { ea = 0; eb = 1; step = i; }
                else if (i == 0) { ea = 0; eb = 2; step = j; }
                else if (k == 0) { ea = 1; eb = 2; step = j; }
                uint32_t id;
                if (corner_id >= 0) {
                    uint32_t& c = corner[v[corner_id]];
                    if (c == UINT32_MAX) c = make();
                    id = c;
                } else if (ea >= 0) {
                    uint32_t a = v[ea], b = v[eb];
                    int s = step;
                    if (a > b) { std::swap(a, b); s = level - s; }
                    const uint64_t key = (uint64_t(a) << 40) ^ (uint64_t(b) << 12) ^ uint64_t(s);
                    auto it = edge_vertex.find(key);
                    if (it == edge_vertex.end()) it = edge_vertex.emplace(key, make()).first;
                    id = it->second;
                } else {
                    id = make();
                }
                at(i, j) = id;
            }
        for (int j = 0; j < level; ++j)
            for (int i = 0; i + j < level; ++i) {
                out.indices.insert(out.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
                if (i + j + 1 < level) out.indices.insert(out.indices.end(), {at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
            }
    }
    compute_normals(out);
    compute_tangents(out);
    return out;
}

}  // namespace matgraph::render::trace
