#include "vdb_bake/voxelize/voxelize.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/trigonometric.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

using openvdb::Coord;

GridSpec unitGrid() {
    GridSpec g;
    g.voxelSize = 1.0;
    g.origin = glm::dvec3(0.0);
    return g;
}

std::set<Coord> touchedBySquare(double x0, double x1, double y0, double y1, double z,
                                const GridSpec& g) {
    const glm::dvec3 a(x0, y0, z), b(x1, y0, z), c(x1, y1, z), d(x0, y1, z);
    const glm::dvec3 t1[3] = {a, b, c}, t2[3] = {a, c, d};
    std::set<Coord> out;
    for (const auto& v : voxelsTouchedByTriangle(t1, g)) out.insert(v);
    for (const auto& v : voxelsTouchedByTriangle(t2, g)) out.insert(v);
    return out;
}

// Voxel i spans [i-0.5, i+0.5] (closed): an interval [a, b] covers ceil(a-0.5)..floor(b+0.5).
int analyticCount(double a, double b) {
    return int(std::floor(b + 0.5) - std::ceil(a - 0.5)) + 1;
}

TEST(Voxelize, AxisAlignedSquareCoversAnalyticCount) {
    const GridSpec g = unitGrid();
    // Edges strictly inside voxels, plane strictly inside layer 0.
    auto s = touchedBySquare(0.1, 3.7, 0.1, 2.3, 0.25, g);
    EXPECT_EQ(int(s.size()), analyticCount(0.1, 3.7) * analyticCount(0.1, 2.3));
    EXPECT_EQ(s.size(), 15u);
    for (const auto& c : s) EXPECT_EQ(c.z(), 0);
    // A larger square over many voxels, on negative coordinates too.
    auto big = touchedBySquare(-7.3, 12.9, -3.2, 5.1, -2.2, g);
    EXPECT_EQ(int(big.size()), analyticCount(-7.3, 12.9) * analyticCount(-3.2, 5.1));
}

TEST(Voxelize, TieRuleSquareEdgesOnVoxelFacesIncludeNeighbours) {
    // Edges exactly on voxel faces x = -0.5 and x = 2.5: the closed-box rule includes the
    // voxels on both sides of each face, so 5 columns, not 3.
    auto s = touchedBySquare(-0.5, 2.5, -0.5, 2.5, 0.0, unitGrid());
    EXPECT_EQ(s.size(), 25u);
    EXPECT_TRUE(s.count(Coord(-1, -1, 0)));
    EXPECT_TRUE(s.count(Coord(3, 3, 0)));
}

TEST(Voxelize, TieRuleTriangleInVoxelFacePlaneLandsInBothLayers) {
    auto s = touchedBySquare(-0.4, 0.4, -0.4, 0.4, 0.5, unitGrid());  // plane z = 0.5: a face
    EXPECT_EQ(s.size(), 2u);
    EXPECT_TRUE(s.count(Coord(0, 0, 0)));
    EXPECT_TRUE(s.count(Coord(0, 0, 1)));
}

TEST(Voxelize, TriangleTouchingVoxelAtEdgeAndCorner) {
    const GridSpec g = unitGrid();
    // Vertex exactly at the corner (0.5, 0.5, 0.5) shared by 8 voxels; the triangle extends
    // away into the +++ octant, so it touches voxels (0,0,0) only at that corner.
    const glm::dvec3 corner[3] = {{0.5, 0.5, 0.5}, {1.4, 0.6, 0.7}, {0.7, 1.4, 0.6}};
    auto v = voxelsTouchedByTriangle(corner, g);
    EXPECT_TRUE(std::count(v.begin(), v.end(), Coord(0, 0, 0)));
    EXPECT_TRUE(std::count(v.begin(), v.end(), Coord(1, 1, 1)));
    // Edge: a triangle with one edge lying on the voxel edge x = 0.5, y = 0.5.
    const glm::dvec3 edge[3] = {{0.5, 0.5, 0.1}, {0.5, 0.5, 0.4}, {1.2, 1.3, 0.2}};
    auto e = voxelsTouchedByTriangle(edge, g);
    EXPECT_TRUE(std::count(e.begin(), e.end(), Coord(0, 0, 0)));
    EXPECT_TRUE(std::count(e.begin(), e.end(), Coord(1, 0, 0)));
    EXPECT_TRUE(std::count(e.begin(), e.end(), Coord(0, 1, 0)));
    EXPECT_TRUE(std::count(e.begin(), e.end(), Coord(1, 1, 0)));
    // Moving it a hair away from the edge drops voxel (0,0,0).
    const glm::dvec3 moved[3] = {
        {0.5 + 1e-9, 0.5 + 1e-9, 0.1}, {0.5 + 1e-9, 0.5 + 1e-9, 0.4}, {1.2, 1.3, 0.2}};
    auto m = voxelsTouchedByTriangle(moved, g);
    EXPECT_FALSE(std::count(m.begin(), m.end(), Coord(0, 0, 0)));
}

