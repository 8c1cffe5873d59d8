// matgraph — render/trace/sampler.h
// Deterministic sample values keyed on (pixel, sample, dimension): a sample's value never depends on which
// thread rendered it or in which order, so images are identical for any thread count.
// Dimensions come in pairs drawn from the first two dimensions of the Sobol sequence, Owen-scrambled with
// the Laine-Karras hash and shuffled per (pixel, pair) (Burley 2020, "Practical Hash-based Owen
// Scrambling"): stratified in 2-D for any prefix of a power-of-two count, decorrelated between pairs.
#pragma once

#include <cstdint>

namespace matgraph::render::trace {

/// A 32-bit integer hash with good avalanche (PCG's output permutation applied to an LCG step).
constexpr uint32_t pcg_hash(uint32_t v) {
    const uint32_t state = v * 747796405u + 2891336453u;
    const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

constexpr uint32_t reverse_bits(uint32_t x) {
    // The bytes in one instruction, then the bits within each byte.
    x = __builtin_bswap32(x);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    return ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
}

/// The Laine-Karras permutation on bit-reversed values (each bit depends only on the bits below it).
inline uint32_t laine_karras(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

/// Nested uniform (Owen) scramble of the bits of x, approximated by the Laine-Karras permutation.
inline uint32_t owen_scramble(uint32_t x, uint32_t seed) { return reverse_bits(laine_karras(reverse_bits(x), seed)); }

/// Second dimension of the Sobol sequence (the first is reverse_bits(i)), bit by bit.
inline uint32_t sobol_dim1_reference(uint32_t i) {
    uint32_t r = 0;
    for (uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
        if (i & 1u) r ^= v;
    return r;
}

/// The same map by bytes: it is linear over GF(2), so it is the XOR of four 256-entry tables, one per byte
/// of the index (the shuffled indices have all 32 bits in use, so the bit loop ran 32 times).
struct SobolDim1Tables {
    uint32_t t[4][256];
    uint32_t rev[4][256];  // the same, bit-reversed (reversal is linear too)
    constexpr SobolDim1Tables() : t(), rev() {
        for (int b = 0; b < 4; ++b)
            for (uint32_t x = 0; x < 256; ++x) {
                // The direction numbers of bits 8b .. 8b+7.
                uint32_t v = 1u << 31;
                for (int k = 0; k < 8 * b; ++k) v ^= v >> 1;
                uint32_t r = 0;
                for (int k = 0; k < 8; ++k, v ^= v >> 1)
                    if ((x >> k) & 1u) r ^= v;
                t[b][x] = r;
                rev[b][x] = reverse_bits(r);
            }
    }
};
inline constexpr SobolDim1Tables kSobolDim1{};

inline uint32_t sobol_dim1(uint32_t i) {
    return kSobolDim1.t[0][i & 255u] ^ kSobolDim1.t[1][(i >> 8) & 255u] ^ kSobolDim1.t[2][(i >> 16) & 255u] ^
           kSobolDim1.t[3][i >> 24];
}
/// reverse_bits(sobol_dim1(i)).
inline uint32_t sobol_dim1_reversed(uint32_t i) {
    return kSobolDim1.rev[0][i & 255u] ^ kSobolDim1.rev[1][(i >> 8) & 255u] ^ kSobolDim1.rev[2][(i >> 16) & 255u] ^
           kSobolDim1.rev[3][i >> 24];
}

/// The hash of pair k's index that keys its scramble, for the first pairs a path uses (a table: one hash
/// less per pair).
struct PairKeys {
    static constexpr uint32_t kCount = 64;
    uint32_t key[kCount];
    constexpr PairKeys() : key() {
        for (uint32_t k = 0; k < kCount; ++k) key[k] = pcg_hash(k * 0x9E3779B9u + 1u);
    }
    uint32_t operator()(uint32_t k) const { return k < kCount ? key[k] : pcg_hash(k * 0x9E3779B9u + 1u); }
};
inline constexpr PairKeys kPairKeys{};

/// The stream of uniform numbers of one (pixel, sample) pair. Each call to next() moves to the next
/// dimension; dimensions 2k and 2k+1 form one stratified 2-D pair.
class PixelSampler {
public:
    /// `pixel` = row * width + column, `sample` = index of the sample in that pixel, `seed` = render seed.
    PixelSampler(uint32_t pixel, uint32_t sample, uint32_t seed)
        : key_(pcg_hash(pixel ^ pcg_hash(seed + 0x68bc21ebu))), reversed_sample_(reverse_bits(sample)) {}
    /// A uniform number in [0, 1) (24 bits, never 1).
    float next() {
        if ((dim_ & 1u) == 0) {
            float a;
            pair(dim_ >> 1, a, pending_);
            ++dim_;
            return a;
        }
        ++dim_;
        return pending_;
    }
    /// The values of dimensions 2k and 2k+1, whatever the current dimension (next() gives the same).
    void pair(uint32_t k, float& a, float& b) const {
        const uint32_t s = pcg_hash(key_ ^ kPairKeys(k));
        // owen_scramble(sample, s), with the sample's bits reversed once per path.
        const uint32_t i = reverse_bits(laine_karras(reversed_sample_, s));
        // owen_scramble(reverse_bits(i)) and owen_scramble(sobol_dim1(i)) with the reversals that cancel
        // left out.
        a = to_float(reverse_bits(laine_karras(i, pcg_hash(s ^ 0x7F4A7C15u))));
        b = to_float(reverse_bits(laine_karras(sobol_dim1_reversed(i), pcg_hash(s ^ 0x2545F491u))));
    }
    uint32_t dimension() const { return dim_; }
    /// Moves to the start of the next 2-D pair (so pairs stay aligned with their use).
    void align_pair() {
        if (dim_ & 1u) ++dim_;
    }
    /// Skips n whole pairs without computing them (from a pair boundary).
    void skip_pairs(uint32_t n) {
        align_pair();
        dim_ += 2u * n;
    }

private:
    static float to_float(uint32_t h) { return float(h >> 8) * (1.0f / 16777216.0f); }
    uint32_t key_;
    uint32_t reversed_sample_;
    uint32_t dim_ = 0;
    float pending_ = 0.f;
};

}  // namespace matgraph::render::trace
