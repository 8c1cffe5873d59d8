// matgraph — render/preview/preview.h
// The artist's previews (SPEC section 8): the specular design sheet and the object preview. They draw a
// ShadingMaterial with Eq. 3 (render/brdf.h) under one directional light, direct lighting only, with the
// meso-geometry of render/preview/pom.h. Output images are linear RGB float; see display.h for files.
//
// Light convention: a pixel is f(L, V) * max(L.N', 0) * light_intensity. The default intensity is pi, so a
// white Lambertian surface lit and seen head-on shows 1.0.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "render/preview/pom.h"
#include "render/shading.h"

namespace matgraph::render {

/// One design viewport: a light and a view direction in the flat sample's frame (T=+x, B=+y, N=+z), both
/// unit and above the horizon.
struct SheetViewport {
    glm::vec3 light{0.f, 0.f, 1.f};
    glm::vec3 view{0.f, 0.f, 1.f};
};

/// The design sheet's layout. It is data: read and written as JSON (sheet_layout_to_json / _from_json).
///
/// Default (default_sheet_layout()): nine viewports in a 3x3 grid whose half vectors H = normalize(L+V)
/// spread over the parabolic disc, each placed in the grid where its H lands on the disc: the centre
/// viewport has H = N; the four edge-middle ones have theta_H = 30 degrees at phi_H = 0, 90, 180, 270
/// (right, top, left, bottom); the four corners have theta_H = 55 degrees at phi_H = 45, 135, 225, 315. L and V
/// lie symmetric about H, 20 degrees on either side of it across the plane of N and H (so L.N = V.N).
struct SheetLayout {
    std::vector<SheetViewport> viewports;  ///< row-major in the grid
    int columns = 3;                       ///< grid columns (rows follow from the count)
    int viewport_size = 170;               ///< pixels per viewport side
    int disc_size = 170;                   ///< pixels per specular-position disc
    int gap = 4;                           ///< pixels between and around blocks
    bool labels = true;                    ///< numbers on viewports and dots (needs a font; skipped if none)
};

/// The documented default layout above.
SheetLayout default_sheet_layout();
nlohmann::json sheet_layout_to_json(const SheetLayout& l);
/// Parses a layout; missing keys keep their defaults, a missing "viewports" keeps the default nine.
/// False with a message naming the key on malformed input (non-unit or below-horizon directions included:
/// directions are normalised, and z <= 0 is an error).
bool sheet_layout_from_json(const nlohmann::json& j, SheetLayout& out, std::string& error);
bool read_sheet_layout(const std::filesystem::path& file, SheetLayout& out, std::string& error);

/// Rendering settings shared by both previews.
struct PreviewOptions {
    MesoOptions meso;
    float light_intensity = 3.14159265f;
    glm::vec3 background{0.05f, 0.05f, 0.05f};  ///< linear RGB behind objects and between blocks
    int forced_layers = 0;                        ///< > 0: fixed POM layer count (benchmarks, references)
};

/// Texture coordinate of the centre of pixel (i, j) of an n x n design viewport (SPEC section 1):
/// u = (i+0.5)/n, v = 1-(j+0.5)/n; the material's tiling is applied by the ShadingMaterial.
inline glm::vec2 viewport_pixel_uv(int i, int j, int n) {
    return {(float(i) + 0.5f) / float(n), 1.0f - (float(j) + 0.5f) / float(n)};
}

/// Pixel rectangle of viewport k in the sheet (x, y of its top-left corner; size from the layout).
glm::ivec2 sheet_viewport_origin(const SheetLayout& l, int k);
/// Pixel position of the top-left corner of specular map k's disc square in the sheet.
glm::ivec2 sheet_disc_origin(const SheetLayout& l, int k);
/// Sheet size in pixels for `spec_maps` specular maps.
glm::ivec2 sheet_size(const SheetLayout& l, int spec_maps);

/// The half vector of a viewport as the specular-position block shows it: normalize(L+V) in the flat frame,
/// through the material's tilt (rotation is per pixel, so it is not applied), mapped to the disc (s, t).
glm::vec2 viewport_half_vector_disc(const ShadingMaterial& sm, const SheetViewport& vp);

/// Renders one design viewport (a flat square patch, pixel grid = uv grid, fixed L and V) into `rgb`
/// (n*n*3 floats at `row_stride` floats per row). For tests and tools that want one swatch.
void render_patch(const ShadingMaterial& sm, const SheetViewport& vp, int n, const PreviewOptions& o,
                  const HeightField& hf, float* rgb, size_t row_stride);
/// The same into a new n x n RGB float image.
bool render_patch(const ShadingMaterial& sm, const SheetViewport& vp, int n, const PreviewOptions& o,
                  OIIO::ImageBuf& out, std::string& error);

/// The specular design sheet: the viewport grid, then the 'specular position' block (each S_k over its disc
/// with a red dot at every viewport's half vector). `out` is reused when it already has the right shape.
bool render_design_sheet(const ShadingMaterial& sm, const SheetLayout& layout, OIIO::ImageBuf& out,
                         std::string& error, const PreviewOptions& o = {});

/// A triangle mesh for the object preview: per-vertex position, normal, uv (and optional tangent).
struct PreviewMesh {
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec2> uvs;
    std::vector<glm::vec4> tangents;  ///< xyz + handedness sign; empty = derived from uv per triangle
    std::vector<glm::uvec3> triangles;
};

enum class PreviewShape { sphere, plane, mesh };
bool parse_preview_shape(const std::string& text, PreviewShape& out);

/// Settings of the object preview. The camera is orthographic, looking down -z (y up); the object fills
/// the frame. Light azimuth 0 = from the camera, 90 = from the right; elevation 90 = from above (+y).
struct ObjectPreviewOptions {
    PreviewShape shape = PreviewShape::sphere;
    int size = 512;
    float light_azimuth_deg = -35.f;
    float light_elevation_deg = 35.f;
    /// Texture repeats on the object; (0, 0) = automatic: sphere 2 x 1 (u around, v pole to pole, which keeps
    /// texels square), plane and mesh 1 x 1.
    glm::vec2 uv_scale{0.f, 0.f};
    float plane_view_elevation_deg = 45.f;  ///< plane: camera looks down at this angle
    const PreviewMesh* mesh = nullptr;      ///< shape == mesh: the mesh (fitted into the frame)
    PreviewOptions shading;
};

/// World light direction (unit) of the object preview's angles.
glm::vec3 preview_light_direction(float azimuth_deg, float elevation_deg);

/// The object preview (size x size RGB float, linear). `out` is reused when it already has the right shape.
bool render_object_preview(const ShadingMaterial& sm, const ObjectPreviewOptions& o, OIIO::ImageBuf& out,
                           std::string& error);

/// Shades one surface point: tangent-space view and light (unit, geometric frame T=+u, B=+v, N=+z), the
/// texture-space entry point `t` (uv * tiling), returning f * cos * intensity (the previews' pixel value).
/// All previews go through this, so a test can evaluate it directly.
glm::vec3 shade_point(const ShadingMaterial& sm, const HeightField& hf, glm::vec2 t, const glm::vec3& v_ts,
                      const glm::vec3& l_ts, const PreviewOptions& o);

/// Surface points to shade together (structure of arrays): texture-space entry points, tangent-space view
/// and light directions, as shade_point takes them.
struct ShadeBatch {
    std::vector<float> tx, ty, vx, vy, vz, lx, ly, lz;
    void resize(size_t n);
    size_t size() const { return tx.size(); }
    void set(size_t i, glm::vec2 t, const glm::vec3& v, const glm::vec3& l) {
        tx[i] = t.x, ty[i] = t.y, vx[i] = v.x, vy[i] = v.y, vz[i] = v.z, lx[i] = l.x, ly[i] = l.y, lz[i] = l.z;
    }
};

/// shade_point for the first `count` points of `b` (count <= b.size()), written to rgb[3 * i ...]. Sixteen
/// points at a time through an AVX-512 kernel, or eight through an AVX2 + FMA one, when the CPU has the
/// instructions and the material fits the kernel (at most kMaxLobesPerPoint specular maps, identity tilt);
/// otherwise one shade_point per point. All agree to float rounding (tested).
void shade_points(const ShadingMaterial& sm, const HeightField& hf, const ShadeBatch& b, size_t count,
                  const PreviewOptions& o, float* rgb);

/// The ways shade_points can run.
enum class ShadeKernel {
    automatic,  ///< the widest the CPU has (for set_shade_points_kernel)
    scalar,     ///< shade_point per point
    avx2,       ///< eight lanes, AVX2 + FMA
    avx512,     ///< sixteen lanes, AVX-512 F/VL/DQ/BW
};
const char* shade_kernel_name(ShadeKernel k);
/// True when this binary and this CPU can run `k` (automatic and scalar always can).
bool shade_kernel_available(ShadeKernel k);

/// The kernel shade_points would use for this material now (for tests and benchmarks).
ShadeKernel shade_points_kernel(const ShadingMaterial& sm);
/// shade_points_kernel(sm) != scalar.
bool shade_points_vectorised(const ShadingMaterial& sm);

/// Caps shade_points at `k` (tests compare the paths; benchmarks chart them). Process-wide. avx2 keeps an
/// AVX-512 CPU on the eight-lane kernel; a kernel the CPU lacks falls back to the next narrower one.
void set_shade_points_kernel(ShadeKernel k);
/// set_shade_points_kernel(scalar) or (automatic).
void set_shade_points_scalar(bool scalar_only);

}  // namespace matgraph::render
