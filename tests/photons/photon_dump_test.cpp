// bake --dump-photons: the sample of photon hits is exactly the hits of every stride-th photon
// (checked against the tracer's own photon paths), the same at any thread count, within the
// limit, and unbiased.
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/vdbio/photon_dump_io.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

// Closed box [0,1]^3 with a point light inside; albedo 1 and max depth D make every photon hit
// exactly D times (Russian roulette never ends a path at albedo 1).
Scene closedBox(float albedo) {
    Scene s;
    s.materials.push_back(Material{"wall", glm::vec3(albedo), glm::vec3(0.f)});
    const glm::vec3 p[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                         {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (const auto& f : q) test::addQuad(s, p[f[0]], p[f[1]], p[f[2]], p[f[3]], 0);
    s.pointLights.push_back({glm::vec3(0.5f, 0.43f, 0.57f), glm::vec3(10.f)});
    s.sourcePath = "box";
    return s;
}

struct Bake {
    Scene scene;
    OctreeCache cache{1.0, openvdb::Vec3d(0.0)};
    PhotonOptions po;
    explicit Bake(float albedo, uint64_t photons, int maxDepth) : scene(closedBox(albedo)) {
        VoxelizeOptions vo;
        vo.resolution = 12;
        cache = voxelize(scene, vo);
        po.photons = photons;
        po.maxDepth = maxDepth;
        po.seed = 5;
    }
    // Traces with a dump of @p limit at @p threads threads; returns the dump.
    std::unique_ptr<PhotonDump> dump(uint64_t limit, int threads, PhotonStats* st = nullptr) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        auto d = std::make_unique<PhotonDump>(limit);
        EmbreeScene rt(scene);
        LightSet lights(scene);
        tracePhotons(rt, lights, cache, po, st, {}, d.get());
        return d;
    }
    // Every hit of every photon, from the tracer's single-photon path, in (photon, bounce) order.
    std::vector<DumpedHit> allHits() {
        EmbreeScene rt(scene);
        LightSet lights(scene);
        std::vector<DumpedHit> out;
        for (uint64_t p = 0; p < po.photons; ++p) {
            int32_t b = 0;
            tracePhotonPath(rt, lights, po, p,
                            [&](const glm::vec3& x, const glm::vec3& ng, const glm::vec3& dir,
                                const glm::vec3& power) {
                                const glm::vec3 side = glm::dot(ng, dir) < 0.f ? ng : -ng;
                                out.push_back({p, b++, openvdb::Vec3f(x.x, x.y, x.z),
                                               openvdb::Vec3f(side.x, side.y, side.z),
                                               openvdb::Vec3f(power.x, power.y, power.z)});
                            });
        }
        return out;
    }
};

TEST(PhotonDump, UncappedDumpIsEveryHitOfTheBake) {
    Bake b(0.6f, 3000, 100);
    PhotonStats st;
    auto d = b.dump(1000000, 2, &st);
    const std::vector<DumpedHit> all = b.allHits();
    EXPECT_EQ(d->stride(), 1u);
    EXPECT_FALSE(d->truncated());
    EXPECT_EQ(d->totalHits(), st.hits);
    EXPECT_EQ(d->totalHits(), all.size());
    EXPECT_TRUE(d->sorted() == all);
}

TEST(PhotonDump, CappedKeepsWholePathsOfEveryStrideThPhotonAtAnyThreadCount) {
    // Albedo 1, depth 5: every photon has exactly 5 hits, so hits(k) = 5 ceil(1000 / k).
    Bake b(1.f, 1000, 5);
    const std::vector<DumpedHit> all = b.allHits();
    ASSERT_EQ(all.size(), 5000u);
    // Limit 1250 = hits(4): stride 4 fits exactly, stride 2 (2500 hits) does not.
    auto one = b.dump(1250, 1), two = b.dump(1250, 2);
    EXPECT_EQ(one->stride(), 4u);
    EXPECT_EQ(two->stride(), 4u);
    std::vector<DumpedHit> expected;
    for (const DumpedHit& h : all)
        if (h.photon % 4 == 0) expected.push_back(h);
    EXPECT_TRUE(one->sorted() == expected);
    EXPECT_TRUE(two->sorted() == expected);
    EXPECT_EQ(one->totalHits(), 5000u);
    // One hit less than hits(4): the stride must double once more.
    EXPECT_EQ(b.dump(1249, 2)->stride(), 8u);
    EXPECT_EQ(b.dump(1249, 2)->sorted().size(), 5u * 125u);
}

TEST(PhotonDump, CappedPowerSumIsUnbiased) {
    // The dump's power, scaled by the stride, estimates the total power of all hits. For
    // Bernoulli(1/k) sampling of photons with path powers s_p the estimator's variance is
    // (k - 1) * sum s_p^2; tolerance 4 sigma. 20000 photons, albedo 0.6 (~2.5 hits each).
    Bake b(0.6f, 20000, 100);
    const std::vector<DumpedHit> all = b.allHits();
    std::vector<double> pathPower(b.po.photons, 0.0);
    double total = 0.0;
    for (const DumpedHit& h : all) {
        pathPower[h.photon] += h.power[0];
        total += h.power[0];
    }
    auto d = b.dump(all.size() / 10, 2);
    const double k = double(d->stride());
    ASSERT_GE(k, 8.0);
    double est = 0.0;
    for (const DumpedHit& h : d->sorted()) est += k * h.power[0];
    double sumSq = 0.0;
    for (double s : pathPower) sumSq += s * s;
    const double sigma = std::sqrt((k - 1.0) * sumSq);
    EXPECT_LE(d->sorted().size(), all.size() / 10);
    EXPECT_NEAR(est, total, 4.0 * sigma) << "stride " << k;
    EXPECT_LT(sigma / total, 0.05);  // the check has teeth
}

TEST(PhotonDump, OnePathLongerThanTheLimitIsTruncated) {
    Bake b(1.f, 100, 5);
    auto d = b.dump(3, 2);
    EXPECT_TRUE(d->truncated());
    const auto kept = d->sorted();
    ASSERT_EQ(kept.size(), 3u);
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(kept[size_t(i)].photon, 0u);
        EXPECT_EQ(kept[size_t(i)].bounce, i);
    }
}

