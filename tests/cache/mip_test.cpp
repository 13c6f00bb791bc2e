// MIP levels (cache/mip.h) and filtered lookups (cache/filtered_query.h): analytic checks —
// constant stays constant, area-weighted energy is kept, trilinear reproduces a linear ramp,
// level selection follows the footprint.
#include "vdb_bake/cache/mip.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::Vec3f;

std::string usageMessage(int levels, int resolution) {
    try {
        validateMipLevels(levels, resolution);
    } catch (const UsageError& e) {
        return e.what();
    }
    return "no error";
}

TEST(Mip, LevelLimits) {
    EXPECT_EQ(maxMipLevels(2), 0);
    EXPECT_EQ(maxMipLevels(3), 1);
    EXPECT_EQ(maxMipLevels(64), 5);   // level 5: 32 voxels wide, 2 across
    EXPECT_EQ(maxMipLevels(65), 6);
    EXPECT_EQ(maxMipLevels(256), 7);
    EXPECT_EQ(maxMipLevels(32768), 14);
    EXPECT_EQ(usageMessage(7, 256), "no error");
    EXPECT_EQ(usageMessage(0, 2), "no error");
    EXPECT_EQ(usageMessage(-1, 256), "mip_levels: must be >= 0, got -1");
    EXPECT_EQ(usageMessage(8, 256),
              "mip_levels: at most 7 for a grid of resolution 256 (a level-L voxel is 2^L voxels wide "
              "and the coarsest level must keep 2 across the scene), got 8");
}

// A plane through the scene: the quad (0,0,0)-(L,0,0)-(L,L,h)-(0,L,h) (tilted when h != 0).
Scene planeScene(float L, float h) {
    Scene s = test::makeScene({});
    test::addQuad(s, {0, 0, 0}, {L, 0, 0}, {L, L, h}, {0, L, h}, 0);
    return s;
}

OctreeCache voxelizeAt(const Scene& s, int resolution) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    return voxelize(s, vo);
}

// Random points on the quad of planeScene, world space.
std::vector<Vec3f> pointsOnPlane(float L, float h, int count, float margin, uint64_t seed) {
    Rng rng(seed, 0);
    std::vector<Vec3f> pts;
    for (int i = 0; i < count; ++i) {
        const float u = margin + (L - 2 * margin) * rng.uniform(), v = margin + (L - 2 * margin) * rng.uniform();
        pts.emplace_back(u, v, h * v / L);
    }
    return pts;
}

TEST(Mip, ConstantPlaneStaysConstantAtEveryLevel) {
    const Vec3f front(1.f, 2.f, 3.f), back(0.5f, 0.25f, 0.125f);
    for (float h : {0.f, 3.7f}) {  // axis-aligned, and tilted (clipped areas vary per voxel)
        SCOPED_TRACE(h);
        Scene s = planeScene(10.f, h);
        OctreeCache cache = voxelizeAt(s, 64);
        for (Cluster& c : cache.clusters()) {
            c.irradiance[kFront] = front;
            c.irradiance[kBack] = back;
            c.weight[kFront] = 7.f;
            c.weight[kBack] = 9.f;
        }
        buildMipLevels(cache, maxMipLevels(64));
        ASSERT_EQ(cache.mipLevelCount(), 5);
        const Vec3f n0 = cache.clusters()[0].normal;
        for (int l = 1; l <= 5; ++l) {
            const OctreeCache& m = cache.mipLevels()[size_t(l - 1)];
            EXPECT_DOUBLE_EQ(m.voxelSize(), cache.voxelSize() * double(1 << l));
            EXPECT_EQ(m.clusterCount(), m.voxelCount()) << "a plane is one cluster per voxel";
            for (const Cluster& c : m.clusters())
                for (int k = 0; k < 3; ++k) {
                    EXPECT_NEAR(c.irradiance[kFront][k], front[k], 1e-6f * front[k]) << l;
                    EXPECT_NEAR(c.irradiance[kBack][k], back[k], 1e-6f * back[k]) << l;
                    EXPECT_NEAR(c.normal[k], n0[k], 1e-6f) << l;
                    EXPECT_NEAR(c.weight[kFront], 7.f, 1e-5f);
                    EXPECT_NEAR(c.weight[kBack], 9.f, 1e-5f);
                }
        }
        // Filtered lookups anywhere on the plane, edges included (renormalised, no darkening),
        // at every level and blended between levels.
        FilteredQuery q(cache);
        const Vec3f n = n0;
        for (const Vec3f& p : pointsOnPlane(10.f, h, 400, 0.f, 7)) {
            for (int l = 0; l <= q.levels(); ++l) {
                Vec3f e;
                ASSERT_TRUE(q.trilinear(l, p, n, e)) << p << " level " << l;
                for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], front[k], 1e-5f * front[k]) << p << l;
                ASSERT_TRUE(q.trilinear(l, p, -n, e));
                for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], back[k], 1e-5f * back[k]) << p << l;
            }
            const float footprint = float(cache.voxelSize()) * std::exp2(5.f * (p.x() / 10.f));
            const Vec3f e = q.lookup(p, n, footprint);
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], front[k], 1e-5f * front[k]) << p;
        }
    }
}

