// matgraph — nodes/interchange/export_maps.h
// The paper's model (SPEC section 2) approximated by the metallic-roughness model of glTF and MaterialX's
// standard_surface: each specular colour map S_k is fitted by one GGX lobe (roughness, anisotropy and its
// direction, colour scale), then every texel gets the lobes of its index weights blended into one (roughness
// sum_k w_k r_k, anisotropy likewise, direction of its heaviest lobe turned by the rotation map) and its F0
// (r0 * mask * specular_scale * the lobe colour) split into metallic, base colour and a specular colour.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "nodes/interchange/pbr_fit.h"
#include "render/material.h"
#include "render/tilt.h"

namespace matgraph::nodes {

/// One specular map fitted by a GGX lobe.
struct LobeFit {
    GgxLobe lobe;                                ///< weight 1; angle in the parabolic map's frame (from +s)
    std::array<float, 3> color{1.f, 1.f, 1.f};   ///< scale of S_k over the fitted GGX profile, per channel
    bool from_provenance = false;                ///< taken from provenance.specular_fit (an imported material)
    FitError error;                              ///< Eq. 3 with S_k alone vs the lobe (relative to Eq. 3)
};

/// Fits one parabolic specular map (RGB) with a GGX lobe: anisotropy and direction from the second moments
/// of its luminance over the disc, roughness by golden-section search on the radial profile against
/// fit_ggx_profile (least-squares scale per candidate), colour from the scale per channel.
bool fit_specular_map(const OIIO::ImageBuf& map, LobeFit& out, std::string& error);

/// The specular map as Eq. 3 sees it through the tilt curve: out(H) = map(H_T), H_T = direction(T(theta_H),
/// phi_H) (SPEC section 6), at the map's size (RGB, bilinear, 0 outside the disc). This is the lobe over the
/// true half vector that an export target has to reproduce; with identity tilt it is the map itself.
bool tilted_specular_map(const OIIO::ImageBuf& map, const render::TiltLut& tilt, OIIO::ImageBuf& out,
                         std::string& error);

/// The values of a map at w x h texels, `channels` per texel (a constant broadcast; an image of that size
/// read as it is, its last channel repeated when it has fewer).
std::vector<float> map_values(const render::Map& map, int w, int h, int channels);

/// Per-texel metallic-roughness maps of a material (row-major, w x h, linear).
struct PbrExport {
    int width = 1, height = 1;
    std::vector<float> base_color;      ///< RGB, linear
    std::vector<float> metallic;        ///< 1 channel
    std::vector<float> roughness;       ///< 1 channel, perceptual (alpha = r^2)
    std::vector<float> specular_color;  ///< RGB: dielectric F0 / 0.04 (KHR_materials_specular), may exceed 1
    std::vector<float> anisotropy;      ///< 1 channel, KHR strength 0..1
    std::vector<float> anisotropy_angle;  ///< radians from the tangent (T = +u)
    std::vector<float> normal;          ///< RGB unit normals (OpenGL), empty for a flat material
    std::vector<int> texel_class;       ///< heaviest specular map per texel
    bool anisotropic = false;           ///< some texel has strength > 0.01
    bool needs_specular = false;        ///< some dielectric texel's F0 is not 4 %
    std::vector<LobeFit> lobes;         ///< one per specular map
};

/// Builds the export maps of `m` (valid material). Lobes come from provenance.specular_fit when it lists
/// one level per specular map (import's exact roughness) and the tilt is the identity (the import's), else
/// from fit_specular_map of each map seen through the tilt (tilted_specular_map), so a tilt curve is carried
/// by the lobes' roughness and anisotropy. `error_grid`: n of the direction grid for the lobe fit errors,
/// which are measured against Eq. 3 with the material's tilt.
bool material_to_pbr(const render::Material& m, int error_grid, PbrExport& out, std::string& error);

/// What each export target loses against Eq. 3 for one texel class (the texels whose heaviest index weight
/// is specular map k), at the class's mean index weights, with the material's tilt and without rotation,
/// F = 1 on both sides: relative RMSE of the cosine-weighted specular term over n x n light and n x n view
/// directions (0..85 degrees).
struct ClassFitError {
    int map = 0;                ///< k
    double share = 0.0;         ///< fraction of texels in the class
    double gltf_core = 0.0;     ///< one isotropic GGX lobe (core metallic-roughness)
    double gltf_khr = 0.0;      ///< one anisotropic GGX lobe (KHR_materials_anisotropy; standard_surface too)
    double mtlx_lossless = 0.0; ///< one GGX lobe per specular map, weighted (the MaterialX node graph)
};

/// The per-class errors of the three targets (classes without texels are skipped).
bool export_fit_errors(const render::Material& m, const PbrExport& pbr, int n, std::vector<ClassFitError>& out,
                       std::string& error);

/// F0 (RGB) and diffuse (RGB) of one texel -> metallic m, base colour and dielectric specular colour
/// (F0 / 0.04) with d = base (1 - m) and F0 = 0.04 spec (1 - m) + base m (luminance matched; m = 0 when
/// F0 is at most 4.1 %).
void split_metallic(const float* diffuse, const float* f0, float& metallic, float* base, float* spec_color);

}  // namespace matgraph::nodes
