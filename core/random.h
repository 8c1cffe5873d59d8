// matgraph — core/random.h
// SplitMix64: a tiny generator whose every output is fixed by its definition, so seeded results are the
// same with every compiler and standard library (std:: distributions differ between implementations).
#pragma once

#include <cstdint>

namespace matgraph {

/// SplitMix64 (Steele, Lea, Flood 2014). Not for cryptography; fine for dithering, sampling, k-means seeds.
struct SplitMix64 {
    std::uint64_t state = 0;

    /// The next 64 random bits.
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1) with the 53 bits a double holds.
    double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
    /// Uniform in [0, 1) with 24 bits (every value exactly representable as a float).
    float uniform_float() { return float(next() >> 40) * (1.0f / 16777216.0f); }
};

}  // namespace matgraph
