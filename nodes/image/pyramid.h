// matgraph — nodes/image/pyramid.h
// The two steps of a Gaussian (Burt–Adelson) pyramid on one float plane: reduce (blur, keep every other row
// and column) and expand (back up to twice the size, smoothly). Multi-scale filters (height_from_photo's
// octave bands, its guided filter's window means) run their coarse scales on these at a quarter of the pixels
// per octave, O(pixels) in all. Both are deterministic: TBB splits rows, every sample is one fixed sum.
#pragma once

#include <vector>

#include "nodes/image/image_edit.h"

namespace matgraph::nodes {

/// Blur variance (px^2 of the finer level, per axis) that pyramid_reduce applies before it decimates.
inline constexpr double kPyramidReduceVariance = 2.0;
/// Blur variance (px^2 of the finer level, per axis) that pyramid_expand adds: it approximates rather than
/// interpolates, which is what keeps it smooth (its derivative is continuous where bilinear's jumps).
inline constexpr double kPyramidExpandVariance = 1.0;

/// True when a w x h plane can go one level down: both sizes even (a wrapped plane then stays exactly
/// periodic) and at least `min_size`.
inline bool pyramid_can_reduce(int w, int h, int min_size = 16) {
    return w % 2 == 0 && h % 2 == 0 && w >= min_size && h >= min_size;
}

/// One level down: `in` (w x h, both even) blurred per axis with the binomial kernel (1 8 28 56 70 56 28 8
/// 1) / 256 (variance kPyramidReduceVariance, close to a Gaussian) and sampled at the even rows and columns
/// into `out` ((w/2) x (h/2)). Only the kept samples are computed.
void pyramid_reduce(const std::vector<float>& in, int w, int h, std::vector<float>& out, Border border);

/// One level up: `in` ((w/2) x (h/2)) to `out` (w x h, both even) by zero insertion and the kernel
/// (1 4 6 4 1) / 8 per axis (a sample keeps (1 6 1) / 8 of its neighbourhood, a new one between two takes
/// their mean). Adds a blur of variance kPyramidExpandVariance; preserves constants and, with `wrap`, the
/// mean.
void pyramid_expand(const std::vector<float>& in, int w, int h, std::vector<float>& out, Border border);

}  // namespace matgraph::nodes