// A plane whose two triangles wind opposite ways: fine clusters point up or down, and merging must
// hand a downward member's back to an upward cluster's front. Up-facing light A, down-facing B.
TEST(Mip, OppositeNormalsMergeWithTheirSidesSwapped) {
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(10, 0, 0), glm::vec3(10, 10, 0)},     // +z
                               {glm::vec3(0, 0, 0), glm::vec3(0, 10, 0), glm::vec3(10, 10, 0)}});   // -z
    OctreeCache cache = voxelizeAt(s, 64);
    const Vec3f A(4.f, 2.f, 1.f), B(0.5f, 3.f, 7.f);
    size_t up = 0, down = 0;
    for (Cluster& c : cache.clusters()) {
        const bool faceUp = c.normal.z() > 0.f;
        c.irradiance[kFront] = faceUp ? A : B;
        c.irradiance[kBack] = faceUp ? B : A;
        (faceUp ? up : down)++;
    }
    ASSERT_GT(up, 100u);
    ASSERT_GT(down, 100u);
    buildMipLevels(cache, 5);
    for (int l = 1; l <= 5; ++l)
        for (const Cluster& c : cache.mipLevels()[size_t(l - 1)].clusters()) {
            const bool faceUp = c.normal.z() > 0.f;
            ASSERT_NEAR(std::abs(c.normal.z()), 1.f, 1e-6f);
            for (int k = 0; k < 3; ++k) {
                EXPECT_NEAR(c.irradiance[kFront][k], (faceUp ? A : B)[k], 1e-5f) << l;
                EXPECT_NEAR(c.irradiance[kBack][k], (faceUp ? B : A)[k], 1e-5f) << l;
            }
        }
    FilteredQuery q(cache);
    for (const Vec3f& p : pointsOnPlane(10.f, 0.f, 200, 0.f, 3))
        for (float footprint : {0.f, 0.4f, 1.f, 3.f}) {
            const Vec3f ea = q.lookup(p, Vec3f(0, 0, 1), footprint), eb = q.lookup(p, Vec3f(0, 0, -1), footprint);
            for (int k = 0; k < 3; ++k) {
                EXPECT_NEAR(ea[k], A[k], 1e-5f) << p;
                EXPECT_NEAR(eb[k], B[k], 1e-5f) << p;
            }
        }
}

// The Cornell box at resolution 64 with random irradiance and weights per cluster and side.
OctreeCache cornellWithRandomValues(int resolution, uint32_t seed) {
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = voxelizeAt(s, resolution);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.f, 100.f);
    for (auto& c : cache.clusters())
        for (int side = 0; side < 2; ++side) {
            c.irradiance[side] = Vec3f(u(rng), u(rng), u(rng));
            c.weight[side] = u(rng);
        }
    return cache;
}

Coord parentAt(const Coord& c, int level) {
    auto f = [&](int v) { return int(std::floor(double(v) / double(1 << level))); };
    return Coord(f(c.x()), f(c.y()), f(c.z()));
}

struct Energy {
    double area = 0.0;
    Vec3d both{0.0};  // sum of area * (E_front + E_back): independent of cluster orientation
    Vec3d front{0.0};
};

