#include "vdb_bake/voxelize/pieces.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using test::addQuad;

// One voxel [0, 1]^3 as a closed box.
const double kLo[3] = {0, 0, 0}, kHi[3] = {1, 1, 1};

PieceTriangle tri(glm::dvec3 a, glm::dvec3 b, glm::dvec3 c, uint32_t cluster) {
    PieceTriangle t;
    t.v[0] = a;
    t.v[1] = b;
    t.v[2] = c;
    t.normal = glm::normalize(glm::cross(b - a, c - a));
    t.cluster = cluster;
    t.albedo = glm::dvec3(0.5);
    return t;
}

// A floor y = 0.2 across the voxel (two triangles, cluster 0) and a wall x = 0.3 standing on it
// (cluster 1), reaching below the floor too.
std::vector<PieceTriangle> floorAndWall(double wallBottom) {
    return {tri({-1, 0.2, -1}, {-1, 0.2, 2}, {2, 0.2, 2}, 0), tri({-1, 0.2, -1}, {2, 0.2, 2}, {2, 0.2, -1}, 0),
            tri({0.3, wallBottom, -1}, {0.3, 2, -1}, {0.3, 2, 2}, 1),
            tri({0.3, wallBottom, -1}, {0.3, 2, 2}, {0.3, wallBottom, 2}, 1)};
}

