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
            const Cluster& c = cache.clusters()[size_t(i)];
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

}  // namespace
}  // namespace vdb_bake
