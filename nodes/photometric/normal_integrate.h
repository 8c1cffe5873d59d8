// matgraph — nodes/photometric/normal_integrate.h
// Height from a normal map: Frankot–Chellappa (FFT, periodic boundaries) and the mirror-extended / DCT
// Poisson solver (Neumann boundaries, keeps tilts).
//
// Units. Heights are in texels (one unit = one texel width). The gradients taken from a unit normal n in the
// SPEC frame (x right, y up the image, z out of the surface) are p = -n.x/n.z = dZ/dx and q = -n.y/n.z =
// dZ/dy, x along the columns and y up the image, both in texels per texel. SPEC section 3 gives a material
// with height map h (0..1) and depth `depth` (texture widths) the normal normalize(-depth dh/du, -depth
// dh/dv, 1), u in texture widths, so its height in texels is Z = depth * W * h. A height output in units of
// `scale` texels therefore reproduces the normals with depth = scale / W (exact for square images; SPEC 3
// measures v derivatives per texture height).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// Which Poisson solver integrates the gradient field.
enum class Integrator {
    dct,  ///< least squares on the grid with Neumann boundaries (DCT-II), keeps planes and tilts exactly
    fc,   ///< Frankot–Chellappa: spectral derivatives, periodic boundaries; drops any mean gradient
};
/// The spellings of Integrator in graph files (node declarations take them from here; parse_integrator
/// also takes the long name).
inline const std::vector<std::pair<std::string, Integrator>> kIntegratorNames = {{"dct", Integrator::dct},
                                                                                 {"fc", Integrator::fc}};

/// Parses "dct" / "fc" (also "frankot-chellappa"); false on anything else.
bool parse_integrator(const std::string& name, Integrator& out);

/// Options of normal_integrate().
struct IntegrateOptions {
    Integrator method = Integrator::dct;
    /// Normals with n.z below this are clamped to n.z = min_nz (keeping their azimuth) and flagged.
    float min_nz = 0.05f;
    /// Rescale the height to 0..1 (the material's convention); otherwise it is in texels with its minimum at
    /// 0.
    bool normalize = false;
};

/// What normal_integrate() produces.
struct IntegrateResult {
    OIIO::ImageBuf height;  ///< 1 channel float; attribute "matgraph:height_scale" = `scale`
    OIIO::ImageBuf
        flags;          ///< 1 channel: 1 where the normal was clamped (steep, n.z <= 0 or not finite), else 0
    float scale = 1.f;  ///< texels per unit of the height values
    float depth = 0.f;  ///< the material depth (texture widths) that reproduces the normals: scale / width
    size_t clamped = 0;  ///< number of flagged pixels
};

/// Gradients (p, q) in texels per texel from a 3-channel normal map, row-major, with the steep-normal clamp.
/// `flags[i]` is 1 where pixel i was clamped. Returns the number of clamped pixels.
size_t gradients_from_normals(const OIIO::ImageBuf& normal, float min_nz, std::vector<double>& p,
                              std::vector<double>& q, std::vector<unsigned char>& flags);

/// Integrates p = dZ/dx (along columns) and q = dZ/dy (y up the image) on a w x h grid into `z` (row-major,
/// zero mean). False with a message for empty or mismatched input.
bool integrate_gradients(const std::vector<double>& p, const std::vector<double>& q, int w, int h,
                         Integrator method, std::vector<double>& z, std::string& error);

/// Height from a unit normal map (3 channels, SPEC frame). False with a message on bad input (wrong channel
/// count, empty image).
bool normal_integrate(const OIIO::ImageBuf& normal, const IntegrateOptions& options, IntegrateResult& out,
                      std::string& error);

}  // namespace matgraph::nodes