TEST(PhotonDump, FileHasPointsAttributesAndSamplingMetadata) {
    Bake b(1.f, 1000, 5);
    auto d = b.dump(1250, 2);
    test::TempDir dir;
    PhotonDumpInfo info;
    info.sceneFile = "box";
    info.photons = 1000;
    info.commandLine = "vdb_bake bake box --dump-photons p.vdb";
    savePhotonDump(*d, info, dir.path("p.vdb"));
    openvdb::initialize();
    openvdb::io::File f(dir.path("p.vdb"));
    f.open();
    auto meta = f.getMetadata();
    auto grid = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(f.readGrid("photons"));
    f.close();
    ASSERT_TRUE(grid);
    EXPECT_EQ(meta->metaValue<int64_t>("dump_points"), 1250);
    EXPECT_EQ(meta->metaValue<int64_t>("dump_total_hits"), 5000);
    EXPECT_EQ(meta->metaValue<int64_t>("dump_dropped"), 3750);
    EXPECT_EQ(meta->metaValue<int64_t>("dump_stride"), 4);
    EXPECT_EQ(meta->metaValue<double>("dump_power_scale"), 4.0);
    EXPECT_EQ(meta->metaValue<std::string>("command_line"), info.commandLine);
    // Points: bounce histogram (each kept photon contributes bounces 0..4) and scaled power.
    const std::vector<DumpedHit> kept = d->sorted();
    int bounces[5] = {0, 0, 0, 0, 0};
    double power = 0.0, expectedPower = 0.0;
    size_t n = 0;
    for (const DumpedHit& h : kept) expectedPower += 4.0 * h.power[1];
    for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
        openvdb::points::AttributeHandle<int32_t> hb(leaf->constAttributeArray("bounce"));
        openvdb::points::AttributeHandle<openvdb::Vec3f> hp(leaf->constAttributeArray("power"));
        openvdb::points::AttributeHandle<openvdb::Vec3f> hn(leaf->constAttributeArray("N"));
        for (auto idx = leaf->beginIndexOn(); idx; ++idx, ++n) {
            const int bi = hb.get(*idx);
            ASSERT_GE(bi, 0);
            ASSERT_LT(bi, 5);
            ++bounces[bi];
            power += hp.get(*idx)[1];
            EXPECT_NEAR(hn.get(*idx).length(), 1.f, 1e-5f);
        }
    }
    EXPECT_EQ(n, 1250u);
    for (int c : bounces) EXPECT_EQ(c, 250);
    EXPECT_NEAR(power, expectedPower, 1e-5 * expectedPower);
}

}  // namespace
}  // namespace vdb_bake
