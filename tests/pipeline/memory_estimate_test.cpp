// Memory estimates: the counts predicted from the surface (voxels, clusters, 8^3 leaves) match
// voxelization, the cache-file estimate reads the counts stored by saveCache, the pilot photons
// predict the bake's hits, and the terms that scale with threads and the photon dump are there.
// The estimate against measured peak memory is tests/integration/memory_limit_test.cpp.
#include "vdb_bake/pipeline/memory_estimate.h"

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/vdbio/cache_io.h"

namespace vdb_bake {
namespace {

TEST(MemoryEstimate, CornellCountsWithin10Percent) {
    const Scene s = loadScene(test::cornellScenePath());
    for (int res : {48, 128, 256}) {
        VoxelizeOptions o;
        o.resolution = res;
        const MemoryEstimate e = estimateBakeMemory(s, o);
        const OctreeCache c = voxelize(s, o);
        EXPECT_NEAR(double(e.voxels), double(c.voxelCount()), 0.10 * double(c.voxelCount())) << res;
        EXPECT_NEAR(double(e.clusters), double(c.clusterCount()), 0.10 * double(c.clusterCount()))
            << res;
        // The area rule counts the leaves along the room's edges once for each wall that meets
        // there: high by 32 % at resolution 48 (4^3 leaves of 6 walls), 5 % at 256.
        const double leaves = double(c.indexGrid().tree().leafCount());
        EXPECT_GE(double(e.leaves), leaves) << res;
        EXPECT_LE(double(e.leaves), 1.35 * leaves) << res;
        EXPECT_GT(e.bytes, c.memoryBytes()) << res;  // it holds the cache it builds, at least
    }
}

TEST(MemoryEstimate, ObliquePlaneCrossesL1NormOverVoxelArea) {
    // A rectangle with unit normal (1,-1,0)/sqrt2 and area 2*sqrt2 at voxel size 0.05, off the
    // voxel lattice (a plane through voxel edges touches more voxels by the closed-box rule).
    Scene s = test::makeScene({});
    test::addQuad(s, {0, 0.0137f, 0}, {2, 2.0137f, 0}, {2, 2.0137f, 1}, {0, 0.0137f, 1}, 0);
    test::addQuad(s, {-1, 0, 0}, {-1, 0, 0.0001f}, {-1, 0.0001f, 0.0001f}, {-1, 0.0001f, 0},
                  0);  // sets the bbox min
    VoxelizeOptions o;
    o.voxelSize = 0.05;
    const MemoryEstimate e = estimateBakeMemory(s, o);
    const double expected = 2 * std::sqrt(2.0) * std::sqrt(2.0) / (0.05 * 0.05);  // A |n|_1 / s^2
    const OctreeCache c = voxelize(s, o);
    EXPECT_NEAR(double(e.voxels), expected, 10.0);  // + one voxel per open edge (8)
    EXPECT_NEAR(double(e.voxels), double(c.voxelCount()), 0.25 * double(c.voxelCount()))
        << c.voxelCount();
}

TEST(MemoryEstimate, FinelyTessellatedSphereCountsItsArea) {
    // A closed UV sphere of radius 1 in 128 x 64 facets (16256 triangles) at voxel size 0.05:
    // about 4 pi r^2 * 3/2 (the mean |n|_1 over a sphere) / s^2 = 7540 voxels. A border voxel
    // per triangle would triple that; a smooth closed mesh has no open or sharp edge to add.
    const int nu = 128, nv = 64;
    auto p = [&](int i, int j) {
        if (j == 0 || j == nv)
            return glm::vec3(0.f, j == 0 ? 1.f : -1.f, 0.f);  // one vertex per pole
        const double th = kPi * j / nv, ph = 2.0 * kPi * (i % nu) / nu;
        return glm::vec3(float(std::sin(th) * std::cos(ph)), float(std::cos(th)),
                         float(std::sin(th) * std::sin(ph)));
    };
    std::vector<std::array<glm::vec3, 3>> tris;
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            if (j > 0) tris.push_back({p(i, j), p(i + 1, j), p(i + 1, j + 1)});
            if (j < nv - 1) tris.push_back({p(i, j), p(i + 1, j + 1), p(i, j + 1)});
        }
    const Scene s = test::makeScene(tris);
    VoxelizeOptions o;
    o.voxelSize = 0.05;
    const MemoryEstimate e = estimateBakeMemory(s, o);
    const OctreeCache c = voxelize(s, o);
    EXPECT_NEAR(double(e.voxels), 4.0 * kPi * 1.5 / (0.05 * 0.05), 0.02 * double(e.voxels));
    EXPECT_NEAR(double(e.voxels), double(c.voxelCount()), 0.10 * double(c.voxelCount()))
        << c.voxelCount();
    EXPECT_NEAR(double(e.clusters), double(c.clusterCount()), 0.10 * double(c.clusterCount()));
}

TEST(MemoryEstimate, CacheFileCountsFromGridStatistics) {
    test::TempDir dir;
    const Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions o;
    o.resolution = 32;
    const OctreeCache c = voxelize(s, o);
    saveCache(c, dir.path("c.vdb"));
    const MemoryEstimate e = estimateCacheLoadMemory(dir.path("c.vdb"));
    EXPECT_EQ(e.voxels, c.voxelCount());
    EXPECT_EQ(e.clusters, c.clusterCount());
    EXPECT_GT(e.bytes, c.memoryBytes());
    // A render adds the query table and its image (which may reuse the memory of the file's
    // grids, freed by then, but not more than that).
    const MemoryEstimate render =
        estimateCacheLoadMemory(dir.path("c.vdb"), true, false, 256u << 20);
    EXPECT_GT(render.bytes, e.bytes);
    EXPECT_GT(render.bytes, 256u << 20);
    // Not a VDB: no estimate, loadCache reports the file.
    EXPECT_EQ(estimateCacheLoadMemory(dir.write("t.vdb", "text")).bytes, 0u);
}

// MIP levels (bake --mip-levels): the voxels and clusters they add, predicted and read back.
TEST(MemoryEstimate, MipLevelsWithin25Percent) {
    const Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions o;
    o.resolution = 128;
    const MemoryEstimate without = estimateBakeMemory(s, o), with = estimateBakeMemory(s, o, 6);
    OctreeCache c = voxelize(s, o);
    buildMipLevels(c, 6);
    size_t voxels = 0, clusters = 0;
    for (const OctreeCache& m : c.mipLevels())
        voxels += m.voxelCount(), clusters += m.clusterCount();
    EXPECT_NEAR(double(with.voxels - without.voxels), double(voxels), 0.25 * double(voxels));
    EXPECT_NEAR(double(with.clusters - without.clusters), double(clusters),
                0.25 * double(clusters));
    EXPECT_GT(with.bytes, without.bytes);
    test::TempDir dir;
    saveCache(c, dir.path("m.vdb"));
    const MemoryEstimate load = estimateCacheLoadMemory(dir.path("m.vdb"));
    EXPECT_EQ(load.voxels, c.voxelCount() + voxels);
    EXPECT_EQ(load.clusters, c.clusterCount() + clusters);
}

// The pilot photons are the bake's first photons: exact for a short bake, and within the
// pilot's statistics (4096 photons, mean + 2 standard errors) for a long one.
TEST(MemoryEstimate, PilotPhotonsPredictTheHits) {
    const Scene s = loadScene(test::cornellScenePath());
    const EmbreeScene rt(s);
    const LightSet lights(s);
    PhotonOptions po;
    po.photons = 3000;
    EXPECT_EQ(expectedPhotonHits(rt, lights, po), double(collectPhotons(rt, lights, po).size()));
    po.photons = 100000;
    const double hits = double(collectPhotons(rt, lights, po).size());
    const double predicted = expectedPhotonHits(rt, lights, po);
    EXPECT_GE(predicted, 0.97 * hits);
    EXPECT_LE(predicted, 1.07 * hits);
}

// Every splat thread holds an accumulator of 64 bytes per cluster (and a hit buffer).
TEST(MemoryEstimate, AccumulatorsScaleWithThreadsAndClusters) {
    const Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions o;
    o.resolution = 128;
    OctreeWork w;
    w.photons = 1000000;
    w.photonHits = 1.9e6;
    w.save = false;
    w.threads = 1;
    const MemoryEstimate one = estimateBakeMemory(s, o, 0, w);
    w.threads = 5;
    const MemoryEstimate five = estimateBakeMemory(s, o, 0, w);
    EXPECT_GE(five.bytes, one.bytes + 4 * 64 * one.clusters);
}

// The dump is held at its bound: the limit, or the most hits the photons can make (max depth
// each), whichever is lower; twice (the kept hits and their sorted copy) and as point grids.
TEST(MemoryEstimate, PhotonDumpTerm) {
    const Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions o;
    o.resolution = 64;
    OctreeWork w;
    w.photons = 1000000;
    w.photonHits = 1.9e6;
    w.maxDepth = 2;
    const MemoryEstimate none = estimateBakeMemory(s, o, 0, w);
    EXPECT_EQ(none.dumpBytes, 0u);
    w.dumpLimit = 1000000;
    const MemoryEstimate million = estimateBakeMemory(s, o, 0, w);
    EXPECT_GE(million.dumpBytes, uint64_t(1000000 * 2 * sizeof(DumpedHit)));
    w.dumpLimit = 1000000000;  // more than 2 hits per photon: the photons decide
    const MemoryEstimate all = estimateBakeMemory(s, o, 0, w);
    EXPECT_GT(all.dumpBytes, million.dumpBytes);
    w.dumpLimit = 2000000;
    EXPECT_EQ(estimateBakeMemory(s, o, 0, w).dumpBytes, all.dumpBytes);
}

}  // namespace
}  // namespace vdb_bake
