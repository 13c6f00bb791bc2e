#include "vdb_bake/voxelize/tri_box.h"

#include <gtest/gtest.h>

#include <random>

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

TEST(TriBox, CertifiedCrossingProvesAnIntersection) {
    // Through the box centre, q at the centre: proven; the other axes and a q outside the
    // triangle prove nothing (the test is sufficient only, never a "no").
    const double tri[3][3] = {{-1, -1, 0.5}, {3, -1, 0.5}, {-1, 3, 0.5}};
    const double centre[3] = {0.5, 0.5, 0.5};
    EXPECT_TRUE(triangleCrossesBoxCertified(tri, kLo, kHi, centre, 2));
    const double outside[3] = {0.99, 0.99, 0.5};
    const double small[3][3] = {{0, 0, 0.5}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    EXPECT_FALSE(triangleCrossesBoxCertified(small, kLo, kHi, outside, 2));
    // In a face plane (the segment's end on the plane): not certain, CGAL decides.
    const double face[3][3] = {{-1, -1, 1}, {3, -1, 1}, {-1, 3, 1}};
    EXPECT_FALSE(triangleCrossesBoxCertified(face, kLo, kHi, centre, 2));
    EXPECT_TRUE(triangleIntersectsBox(face, kLo, kHi));
}

TEST(TriBox, CertifiedCrossingNeverDisagreesWithCgal) {
    // Random triangles near the unit box, many grazing it (vertices snapped to the box's
    // planes and edges), q random in the box's (u, v) footprint: wherever the certified test
    // says true, the exact CGAL test must say true. It must also prove a good share.
    std::mt19937_64 rng(21);
    std::uniform_real_distribution<double> coord(-0.5, 1.5), unit(0.0, 1.0);
    std::uniform_int_distribution<int> pick(0, 5);
    const double snaps[] = {0.0, 1.0};
    int proven = 0, intersecting = 0;
    for (int i = 0; i < 200000; ++i) {
        double tri[3][3];
        for (auto& v : tri)
            for (double& x : v) {
                x = coord(rng);
                if (pick(rng) == 0) x = snaps[pick(rng) % 2];
                if (pick(rng) == 0) x += (unit(rng) - 0.5) * 1e-12;
            }
        const int d = pick(rng) % 3;
        double q[3] = {unit(rng), unit(rng), unit(rng)};
        if (pick(rng) == 0) q[(d + 1) % 3] = snaps[pick(rng) % 2];
        const bool exact = triangleIntersectsBox(tri, kLo, kHi);
        const bool certified = triangleCrossesBoxCertified(tri, kLo, kHi, q, d);
        intersecting += exact;
        proven += certified;
        if (certified) {
            ASSERT_TRUE(exact) << "case " << i;
        }
    }
    EXPECT_GT(proven, intersecting / 10) << proven << " proven of " << intersecting;
}

}  // namespace
}  // namespace vdb_bake