// Per-voxel sums of @p cache, keyed by the level-@p level voxel containing each voxel.
std::map<Coord, Energy> energyByVoxel(const OctreeCache& cache, int level) {
    std::map<Coord, Energy> out;
    const auto& cl = cache.clusters();
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        Energy& e = out[parentAt(it.getCoord(), level)];
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cl[size_t(i)].next) {
            const Cluster& c = cl[size_t(i)];
            e.area += c.area;
            e.both += double(c.area) * (Vec3d(c.irradiance[kFront]) + Vec3d(c.irradiance[kBack]));
            e.front += double(c.area) * Vec3d(c.irradiance[kFront]);
        }
    }
    return out;
}

// sum(area * E) over every coarse voxel == the sum over the level-0 voxels it covers, and the
// coarse voxels are exactly the parents of the fine ones.
void expectEnergyPreserved(const OctreeCache& cache, bool checkFront) {
    for (int l = 1; l <= cache.mipLevelCount(); ++l) {
        SCOPED_TRACE("level " + std::to_string(l));
        const std::map<Coord, Energy> fine = energyByVoxel(cache, l);
        const std::map<Coord, Energy> coarse = energyByVoxel(cache.mipLevels()[size_t(l - 1)], 0);
        ASSERT_EQ(fine.size(), coarse.size());
        double total = 0.0, totalCoarse = 0.0;
        for (const auto& [c, f] : fine) {
            auto it = coarse.find(c);
            ASSERT_NE(it, coarse.end()) << c;
            const Energy& g = it->second;
            EXPECT_NEAR(g.area, f.area, 1e-5 * f.area + 1e-12) << c;
            for (int k = 0; k < 3; ++k) {
                EXPECT_NEAR(g.both[k], f.both[k], 1e-5 * f.both[k] + 1e-9) << c;
                if (checkFront) {
                    EXPECT_NEAR(g.front[k], f.front[k], 1e-5 * f.front[k] + 1e-9) << c;
                }
            }
            total += f.both[0] + f.both[1] + f.both[2];
            totalCoarse += g.both[0] + g.both[1] + g.both[2];
        }
        EXPECT_NEAR(totalCoarse, total, 1e-6 * total);
        EXPECT_GT(total, 0.0);
    }
}

TEST(Mip, AreaWeightedEnergyIsPreservedInEveryCoarseVoxel) {
    OctreeCache cache = cornellWithRandomValues(64, 3);
    buildMipLevels(cache, 4);
    // Coarse voxels hold several clusters (walls meeting, the rotated boxes): merging by normal
    // is exercised, not only plain averaging.
    EXPECT_GE(cache.mipLevels()[3].maxClustersPerVoxel(), 3);
    expectEnergyPreserved(cache, /*checkFront=*/false);

    // One orientation only (a tilted plane): each side's energy is kept on its own.
    Scene s = planeScene(10.f, 3.7f);
    OctreeCache plane = voxelizeAt(s, 64);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.f, 10.f);
    for (Cluster& c : plane.clusters()) c.irradiance[kFront] = Vec3f(u(rng), u(rng), u(rng));
    buildMipLevels(plane, 5);
    expectEnergyPreserved(plane, /*checkFront=*/true);
}

