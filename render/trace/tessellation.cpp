// matgraph — render/trace/tessellation.cpp
#include "render/trace/tessellation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <OpenImageIO/imagebufalgo.h>

#include "core/math.h"
#include "render/trace/scene.h"

namespace matgraph::render::trace {

namespace {

// Triangles a displaced object may have (each triangle split into level^2).
constexpr double kTriangleBudget = 4.0e6;

// The height map's peak-to-peak range (0..1 units).
double height_range(const Material& m) {
    if (m.height.is_constant()) return 0.0;
    const auto stats = OIIO::ImageBufAlgo::computePixelStats(*m.height.image);
    if (stats.min.empty() || stats.max.empty()) return 1.0;  // unknown: assume the full range
    return std::clamp(double(stats.max[0]) - double(stats.min[0]), 0.0, 1.0);
}

}  // namespace

double displacement_amount(const TriMesh& mesh, const Material& material) {
    return material.depth * mesh.uv_scale() / std::max(1e-6f, material.tiling_u);
}

ObjectGeometry plan_object_geometry(const std::string& name, const TriMesh& mesh, const Material& material,
                                    const Camera& camera, int width, int height, MesoMode requested,
                                    int forced_level) {
    ObjectGeometry g;
    g.name = name;
    g.triangles = mesh.triangle_count();
    g.meso = requested == MesoMode::normal ? MesoMode::normal : MesoMode::flat;
    if (material.height.is_constant()) {
        g.meso = MesoMode::flat;
        g.reason = "no height map";
        return g;
    }
    if (!moves_surface(requested)) {
        g.reason = requested == MesoMode::normal ? "normal mapping requested" : "flat requested";
        return g;
    }
    // World size of one pixel at unit distance (vertical field of view over the image height).
    const double pixel_at_unit =
        2.0 * std::tan(0.5 * double(camera.fov_y_deg) * kPi / 180.0) / std::max(1, height);
    const double tiling = std::max(material.tiling_u, material.tiling_v);
    double nearest = INFINITY, max_edge_px = 0.0, max_edge_uv = 0.0;
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        double d = INFINITY, edge = 0.0;
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = mesh.indices[t + e], b = mesh.indices[t + (e + 1) % 3];
            d = std::min(d, double(glm::length(mesh.positions[a] - camera.position)));
            edge = std::max(edge, double(glm::length(mesh.positions[a] - mesh.positions[b])));
            max_edge_uv = std::max(max_edge_uv, double(glm::length(mesh.uvs[a] - mesh.uvs[b])) * tiling);
        }
        d = std::max(d, 1e-6);
        nearest = std::min(nearest, d);
        max_edge_px = std::max(max_edge_px, edge / (d * pixel_at_unit));
    }
    const int tex_w = material.height.image->spec().width, tex_h = material.height.image->spec().height;
    const double relief = displacement_amount(mesh, material) * height_range(material);
    g.edge_px = float(std::min(max_edge_px, 1e9));
    g.relief_px = float(std::min(relief / (nearest * pixel_at_unit), 1e9));
    g.texel_level = std::max(1, int(std::ceil(std::min(max_edge_uv * std::max(tex_w, tex_h), 1e6))));
    const int budget =
        std::max(1, int(std::sqrt(kTriangleBudget / double(std::max<size_t>(1, g.triangles)))));
    if (forced_level > 0) {
        g.meso = MesoMode::displacement;
        g.level = forced_level;
        g.reason = "forced level";
    } else if (g.relief_px < kMinDisplacedReliefPx) {
        g.meso = MesoMode::normal;
        g.reason = "relief below a pixel";
        return g;
    } else {
        g.meso = MesoMode::displacement;
        const int screen_level = std::max(1, int(std::ceil(std::min(max_edge_px, 1e6))));
        g.level = std::min({screen_level, g.texel_level, budget});
        g.reason = g.level == budget && budget < std::min(screen_level, g.texel_level) ? "triangle budget"
                   : screen_level <= g.texel_level ? "one vertex per pixel"
                                                   : "one vertex per texel";
    }
    g.triangles = mesh.triangle_count() * size_t(g.level) * size_t(g.level);
    return g;
}

std::string describe(const ObjectGeometry& g) {
    char buf[256];
    const char* what = g.meso == MesoMode::displacement ? "displaced"
                       : g.meso == MesoMode::normal     ? "normal-mapped"
                                                        : "as modelled";
    const double tris = double(g.triangles);
    const std::string count = tris >= 1e6
                                  ? (std::snprintf(buf, sizeof buf, "%.2f M", tris / 1e6), std::string(buf))
                                  : std::to_string(g.triangles);
    // Only a planned object (texel_level set) has figures to show.
    if (g.texel_level == 0) return g.name + ": " + what + ", " + count + " triangles (" + g.reason + ")";
    std::snprintf(buf, sizeof buf, "relief %.3g px, longest edge %.3g px, texel level %d",
                  double(g.relief_px), double(g.edge_px), g.texel_level);
    return g.name + ": " + what + ", level " + std::to_string(g.level) + ", " + count + " triangles (" +
           g.reason + "; " + buf + ")";
}

}  // namespace matgraph::render::trace