TEST(Pieces, AWallStandingOnTheFloorSplitsItInTwo) {
    const auto split = splitVoxelClusters(floorAndWall(0.2), 2, kLo, kHi);
    ASSERT_EQ(split.size(), 2u);
    ASSERT_EQ(split[0].planes.size(), 1u);
    ASSERT_EQ(split[0].pieces.size(), 2u);
    double total = 0.0;
    for (const VoxelPiece& p : split[0].pieces) {
        total += p.area;
        // x < 0.3 holds 0.3 of the floor's unit area, x > 0.3 the rest; each point lies on its piece.
        const bool right = p.point.x > 0.3;
        EXPECT_NEAR(p.area, right ? 0.7 : 0.3, 1e-12);
        EXPECT_NEAR(p.point.y, 0.2, 1e-12);
        EXPECT_EQ(p.mask != 0, glm::dot(glm::dvec3(split[0].planes[0]), p.point) > split[0].planes[0].w);
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
    // The wall rises from the floor: the floor's plane leaves all of it on one side, no split.
    EXPECT_EQ(split[1].pieces.size(), 1u);
    // A wall crossing the floor (reaching below it too) is cut by the floor as well.
    const auto cross = splitVoxelClusters(floorAndWall(-0.5), 2, kLo, kHi);
    EXPECT_EQ(cross[0].pieces.size(), 2u);
    EXPECT_EQ(cross[1].pieces.size(), 2u);
}

TEST(Pieces, AWallAboveTheFloorOrAtItsEdgeSplitsNothing) {
    // Hanging 0.05 voxel above the floor: light passes under it.
    auto s = splitVoxelClusters(floorAndWall(0.25), 2, kLo, kHi);
    EXPECT_EQ(s[0].pieces.size(), 1u);
    EXPECT_TRUE(s[0].planes.empty());
    // An L corner: the floor ends at the wall (x <= 0.3), the wall rises from the floor's edge.
    const std::vector<PieceTriangle> corner = {
        tri({-1, 0.2, -1}, {-1, 0.2, 2}, {0.3, 0.2, 2}, 0), tri({-1, 0.2, -1}, {0.3, 0.2, 2}, {0.3, 0.2, -1}, 0),
        tri({0.3, 0.2, -1}, {0.3, 2, -1}, {0.3, 2, 2}, 1), tri({0.3, 0.2, -1}, {0.3, 2, 2}, {0.3, 0.2, 2}, 1)};
    s = splitVoxelClusters(corner, 2, kLo, kHi);
    EXPECT_EQ(s[0].pieces.size(), 1u);
    EXPECT_EQ(s[1].pieces.size(), 1u);
    EXPECT_NEAR(s[0].pieces[0].area, 0.3, 1e-12);
}

TEST(Pieces, ParallelLayersSplitAtTheirMidPlaneAndAlongTheirOutline) {
    // A lamp 0.05 voxel under a ceiling, and the ceiling: one cluster, two layers. The lamp
    // covers the voxel from x = 0.3 on: its edge x = 0.3 (perpendicular to the layers) also cuts
    // the ceiling into the part the lamp covers and the open part; the lamp's other edges and
    // its diagonal lie outside the voxel or inside the lamp and cut nothing.
    const std::vector<PieceTriangle> t = {
        tri({-1, 0.6, -1}, {2, 0.6, -1}, {2, 0.6, 2}, 0), tri({-1, 0.6, -1}, {2, 0.6, 2}, {-1, 0.6, 2}, 0),
        tri({0.3, 0.55, -1}, {2, 0.55, -1}, {2, 0.55, 2}, 0),
        tri({0.3, 0.55, -1}, {2, 0.55, 2}, {0.3, 0.55, 2}, 0)};
    const auto s = splitVoxelClusters(t, 1, kLo, kHi);
    ASSERT_EQ(s[0].planes.size(), 2u);
    EXPECT_NEAR(std::abs(s[0].planes[0].y), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(s[0].planes[0].w), 0.575, 1e-12);
    EXPECT_NEAR(std::abs(s[0].planes[1].x), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(s[0].planes[1].w), 0.3, 1e-12);
    ASSERT_EQ(s[0].pieces.size(), 3u);
    double lamp = 0.0, covered = 0.0, open = 0.0;
    for (const VoxelPiece& p : s[0].pieces) {
        if (p.point.y < 0.575) lamp += p.area;
        else if (p.point.x > 0.3) covered += p.area;
        else open += p.area;
    }
    EXPECT_NEAR(lamp, 0.7, 1e-12);
    EXPECT_NEAR(covered, 0.7, 1e-12);
    EXPECT_NEAR(open, 0.3, 1e-12);
    // A lamp inside the voxel: its four edges cut the ceiling too; the covered ceiling is the
    // lamp's own square, and all pieces add up to the two layers' areas.
    const std::vector<PieceTriangle> inner = {
        t[0], t[1], tri({0.2, 0.55, 0.2}, {0.8, 0.55, 0.2}, {0.8, 0.55, 0.8}, 0),
        tri({0.2, 0.55, 0.2}, {0.8, 0.55, 0.8}, {0.2, 0.55, 0.8}, 0)};
    const auto in = splitVoxelClusters(inner, 1, kLo, kHi);
    EXPECT_EQ(in[0].planes.size(), 5u);
    double total = 0.0, under = 0.0;
    for (const VoxelPiece& p : in[0].pieces) {
        total += p.area;
        if (p.point.y > 0.575 && p.point.x > 0.2 && p.point.x < 0.8 && p.point.z > 0.2 && p.point.z < 0.8)
            under += p.area;
    }
    EXPECT_NEAR(total, 1.36, 1e-12);
    EXPECT_NEAR(under, 0.36, 1e-12);
    // Coplanar triangles are one layer.
    const auto flat = splitVoxelClusters({t[0], t[1]}, 1, kLo, kHi);
    EXPECT_EQ(flat[0].pieces.size(), 1u);
}

TEST(Pieces, TheQueryPicksThePieceOnThePointsSideOfTheWall) {
    // A floor quad across x in [0, 2] and a 1 mm wall through the middle of voxel 32's column;
    // each piece gets its own irradiance, and points 1e-5 from the wall's faces read their side.
    Scene s;
    s.materials.push_back(Material{"m", glm::vec3(0.5f), glm::vec3(0.f)});
    addQuad(s, {0, 0, 0}, {0, 0, 1}, {2, 0, 1}, {2, 0, 0}, 0);
    const float a = float(32.0 * 2.0 / 63.0), t = 0.0005f;
    addQuad(s, {a - t, 0, 0}, {a - t, 0, 1}, {a - t, 1, 1}, {a - t, 1, 0}, 0);
    addQuad(s, {a + t, 0, 0}, {a + t, 1, 0}, {a + t, 1, 1}, {a + t, 0, 1}, 0);
    s.sourcePath = "pieces";
    VoxelizeOptions vo;
    vo.resolution = 64;
    OctreeCache cache = voxelize(s, vo);
    ASSERT_FALSE(cache.pieces().empty());
    const ClusterPieces& pc = cache.pieces();
    int split = 0;
    for (const PieceGroup& g : pc.groups) {
        if (g.count < 2) continue;
        ++split;
        for (int k = 0; k < g.count; ++k) {
            Cluster& c = cache.clusters()[size_t(g.first + k)];
            const openvdb::Vec3f& q = pc.points[size_t(g.pieceBegin + k)];
            // Value: +1 right of the wall, -1 left, 0 under it.
            const float v = q.x() > a + t ? 1.f : q.x() < a - t ? -1.f : 0.f;
            c.irradiance[kFront] = c.irradiance[kBack] = openvdb::Vec3f(v);
        }
    }
    EXPECT_GT(split, 0);
    CacheQuery q(cache);
    for (float z : {0.1f, 0.37f, 0.5f, 0.9f})
        for (float dy : {0.f}) {
            const openvdb::Vec3f left(a - t - 1e-5f, dy, z), right(a + t + 1e-5f, dy, z);
            EXPECT_EQ(q.lookup(left, {0, 1, 0})[0], -1.f) << z;
            EXPECT_EQ(q.lookup(right, {0, 1, 0})[0], 1.f) << z;
            EXPECT_EQ(q.lookupViaTree(left, {0, 1, 0})[0], -1.f) << z;
            EXPECT_EQ(q.lookupViaTree(right, {0, 1, 0})[0], 1.f) << z;
            openvdb::Vec3f out[2], p[2] = {left, right}, n[2] = {{0, 1, 0}, {0, 1, 0}};
            q.lookupBatch(p, n, out, 2);
            EXPECT_EQ(out[0][0], -1.f);
            EXPECT_EQ(out[1][0], 1.f);
            openvdb::Vec3f e;
            ASSERT_TRUE(q.lookupVoxel(openvdb::Coord(32, 0, int(std::lround(z * 31.5f))), {0, 1, 0}, e, &right));
            EXPECT_EQ(e[0], 1.f);
        }
}

}  // namespace
}  // namespace vdb_bake