TEST(Voxelize, ClippedAreasSumToTriangleArea) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-6.0, 6.0);
    GridSpec g;
    g.voxelSize = 0.37;
    g.origin = glm::dvec3(0.11, -0.2, 0.05);
    for (int trial = 0; trial < 20; ++trial) {
        const glm::dvec3 tri[3] = {
            {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}};
        const double area = 0.5 * glm::length(glm::cross(tri[1] - tri[0], tri[2] - tri[0]));
        double sum = 0.0;
        for (const auto& c : voxelsTouchedByTriangle(tri, g)) {
            double lo[3], hi[3];
            g.voxelBox(c, lo, hi);
            sum += clippedTriangleArea(tri, lo, hi);
        }
        EXPECT_NEAR(sum, area, 1e-9 * area) << "trial " << trial;
    }
}

Scene unitCube() {
    // 12 triangles of the cube [0,1]^3, outward CCW normals.
    const glm::vec3 p[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                         {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    std::vector<std::array<glm::vec3, 3>> tris;
    for (const auto& f : q) {
        tris.push_back({p[f[0]], p[f[1]], p[f[2]]});
        tris.push_back({p[f[0]], p[f[2]], p[f[3]]});
    }
    return test::makeScene(tris);
}

TEST(Voxelize, CubeCornerVoxelHasThreeClusters) {
    Scene s = unitCube();
    VoxelizeOptions opt;
    opt.voxelSize = 0.25;  // voxel (0,0,0) is centred on the cube corner (the bbox minimum)
    OctreeCache cache = voxelize(s, opt);
    EXPECT_EQ(cache.clusterCountAt(Coord(0, 0, 0)), 3);
    EXPECT_EQ(cache.clusterCountAt(Coord(4, 4, 4)), 3);
    EXPECT_EQ(cache.clusterCountAt(Coord(2, 0, 0)), 2);  // edge voxel
    EXPECT_EQ(cache.clusterCountAt(Coord(2, 2, 0)), 1);  // face voxel
    EXPECT_EQ(cache.clusterCountAt(Coord(2, 2, 2)), 0);  // interior: empty
    // The corner's cluster normals are the three axes (oriented by the first triangle seen).
    const auto& cl = cache.clusters();
    int32_t i = cache.indexGrid().tree().getValue(Coord(0, 0, 0));
    std::set<int> axes;
    for (; i != OctreeCache::kNoCluster; i = cl[size_t(i)].next) {
        const auto& n = cl[size_t(i)].normal;
        for (int a = 0; a < 3; ++a)
            if (std::abs(std::abs(n[a]) - 1.f) < 1e-6f) axes.insert(a);
    }
    EXPECT_EQ(axes, (std::set<int>{0, 1, 2}));
    // Cluster areas add up to the cube's surface area (clipped areas partition each face).
    double area = 0.0;
    for (const auto& c : cache.clusters()) area += c.area;
    EXPECT_NEAR(area, 6.0, 1e-5);
    // Outer faces: 6 faces * 25 voxels minus shared edges/corners; every voxel is on the shell.
    EXPECT_EQ(cache.voxelCount(), size_t(5 * 5 * 5 - 3 * 3 * 3));
}

glm::dvec3 rotatedZ(double degrees) {
    const double r = glm::radians(degrees);
    return {std::sin(r), 0.0, std::cos(r)};
}

TEST(Clustering, FortyFiveDegreeBoundary) {
    auto n = [](double deg) {
        return clusterNormals({{glm::dvec3(0, 0, 1), 1.0}, {rotatedZ(deg), 1.0}}).size();
    };
    EXPECT_EQ(n(0.0), 1u);
    EXPECT_EQ(n(44.9), 1u);
    EXPECT_EQ(n(45.1), 2u);
    EXPECT_EQ(n(90.0), 2u);
    // Unoriented: opposite normals (two faces of a thin wall) share a cluster.
    EXPECT_EQ(n(180.0), 1u);
    EXPECT_EQ(n(180.0 - 44.9), 1u);
    EXPECT_EQ(n(180.0 - 45.1), 2u);
}

TEST(Clustering, MeanIsAreaWeightedAndOrientedByFirstNormal) {
    auto c = clusterNormals({{glm::dvec3(0, 0, 1), 3.0}, {-rotatedZ(30.0), 1.0}});
    ASSERT_EQ(c.size(), 1u);
    // Second normal flipped to (sin30, 0, cos30) before averaging with weight 1 against 3.
    const glm::dvec3 expect = glm::normalize(3.0 * glm::dvec3(0, 0, 1) + rotatedZ(30.0));
    EXPECT_NEAR(c[0].normal.x, expect.x, 1e-12);
    EXPECT_NEAR(c[0].normal.z, expect.z, 1e-12);
    EXPECT_DOUBLE_EQ(c[0].weight, 4.0);
}

TEST(Clustering, VoxelizedTrianglesAt44And46Degrees) {
    // Two triangles through the same voxel, tilted about the y axis by the given angle.
    auto clustersAt = [](double deg) {
        const glm::dvec3 n2 = rotatedZ(deg);
        // A plane through the voxel centre (0,0,0) with normal n2 contains y and (n2.z,0,-n2.x).
        const glm::dvec3 t(n2.z, 0, -n2.x);
        const glm::dvec3 c(0.3, 0.3, 0.3);
        Scene s = test::makeScene({
            {glm::vec3(c + glm::dvec3(-0.2, -0.2, 0)), glm::vec3(c + glm::dvec3(0.2, -0.2, 0)),
             glm::vec3(c + glm::dvec3(0, 0.2, 0))},
            {glm::vec3(c - 0.2 * t - glm::dvec3(0, 0.2, 0)),
             glm::vec3(c + 0.2 * t - glm::dvec3(0, 0.2, 0)), glm::vec3(c + glm::dvec3(0, 0.2, 0))},
            // a far-away triangle so the bbox minimum (grid origin) is fixed at (-2,-2,-2)
            {glm::vec3(-2, -2, -2), glm::vec3(-1.5f, -2, -2), glm::vec3(-2, -1.5f, -2)},
        });
        VoxelizeOptions opt;
        opt.voxelSize = 1.0;  // origin (-2,-2,-2): voxel (2,2,2) is world [-0.5, 0.5]^3
        OctreeCache cache = voxelize(s, opt);
        // Normal clusters: the triangles cross, so at 46 degrees each cuts the other into two
        // pieces (pieces.h); pieces of one cluster share its normal and count once here.
        std::vector<openvdb::Vec3f> normals;
        const auto& cl = cache.clusters();
        for (int32_t i = cache.indexGrid().tree().getValue(Coord(2, 2, 2));
             i != OctreeCache::kNoCluster; i = cl[size_t(i)].next)
            if (std::find(normals.begin(), normals.end(), cl[size_t(i)].normal) == normals.end())
                normals.push_back(cl[size_t(i)].normal);
        return int(normals.size());
    };
    EXPECT_EQ(clustersAt(44.0), 1);
    EXPECT_EQ(clustersAt(46.0), 2);
}

TEST(Voxelize, SameGridAtOneAndTwoThreads) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions opt;
    opt.resolution = 96;
    std::unique_ptr<OctreeCache> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = std::make_unique<OctreeCache>(voxelize(s, opt));
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = std::make_unique<OctreeCache>(voxelize(s, opt));
    }
    EXPECT_GT(one->voxelCount(), 10000u);
    EXPECT_TRUE(*one == *two);
}