TEST(Mip, PhotonBakeKeepsItsPowerAndGetsSmootherWithLevel) {
    // A closed box of albedo a, emission Le: irradiance is pi Le / (1 - a) everywhere (W/m^2,
    // one metre per unit). 2e5 photons over 6 walls at resolution 32: level 0 is noisy, coarse
    // levels average ~4^l times more photons, and every level keeps sum(area * E).
    const float a = 0.5f, le = 1.f;
    Scene s = test::makeScene({});
    s.materials[0] = Material{"wall", glm::vec3(a), glm::vec3(le)};
    const glm::vec3 p[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (const auto& f : q) test::addQuad(s, p[f[3]], p[f[2]], p[f[1]], p[f[0]], 0);
    OctreeCache cache = voxelizeAt(s, 32);
    PhotonOptions po;
    po.photons = 200000;
    po.seed = 4;
    bakePhotons(s, cache, po);
    buildMipLevels(cache, 3);
    const double expected = 3.14159265358979 * le / (1 - a);
    auto stats = [&](const OctreeCache& c, double& mean, double& rms) {
        double area = 0, sum = 0, sq = 0;
        for (const Cluster& k : c.clusters()) {
            // Inside the box: the side the walls face (the front).
            const double e = k.irradiance[kFront][0];
            area += k.area;
            sum += k.area * e;
            sq += k.area * (e - expected) * (e - expected);
        }
        mean = sum / area;
        rms = std::sqrt(sq / area) / expected;
    };
    double mean0, rms0;
    stats(cache, mean0, rms0);
    std::printf("level 0: mean %.4f (expected %.4f), relative rms %.4f\n", mean0, expected, rms0);
    EXPECT_NEAR(mean0, expected, 0.02 * expected);
    double prevRms = rms0;
    for (int l = 1; l <= 3; ++l) {
        double mean, rms;
        stats(cache.mipLevels()[size_t(l - 1)], mean, rms);
        std::printf("level %d: mean %.4f, relative rms %.4f\n", l, mean, rms);
        EXPECT_NEAR(mean, mean0, 1e-5 * mean0) << l;  // the same power over the same area
        EXPECT_LT(rms, prevRms) << l;
        prevRms = rms;
    }
    EXPECT_LT(prevRms, 0.5 * rms0);
}

TEST(Mip, LevelGeometry) {
    OctreeCache cache = cornellWithRandomValues(48, 1);
    buildMipLevels(cache, 3);
    for (int l = 1; l <= 3; ++l) {
        const OctreeCache& m = cache.mipLevels()[size_t(l - 1)];
        const double s = cache.voxelSize() * double(1 << l);
        EXPECT_DOUBLE_EQ(m.voxelSize(), s);
        EXPECT_NEAR((m.transform().indexToWorld(Vec3d(0.0)) - mipOrigin(cache, l)).length(), 0.0, 1e-9 * s);
        // Level-l voxel I spans the level-0 voxels 2^l I ... 2^l I + 2^l - 1: its world box is
        // their union.
        const Coord I(3, 5, 7);
        const Vec3d lo = m.transform().indexToWorld(Vec3d(I.x(), I.y(), I.z()) - Vec3d(0.5));
        const Vec3d fineLo = cache.transform().indexToWorld(Vec3d(I.x(), I.y(), I.z()) * double(1 << l) - Vec3d(0.5));
        EXPECT_NEAR((lo - fineLo).length(), 0.0, 1e-9 * s);
        EXPECT_EQ(m.info.resolution, (48 - 1) / (1 << l) + 1);
        EXPECT_EQ(m.info.sceneHash, cache.info.sceneHash);
    }
    buildMipLevels(cache, 0);
    EXPECT_EQ(cache.mipLevelCount(), 0);
    EXPECT_THROW(buildMipLevels(cache, 6), UsageError);  // resolution 48: at most 5
}

// A linear irradiance E(x, y) = a + b x + c y over a plane lying between voxel centre planes
// (the neighbour layer of every trilinear stencil is empty, so the weights are renormalised):
// trilinear lookups reproduce it exactly at level 0 and, away from the plane's edges (where the
// coarse voxels average whole children), at the coarse levels and between levels.
TEST(Mip, TrilinearOfALinearRampIsExact) {
    const float L = 64.f;
    Scene s = planeScene(L, 0.f);
    // A speck below the plane moves the bounding box (and voxel centres) 0.3 voxel down.
    test::addQuad(s, {L + 3, L + 3, -0.3f}, {L + 3.2f, L + 3, -0.3f}, {L + 3.2f, L + 3.2f, -0.3f},
                  {L + 3, L + 3.2f, -0.3f}, 0);
    VoxelizeOptions vo;
    vo.voxelSize = 1.0;
    OctreeCache cache = voxelize(s, vo);
    ASSERT_NEAR(cache.transform().indexToWorld(Vec3d(0.0)).z(), -0.3, 1e-6);
    auto ramp = [](double x, double y) { return Vec3d(2.0 + 0.25 * x + 0.125 * y, 5.0 - 0.0625 * x, 1.0 + 0.03125 * y); };
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const Vec3d c = cache.transform().indexToWorld(it.getCoord());
        Cluster& k = cache.clusters()[size_t(it.getValue())];
        k.irradiance[kFront] = Vec3f(ramp(c.x(), c.y()));
    }
    buildMipLevels(cache, 3);
    FilteredQuery q(cache);
    const Vec3f up(0, 0, 1);
    for (int l = 0; l <= 3; ++l) {
        // Stencils of level l reach 2 level-l voxels from the point; keep them off the edges.
        const float margin = 2.f * float(1 << l) + 1.f;
        for (const Vec3f& p : pointsOnPlane(L, 0.f, 300, margin, 11 + uint64_t(l))) {
            Vec3f e;
            ASSERT_TRUE(q.trilinear(l, p, up, e));
            const Vec3d want = ramp(p.x(), p.y());
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], want[k], 2e-5 * std::abs(want[k])) << p << " level " << l;
            if (l > 0) {  // halfway between levels l - 1 and l: still the ramp
                const Vec3f b = q.lookup(p, up, float(std::exp2(l - 0.5)));
                for (int k = 0; k < 3; ++k) EXPECT_NEAR(b[k], want[k], 2e-5 * std::abs(want[k])) << p;
            }
        }
    }
    // And the test can fail: the nearest voxel's value is not the ramp between centres.
    CacheQuery nearest(cache);
    const Vec3f p(20.5f, 30.25f, 0.f);
    EXPECT_GT(std::abs(nearest.lookup(p, up)[0] - float(ramp(p.x(), p.y())[0])), 0.05f);
}

