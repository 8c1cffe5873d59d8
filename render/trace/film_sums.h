// matgraph — render/trace/film_sums.h
// Per-pixel sample sums in fixed point. Integer addition is associative, so the sum over samples 0..N-1 is
// the same number whether one render adds them all or several renders each add a range and a merge adds
// their sums: that is what makes a merged render bit-identical to the whole render (docs/scale.md).
// Floating-point sums would depend on where the ranges were split.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace matgraph::render::trace {

/// A fixed-point sum (GCC/Clang 128-bit integer; 96 bits are ever used, see kFixedBits).
__extension__ using FixedSum = __int128;

/// The quantities summed per pixel, in this order.
enum SumQuantity : int {
    kSumR,
    kSumG,
    kSumB,  ///< beauty
    kSumAlbedoR,
    kSumAlbedoG,
    kSumAlbedoB,
    kSumNX,
    kSumNY,
    kSumNZ,
    kSumDepth,
    kSumLum,     ///< luminance of the beauty sample
    kSumLum2,    ///< its square (for the variance AOV)
    kSumRGB2,    ///< the mean of the beauty's squared channels, (R^2 + G^2 + B^2) / 3 (adaptive sampling)
    kSumCount_,  ///< number of quantities
};
constexpr int kSumQuantities = kSumCount_;

/// Bits of a stored sum (two's complement). The fraction bits and per-sample caps below keep any sum of up
/// to 2^24 samples inside it: 2^38 * 2^32 * 2^24 = 2^94 (the squares: 2^54 * 2^16 * 2^24 = 2^94).
constexpr int kFixedBits = 96;

/// Whether a quantity is a square (its range is larger).
constexpr bool fixed_is_square(int quantity) {
    return quantity == kSumLum2 || quantity == kSumRGB2;
}
/// Fraction bits of a quantity: 2^-32 for linear values; 2^-16 for squares.
constexpr int fixed_fraction_bits(int quantity) {
    return fixed_is_square(quantity) ? 16 : 32;
}
/// Largest magnitude of one sample of a quantity; larger samples saturate (radiance beyond 2.7e11).
constexpr double fixed_sample_cap(int quantity) {
    return fixed_is_square(quantity) ? 0x1p54 : 0x1p38;
}

/// One sample value in fixed point: scaled by a power of two (exact), saturated, truncated toward zero.
inline FixedSum to_fixed(double v, int quantity) {
    const double cap = fixed_sample_cap(quantity);
    if (!(v == v)) v = 0.0;  // NaN never reaches here (the integrator rejects it), but stay defined
    v = v > cap ? cap : (v < -cap ? -cap : v);
    const double scaled = v * double(uint64_t(1) << fixed_fraction_bits(quantity));
    // Through int64 where it fits: the same truncation toward zero, without the slow 128-bit conversion
    // (libgcc's __fixdfti, a few percent of a render).
    if (scaled > -0x1p62 && scaled < 0x1p62) return FixedSum(int64_t(scaled));
    return FixedSum(scaled);
}

/// A sum back to a double (rounded to 53 bits, deterministically).
inline double from_fixed(FixedSum s, int quantity) {
    return double(s) / double(uint64_t(1) << fixed_fraction_bits(quantity));
}

/// The unbiased variance of n samples from the square of their mean and the mean of their squares (0 for
/// one sample; never below 0, which rounding could give).
inline double variance_from_moments(double squared_mean, double mean_of_squares, double n) {
    return n > 1 ? std::max(0.0, (mean_of_squares - squared_mean) * n / (n - 1.0)) : 0.0;
}

/// The unbiased variance of n samples from their mean and the mean of their squares.
inline double sample_variance(double mean, double mean_of_squares, double n) {
    return variance_from_moments(mean * mean, mean_of_squares, n);
}

/// The unbiased variance of n samples averaged over the three colour channels, (var R + var G + var B) / 3,
/// from the channels' means and the mean of (R^2 + G^2 + B^2) / 3: the per-pixel term of the image's RMSE
/// over pixels and channels, which a variance of the luminance underrates where the noise is coloured (a
/// red wall's noise is mostly in R, which luminance weighs 0.21).
inline double channel_variance(const double mean[3], double mean_of_squares, double n) {
    return variance_from_moments((mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]) / 3.0,
                                 mean_of_squares, n);
}

/// The beauty's mean over samples and channels from a pixel's sums `q` of n > 0 samples.
inline double channel_mean(const FixedSum* q, int n) {
    return (from_fixed(q[kSumR], kSumR) + from_fixed(q[kSumG], kSumG) + from_fixed(q[kSumB], kSumB)) /
           (3.0 * n);
}

/// channel_variance() from a pixel's sums `q` (kSumQuantities of them) of n > 0 samples.
inline double channel_variance(const FixedSum* q, int n) {
    const double mean[3] = {from_fixed(q[kSumR], kSumR) / n, from_fixed(q[kSumG], kSumG) / n,
                            from_fixed(q[kSumB], kSumB) / n};
    return channel_variance(mean, from_fixed(q[kSumRGB2], kSumRGB2) / n, n);
}

/// Sample sums of a rectangle of pixels: `q` holds kSumQuantities sums per pixel (row-major, row 0 at the
/// top), `count` the samples added per pixel.
struct FilmSums {
    int width = 0, height = 0;
    std::vector<FixedSum> q;
    std::vector<int> count;

    void reset(int w, int h) {
        width = w;
        height = h;
        q.assign(size_t(w) * size_t(h) * kSumQuantities, FixedSum(0));
        count.assign(size_t(w) * size_t(h), 0);
    }
    FixedSum* pixel(size_t k) { return &q[k * kSumQuantities]; }
    const FixedSum* pixel(size_t k) const { return &q[k * kSumQuantities]; }
};

/// A stored sum split into pieces of 24 bits, each an integer a float holds exactly (EXR channels).
constexpr int kFixedPieces = kFixedBits / 24;

/// Splits `s` into kFixedPieces floats (least significant first).
inline void fixed_to_pieces(FixedSum s, float* pieces) {
    __extension__ using U = unsigned __int128;
    const U u = U(s);
    for (int i = 0; i < kFixedPieces; ++i) pieces[i] = float(uint32_t((u >> (24 * i)) & 0xFFFFFFu));
}

/// Joins pieces written by fixed_to_pieces. False when a piece is not an integer in [0, 2^24) (a file that
/// did not come from fixed_to_pieces).
inline bool fixed_from_pieces(const float* pieces, FixedSum& s) {
    __extension__ using U = unsigned __int128;
    U u = 0;
    for (int i = 0; i < kFixedPieces; ++i) {
        const float p = pieces[i];
        if (!(p >= 0.f && p < 16777216.f) || float(uint32_t(p)) != p) return false;
        u |= U(uint32_t(p)) << (24 * i);
    }
    // Sign-extend from bit kFixedBits - 1.
    if (u & (U(1) << (kFixedBits - 1))) u |= ~U(0) << kFixedBits;
    s = FixedSum(u);
    return true;
}

}  // namespace matgraph::render::trace
