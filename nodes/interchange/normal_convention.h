// matgraph — nodes/interchange/normal_convention.h
// What a normal-map file from another tool needs before it can be trusted: is its RGB premultiplied by an
// alpha (often the height), and which Y convention (OpenGL green up, DirectX green down) does it use.
//
// Y from the normal map alone (integrability). The slopes p = -n.x/n.z = dh/du and q = -n.y/n.z = dh/dv of a
// height field satisfy dp/dv = dq/du (zero curl). Read with the wrong Y sign, q becomes -q and the curl
// dp/dv + dq/du = 2 h_uv. With a = dp/dv and b = dq/du per texel, the curl energies of the two readings are
// E_gl = sum (a - b)^2 and E_dx = sum (a + b)^2, and score = (E_dx - E_gl) / (E_dx + E_gl) = 2 sum ab /
// sum (a^2 + b^2) lies in [-1, 1]: +1 for an integrable OpenGL map, -1 for a DirectX one, near 0 when the
// map has no mixed derivative (h = f(u) + g(v), a plane, ridges along one axis) or is not a height field's
// at all (noise). |score| is the confidence; below a threshold the detector abstains.
#pragma once

#include <string>

#include <OpenImageIO/imagebuf.h>

#include "nodes/height/height_ops.h"

namespace matgraph::nodes {

/// What detect_premultiplied_normal found.
struct PremultipliedInfo {
    bool premultiplied = false;  ///< the map's RGB was multiplied by an alpha
    double median_length = 1.0;  ///< median |2 rgb - 1| of the file as stored (1 for a plain normal map)
    double low_fraction = 0.0;   ///< fraction of texels with |2 rgb - 1| < 0.9
    double median_alpha = 1.0;   ///< median of the alpha solved per texel
};

/// Tells whether an encoded normal map (3+ channels, 0..1 as loaded data) stores rgb = alpha * (n/2 + 1/2):
/// a plain map decodes to unit vectors (up to 8-bit quantisation, |2 rgb - 1| within a few percent of 1), a
/// premultiplied one to shorter ones. Premultiplied when more than a quarter of the texels are shorter than
/// 0.9. Fails (naming the input) on a missing image, fewer than 3 channels or NaN/Inf.
bool detect_premultiplied_normal(const OIIO::ImageBuf& encoded, PremultipliedInfo& out, std::string& error);

/// Undoes premultiplied alpha: per texel the alpha a that makes |2 rgb / a - 1| = 1 (the larger root of
/// 4|rgb|^2 s^2 - 4 sum(rgb) s + 2 = 0, s = 1/a: the smaller one points below the surface), clamped to
/// [1e-3, 1]. `unpremultiplied` gets rgb / a (3 channels, 0..1, same encoding as the input), `alpha` the
/// solved alpha (1 channel). Where a < 0.02 the texel holds too few code values to trust and is set to the
/// flat normal (0.5, 0.5, 1). No height map is needed: the alpha is recovered from unit length alone.
bool unpremultiply_normal(const OIIO::ImageBuf& encoded, OIIO::ImageBuf& unpremultiplied, OIIO::ImageBuf& alpha,
                          std::string& error);

/// The Y sign chosen by curl energy (see the file comment).
struct CurlConvention {
    double score = 0.0;          ///< (E_dx - E_gl) / (E_dx + E_gl), in [-1, 1]
    double energy_opengl = 0.0;  ///< curl energy when the file is read as OpenGL
    double energy_directx = 0.0;
    bool decided = false;  ///< |score| >= min_confidence
    NormalConvention convention = NormalConvention::opengl;  ///< meaningful when decided
    size_t texels = 0;                                       ///< interior texels that took part
};

/// Curl-energy Y convention of a normal map (3+ channels, encoded 0..1 or decoded -1..1 as the file stores
/// Y, not premultiplied: call unpremultiply_normal first). Central differences on interior texels (no wrap:
/// the map need not tile); texels with n.z < 0.05 are skipped. `weight` (optional, 1 channel, same size, e.g.
/// the alpha of unpremultiply_normal) weighs each texel's terms. Fails on bad input or a map under 3x3.
bool curl_normal_convention(const OIIO::ImageBuf& normal, const OIIO::ImageBuf* weight, double min_confidence,
                            CurlConvention& out, std::string& error);

/// Options of detect_normal_convention.
struct DetectConventionOptions {
    double min_curl_confidence = 0.15;  ///< |curl score| below this: the curl test abstains
    /// "auto" detects premultiplication, "yes" always undoes it, "no" never does.
    std::string premultiplied = "auto";
};

/// The combined verdict on one normal-map file.
struct NormalConventionReport {
    std::string convention = "unknown";  ///< "opengl", "directx" or "unknown" (abstained)
    double confidence = 0.0;             ///< of the test that decided (|score| or |corr_y|), 0 when unknown
    std::string method = "none";         ///< "curl", "height", "curl+height" or "none"
    PremultipliedInfo premultiplied;
    bool undone = false;  ///< premultiplication was undone before the tests
    CurlConvention curl;
    bool has_height = false;
    ConventionGuess height;  ///< normal_convention_detect on the (unpremultiplied) map, when a height is given
    std::string note;        ///< why it abstained, when it did
    OIIO::ImageBuf normal;   ///< unit normals in the in-memory OpenGL frame (the decided convention undone;
                             ///< read as OpenGL when unknown), premultiplication undone
    OIIO::ImageBuf alpha;    ///< the solved alpha (1 channel; all 1 when nothing was undone)
};

/// Detects premultiplied alpha (and undoes it), then the Y convention from curl energy and, when `height`
/// (1 channel, same size) is given, from its Sobel normal (normal_convention_detect). Both confident and in
/// agreement: that convention with the larger confidence; confident and in disagreement: unknown; one
/// confident: that one. Fails (naming the input) on bad images; an abstention is a success with "unknown".
bool detect_normal_convention(const OIIO::ImageBuf& encoded, const OIIO::ImageBuf* height,
                              const DetectConventionOptions& options, NormalConventionReport& out,
                              std::string& error);

}  // namespace matgraph::nodes
