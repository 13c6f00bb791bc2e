#include "vdb_bake/cache/query.h"

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

TEST(Query, ReturnsTheMatchingClusterAndSide) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 48;
    OctreeCache cache = voxelize(s, vo);
    // Distinct values per cluster and side, so a wrong pick shows.
    for (size_t i = 0; i < cache.clusters().size(); ++i) {
        Cluster& c = cache.clusters()[i];
        c.irradiance[kFront] = openvdb::Vec3f(float(i), 1.f, 2.f);
        c.irradiance[kBack] = openvdb::Vec3f(float(i), -1.f, -2.f);
    }
    CacheQuery q(cache);
    const auto& xf = cache.transform();
    size_t checked = 0;
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const openvdb::Vec3f p(xf.indexToWorld(it.getCoord()));
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cache.clusters()[size_t(i)].next) {
            // A split cluster (the lamp under the ceiling, the floor at the blocks' feet) answers
            // with its piece whose region holds p.
            int32_t expect = i;
            const PieceGroup* g = cache.pieces().groupOf(i);
            if (g && g->count > 1) expect = g->first + cache.pieces().pieceAt(*g, p);
            const Cluster& c = cache.clusters()[size_t(expect)];
            EXPECT_EQ(q.lookup(p, c.normal), c.irradiance[kFront]);
            EXPECT_EQ(q.lookup(p, -c.normal), c.irradiance[kBack]);
            ++checked;
        }
    }
    EXPECT_EQ(checked, cache.clusterCount());
    // Outside the surface voxels: black.
    EXPECT_EQ(q.lookup(openvdb::Vec3f(278, 273, 280), openvdb::Vec3f(0, 1, 0)), openvdb::Vec3f(0.f));
}

TEST(Query, BatchEqualsSingleLookups) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 64;
    OctreeCache cache = voxelize(s, vo);
    PhotonOptions po;
    po.photons = 50000;
    bakePhotons(s, cache, po);
    CacheQuery q(cache);
    Rng rng(3, 0);
    std::vector<openvdb::Vec3f> P, N, out;
    for (int k = 0; k < 5000; ++k) {
        const size_t t = size_t(rng.uniform() * float(s.triangleCount())) % s.triangleCount();
        const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
        const glm::vec3 p = b.x * s.vertex(t, 0) + b.y * s.vertex(t, 1) + b.z * s.vertex(t, 2);
        glm::vec3 n = glm::vec3(glm::normalize(s.geometricNormal(t)));
        if (rng.uniform() < 0.5f) n = -n;
        P.emplace_back(p.x, p.y, p.z);
        N.emplace_back(n.x, n.y, n.z);
    }
    out.resize(P.size());
    q.lookupBatch(P.data(), N.data(), out.data(), P.size());
    size_t lit = 0;
    for (size_t k = 0; k < P.size(); ++k) {
        EXPECT_EQ(out[k], q.lookup(P[k], N[k])) << k;
        lit += out[k][0] > 0.f;
    }
    EXPECT_GT(lit, P.size() / 4);  // the inside of the box is lit
}

// The flattened descent (LeafTable) against an accessor probe of the OpenVDB tree, at random
// points in and well beyond the scene box (negative coordinates included), single and batched.
TEST(Query, LeafTableDescentEqualsTreeDescent) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 70;  // not a multiple of 8: partial blocks at the box's far side
    OctreeCache cache = voxelize(s, vo);
    for (size_t i = 0; i < cache.clusters().size(); ++i)
        cache.clusters()[i].irradiance[kFront] = openvdb::Vec3f(float(i + 1), 0.f, 0.f);
    ASSERT_TRUE(cache.leafTable().valid);
    CacheQuery q(cache);
    Rng rng(11, 0);
    std::vector<openvdb::Vec3f> P, N, out;
    size_t hits = 0;
    for (int k = 0; k < 20000; ++k) {
        // Scene box is about [0,556]^3 (mm); sample [-100, 660]^3.
        const openvdb::Vec3f p(-100.f + 760.f * rng.uniform(), -100.f + 760.f * rng.uniform(),
                               -100.f + 760.f * rng.uniform());
        const glm::vec3 d = sampleUniformSphere(rng.uniform(), rng.uniform());
        const openvdb::Vec3f n(d.x, d.y, d.z);
        const openvdb::Vec3f e = q.lookupViaTree(p, n);
        EXPECT_EQ(q.lookup(p, n), e) << p;
        hits += e[0] > 0.f;
        P.push_back(p);
        N.push_back(n);
    }
    // Every cluster of every voxel, both sides: where nearly every lookup finds a cluster, and
    // where voxels with several clusters (edges, corners) use the overflow records.
    size_t multi = 0;
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const openvdb::Vec3f p(cache.transform().indexToWorld(it.getCoord()));
        multi += cache.clusters()[size_t(it.getValue())].next != OctreeCache::kNoCluster;
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cache.clusters()[size_t(i)].next)
            for (float sign : {1.f, -1.f}) {
                const openvdb::Vec3f n = sign * cache.clusters()[size_t(i)].normal;
                EXPECT_EQ(q.lookup(p, n), q.lookupViaTree(p, n));
                P.push_back(p);
                N.push_back(n);
            }
    }
    EXPECT_GT(multi, 100u);
    out.resize(P.size());
    q.lookupBatch(P.data(), N.data(), out.data(), P.size());
    size_t lit = 0;
    for (size_t k = 0; k < P.size(); ++k) {
        EXPECT_EQ(out[k], q.lookupViaTree(P[k], N[k])) << k;
        lit += out[k][0] > 0.f;
    }
    EXPECT_GT(hits, 0u);
    EXPECT_GT(lit, cache.voxelCount() / 2);
}

// Above the table's size budget the query falls back to the tree; answers are the same.
TEST(Query, FallsBackToTheTreeWhenTheLeafTableIsOverBudget) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 40;
    const size_t saved = LeafTable::maxEntries;
    LeafTable::maxEntries = 10;
    OctreeCache cache = voxelize(s, vo);
    LeafTable::maxEntries = saved;
    for (size_t i = 0; i < cache.clusters().size(); ++i)
        cache.clusters()[i].irradiance[kFront] = openvdb::Vec3f(float(i + 1), 0.f, 0.f);
    EXPECT_FALSE(cache.leafTable().valid);
    CacheQuery q(cache);
    std::vector<openvdb::Vec3f> P, N;
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        P.emplace_back(cache.transform().indexToWorld(it.getCoord()));
        N.push_back(cache.clusters()[size_t(it.getValue())].normal);
    }
    std::vector<openvdb::Vec3f> out(P.size());
    q.lookupBatch(P.data(), N.data(), out.data(), P.size());
    for (size_t k = 0; k < P.size(); ++k) {
        // The voxel's first cluster, or for a split one (lamp, block feet) its piece holding P.
        int32_t c = cache.indexGrid().tree().getValue(cache.transform().worldToIndexCellCentered(P[k]));
        const PieceGroup* g = cache.pieces().groupOf(c);
        if (g && g->count > 1) c = g->first + cache.pieces().pieceAt(*g, P[k]);
        EXPECT_EQ(out[k], cache.clusters()[size_t(c)].irradiance[kFront]);
        EXPECT_GT(out[k][0], 0.f);
    }
}

}  // namespace
}  // namespace vdb_bake
