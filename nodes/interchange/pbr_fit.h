// matgraph — nodes/interchange/pbr_fit.h
// Between the metallic-roughness (GGX) model of game engines and glTF, and the paper's Eq. 3: GGX lobes
// fitted as parabolic specular colour maps, and the error of the fit over light/view directions.
//
// Both models share Schlick's Fresnel with the same cosine (with identity tilt L.H_T = V.H = L.H), so the fit
// leaves F out: a specular map S for roughness r minimises, at every half-vector inclination theta_H,
//   sum over view directions V (L = reflect(-V, H)) of ( S * a/(a+b-ab) - D(H) G2(L,V) / (4 b) )^2,
// the cosine-weighted specular terms (a = L.N, b = V.N) of Eq. 3 and of GGX (Trowbridge-Reitz D,
// height-correlated Smith G2, alpha = r^2, Disney/glTF convention). Closed form: S = sum xy / sum x^2.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::render {
class TiltLut;
}

namespace matgraph::nodes {

/// Roughness below this is fitted as this: a sharper lobe is narrower than a texel of a 256 map.
inline constexpr float kMinFitRoughness = 0.05f;

/// GGX specular times cos(L) without Fresnel: D(H) G2(L, V) / (4 V.N), in the local frame (z = normal).
/// 0 below either horizon. `roughness` is the perceptual (glTF) roughness, alpha = roughness^2.
double ggx_specular_cos(double roughness, const std::array<double, 3>& l, const std::array<double, 3>& v);

/// One GGX lobe of an export target (glTF with KHR_materials_anisotropy, MaterialX): perceptual roughness,
/// anisotropy strength s (KHR convention: alpha along `angle` = mix(alpha, 1, s^2), across it alpha), the
/// direction's angle from the tangent in radians, and the lobe's weight.
struct GgxLobe {
    float roughness = 0.5f;
    float anisotropy = 0.f;
    float angle = 0.f;
    float weight = 1.f;
};

/// Anisotropic GGX specular times cos(L) without Fresnel (weight applied), like ggx_specular_cos.
double ggx_lobe_cos(const GgxLobe& lobe, const std::array<double, 3>& l, const std::array<double, 3>& v);

/// The least-squares S(theta_H) of the file comment at `count` inclinations theta_i = (pi/2) (i/(count-1))^2
/// (dense near the normal, where GGX lobes live).
std::vector<double> fit_ggx_profile(float roughness, int count = 512);

/// A parabolic specular colour map (SPEC 5, size x size RGB, 0 outside the disc) of the fitted GGX profile
/// of `roughness`, times `color` (linear RGB). False with a message when size < 8 or roughness is not in
/// [0, 1].
bool ggx_specular_map(float roughness, const std::array<float, 3>& color, int size, OIIO::ImageBuf& out,
                      std::string& error);

/// Error of Eq. 3's specular term against a reference, over a grid of directions.
struct FitError {
    double rmse = 0.0;            ///< RMSE of the cosine-weighted specular value
    double reference_rms = 0.0;   ///< RMS of the reference over the same directions
    double relative() const { return reference_rms > 0.0 ? rmse / reference_rms : 0.0; }
};

/// Compares Eq. 3 with r0 = 1, mask = 1, scale = 1 and the given specular maps and weights (what one texel
/// of an imported material shades with: index weights w_k, identity tilt, no rotation) with GGX of
/// `roughness`, over `n` x `n` light and `n` x `n` view directions of the upper hemisphere (inclination
/// 0..85 degrees, uniform in cos, and azimuth). Maps are linear RGB parabolic maps; the green channel is
/// compared. False with a message on bad input.
bool eq3_vs_ggx_error(const std::vector<const OIIO::ImageBuf*>& maps, const std::vector<float>& weights,
                      float roughness, int n, FitError& out, std::string& error);

/// The general form: Eq. 3 (maps, weights, rotation delta_phi in radians, tilt; r0 = 1) against the sum
/// of `lobes`, with `reference_is_eq3` choosing which side the relative error divides by (exports measure
/// what they lose against the material, so Eq. 3 is the reference there). `tilt` nullptr = identity.
bool eq3_vs_lobes_error(const std::vector<const OIIO::ImageBuf*>& maps, const std::vector<float>& weights,
                        float rotation, const std::vector<GgxLobe>& lobes, int n, bool reference_is_eq3,
                        FitError& out, std::string& error, const render::TiltLut* tilt = nullptr);

}  // namespace matgraph::nodes
