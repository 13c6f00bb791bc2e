// Where a pixel's primary samples fall: an Owen-scrambled Sobol (0,2)-sequence per pixel.
//
// Pipeline position: cache -> **image** (the film side of render.cpp).
//
// Why this sampler: the stratified grid it replaces (ceil(sqrt n) columns, the last row partly
// empty) is biased whenever n is not a square — at n = 32 the bottom sixth of every pixel held
// 2 of 32 samples — and an emitter edge crossing a pixel then converges to the wrong coverage.
// The first two Sobol dimensions form a (0,2)-sequence in base 2: every prefix of 2^k points is
// a (0,k,2)-net (each elementary interval of area 2^-k holds exactly one point), and prefixes of
// other lengths stay well spread. Nested uniform (Owen) scrambling keeps those net properties and
// makes every point uniformly distributed over the pixel, so the pixel estimate is unbiased for
// every n, square or not, and an edge's error falls about as n^-3/4 instead of n^-1/2.
//
// The scramble is the hash-based one of Burley, "Practical Hash-based Owen Scrambling" (JCGT
// 2020), with the Laine–Karras-style permutation constants improved by N. Vegdahl (2021), then a
// digital shift (an XOR of a second hashed word, itself a nested scramble that keeps the nets):
// the shift alone makes each point uniform on the 2^-24 lattice over pixels, as far as
// splitmix64's words are uniform, whatever the permutation hash's quality. Deterministic: pixel
// p's points depend only on (seed, p), like the shading's Rng(seed, p) streams.
#pragma once

#include <cstdint>

#include <glm/vec2.hpp>

#include "vdb_bake/util/random.h"

namespace vdb_bake {

inline uint32_t reverseBits32(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
}

/// Sobol dimension 0 (van der Corput in base 2) of point @p i, as a 0.32 fixed-point fraction.
inline uint32_t sobolDimension0(uint32_t i) {
    return reverseBits32(i);
}

/// Sobol dimension 1 of point @p i (generator matrix: Pascal's triangle mod 2), 0.32 fixed point.
inline uint32_t sobolDimension1(uint32_t i) {
    uint32_t v = 1u << 31, r = 0;
    for (; i; i >>= 1, v ^= v >> 1)
        if (i & 1u) r ^= v;
    return r;
}

/// Nested uniform scramble of the 0.32 fraction @p x (output bit k depends on input bits
/// above it and the seed only): bit-reverse, hash so that each bit is flipped by a function of
/// the lower ones, reverse back.
inline uint32_t owenScramble(uint32_t x, uint32_t seed) {
    x = reverseBits32(x);
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return reverseBits32(x);
}

/// The sample points of one pixel.
class PixelSampler {
public:
    /// Points of pixel @p pixel (row-major index) of a render seeded with @p seed. Each
    /// @p dimension (a pair of the render's sample dimensions: film, light, gather, bounce) gets
    /// its own scramble, so the pairs are independent while each is stratified ("padded"
    /// sequences, as pbrt's PaddedSobolSampler).
    PixelSampler(uint64_t seed, uint64_t pixel, uint32_t dimension = 0) {
        const uint64_t h = splitmix64((seed ^ splitmix64(pixel ^ 0x5851F42D4C957F2Dull)) +
                                      uint64_t(dimension) * 0x9E3779B97F4A7C15ull);
        const uint64_t g = splitmix64(h);
        mSeed[0] = uint32_t(h);
        mSeed[1] = uint32_t(h >> 32);
        mShift[0] = uint32_t(g);
        mShift[1] = uint32_t(g >> 32);
    }

    /// Point @p index in [0,1)^2 (pixel-relative film offset; x right, y down).
    glm::vec2 sample(uint32_t index) const {
        const uint32_t u = owenScramble(sobolDimension0(index), mSeed[0]) ^ mShift[0];
        const uint32_t v = owenScramble(sobolDimension1(index), mSeed[1]) ^ mShift[1];
        return {float(u >> 8) * 0x1p-24f, float(v >> 8) * 0x1p-24f};
    }

private:
    uint32_t mSeed[2], mShift[2];
};

}  // namespace vdb_bake
