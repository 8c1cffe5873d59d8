// matgraph — nodes/interchange/pbr_import.h
// A metallic-roughness (GGX) texture set turned into the paper's model (SPEC section 2):
//  - diffuse = albedo (1 - metallic);
//  - Fresnel r0 = luminance(F0), F0 = lerp(0.08 specular, albedo, metallic) (specular 0.5 = 4 %: glTF's and
//    Unreal's convention); the specular mask is 1;
//  - roughness levels: K <= max_levels values spread over the map's roughness quantiles (its minimum and
//    maximum included), one fitted GGX specular colour map per level (pbr_fit.h), tinted by the mean F0 colour
//    of the texels nearest the level (white for dielectrics); the index map holds "hat" weights, linear in
//    roughness between the two levels around each texel, so sum_k w_k r_k gives back the texel's roughness
//    exactly and exports can recover it;
//  - height from the height map, or by normal_integrate (DCT, Neumann) from the normal map, with the depth
//    that reproduces the normals; tilt identity, rotation 0 (GGX is isotropic).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "nodes/interchange/pbr_fit.h"
#include "render/material.h"

namespace matgraph::nodes {

/// The input maps, each optional (uninitialised = absent), all of one size. Colours linear, data raw.
struct PbrMaps {
    OIIO::ImageBuf albedo;     ///< RGB, linear
    OIIO::ImageBuf normal;     ///< unit normals, OpenGL frame (see detect_normal_convention)
    OIIO::ImageBuf height;     ///< 1 channel, any range (rescaled to 0..1)
    OIIO::ImageBuf roughness;  ///< 1 channel, 0..1 (a gloss map already inverted)
    OIIO::ImageBuf metallic;   ///< 1 channel, 0..1
    OIIO::ImageBuf specular;   ///< 1 channel, 0..1 (dielectric F0 = 0.08 specular)
};

/// Options of pbr_to_material.
struct PbrImportOptions {
    int max_levels = 4;     ///< most roughness levels (specular maps), 1..8
    int lobe_size = 128;    ///< size of each fitted specular map
    float depth = -1.f;     ///< the material depth; < 0: fitted to the normal map when both exist, else 0.02
    int error_grid = 8;     ///< n of the n x n light and n x n view directions of the fit error
};

/// One roughness level of the fit.
struct RoughnessLevel {
    float roughness = 0.5f;
    std::array<float, 3> color{1.f, 1.f, 1.f};  ///< tint of its specular map (F0 colour / luminance)
    double share = 0.0;                          ///< fraction of texels nearest this level
    FitError at_level;                           ///< Eq. 3 with this map alone vs GGX(roughness)
    FitError in_class;  ///< Eq. 3 with the blended maps vs GGX at the mean roughness of the class's texels
    float class_mean_roughness = 0.5f;
};

/// What pbr_to_material did.
struct PbrImportReport {
    std::vector<RoughnessLevel> levels;
    std::string height_source = "none";  ///< "file", "normal_integrate" or "none"
    float depth = 0.02f;
    std::string depth_source = "default";  ///< "option", "fitted to normal", "normal_integrate", "default"
};

/// Builds `out` from `maps` (see the file comment). Fails with a message naming the map on mismatched sizes,
/// wrong channel counts or bad options.
bool pbr_to_material(const PbrMaps& maps, const PbrImportOptions& options, render::Material& out,
                     PbrImportReport& report, std::string& error);

/// The roughness levels of a roughness map (1 channel): up to `max_levels` values at evenly spaced
/// quantiles, minimum and maximum included, levels closer than 0.02 merged. A map whose range is below
/// 1/255 gives one level (its mean).
std::vector<float> roughness_levels(const std::vector<float>& roughness, int max_levels);

/// Hat weights of `r` over sorted `levels` (linear between the two around r, clamped outside): K values
/// summing to 1 with sum_k w_k levels[k] == r inside [levels.front(), levels.back()].
void hat_weights(float r, const std::vector<float>& levels, float* w);

}  // namespace matgraph::nodes