TEST(Mip, TrilinearAgreesWithTheNearestLookupAtVoxelCentresAndWhereItFindsASurface) {
    OctreeCache cache = cornellWithRandomValues(48, 9);
    CacheQuery nearest(cache);
    FilteredQuery q(cache);
    const auto& xf = cache.transform();
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const Vec3f p(xf.indexToWorld(it.getCoord()));
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cache.clusters()[size_t(i)].next) {
            const Vec3f n = cache.clusters()[size_t(i)].normal;
            Vec3f e;
            ASSERT_TRUE(q.trilinear(0, p, n, e));
            const Vec3f want = nearest.lookup(p, n);
            // The centre can round to a hair off it in float: weight ~1e-6 on a neighbour.
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], want[k], 1e-3f) << p;
        }
    }
    // Random points on the surfaces, both sides: wherever the nearest lookup finds a cluster,
    // trilinear does too (the voxel containing the point weighs >= 1/8).
    Scene s = loadScene(test::cornellScenePath());
    Rng rng(2, 0);
    int found = 0;
    for (int k = 0; k < 5000; ++k) {
        const size_t t = size_t(rng.uniform() * float(s.triangleCount())) % s.triangleCount();
        const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
        const glm::vec3 x = b.x * s.vertex(t, 0) + b.y * s.vertex(t, 1) + b.z * s.vertex(t, 2);
        glm::vec3 n = glm::normalize(glm::vec3(s.geometricNormal(t)));
        if (rng.uniform() < 0.5f) n = -n;
        const Vec3f p(x.x, x.y, x.z), nn(n.x, n.y, n.z);
        Vec3f e;
        const bool has = q.trilinear(0, p, nn, e);
        if (nearest.lookup(p, nn) != Vec3f(0.f)) {
            EXPECT_TRUE(has) << p;
        }
        found += has;
    }
    EXPECT_GT(found, 4900);
}

// @p c without its pieces: the same voxels and clusters, no split clusters.
OctreeCache withoutPieces(const OctreeCache& c) {
    std::vector<Coord> voxels;
    std::vector<size_t> offsets{0};
    std::vector<Cluster> clusters;
    for (auto it = c.indexGrid().tree().cbeginValueOn(); it; ++it) {
        voxels.push_back(it.getCoord());
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = c.clusters()[size_t(i)].next)
            clusters.push_back(c.clusters()[size_t(i)]);
        offsets.push_back(clusters.size());
    }
    OctreeCache out(c.voxelSize(), c.transform().indexToWorld(Vec3d(0.0)));
    out.assign(voxels, offsets, clusters);
    out.info = c.info;
    return out;
}

