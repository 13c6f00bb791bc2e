#include "vdb_bake/voxelize/tri_box.h"

#include <gtest/gtest.h>

namespace vdb_bake {
namespace {

const double kLo[3] = {0, 0, 0};
const double kHi[3] = {1, 1, 1};

TEST(TriBox, TriangleThroughBoxIntersects) {
    const double tri[3][3] = {{-1, 0.5, -1}, {2, 0.5, -1}, {0.5, 0.5, 2}};
    EXPECT_TRUE(triangleIntersectsBox(tri, kLo, kHi));
}

TEST(TriBox, TouchingAFaceCounts) {
    // Triangle lying in the plane x = 1, the box's max-x face.
    const double tri[3][3] = {{1, 0.2, 0.2}, {1, 0.8, 0.2}, {1, 0.5, 0.8}};
    EXPECT_TRUE(triangleIntersectsBox(tri, kLo, kHi));
    // The same triangle moved just off the face does not.
    const double off[3][3] = {{1 + 1e-12, 0.2, 0.2}, {1 + 1e-12, 0.8, 0.2}, {1 + 1e-12, 0.5, 0.8}};
    EXPECT_FALSE(triangleIntersectsBox(off, kLo, kHi));
}

TEST(TriBox, TouchingAnEdgeCounts) {
    // A triangle whose vertex lies on the box edge x = 1, y = 1, reaching away from the box.
    const double tri[3][3] = {{1, 1, 0.5}, {2, 1.5, 0.5}, {1.5, 2, 0.5}};
    EXPECT_TRUE(triangleIntersectsBox(tri, kLo, kHi));
    const double off[3][3] = {{1 + 1e-9, 1, 0.5}, {2, 1.5, 0.5}, {1.5, 2, 0.5}};
    EXPECT_FALSE(triangleIntersectsBox(off, kLo, kHi));
}

TEST(TriBox, TouchingACornerCounts) {
    const double tri[3][3] = {{1, 1, 1}, {2, 1, 1.5}, {1.5, 2, 2}};
    EXPECT_TRUE(triangleIntersectsBox(tri, kLo, kHi));
    const double off[3][3] = {{1, 1, 1 + 1e-9}, {2, 1, 1.5}, {1.5, 2, 2}};
    EXPECT_FALSE(triangleIntersectsBox(off, kLo, kHi));
}

TEST(TriBox, EdgeCrossingBoxWithoutVertexInside) {
    // Large triangle whose plane cuts the box diagonally; no vertex is inside the box.
    const double tri[3][3] = {{-10, -10, 1.4}, {10, -10, 1.4}, {0, 10, -0.6}};
    EXPECT_TRUE(triangleIntersectsBox(tri, kLo, kHi));
    const double far[3][3] = {{-10, -10, 5}, {10, -10, 5}, {0, 10, 3}};
    EXPECT_FALSE(triangleIntersectsBox(far, kLo, kHi));
}

TEST(TriBox, Degenerate) {
    const double line[3][3] = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
    const double tri[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    EXPECT_TRUE(triangleIsDegenerate(line));
    EXPECT_FALSE(triangleIsDegenerate(tri));
}

}  // namespace
}  // namespace vdb_bake
