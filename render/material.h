// matgraph — render/material.h
// The maps of one material (SPEC section 2) and the material folder on disk. Knows nothing about graphs.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <nlohmann/json.hpp>

namespace matgraph::render {

using ImagePtr = std::shared_ptr<const OIIO::ImageBuf>;

/// A map is an image or, when `image` is null, a constant (one value per channel). Model no more than the
/// material needs: constants stay constants.
struct Map {
    ImagePtr image;
    std::vector<float> constant;

    Map() = default;
    explicit Map(std::vector<float> c) : constant(std::move(c)) {}
    explicit Map(ImagePtr img) : image(std::move(img)) {}
    bool is_constant() const { return image == nullptr; }
    int channels() const;
};

/// Number of NaN/Inf values in `img` (0 = all finite). Scans float buffers in place, in parallel; other pixel
/// types are converted a row at a time. Deterministic.
size_t count_non_finite(const OIIO::ImageBuf& img);

/// The tilt curve T: theta/(pi/2) in [0,1] -> [0,1] (SPEC section 6), by control points.
struct TiltCurve {
    std::vector<std::pair<float, float>> points{{0.f, 0.f}, {1.f, 1.f}};
    bool linear = false;  ///< piecewise linear instead of monotone cubic
    bool is_identity() const;
};

/// Most specular colour maps (index channels) one material may have.
inline constexpr int kMaxSpecularMaps = 64;

/// Material format version written into material.json.
inline constexpr int kMaterialFormatVersion = 1;

/// All maps of SPEC section 2, in memory: colours linear, data raw, rotation in radians.
struct Material {
    Map height{std::vector<float>{0.5f}};                  ///< 1 channel, 0..1
    Map diffuse{std::vector<float>{0.5f, 0.5f, 0.5f}};     ///< linear RGB albedo
    Map specular_mask{std::vector<float>{1.0f}};           ///< 1 channel
    Map fresnel{std::vector<float>{0.04f}};                ///< r0, 1 channel
    Map index;                                              ///< K channels (K = specular_maps.size()); empty when K == 1
    std::vector<Map> specular_maps;                         ///< S_k: parabolic RGB maps (linear); at least one
    Map rotation{std::vector<float>{0.0f}};                 ///< radians, 1 channel
    TiltCurve tilt;
    float depth = 0.02f;           ///< height range, in units of the texture's width
    float specular_scale = 1.0f;
    float tiling_u = 1.0f, tiling_v = 1.0f;
    nlohmann::json provenance = nlohmann::json::object();  ///< free-form: graph, source photo, tool version

    /// Every problem that makes the material unusable (mismatched sizes, wrong channel counts, NaN/Inf,
    /// index channel count != number of specular maps, no specular map). Empty = valid.
    /// `validated`: a material that passed validation; images it shares with this one (same pointer: images
    /// are immutable) are not scanned for NaN/Inf again.
    std::vector<std::string> validate(const Material* validated = nullptr) const;
};

/// Options for writing a material folder.
struct SaveOptions {
    bool sixteen_bit = true;  ///< 16-bit PNGs (all maps); 8-bit otherwise
    /// Test hook: fail the save (as a full disk would) after writing this many image files; -1 = never.
    int fail_after_files = -1;
};

/// Writes `dir` (material.json + one image per non-constant map: diffuse.png, specular_<k>.png sRGB
/// 8/16-bit; height/mask/fresnel/index as 16-bit PNG data; rotation as hue-encoded PNG; float maps EXR).
/// A map with values outside [0, 1] is written as a float EXR (linear / data) so nothing is clipped. The
/// index map is split into RGB (or grey) PNGs of at most 3 channels: index_0.png, index_1.png, ...
/// An existing `dir` is replaced only if it is a material folder (has material.json) or empty. Invalid
/// materials (Material::validate) are refused.
/// Atomic: everything is written into a sibling temporary folder that then replaces `dir`; on any failure
/// the old material is untouched. Returns false with a message naming the map and file.
bool save_material(const Material& m, const std::filesystem::path& dir, std::string& error,
                   const SaveOptions& options = {});
/// The decoded map files of earlier load_material calls, so that loading a folder again reads only the files
/// that changed: a file is taken from the cache while its identity (inode, size, modification and change
/// times, from one stat) is the one it had when it was decoded. A map saved by renaming a new file into place
/// has a new inode; one rewritten in place a new modification time. The studio keeps one per session: a
/// repainted map then costs its own decode, not the folder's (bench_studio: the whole folder took 36 ms).
/// Holds at most `max_files` files (the least recently used dropped first). Thread-safe.
class MaterialFileCache {
public:
    explicit MaterialFileCache(size_t max_files = 64);
    ~MaterialFileCache();
    MaterialFileCache(const MaterialFileCache&) = delete;
    MaterialFileCache& operator=(const MaterialFileCache&) = delete;
    /// Files read from disk / taken from the cache since construction.
    size_t reads() const;
    size_t hits() const;
    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
    friend struct MaterialFileCacheAccess;
};

/// Reads a material folder. Colour maps are converted to linear, data maps untouched, rotation decoded from
/// hue. Load then save round-trips every map exactly. False with a message naming the file on failure.
/// With a `cache`, unchanged map files are not decoded again (MaterialFileCache).
bool load_material(const std::filesystem::path& dir, Material& out, std::string& error,
                   MaterialFileCache* cache = nullptr);

}  // namespace matgraph::render
