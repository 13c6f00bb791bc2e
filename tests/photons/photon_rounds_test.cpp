// The photon pass in rounds (`--target-error`, photons/photon_rounds.h): rounds are a split of
// one photon range, so a bake stopped after N photons is the bake of N photons bit for bit at
// any thread count; it stops at the first round whose estimate reaches the target, or at the
// cap; and the estimate tracks the real noise measured against a much longer bake.
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/photons/photon_rounds.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

struct Fixture {
    Scene scene = loadScene(test::cornellScenePath());
    LightSet lights{scene};
    EmbreeScene rt{scene};
    OctreeCache empty() const {
        VoxelizeOptions vo;
        vo.resolution = 32;
        return voxelize(scene, vo);
    }
};

PhotonOptions roundOptions(const OctreeCache& cache, uint64_t cap, double target) {
    PhotonOptions po;
    po.photons = cap;
    po.seed = 5;
    po.targetError = target;
    po.radius = automaticRadius(cache, kTargetErrorRadiusPhotons);
    return po;
}

// The bake of exactly @p photons photons with the radius and seed of @p po.
std::unique_ptr<OctreeCache> plainBake(const Fixture& f, const PhotonOptions& po, uint64_t photons) {
    auto cache = std::make_unique<OctreeCache>(f.empty());
    PhotonOptions plain = po;
    plain.photons = photons;
    plain.targetError = 0.0;
    bakePhotons(f.rt, f.lights, *cache, plain);
    return cache;
}

TEST(PhotonRounds, ScheduleDoublesFromTheFirstRoundUpToTheCap) {
    EXPECT_EQ(roundEnd(0, uint64_t(1) << 30), kFirstRoundPhotons);
    EXPECT_EQ(roundEnd(3, uint64_t(1) << 30), 8 * kFirstRoundPhotons);
    EXPECT_EQ(roundEnd(2, 200000), 200000u);
    EXPECT_EQ(roundEnd(0, 1000), 1000u);
    EXPECT_EQ(roundEnd(60, 12345), 12345u);
}

// A bake stopped by the target after N < cap photons equals `bake --photons N` (same seed and
// radius) bit for bit, at 1 and 2 threads; it stops at the first round at or below the target.
TEST(PhotonRounds, StoppedBakeIsTheBakeOfItsPhotonCountAtOneAndTwoThreads) {
    const Fixture f;
    const OctreeCache proto = f.empty();
    const uint64_t cap = 64 * kFirstRoundPhotons;
    // Estimates of the first rounds (a target no bake reaches here, capped at 4 rounds).
    std::vector<double> estimates;
    {
        OctreeCache c = f.empty();
        PhotonRoundsResult r = bakePhotonRounds(f.rt, f.lights, c, roundOptions(proto, 4 * kFirstRoundPhotons, 1e-6));
        ASSERT_EQ(r.rounds.size(), 3u);
        EXPECT_FALSE(r.converged);
        EXPECT_LT(r.rounds[0].errorEstimate, 0.0);  // no estimate before the second round
        for (const PhotonRound& round : r.rounds) estimates.push_back(round.errorEstimate);
        // Noise falls as 1/sqrt(N): doubling the photons divides it by ~sqrt(2).
        EXPECT_GT(estimates[1], estimates[2]);
        EXPECT_NEAR(estimates[1] / estimates[2], std::sqrt(2.0), 0.25);
    }
    // A target just above the third round's estimate stops there: 4 * 65536 photons.
    const double target = estimates[2] * 1.0001;
    ASSERT_LT(target, estimates[1]);
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        auto cache = std::make_unique<OctreeCache>(f.empty());
        PhotonStats st;
        PhotonRoundsResult r = bakePhotonRounds(f.rt, f.lights, *cache, roundOptions(proto, cap, target), &st);
        EXPECT_TRUE(r.converged);
        EXPECT_EQ(r.photons, 4 * kFirstRoundPhotons);
        EXPECT_EQ(st.emitted, r.photons);
        EXPECT_EQ(r.rounds.size(), 3u);
        EXPECT_EQ(r.rounds.back().errorEstimate, estimates[2]);
        EXPECT_EQ(cache->info.photons, r.photons);
        return cache;
    };
    auto one = run(1), two = run(2);
    auto plain = plainBake(f, roundOptions(proto, cap, target), 4 * kFirstRoundPhotons);
    size_t lit = 0;
    for (const auto& c : one->clusters()) lit += (c.irradiance[0][0] + c.irradiance[1][0]) > 0.f;
    EXPECT_GT(lit, one->clusterCount() / 2);
    EXPECT_TRUE(one->clusters() == plain->clusters());
    EXPECT_TRUE(two->clusters() == plain->clusters());
    EXPECT_EQ(one->info.radius, plain->info.radius);
    // Teeth: the bake of one round fewer differs.
    EXPECT_FALSE(one->clusters() == plainBake(f, roundOptions(proto, cap, target), 2 * kFirstRoundPhotons)->clusters());
}

