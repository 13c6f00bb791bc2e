// The splat kernel and its fixed-point accumulator (cache/splat.h), called directly on caches
// built by hand: the paper's kernel w = 3/(pi h^2) (1 - d^2/h^2)^2 deposited into each matching
// cluster and normalised so that a photon deposits exactly its power, the receiver rules (the
// hit's tangent plane through the voxel, |cos| > kNormalMatchCosine, the side the photon arrives
// on), and int64 sums that do not depend on the order of the splats.
//
// Tolerances. The accumulator rounds every contribution to the nearest multiple of its quantum q
// (PhotonAccumulator::quantize), so a value read back is within q/2 of the double the splat
// computed; the expected values below are computed in double from the kernel's definition in a
// possibly different order of operations (a sum of ~50 terms: ~50 * 2^-53 ~ 6e-15 relative), so
// each value is compared within q/2 + 1e-12 relative. A sum over n receivers of value * area is
// within (q/2) * sum(area) + 1e-12 relative. The quanta here are 2^-24 (values of order 1-10),
// so every tolerance is ~1e-8 relative: any change to the kernel, its radius, its normalisation
// or the area floor moves values by far more.
#include "vdb_bake/cache/splat.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <glm/vec3.hpp>

#include "vdb_bake/util/constants.h"

