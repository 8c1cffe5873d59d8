// matgraph — nodes/specular/segmentation.h
// Segmentation-to-index (SPEC section 7, step 4): k-means colour segmentation of the linear diffuse map in
// CIELAB, giving the K-channel index map w_k of SPEC section 2.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// Largest number of classes segmentation_to_index produces (one specular colour map per class).
inline constexpr int kMaxSegments = 8;

/// Linear Rec.709 RGB -> CIELAB (via XYZ, D65 white). Negative XYZ components are clamped to 0 first.
std::array<float, 3> linear_rgb_to_lab(float r, float g, float b);

/// How segmentation_to_index works.
struct SegmentationOptions {
    int k = 4;                 ///< number of classes, 1..kMaxSegments (with auto_k: unused)
    bool auto_k = false;       ///< choose the smallest K in 1..max_k whose explained variance >= explained
    int max_k = kMaxSegments;  ///< upper limit of the auto_k search, 1..kMaxSegments
    float explained = 0.9f;    ///< auto_k target: 1 - within-class / total variance (in Lab), 0..1
    int max_samples = 65536;   ///< pixels used by the k-means iterations (all pixels are then assigned)
    uint64_t seed = 1;         ///< seeds the sample choice and k-means++; same seed = same result
    int restarts = 1;  ///< k-means++ starts per K (1..32); the one with the lowest within-class sum wins
    int max_iterations = 50;  ///< Lloyd iterations (stops earlier: no sample changes class, or no centre
                              ///< moves by 0.05 Delta E)
    /// Soft weights: w_k = softmax(-dist_k / feather), dist_k = Lab distance (Delta E 76) to centre k.
    /// 0 = hard (one-hot) weights.
    float feather = 0.f;
    /// Box-filter radius in pixels applied to the weights after assignment (0 = none); borders clamp.
    int smooth_radius = 0;
};

/// What segmentation_to_index returns.
struct SegmentationResult {
    OIIO::ImageBuf index;    ///< K channels, float, weights >= 0 summing to 1 at every pixel
    OIIO::ImageBuf labels;   ///< 1 channel, float class id 0..K-1 of the nearest centre
    OIIO::ImageBuf palette;  ///< K x 1 pixels, 3 channels: mean linear RGB of each class (its samples)
    int k = 0;               ///< number of classes (chosen when auto_k)
    float explained = 0.f;   ///< explained variance of the chosen K on the samples
    int iterations = 0;      ///< Lloyd iterations run for the chosen K
    std::vector<std::array<float, 3>> centres_lab;  ///< class centres in Lab, ordered by L* ascending
    std::vector<float> explained_by_k;  ///< auto_k: explained variance of each K tried (index K-1)
};

/// Segments `diffuse` (linear RGB; 1 channel is grey, channels past 3 are ignored) into K colour classes by
/// k-means in CIELAB: a deterministic stratified subsample of `max_samples` pixels, greedy k-means++
/// initialisation from `seed`, Lloyd iterations with fixed-order reductions (identical results for any
/// thread count), then every pixel is assigned to the nearest centre. Classes are ordered by the L* of
/// their centre, darkest first, so channel 0 of `index` is the darkest class. Returns false with a message
/// on an empty image, bad options, or a NaN/Inf pixel (not repaired: an error).
bool segmentation_to_index(const OIIO::ImageBuf& diffuse, const SegmentationOptions& options,
                           SegmentationResult& out, std::string& error);

}  // namespace matgraph::nodes