TEST(Mip, QuadrilinearBlendsTheTwoNearestLevels) {
    // Without pieces: the Cornell box's split clusters (lamp, block feet) send lookups whose
    // coarse stencils cover them to finer levels (filtered_query.h, "Pieces"; checked below).
    OctreeCache cache = withoutPieces(cornellWithRandomValues(64, 4));
    ASSERT_TRUE(cache.pieces().empty());
    buildMipLevels(cache, 4);
    FilteredQuery q(cache);
    const float s = float(cache.voxelSize());
    Scene scene = loadScene(test::cornellScenePath());
    Rng rng(8, 0);
    int blended = 0;
    for (int k = 0; k < 500; ++k) {
        const size_t t = size_t(rng.uniform() * float(scene.triangleCount())) % scene.triangleCount();
        const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
        const glm::vec3 x = b.x * scene.vertex(t, 0) + b.y * scene.vertex(t, 1) + b.z * scene.vertex(t, 2);
        const glm::vec3 n = glm::normalize(glm::vec3(scene.geometricNormal(t)));
        const Vec3f p(x.x, x.y, x.z), nn(n.x, n.y, n.z);
        Vec3f e1, e2;
        if (!q.trilinear(1, p, nn, e1) || !q.trilinear(2, p, nn, e2)) continue;
        const Vec3f e = q.lookup(p, nn, s * std::exp2(1.25f));  // level 1.25
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], 0.75f * e1[c] + 0.25f * e2[c], 1e-4f * (1.f + e[c]));
        // Footprints beyond the coarsest level read level 4 alone, below level 0 read level 0.
        Vec3f e4, e0;
        q.trilinear(4, p, nn, e4);
        q.trilinear(0, p, nn, e0);
        EXPECT_EQ(q.lookup(p, nn, s * 1000.f), e4);
        EXPECT_EQ(q.lookup(p, nn, s * 0.25f), e0);
        ++blended;
    }
    EXPECT_GT(blended, 400);
}

TEST(Mip, CoarseStencilsOverSplitClustersReadAFinerLevel) {
    // With its pieces, a footprint beyond the coarsest level reads level 4 where its stencil
    // covers no split voxel, else the coarsest level below whose stencil covers none (level 0
    // keeps the pieces apart): always one level's trilinear answer, never a blend, and for some
    // points (those near the lamp and the blocks' feet) not level 4's.
    // The same in the cluster-order layout (no leaf table), whose voxel ids differ.
    OctreeCache cache = cornellWithRandomValues(64, 4);
    ASSERT_FALSE(cache.pieces().empty());
    buildMipLevels(cache, 4);
    FilteredQuery q(cache);
    const size_t saved = LeafTable::maxEntries;
    LeafTable::maxEntries = 0;
    OctreeCache fallback = cornellWithRandomValues(64, 4);
    buildMipLevels(fallback, 4);
    LeafTable::maxEntries = saved;
    ASSERT_FALSE(fallback.leafTable().valid);
    ASSERT_FALSE(fallback.mipLevels()[0].leafTable().valid);
    FilteredQuery qf(fallback);
    Scene scene = loadScene(test::cornellScenePath());
    Rng rng(8, 0);
    int finer = 0, total = 0;
    for (int k = 0; k < 500; ++k) {
        const size_t t = size_t(rng.uniform() * float(scene.triangleCount())) % scene.triangleCount();
        const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
        const glm::vec3 x = b.x * scene.vertex(t, 0) + b.y * scene.vertex(t, 1) + b.z * scene.vertex(t, 2);
        const glm::vec3 n = glm::normalize(glm::vec3(scene.geometricNormal(t)));
        const Vec3f p(x.x, x.y, x.z), nn(n.x, n.y, n.z);
        Vec3f e4;
        if (!q.trilinear(4, p, nn, e4)) continue;
        const Vec3f e = q.lookup(p, nn, float(cache.voxelSize()) * 1000.f);
        EXPECT_EQ(qf.lookup(p, nn, float(cache.voxelSize()) * 1000.f), e);
        int level = -1;
        for (int l = 4; l >= 0 && level < 0; --l) {
            Vec3f el;
            if (q.trilinear(l, p, nn, el) && el == e) level = l;
        }
        EXPECT_GE(level, 0) << "not one level's answer at " << p;
        finer += level >= 0 && level < 4;
        ++total;
    }
    std::printf("%d of %d lookups read a level finer than 4\n", finer, total);
    EXPECT_GT(total, 400);
    EXPECT_GT(finer, 0);
    EXPECT_LT(finer, total);
}