namespace vdb_bake {
namespace {

using openvdb::Coord;

const double kQ = std::ldexp(1.0, -24);  // both quanta: W/m^2 and 1/world unit^2 per unit

double sumValue(const PhotonAccumulator& acc, uint32_t c, int slot) {
    return double(acc.sums(c)[slot]) * (slot < 6 ? acc.irradianceQuantum() : acc.weightQuantum());
}

// Within half a quantum (the rounding) and 1e-12 relative (the order of the double operations).
::testing::AssertionResult nearQuantised(double got, double want, double q) {
    const double tol = 0.5 * q + 1e-12 * std::abs(want);
    if (std::abs(got - want) <= tol) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << got << " vs " << want << " (tolerance " << tol << ")";
}

// A flat floor at z = 0: voxels (i, j, 0), |i|, |j| <= half, on a grid of side kS whose voxel
// (0,0,0) is centred at the world origin (so world = index * kS), one cluster each, normal +z,
// areas varying between 0.6 and 0.95 of the voxel's face (so a normalisation by sum(w) instead
// of sum(w * area) shows), and one cluster of area 0 at (1, 0, 0) (normalised with the area floor).
struct Floor {
    static constexpr double kS = 0.5;  // world units
    OctreeCache cache{kS, openvdb::Vec3d(0.0)};
    std::vector<SplatRecord> table;
    explicit Floor(int n) {
        std::vector<Coord> voxels;
        std::vector<size_t> offsets{0};
        std::vector<Cluster> clusters;
        for (int i = -n; i <= n; ++i)
            for (int j = -n; j <= n; ++j) {
                voxels.push_back(Coord(i, j, 0));
                Cluster c;
                c.normal = {0.f, 0.f, 1.f};
                const int v = ((i + n) * 7 + (j + n) * 3) % 8;
                c.area = float(kS * kS * (0.6 + 0.05 * v));
                if (i == 1 && j == 0) c.area = 0.f;
                clusters.push_back(c);
                offsets.push_back(clusters.size());
            }
        cache.assign(voxels, offsets, clusters);
        table = makeSplatTable(cache);
    }
    uint32_t clusterAt(int i, int j) const {
        return uint32_t(cache.indexGrid().tree().getValue(Coord(i, j, 0)));
    }
};

// What splat.h's kernel deposits for a photon on the floor (hit normal +-z), derived from its
// definition: every voxel whose centre is within half a voxel of the hit's plane (z = x.z) and
// within h of the hit in that plane gets w = 3/(pi h^2) (1 - d^2/h^2)^2; the irradiance is
// power * w / (m^2 * sum(w * max(area, 1e-3 voxel^2))).
struct Deposit {
    double w = 0.0;             ///< kernel weight, 1/world unit^2
    std::array<double, 3> e{};  ///< irradiance, W/m^2
    double area = 0.0;          ///< the area the normalisation used, world units^2
};
std::map<uint32_t, Deposit> expectedFloorSplat(const Floor& f, const glm::dvec3& x, double h,
                                               const glm::dvec3& power, double metersPerUnit) {
    const double s = Floor::kS, hIdx = h / s;
    std::map<uint32_t, Deposit> out;
    double norm = 0.0;
    for (auto it = f.cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        const double dx = c.x() - x.x / s, dy = c.y() - x.y / s, dz = c.z() - x.z / s;
        if (std::abs(dz) > 0.5) continue;
        const double d2 = dx * dx + dy * dy;  // in the plane, index units^2
        if (d2 >= hIdx * hIdx) continue;
        const double g = 1.0 - d2 / (hIdx * hIdx);
        Deposit d;
        d.w = 3.0 / (kPi * h * h) * g * g;
        d.area = std::max(double(f.cache.clusters()[size_t(it.getValue())].area), 1e-3 * s * s);
        norm += d.w * d.area;
        out[uint32_t(it.getValue())] = d;
    }
    for (auto& [c, d] : out)
        for (int k = 0; k < 3; ++k)
            d.e[size_t(k)] = power[k] * d.w / (metersPerUnit * metersPerUnit * norm);
    return out;
}

// Every cluster of @p f against @p want on side @p side; the other side must hold nothing.
void expectDeposits(const Floor& f, const PhotonAccumulator& acc,
                    const std::map<uint32_t, Deposit>& want, int side) {
    for (uint32_t c = 0; c < f.cache.clusterCount(); ++c) {
        const auto it = want.find(c);
        for (int k = 0; k < 3; ++k) {
            const double e = it == want.end() ? 0.0 : it->second.e[size_t(k)];
            EXPECT_TRUE(nearQuantised(sumValue(acc, c, 3 * side + k), e, acc.irradianceQuantum()))
                << "cluster " << c << " channel " << k;
            EXPECT_EQ(acc.sums(c)[3 * (1 - side) + k], 0) << "cluster " << c << ": the other side";
        }
        EXPECT_TRUE(nearQuantised(sumValue(acc, c, 6 + side), it == want.end() ? 0.0 : it->second.w,
                                  acc.weightQuantum()))
            << "cluster " << c << " weight";
        EXPECT_EQ(acc.sums(c)[6 + 1 - side], 0) << "cluster " << c << ": the other side's weight";
    }
}

TEST(Splat, DepositsThePapersKernelNormalisedToThePhotonsPower) {
    const Floor f(6);  // centres at -3 ... 3 world units
    const double h = 1.3, metersPerUnit = 0.5;  // h = 2.6 voxels
    const glm::vec3 power(1.f, 0.5f, 0.25f);    // W
    // An interior hit (near the zero-area cluster at x = 0.5) and one whose kernel runs off the
    // floor's edge (x = 3): the normalisation gives both exactly their power.
    for (const glm::vec3 x : {glm::vec3(0.125f, -0.25f, 0.f), glm::vec3(2.875f, 0.375f, 0.f)}) {
        SCOPED_TRACE(::testing::Message() << "hit at " << x.x << ", " << x.y);
        PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
        Splatter sp(f.cache, f.table.data(), h, metersPerUnit);
        const auto want = expectedFloorSplat(f, glm::dvec3(x), h, glm::dvec3(power), metersPerUnit);
        ASSERT_GT(want.size(), 10u);
        EXPECT_EQ(sp.splat(x, glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), power, acc), int(want.size()));
        expectDeposits(f, acc, want, kFront);
        // Energy: sum of E * area (in m^2) over the receivers is the photon's power, whatever
        // the kernel's shape; rounding adds at most q/2 per receiver.
        for (int k = 0; k < 3; ++k) {
            double deposited = 0.0, tol = 1e-12 * power[k];
            for (const auto& [c, d] : want) {
                deposited += sumValue(acc, c, k) * d.area * metersPerUnit * metersPerUnit;
                tol += 0.5 * kQ * d.area * metersPerUnit * metersPerUnit;
            }
            EXPECT_NEAR(deposited, power[k], tol) << "channel " << k;
        }
    }
}

// The kernel's normalisation 3/(pi h^2) makes its integral over the plane 1, so on a flat grid of
// unit cells the weights sum to ~1 / voxel area. The sum over the lattice differs from the
// integral by the Poisson-summation terms sum_{k != 0} F(2 pi k / s), F(q) = 48 J_3(qh)/(qh)^3
// the kernel's Fourier transform; with |J_3(x)| <= 0.7858 x^(-1/3) (Landau's bound) and
// h / s = 2.6 they add up to at most 48 * 0.7858 * Z(10/3) / (2 pi 2.6)^(10/3) = 0.026 (Z the
// lattice sum of |k|^(-10/3), 7.51). The actual deviation is ~0.25 %.
TEST(Splat, KernelWeightsIntegrateToOneOverAFlatGrid) {
    const Floor f(6);
    const double h = 1.3, s = Floor::kS;
    for (const glm::vec3 x :
         {glm::vec3(0.f, 0.f, 0.f), glm::vec3(-0.375f, 0.125f, 0.f), glm::vec3(0.2f, 0.3f, 0.f)}) {
        PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
        Splatter sp(f.cache, f.table.data(), h, 1.0);
        ASSERT_GT(sp.splat(x, glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(1.f), acc), 0);
        double sum = 0.0;
        for (uint32_t c = 0; c < f.cache.clusterCount(); ++c) sum += sumValue(acc, c, 6) * s * s;
        EXPECT_NEAR(sum, 1.0, 0.026) << "hit at " << x.x << ", " << x.y;
    }
    // A hit on a voxel centre: that voxel's weight is the kernel's peak, 3/(pi h^2).
    PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
    Splatter sp(f.cache, f.table.data(), h, 1.0);
    sp.splat(glm::vec3(-1.f, 0.5f, 0.f), glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(1.f), acc);
    EXPECT_TRUE(nearQuantised(sumValue(acc, f.clusterAt(-2, 1), 6), 3.0 / (kPi * h * h), kQ));
}

// One voxel holding a floor and a wall cluster, and its neighbours holding clusters tilted from
// the floor by 44 and 46 degrees (kNormalMatchCosine 0.7 is cos 45.6), 40 and 50 degrees, and
// one facing down: a hit on the floor reaches the clusters within ~45 degrees of its normal, on
// the side the photon arrives from, and nothing else.
TEST(Splat, OnlyClustersFacingTheHitSurfaceReceiveOnTheSideThePhotonArrivesFrom) {
    const double s = 0.5;
    OctreeCache cache(s, openvdb::Vec3d(0.0));
    auto tilted = [](double degrees, int axis) {
        const double r = degrees * kPi / 180.0;
        openvdb::Vec3f n(0.f, 0.f, float(std::cos(r)));
        n[axis] = float(std::sin(r));
        return n;
    };
    struct Spec {
        Coord voxel;
        openvdb::Vec3f normal;
        bool receives;
    };
    const std::vector<Spec> specs = {
        {Coord(0, 0, 0), {0.f, 0.f, 1.f}, true},   // the floor
        {Coord(0, 0, 0), {1.f, 0.f, 0.f}, false},  // a wall in the same voxel
        {Coord(1, 0, 0), tilted(40, 0), true},
        {Coord(-1, 0, 0), tilted(50, 0), false},
        {Coord(0, -1, 0), tilted(44, 1), true},
        {Coord(1, 1, 0), tilted(46, 1), false},
        {Coord(0, 1, 0), {0.f, 0.f, -1.f}, true},  // facing down: the photon from above hits its back
    };
    std::vector<Coord> voxels;
    std::vector<size_t> offsets{0};
    std::vector<Cluster> clusters;
    for (const Spec& sp : specs) {
        if (voxels.empty() || voxels.back() != sp.voxel) {
            if (!voxels.empty()) offsets.push_back(clusters.size());
            voxels.push_back(sp.voxel);
        }
        Cluster c;
        c.normal = sp.normal;
        c.area = 0.2f;
        clusters.push_back(c);
    }
    offsets.push_back(clusters.size());
    cache.assign(voxels, offsets, clusters);
    const std::vector<SplatRecord> table = makeSplatTable(cache);
    // The cluster of each spec (assign() orders voxels canonically, a voxel's clusters as given).
    std::vector<uint32_t> index;
    for (const Spec& sp : specs)
        for (uint32_t c = uint32_t(cache.indexGrid().tree().getValue(sp.voxel));; ++c)
            if (cache.clusters()[c].normal == sp.normal) {
                index.push_back(c);
                break;
            }
    const glm::vec3 power(2.f, 1.f, 0.5f);
    // From above (travel -z) and from below (travel +z, the hit normal given the other way up:
    // its orientation does not matter, the direction of travel picks the side).
    for (const bool fromAbove : {true, false}) {
        SCOPED_TRACE(fromAbove ? "from above" : "from below");
        PhotonAccumulator acc(cache.clusterCount(), kQ, kQ);
        Splatter splatter(cache, table.data(), 1.0, 1.0);  // h = 2 voxels: all of them in reach
        const int n = splatter.splat(glm::vec3(0.f), glm::vec3(0, 0, fromAbove ? 1 : -1),
                                     glm::vec3(0, 0, fromAbove ? -1 : 1), power, acc);
        EXPECT_EQ(n, 4);
        double deposited = 0.0;
        for (size_t i = 0; i < specs.size(); ++i) {
            const uint32_t c = index[i];
            const bool downward = specs[i].normal[2] < 0.f;
            // The side the photon arrives on: the front is where the cluster's normal points.
            const int lit = (fromAbove != downward) ? kFront : kBack;
            for (int side : {kFront, kBack}) {
                const bool gets = specs[i].receives && side == lit;
                for (int k = 0; k < 3; ++k) {
                    if (gets)
                        EXPECT_GT(acc.sums(c)[3 * side + k], 0) << "spec " << i << " side " << side;
                    else
                        EXPECT_EQ(acc.sums(c)[3 * side + k], 0) << "spec " << i << " side " << side;
                }
                EXPECT_EQ(acc.sums(c)[6 + side] > 0, gets) << "spec " << i << " side " << side;
            }
            deposited += sumValue(acc, c, 3 * lit) * 0.2;
        }
        EXPECT_NEAR(deposited, power.x, 4 * 0.5 * kQ * 0.2 + 1e-12);
    }
}

TEST(Splat, APhotonWhoseKernelMeetsNoVoxelChangesNothing) {
    const Floor f(3);  // centres at -1.5 ... 1.5 world units
    const double h = 0.75;
    Splatter sp(f.cache, f.table.data(), h, 1.0);
    const PhotonAccumulator untouched(f.cache.clusterCount(), kQ, kQ);
    auto splat = [&](const glm::vec3& x) {
        PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
        const int n = sp.splat(x, glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(1.f), acc);
        EXPECT_EQ(n == 0, acc == untouched) << x.x << ", " << x.y << ", " << x.z;
        return n;
    };
    EXPECT_EQ(splat(glm::vec3(100.f, 100.f, 0.f)), 0);  // far from the grid
    // Beside the floor: the nearest centre (1.5, 0) is 0.76 away, beyond h; at 0.7 it receives.
    EXPECT_EQ(splat(glm::vec3(1.5f + 0.76f, 0.f, 0.f)), 0);
    EXPECT_EQ(splat(glm::vec3(1.5f + 0.70f, 0.f, 0.f)), 1);
    // Above the floor: a hit plane 0.6 voxels above the voxel centres passes no floor voxel
    // (half a voxel's extent along the normal); 0.4 voxels above, it passes through them.
    EXPECT_EQ(splat(glm::vec3(0.f, 0.f, 0.3f)), 0);
    EXPECT_GT(splat(glm::vec3(0.f, 0.f, 0.2f)), 0);
    // On a wall (normal +x) crossing the floor: its plane passes floor voxels, whose clusters
    // face 90 degrees away.
    PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
    EXPECT_EQ(sp.splat(glm::vec3(0.f), glm::vec3(1, 0, 0), glm::vec3(-1, 0, 0), glm::vec3(1.f), acc),
              0);
    EXPECT_TRUE(acc == untouched);
}

// Integer adds are associative: the sums are the same in any order of the splats, split over
// accumulators and merged, or added into a shared one. The check has teeth: summing the same
// contributions in double in two orders gives different bits (asserted below), which is what
// a floating-point accumulator would have stored.
TEST(Splat, SumsAreTheSameInAnyOrderOfTheSplats) {
    const Floor f(6);
    const double h = 1.3;
    struct Photon {
        glm::vec3 x, travel, power;
    };
    const std::vector<Photon> photons = {
        {{0.1f, 0.2f, 0.f}, {0, 0, -1}, {1.f, 1.f, 1.f}},
        {{0.4f, -0.3f, 0.f}, {0.6f, 0, -0.8f}, {1.f / 3.f, 0.7f, 1e-3f}},
        {{-0.2f, 0.05f, 0.f}, {0, 0.28f, -0.96f}, {0.1f, 3.7f, 0.01f}},
    };
    auto splatAll = [&](const std::vector<int>& order, PhotonAccumulator& acc) {
        Splatter sp(f.cache, f.table.data(), h, 1.0);
        for (int i : order) {
            const Photon& p = photons[size_t(i)];
            EXPECT_GT(sp.splat(p.x, glm::vec3(0, 0, 1), p.travel, p.power, acc), 0);
        }
    };
    PhotonAccumulator ref(f.cache.clusterCount(), kQ, kQ);
    splatAll({0, 1, 2}, ref);
    std::vector<int> order = {0, 1, 2};
    int orders = 0;
    do {
        PhotonAccumulator acc(f.cache.clusterCount(), kQ, kQ);
        splatAll(order, acc);
        EXPECT_TRUE(acc == ref) << order[0] << order[1] << order[2];
        ++orders;
    } while (std::next_permutation(order.begin(), order.end()));
    EXPECT_EQ(orders, 6);
    // One accumulator per photon, merged in another order; one shared accumulator.
    PhotonAccumulator merged(f.cache.clusterCount(), kQ, kQ);
    for (int i : {2, 0, 1}) {
        PhotonAccumulator one(f.cache.clusterCount(), kQ, kQ);
        splatAll({i}, one);
        EXPECT_FALSE(one == ref);
        merged.merge(one);
    }
    EXPECT_TRUE(merged == ref);
    PhotonAccumulator shared(f.cache.clusterCount(), kQ, kQ);
    shared.setShared(true);
    splatAll({1, 2, 0}, shared);
    EXPECT_TRUE(shared == ref);
    // Double sums of the three photons' irradiance, (a + b) + c against (c + b) + a.
    std::vector<std::map<uint32_t, Deposit>> dep;
    for (const Photon& p : photons)
        dep.push_back(expectedFloorSplat(f, glm::dvec3(p.x), h, glm::dvec3(p.power), 1.0));
    int differ = 0;
    for (uint32_t c = 0; c < f.cache.clusterCount(); ++c)
        for (size_t k = 0; k < 3; ++k) {
            auto e = [&](size_t i) { return dep[i].count(c) ? dep[i].at(c).e[k] : 0.0; };
            differ += (e(0) + e(1)) + e(2) != (e(2) + e(1)) + e(0);
        }
    ASSERT_GT(differ, 0) << "no double sum depends on the order: the check above has no teeth";
}

}  // namespace
}  // namespace vdb_bake
