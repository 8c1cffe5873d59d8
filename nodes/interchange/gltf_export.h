// matgraph — nodes/interchange/gltf_export.h
// Writing the export maps (export_maps.h) as a glTF 2.0 asset (a textured plane) and as a MaterialX
// document.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "nodes/interchange/export_maps.h"
#include "render/material.h"

namespace matgraph::nodes {

/// One texture of an export: its name (file suffix), pixels (linear float) and whether it is colour (written
/// sRGB) or data.
struct ExportImage {
    std::string name;
    OIIO::ImageBuf image;
    bool color = false;
};

/// The glTF texture set: basecolor (sRGB), metallic_roughness (G roughness, B metallic), normal (encoded,
/// OpenGL: glTF's convention), anisotropy (RG direction, B strength; only when anisotropic), specular_color
/// (sRGB, F0 / 0.04 divided by `specular_color_factor`; only when needed). `size` > 0 resizes every map to
/// size x size; 0 keeps the material's size.
bool gltf_images(const PbrExport& pbr, int size, std::vector<ExportImage>& out, float& specular_color_factor,
                 std::string& error);

/// Writes `file`: .gltf (JSON + FILE.bin + FILE_<map>.png beside it) or .glb (one binary file, images
/// embedded). The mesh is a unit plane in XY facing +Z, with normals, tangents (+X) and texture coordinates
/// (u, 1 - v). The material uses the core metallic-roughness model, KHR_materials_anisotropy when the
/// material is anisotropic and KHR_materials_specular when its dielectric F0 is not 4 %.
bool write_gltf(const PbrExport& pbr, const std::filesystem::path& file, int size, const std::string& name,
                std::string& error);

/// Writes a MaterialX 1.38 document `file` (.mtlx) with FILE_<map>.png beside it: images, a normalmap node
/// and a standard_surface fit (base colour, metalness, specular colour, roughness, anisotropy and rotation,
/// converted from the KHR parameters to standard_surface's). With `lossless`, a node graph instead sums a
/// diffuse lobe and one generalized_schlick_bsdf per specular map, weighted by its index channel, with the
/// tangent turned by the rotation map, so that no index weight is lost.
bool write_materialx(const render::Material& m, const PbrExport& pbr, const std::filesystem::path& file, int size,
                     bool lossless, const std::string& name, std::string& error);

}  // namespace matgraph::nodes
