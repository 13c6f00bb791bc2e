// The pixel sampler (render/pixel_sampler.h): unbiased for every sample count, a (0,k,2)-net at
// powers of two, and an edge's coverage error well below independent random sampling. The
// rendered counterpart (an emitter edge across pixels) is in render_test.cpp.
#include "vdb_bake/render/pixel_sampler.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

namespace vdb_bake {
namespace {

// Fraction of the unit square below the line y = a x + b (the region a pixel's edge leaves lit).
double areaBelowLine(double a, double b) { return test::squareAreaInHalfPlane(0, 0, a, -1, b); }

TEST(PixelSampler, SobolDimensionsAreTheKnownSequences) {
    // Sobol's first points in natural (not Gray-code) order: dimension 0 is 0, 1/2, 1/4, 3/4,
    // 1/8, 5/8, 3/8, 7/8; dimension 1 (direction numbers m = 1, 3, 5: v = 1/2, 3/4, 5/8) is
    // 0, 1/2, 3/4, 1/4, 5/8, 1/8, 3/8, 7/8.
    const double d0[8] = {0, .5, .25, .75, .125, .625, .375, .875};
    const double d1[8] = {0, .5, .75, .25, .625, .125, .375, .875};
    for (uint32_t i = 0; i < 8; ++i) {
        EXPECT_EQ(sobolDimension0(i) * 0x1p-32, d0[i]) << i;
        EXPECT_EQ(sobolDimension1(i) * 0x1p-32, d1[i]) << i;
    }
}

TEST(PixelSampler, PowersOfTwoAreNets) {
    // Every prefix of 2^k points is a (0,k,2)-net: for each split k = kx + ky, the 2^kx x 2^ky
    // grid of elementary intervals holds exactly one point per cell. Scrambling must keep it.
    for (uint64_t pixel : {0u, 1u, 77u, 12345u}) {
        const PixelSampler ps(3, pixel);
        for (int k = 0; k <= 10; ++k) {
            const uint32_t n = 1u << k;
            std::vector<glm::vec2> pts;
            for (uint32_t i = 0; i < n; ++i) pts.push_back(ps.sample(i));
            for (int kx = 0; kx <= k; ++kx) {
                const int ky = k - kx;
                std::set<uint64_t> cells;
                for (const glm::vec2& p : pts) {
                    ASSERT_GE(p.x, 0.f);
                    ASSERT_LT(p.x, 1.f);
                    ASSERT_GE(p.y, 0.f);
                    ASSERT_LT(p.y, 1.f);
                    cells.insert((uint64_t(p.x * float(1u << kx)) << 32) | uint64_t(p.y * float(1u << ky)));
                }
                EXPECT_EQ(cells.size(), size_t(n)) << "pixel " << pixel << " n " << n << " split " << kx;
            }
        }
    }
}

// Mean and RMS over many pixels (each its own scramble) of the coverage error of an edge.
struct EdgeError {
    double bias, rms;
};
EdgeError edgeError(int n, double a, double b, int pixels) {
    const double exact = areaBelowLine(a, b);
    double sum = 0, sum2 = 0;
    for (int p = 0; p < pixels; ++p) {
        const PixelSampler ps(1, uint64_t(p));
        int below = 0;
        for (int i = 0; i < n; ++i) {
            const glm::vec2 u = ps.sample(uint32_t(i));
            below += double(u.y) < a * double(u.x) + b;
        }
        const double e = double(below) / n - exact;
        sum += e;
        sum2 += e * e;
    }
    return {sum / pixels, std::sqrt(sum2 / pixels)};
}

TEST(PixelSampler, EdgeCoverageIsUnbiasedForEveryCount) {
    // A straight edge across the pixel: the mean estimate over 8192 pixels must equal the exact
    // covered fraction for n = 1..64. The old stratified grid fails this at every non-square n
    // (at n = 32 the horizontal edge y = 5/6 gave 30/32 = 0.9375 instead of 0.8333).
    // Tolerance: 4.5 standard errors of the mean, the standard error bounded by independent
    // sampling's sqrt(p (1 - p) / n / pixels) (the scrambled net is never worse than that).
    const int pixels = 8192;
    const struct { double a, b; } edges[] = {{0.0, 5.0 / 6.0}, {0.3, 0.41}, {-2.1, 1.37}, {7.0, -3.2}};
    for (const auto& edge : edges) {
        const double p = areaBelowLine(edge.a, edge.b);
        for (int n = 1; n <= 64; ++n) {
            const EdgeError e = edgeError(n, edge.a, edge.b, pixels);
            const double se = std::sqrt(p * (1 - p) / n / pixels);
            EXPECT_LT(std::abs(e.bias), 4.5 * se + 1e-6)
                << "edge y = " << edge.a << " x + " << edge.b << ", n = " << n << ": bias " << e.bias;
        }
    }
}

TEST(PixelSampler, EdgeErrorFallsFasterThanRandomSampling) {
    // Independent uniform samples give an RMS coverage error sqrt(p (1 - p) / n); a scrambled
    // (0,2)-sequence gives O(n^-3/4) for an edge. At n = 16 and 64 the RMS must be well below
    // random's (measured: ~0.35x and ~0.25x), and also at the non-square n = 32 and 48.
    const struct { double a, b; } edges[] = {{0.3, 0.41}, {-2.1, 1.37}};
    for (const auto& edge : edges) {
        const double p = areaBelowLine(edge.a, edge.b);
        for (int n : {16, 32, 48, 64}) {
            const EdgeError e = edgeError(n, edge.a, edge.b, 4096);
            const double random = std::sqrt(p * (1 - p) / n);
            std::printf("edge (%.2f, %.2f) n %2d: RMS %.4f, random %.4f (%.2fx)\n", edge.a, edge.b, n,
                        e.rms, random, e.rms / random);
            EXPECT_LT(e.rms, 0.6 * random) << "n = " << n;
        }
    }
}

TEST(PixelSampler, DeterministicPerPixelAndDifferentAcrossPixels) {
    const PixelSampler a(5, 10), b(5, 10), c(5, 11), d(6, 10);
    int differ = 0, differSeed = 0;
    for (uint32_t i = 0; i < 64; ++i) {
        EXPECT_EQ(a.sample(i), b.sample(i));
        differ += a.sample(i) != c.sample(i);
        differSeed += a.sample(i) != d.sample(i);
    }
    EXPECT_EQ(differ, 64);
    EXPECT_EQ(differSeed, 64);
}

}  // namespace
}  // namespace vdb_bake