// A target the cap does not allow: the bake traces the cap (the last round shorter), says it
// did not converge, and equals the bake of the cap.
TEST(PhotonRounds, CapReachedIsTheBakeOfTheCap) {
    const Fixture f;
    const OctreeCache proto = f.empty();
    const uint64_t cap = 200000;  // rounds 65536, 131072, 200000
    OctreeCache c = f.empty();
    const PhotonOptions po = roundOptions(proto, cap, 1e-4);
    PhotonRoundsResult r = bakePhotonRounds(f.rt, f.lights, c, po);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.photons, cap);
    ASSERT_EQ(r.rounds.size(), 3u);
    EXPECT_EQ(r.rounds[2].photons, cap);
    EXPECT_GT(r.rounds[2].errorEstimate, po.targetError);
    EXPECT_TRUE(c.clusters() == plainBake(f, po, cap)->clusters());
}

// Relative RMS of @p x against @p ref over every cluster side and channel, area-weighted: the
// measure the estimate claims to estimate, computed from the written caches.
double relativeRmsError(const OctreeCache& x, const OctreeCache& ref) {
    double d2 = 0.0, r2 = 0.0;
    for (size_t c = 0; c < ref.clusters().size(); ++c) {
        const double a = ref.clusters()[c].area;
        for (int s = 0; s < 2; ++s)
            for (int k = 0; k < 3; ++k) {
                const double d = double(x.clusters()[c].irradiance[s][k]) - ref.clusters()[c].irradiance[s][k];
                d2 += a * d * d;
                r2 += a * double(ref.clusters()[c].irradiance[s][k]) * ref.clusters()[c].irradiance[s][k];
            }
    }
    return std::sqrt(d2 / r2);
}

// The estimate from the change between N and 2N photons against the real error of the 2N-photon
// cache, measured against a bake of 32 x 2N photons with another seed (whose own noise adds
// sqrt(1 + 1/32) - 1 < 1.6% to the measured error). Tolerance: a factor 2 either way, at three
// photon counts; the estimate averages over ~10^4 clusters, so it is far tighter in practice
// (docs/BENCHMARKS.md, the same on the full-size Cornell box).
TEST(PhotonRounds, EstimateTracksTheErrorAgainstALongBake) {
    const Fixture f;
    const OctreeCache proto = f.empty();
    PhotonOptions po = roundOptions(proto, 1, 0.0);
    po.targetError = 0.0;
    const uint64_t nMax = 32768;
    PhotonOptions ref = po;
    ref.seed = 99;
    auto reference = plainBake(f, ref, 32 * nMax);
    for (uint64_t n : {uint64_t(4096), uint64_t(16384), nMax / 2}) {
        po.photons = 2 * n;
        po.first = 0;
        po.last = n;
        PhotonAccumulator before = tracePhotons(f.rt, f.lights, proto, po);
        po.first = n;
        po.last = 2 * n;
        PhotonAccumulator added = tracePhotons(f.rt, f.lights, proto, po);
        const double estimate = roundErrorEstimate(proto, before, n, added, 2 * n);
        before.merge(added);
        OctreeCache cache = f.empty();
        writeIrradiance(before, 2 * n, cache);
        const double real = relativeRmsError(cache, *reference);
        EXPECT_GT(estimate, 0.5 * real) << n;
        EXPECT_LT(estimate, 2.0 * real) << n;
    }
}

TEST(PhotonRounds, DarkCacheHasNoFiniteEstimate) {
    const Fixture f;
    const OctreeCache proto = f.empty();
    const PhotonAccumulator zero = PhotonAccumulator::forCache(proto, 1.0);
    EXPECT_EQ(roundErrorEstimate(proto, zero, 10, zero, 20), std::numeric_limits<double>::infinity());
}

TEST(PhotonRounds, TargetOutsideTheUnitIntervalIsRefusedByName) {
    auto message = [](double target) {
        PhotonOptions o;
        o.targetError = target;
        try {
            validate(o);
        } catch (const UsageError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string want = "target_error: must be a relative error in (0, 1], e.g. 0.05";
    EXPECT_EQ(message(-0.1), want);
    EXPECT_EQ(message(1.5), want);
    EXPECT_EQ(message(std::nan("")), want);
    EXPECT_EQ(message(1.0), "no error");
    EXPECT_EQ(message(0.0), "no error");  // 0 = not set
}

}  // namespace
}  // namespace vdb_bake
