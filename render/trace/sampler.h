// matgraph — render/trace/sampler.h
// Deterministic random numbers keyed on (pixel, sample, dimension): a sample's value never depends on which
// thread rendered it or in which order, so images are identical for any thread count.
#pragma once

#include <cstdint>

namespace matgraph::render::trace {

/// A 32-bit integer hash with good avalanche (PCG's output permutation applied to an LCG step).
inline uint32_t pcg_hash(uint32_t v) {
    const uint32_t state = v * 747796405u + 2891336453u;
    const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

/// The stream of uniform numbers of one (pixel, sample) pair. Each call to next() moves to the next dimension.
class PixelSampler {
public:
    /// `pixel` = row * width + column, `sample` = index of the sample in that pixel, `seed` = render seed.
    PixelSampler(uint32_t pixel, uint32_t sample, uint32_t seed)
        : key_(pcg_hash(pcg_hash(pixel ^ pcg_hash(seed)) + sample)) {}
    /// A uniform number in [0, 1) (24 bits, never 1).
    float next() {
        const uint32_t h = pcg_hash(key_ ^ pcg_hash(dim_++ * 0x9E3779B9u));
        return float(h >> 8) * (1.0f / 16777216.0f);
    }
    uint32_t dimension() const { return dim_; }

private:
    uint32_t key_;
    uint32_t dim_ = 0;
};

}  // namespace matgraph::render::trace
