// The counts predicted from the surface (voxel_prediction.h) on shapes whose answer is known:
// an open quad (area rule plus its open edges), a closed box (creases along its edges, three
// orientations at its corners), and the bytes of the prediction's own arrays. Their agreement
// with voxelize() on the Cornell box and on spheres is tests/pipeline/memory_estimate_test.cpp.
#include "vdb_bake/voxelize/voxel_prediction.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace vdb_bake {
namespace {

GridSpec gridOf(const Scene& s, double voxelSize) {
    VoxelizeOptions o;
    o.voxelSize = voxelSize;
    return chooseGrid(s.bounds(), o);
}

TEST(VoxelPrediction, OpenQuadIsAreaRulePlusItsOpenEdges) {
    // A 1 x 1 square in z = 0.0137 (off the voxel lattice): |n|_1 = 1, four open edges (the
    // diagonal is shared and flat).
    Scene s = test::makeScene({});
    test::addQuad(s, {0, 0, 0.0137f}, {1, 0, 0.0137f}, {1, 1, 0.0137f}, {0, 1, 0.0137f}, 0);
    const GridSpec grid = gridOf(s, 0.05);
    const SurfaceTerms t = surfaceTerms(s, grid);
    EXPECT_NEAR(t.areaL1, 1.0, 1e-6);
    EXPECT_EQ(t.creaseEdges, 4.0);
    EXPECT_NEAR(t.creaseL1, 4.0, 1e-6);
    const LevelPrediction p = predictLevel(t, 0.05, 0);
    EXPECT_NEAR(p.voxels, 1.0 / (0.05 * 0.05) + 4.0, 1e-6);
    // Open edges count as creases: a second cluster in every voxel along them.
    EXPECT_NEAR(p.clusters, p.voxels + 4.0 / 0.05 + 4.0, 1e-6);
    ASSERT_EQ(p.layers.size(), 2u);  // every voxel, the edge voxels; no corner of 3 orientations
    EXPECT_LE(p.nodes.leaves, p.voxels);
    EXPECT_LE(p.nodes.n4, p.nodes.leaves);
}

TEST(VoxelPrediction, ClosedBoxHasCreasesAndThreeOrientationCorners) {
    Scene s = test::makeScene({});
    auto v = [](int x, int y, int z) { return glm::vec3(float(x), float(y), float(z)); };
    test::addQuad(s, v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0), 0);  // z = 0
    test::addQuad(s, v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1), 0);  // z = 1
    test::addQuad(s, v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1), 0);  // y = 0
    test::addQuad(s, v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0), 0);  // y = 1
    test::addQuad(s, v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0), 0);  // x = 0
    test::addQuad(s, v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1), 0);  // x = 1
    const GridSpec grid = gridOf(s, 0.1);
    const SurfaceTerms t = surfaceTerms(s, grid);
    EXPECT_NEAR(t.areaL1, 6.0, 1e-6);
    EXPECT_EQ(t.creaseEdges, 12.0);  // the 12 edges bend by 90 degrees; the diagonals are flat
    EXPECT_NEAR(t.creaseL1, 12.0, 1e-6);
    const LevelPrediction p = predictLevel(t, 0.1, 0);
    // The bounding box caps the area rule: 11^3 voxel centres from 0 to 1.
    EXPECT_LE(p.voxels, 11.0 * 11.0 * 11.0);
    EXPECT_NEAR(p.voxels, 6.0 / (0.1 * 0.1) + 12.0, 1e-6);
    // The 8 corners meet three orientations: a third cluster layer of 8 voxels.
    ASSERT_EQ(p.layers.size(), 3u);
    EXPECT_EQ(p.layers[2].leaves, 8.0);
}

TEST(VoxelPrediction, ArrayBytesAreThoseOfItsArrays) {
    Scene s = test::makeScene({});
    test::addQuad(s, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, 0);
    const std::vector<double> b = surfaceTermsArrayBytes(s);
    // Unit normals (dvec3 per triangle), the weld's order and map (uint32 per vertex), the edges
    // (3 uint32 per triangle side) and the corners (uint64 code + uint32 triangle, padded).
    EXPECT_EQ(b, (std::vector<double>{2 * 24.0, 4 * 4.0, 4 * 4.0, 6 * 12.0, 6 * 16.0}));
}

}  // namespace
}  // namespace vdb_bake
