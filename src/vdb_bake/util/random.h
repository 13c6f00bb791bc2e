// Deterministic random numbers and the sampling routines built on them.
//
// Every photon (and later every pixel sample) gets its own PCG32 stream seeded from
// (seed, index), so results never depend on how work is split across threads or machines.
#pragma once

#include <cmath>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace vdb_bake {

inline uint64_t splitmix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/// PCG32 (O'Neill, XSH-RR).
class Rng {
public:
    /// Stream for item @p index of a job seeded with @p seed.
    Rng(uint64_t seed, uint64_t index) {
        mInc = (splitmix64(index ^ 0xD1B54A32D192ED03ull) << 1u) | 1u;
        mState = 0;
        nextU32();
        mState += splitmix64(seed ^ splitmix64(index));
        nextU32();
    }
    uint32_t nextU32() {
        const uint64_t old = mState;
        mState = old * 6364136223846793005ull + mInc;
        const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
    }
    /// Uniform in [0, 1).
    float uniform() { return float(nextU32() >> 8) * 0x1p-24f; }
    double uniformDouble() {
        return double((uint64_t(nextU32()) << 21) ^ (nextU32() >> 11)) * 0x1p-53;
    }

private:
    uint64_t mState, mInc;
};

/// Orthonormal basis around unit @p n (Duff et al. 2017).
inline void orthonormalBasis(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float c = n.x * n.y * a;
    t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x);
    b = glm::vec3(c, sign + n.y * n.y * a, -n.y);
}

/// Cosine-weighted direction about unit @p n (pdf cos/pi).
inline glm::vec3 sampleCosineHemisphere(const glm::vec3& n, float u1, float u2) {
    const float r = std::sqrt(u1);
    const float phi = 6.28318530717958647692f * u2;
    const float x = r * std::cos(phi), y = r * std::sin(phi);
    const float z = std::sqrt(std::max(0.0f, 1.0f - u1));
    glm::vec3 t, b;
    orthonormalBasis(n, t, b);
    return glm::normalize(x * t + y * b + z * n);
}

/// Uniform direction in the cone about unit @p axis of half-angle alpha, given 1 - cos alpha
/// (pdf 1 / (2 pi (1 - cos alpha))); the complement is passed so a tiny cone keeps its digits.
inline glm::vec3 sampleUniformCone(const glm::vec3& axis, double oneMinusCos, float u1, float u2) {
    const double c = 1.0 - double(u1) * oneMinusCos;
    const double s =
        std::sqrt(std::max(0.0, double(u1) * oneMinusCos * (2.0 - double(u1) * oneMinusCos)));
    const double phi = 6.28318530717958647692 * double(u2);
    glm::vec3 t, b;
    orthonormalBasis(axis, t, b);
    return glm::normalize(float(s * std::cos(phi)) * t + float(s * std::sin(phi)) * b +
                          float(c) * axis);
}

/// A point uniform over the unit disc from two uniform numbers, by Shirley and Chiu's
/// concentric map of the square (area-preserving, low distortion).
inline glm::vec2 sampleConcentricDisc(float u1, float u2) {
    const float a = 2.f * u1 - 1.f, b = 2.f * u2 - 1.f;  // in [-1, 1]^2
    if (a == 0.f && b == 0.f) return glm::vec2(0.f);
    constexpr double kQuarterPi = 0.78539816339744830962;
    float r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = float(kQuarterPi) * (b / a);
    } else {
        r = b;
        phi = float(2.0 * kQuarterPi) - float(kQuarterPi) * (a / b);
    }
    return glm::vec2(r * std::cos(phi), r * std::sin(phi));
}

/// Uniform direction on the unit sphere.
inline glm::vec3 sampleUniformSphere(float u1, float u2) {
    const float z = 1.0f - 2.0f * u1;
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const float phi = 6.28318530717958647692f * u2;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

/// Uniform point on a triangle as barycentric weights (b0, b1, b2).
inline glm::vec3 sampleTriangleBarycentric(float u1, float u2) {
    const float su = std::sqrt(u1);
    return {1.0f - su, su * (1.0f - u2), su * u2};
}

}  // namespace vdb_bake