// voxelize() writes its clusters in the index tree's order and hands them to the cache without
// the canonical renumbering of assign(): the cache is the one assign() builds from the same
// voxels given in another order (reversed), and assignInTreeOrder refuses that order. The
// Cornell box's blocks split the floor under them, so pieces are renumbered too.
TEST(Voxelize, CacheIsTheOneAssignBuildsFromAnyVoxelOrder) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions opt;
    opt.resolution = 96;
    const OctreeCache cache = voxelize(s, opt);
    ASSERT_GT(cache.pieces().groups.size(), 0u);
    // Its voxels in tree order with their cluster ranges.
    std::vector<Coord> voxels;
    std::vector<size_t> offsets{0};
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        voxels.push_back(it.getCoord());
        size_t n = 0;
        for (int32_t c = it.getValue(); c != OctreeCache::kNoCluster;
             c = cache.clusters()[size_t(c)].next)
            ++n;
        ASSERT_EQ(size_t(it.getValue()), offsets.back());
        offsets.push_back(offsets.back() + n);
    }
    // The same voxels reversed: clusters moved with their voxel, groups renumbered (their planes
    // and pieces stay where they are: assign() reads them by index).
    const size_t nv = voxels.size();
    std::vector<Coord> rv(voxels.rbegin(), voxels.rend());
    std::vector<size_t> ro{0};
    std::vector<Cluster> rc;
    std::vector<size_t> newFirst(nv);
    for (size_t i = 0; i < nv; ++i) {
        const size_t v = nv - 1 - i;
        newFirst[v] = rc.size();
        rc.insert(rc.end(), cache.clusters().begin() + ptrdiff_t(offsets[v]),
                  cache.clusters().begin() + ptrdiff_t(offsets[v + 1]));
        ro.push_back(rc.size());
    }
    ClusterPieces rp = cache.pieces();
    for (PieceGroup& g : rp.groups) {
        const size_t v = size_t(std::upper_bound(offsets.begin(), offsets.end(), size_t(g.first)) -
                                offsets.begin()) -
                         1;
        g.first = int32_t(newFirst[v] + (size_t(g.first) - offsets[v]));
    }
    OctreeCache reversed(cache.voxelSize(), cache.transform().indexToWorld(openvdb::Vec3d(0.0)));
    reversed.assign(rv, ro, rc, rp);
    reversed.info = cache.info;
    EXPECT_TRUE(reversed == cache);
    OctreeCache inOrder(cache.voxelSize(), cache.transform().indexToWorld(openvdb::Vec3d(0.0)));
    inOrder.assignInTreeOrder(voxels, offsets, std::vector<Cluster>(cache.clusters()),
                              ClusterPieces(cache.pieces()));
    inOrder.info = cache.info;
    EXPECT_TRUE(inOrder == cache);
    OctreeCache refused(cache.voxelSize(), cache.transform().indexToWorld(openvdb::Vec3d(0.0)));
    EXPECT_THROW(refused.assignInTreeOrder(rv, ro, std::move(rc), std::move(rp)), InternalError);
}

