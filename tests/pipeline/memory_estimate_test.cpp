// Memory estimates: the voxel count predicted from the surface area matches voxelization, and
// the cache-file estimate reads the counts stored by saveCache.
#include "vdb_bake/pipeline/memory_estimate.h"

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/scene/import.h"

namespace vdb_bake {
namespace {

TEST(MemoryEstimate, CornellVoxelCountWithin25Percent) {
    const Scene s = loadScene(test::cornellScenePath());
    for (int res : {48, 128}) {
        VoxelizeOptions o;
        o.resolution = res;
        const MemoryEstimate e = estimateBakeMemory(s, o);
        const OctreeCache c = voxelize(s, o);
        EXPECT_NEAR(double(e.voxels), double(c.voxelCount()), 0.25 * double(c.voxelCount())) << res;
        EXPECT_NEAR(double(e.clusters), double(c.clusterCount()), 0.25 * double(c.clusterCount())) << res;
        EXPECT_GE(e.bytes, e.voxels * (kPeakBytesPerVoxel + kPeakBytesPerCluster));
    }
}

TEST(MemoryEstimate, ObliquePlaneCrossesL1NormOverVoxelArea) {
    // A rectangle with unit normal (1,-1,0)/sqrt2 and area 2*sqrt2 at voxel size 0.05, off the
    // voxel lattice (a plane through voxel edges touches more voxels by the closed-box rule).
    Scene s = test::makeScene({});
    test::addQuad(s, {0, 0.0137f, 0}, {2, 2.0137f, 0}, {2, 2.0137f, 1}, {0, 0.0137f, 1}, 0);
    test::addQuad(s, {-1, 0, 0}, {-1, 0, 0.0001f}, {-1, 0.0001f, 0.0001f}, {-1, 0.0001f, 0}, 0);  // sets the bbox min
    VoxelizeOptions o;
    o.voxelSize = 0.05;
    const MemoryEstimate e = estimateBakeMemory(s, o);
    const double expected = 2 * std::sqrt(2.0) * std::sqrt(2.0) / (0.05 * 0.05);  // A |n|_1 / s^2
    const OctreeCache c = voxelize(s, o);
    EXPECT_NEAR(double(e.voxels), expected, 6.0);  // + one border voxel per triangle
    EXPECT_NEAR(double(e.voxels), double(c.voxelCount()), 0.25 * double(c.voxelCount())) << c.voxelCount();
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
    for (const OctreeCache& m : c.mipLevels()) voxels += m.voxelCount(), clusters += m.clusterCount();
    EXPECT_NEAR(double(with.voxels - without.voxels), double(voxels), 0.25 * double(voxels));
    EXPECT_NEAR(double(with.clusters - without.clusters), double(clusters), 0.25 * double(clusters));
    EXPECT_GT(with.bytes, without.bytes);
    test::TempDir dir;
    saveCache(c, dir.path("m.vdb"));
    const MemoryEstimate load = estimateCacheLoadMemory(dir.path("m.vdb"));
    EXPECT_EQ(load.voxels, c.voxelCount() + voxels);
    EXPECT_EQ(load.clusters, c.clusterCount() + clusters);
}

}  // namespace
}  // namespace vdb_bake