TEST(Mip, LevelSelectionFollowsTheFootprint) {
    OctreeCache cache = cornellWithRandomValues(64, 2);
    buildMipLevels(cache, 5);
    const float s = float(cache.voxelSize());
    FilteredQuery q(cache);
    for (int l = 0; l <= 5; ++l) EXPECT_NEAR(q.levelOf(s * float(1 << l)), float(l), 1e-5f) << l;
    EXPECT_NEAR(q.levelOf(s * std::sqrt(2.f)), 0.5f, 1e-5f);
    EXPECT_EQ(q.levelOf(s * 0.1f), 0.f);
    EXPECT_EQ(q.levelOf(s * 1e6f), 5.f);
    EXPECT_EQ(q.levelOf(0.f), 0.f);
    EXPECT_EQ(q.levelOf(-1.f), 0.f);
    EXPECT_EQ(q.levelOf(std::nanf("")), 0.f);
    FilteredQuery biased(cache, 1.5f);
    EXPECT_NEAR(biased.levelOf(s), 1.5f, 1e-5f);
    FilteredQuery sharper(cache, -1.f);
    EXPECT_NEAR(sharper.levelOf(s * 8.f), 2.f, 1e-5f);

    // Gather-ray footprints: d sqrt(pi / (N cos theta)), monotone in the distance, and the level
    // chosen from them never decreases with distance and rises by one per doubling.
    EXPECT_NEAR(gatherFootprint(100.f, 1.f, 64), 100.f * std::sqrt(3.14159265f / 64.f), 1e-3f);
    EXPECT_NEAR(gatherFootprint(100.f, 0.25f, 64), 200.f * std::sqrt(3.14159265f / 64.f), 1e-3f);
    EXPECT_EQ(gatherFootprint(100.f, 0.f, 64), gatherFootprint(100.f, kMinFootprintCosine, 64));
    for (float cosTheta : {1.f, 0.5f, 0.05f}) {
        float prev = -1.f;
        for (float d = 0.f; d < 2000.f; d += 0.37f) {
            const float lod = q.levelOf(gatherFootprint(d, cosTheta, 64));
            EXPECT_GE(lod, prev) << d;
            prev = lod;
        }
        EXPECT_EQ(prev, 5.f);
    }
    const float d0 = 3.f * s / gatherFootprint(1.f, 1.f, 64);  // footprint 3 voxels: level log2(3)
    EXPECT_NEAR(q.levelOf(gatherFootprint(2 * d0, 1.f, 64)) - q.levelOf(gatherFootprint(d0, 1.f, 64)), 1.f, 1e-4f);
}

TEST(Mip, FilterNames) {
    EXPECT_EQ(parseCacheFilter("nearest"), CacheFilter::Nearest);
    EXPECT_EQ(parseCacheFilter("trilinear"), CacheFilter::Trilinear);
    EXPECT_EQ(parseCacheFilter("mip"), CacheFilter::Mip);
    try {
        parseCacheFilter("bilinear");
        FAIL() << "expected UsageError";
    } catch (const UsageError& e) {
        EXPECT_EQ(std::string(e.what()), "filter: unknown filter 'bilinear' (use nearest, trilinear or mip)");
    }
    EXPECT_STREQ(cacheFilterName(CacheFilter::Mip), "mip");
}

TEST(Mip, SameLevelsAtOneAndTwoThreads) {
    auto build = [](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        OctreeCache cache = cornellWithRandomValues(64, 6);
        buildMipLevels(cache, 4);
        return cache;
    };
    EXPECT_TRUE(build(1) == build(2));
}

}  // namespace
}  // namespace vdb_bake