TEST(Voxelize, ResolutionRuleAndOptionErrors) {
    Bounds b;
    b.extend({0, 0, 0});
    b.extend({10, 5, 2});
    VoxelizeOptions opt;
    opt.resolution = 11;
    EXPECT_DOUBLE_EQ(chooseGrid(b, opt).voxelSize, 1.0);  // 11 centres from 0 to 10
    opt.resolution = 1;
    try {
        chooseGrid(b, opt);
        FAIL() << "expected UsageError";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("resolution: must be in [2, 32768], got 1"),
                  std::string::npos)
            << e.what();
    }
    opt.voxelSize = -1.0;
    EXPECT_THROW(chooseGrid(b, opt), UsageError);
    opt.voxelSize = 1e-9;
    try {
        chooseGrid(b, opt);
        FAIL() << "expected UsageError";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("voxel_size"), std::string::npos) << e.what();
    }
}

// The progress callback ends at its total, never goes back at one thread, moves during the
// triangle pass even for a scene of few big triangles, and does not change the result.
TEST(Voxelize, ProgressIsMonotoneAndEndsAtTheTotal) {
    Scene s = loadScene(test::cornellScenePath());  // 32 large triangles
    VoxelizeOptions opt;
    opt.resolution = 96;
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    std::vector<uint64_t> reports;
    uint64_t total = 0;
    OctreeCache withProgress = voxelize(s, opt, nullptr, nullptr, [&](uint64_t d, uint64_t t) {
        reports.push_back(d);
        total = t;
    });
    ASSERT_GT(reports.size(), 10u);
    EXPECT_TRUE(std::is_sorted(reports.begin(), reports.end()));
    EXPECT_EQ(reports.back(), total);
    size_t inTrianglePass = 0;
    for (uint64_t d : reports)
        inTrianglePass += d > 0 && d < total * 45 / 100;  // pass 1 is the first half
    EXPECT_GT(inTrianglePass, 5u);
    EXPECT_TRUE(withProgress == voxelize(s, opt));
}

}  // namespace
}  // namespace vdb_bake
