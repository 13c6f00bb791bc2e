// The batched query job (pipeline/query_job.h) and saving a bake afterwards
// (pipeline/save_bake_job.h), the entry points of the Python module: queryJob answers every point
// as the single lookups of cache/ do (nearest, trilinear, mip), at any thread count; its option
// errors name the option; an interrupt stops it; a bake saved afterwards is the file the bake
// writes itself.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "test_util.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/query_job.h"
#include "vdb_bake/pipeline/save_bake_job.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

BakeJobOptions smallBake(int mipLevels = 0) {
    BakeJobOptions o;
    o.voxelize.grid.resolution = 32;
    if (mipLevels) o.voxelize.mipLevels = mipLevels;
    o.photons.photons = 40000;
    return o;
}

// Points on the Cornell box's surfaces and beside them, with random unit normals and
// footprints: hits, misses and points outside the grid.
struct Points {
    std::vector<openvdb::Vec3f> p, n;
    std::vector<float> footprint;
    explicit Points(const Scene& s, size_t count) {
        std::mt19937 rng(5);
        const Bounds b = s.bounds();
        std::uniform_real_distribution<float> u(0.f, 1.f);
        std::normal_distribution<float> g;
        for (size_t i = 0; i < count; ++i) {
            openvdb::Vec3f q;
            if (i % 2) {  // on a triangle
                const size_t t = rng() % s.triangleCount();
                float a = u(rng), c = u(rng);
                if (a + c > 1) a = 1 - a, c = 1 - c;
                const glm::vec3 x = s.vertex(t, 0) + a * (s.vertex(t, 1) - s.vertex(t, 0)) +
                                    c * (s.vertex(t, 2) - s.vertex(t, 0));
                q = {x.x, x.y, x.z};
            } else {  // anywhere in a box 10 % larger than the scene
                for (int k = 0; k < 3; ++k)
                    q[k] = float(b.lo[k] + (1.2 * u(rng) - 0.1) * (b.hi[k] - b.lo[k]));
            }
            openvdb::Vec3f d(g(rng), g(rng), g(rng));
            d.normalize();
            p.push_back(q);
            n.push_back(d);
            footprint.push_back(float(std::pow(2.0, 6.0 * u(rng) - 1.0) * 555.0 / 32.0));
        }
    }
};

TEST(QueryJob, AnswersEveryPointAsTheSingleLookupsAtAnyThreadCount) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobResult bake = bakeJob(scene, smallBake(2));
    const Points pts(scene, 3 * kQueryChunk + 17);  // a partial last chunk
    const size_t count = pts.p.size();
    CacheQuery single(*bake.cache);
    FilteredQuery filtered(*bake.cache, 0.5f);
    FilteredQuery filteredNoBias(*bake.cache);
    size_t lit = 0;
    for (CacheFilter f : {CacheFilter::Nearest, CacheFilter::Trilinear, CacheFilter::Mip}) {
        QueryJobOptions o;
        o.filter = f;
        if (f == CacheFilter::Mip) o.mipBias = 0.5f;
        const float* fp = f == CacheFilter::Mip ? pts.footprint.data() : nullptr;
        std::vector<openvdb::Vec3f> one(count), two(count);
        JobContext c1, c2;
        c1.threads = 1;
        c2.threads = 2;
        queryJob(bake, pts.p.data(), pts.n.data(), fp, one.data(), count, o, c1);
        queryJob(bake, pts.p.data(), pts.n.data(), fp, two.data(), count, o, c2);
        for (size_t i = 0; i < count; ++i) {
            ASSERT_EQ(one[i], two[i]) << cacheFilterName(f) << " point " << i;
            openvdb::Vec3f expected(0.f);
            if (f == CacheFilter::Nearest) {
                expected = single.lookup(pts.p[i], pts.n[i]);
                ASSERT_EQ(expected, single.lookupViaTree(pts.p[i], pts.n[i])) << i;
            } else if (f == CacheFilter::Trilinear) {
                filteredNoBias.trilinear(0, pts.p[i], pts.n[i], expected);
            } else {
                expected = filtered.lookup(pts.p[i], pts.n[i], pts.footprint[i]);
            }
            ASSERT_EQ(one[i], expected) << cacheFilterName(f) << " point " << i;
            lit += expected != openvdb::Vec3f(0.f);
        }
    }
    EXPECT_GT(lit, count / 4);  // the comparison is not of black against black
}

std::string usageErrorOf(const BakeJobResult& bake, const QueryJobOptions& o, bool footprints) {
    try {
        validate(o, bake, footprints);
    } catch (const UsageError& e) {
        return e.what();
    }
    return "no error";
}

TEST(QueryJob, OptionErrorsNameTheOption) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobResult bake = bakeJob(scene, smallBake());
    QueryJobOptions o;
    o.filter = CacheFilter::Mip;
    EXPECT_EQ(usageErrorOf(bake, o, true),
              "filter mip: the bake has no MIP levels (bake it with mip_levels K)");
    o.filter = CacheFilter::Nearest;
    EXPECT_EQ(usageErrorOf(bake, o, true), "footprints: only used with filter mip, not nearest");
    o.mipBias = 1.f;
    EXPECT_EQ(usageErrorOf(bake, o, false), "mip_bias: applies to filter mip only");
    const BakeJobResult mip = bakeJob(scene, smallBake(1));
    o = {};
    o.filter = CacheFilter::Mip;
    EXPECT_EQ(usageErrorOf(mip, o, false),
              "filter mip: needs a footprint per point (the ray cone's width)");
    o.mipBias = 17.f;
    EXPECT_EQ(usageErrorOf(mip, o, true), "mip_bias: must be in [-16, 16] levels");
    BakeJobOptions knn = smallBake();
    knn.backend = CacheBackend::KdTreeKnn;
    knn.voxelize = {};  // the grid and MIP levels are the octree's (refused with a kd-tree backend)
    const BakeJobResult map = bakeJob(scene, knn);
    o = {};
    o.filter = CacheFilter::Trilinear;
    EXPECT_EQ(usageErrorOf(map, o, false),
              "filter trilinear: applies to the octree backend only, not kdtree-knn");
    // The kd-tree map answers nearest queries as its own lookups do.
    const Points pts(scene, 100);
    std::vector<openvdb::Vec3f> out(100), expected(100);
    queryJob(map, pts.p.data(), pts.n.data(), nullptr, out.data(), 100);
    map.source()->makeLookup()->lookupBatch(pts.p.data(), pts.n.data(), expected.data(), 100);
    EXPECT_EQ(out, expected);
}

TEST(QueryJob, StopsWhenInterrupted) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobResult bake = bakeJob(scene, smallBake());
    const Points pts(scene, 1000);
    std::vector<openvdb::Vec3f> out(1000);
    Interrupter stop;
    stop.interrupt();
    JobContext c;
    c.interrupter = &stop;
    EXPECT_THROW(queryJob(bake, pts.p.data(), pts.n.data(), nullptr, out.data(), 1000, {}, c),
                 Interrupted);
}

// The lookup clamps a normal's components to [-1, 1] and does not normalize: a normal that is
// not unit is refused by name, before anything is written (issue #28's closing sweep).
TEST(QueryJob, RefusesNormalsThatAreNotUnit) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobResult bake = bakeJob(scene, smallBake());
    const openvdb::Vec3f p(278.f, 1.f, 278.f);
    const openvdb::Vec3f unset(-7.f);
    for (const auto& [n, message] : std::vector<std::pair<openvdb::Vec3f, std::string>>{
             {{0.f, 5.f, 1.f}, "normals[0]: (0, 5, 1) is not a unit vector (length 5.09902; normalize the normals)"},
             {{0.f, 1e-30f, 0.f}, "normals[0]: (0, 1e-30, 0) is not a unit vector (length 1e-30; normalize the normals)"}}) {
        openvdb::Vec3f out = unset;
        try {
            queryJob(bake, &p, &n, nullptr, &out, 1);
            ADD_FAILURE() << "accepted " << n;
        } catch (const UsageError& e) {
            EXPECT_EQ(std::string(e.what()), message);
        }
        EXPECT_EQ(out, unset);
    }
    // Within the tolerance: a float normalization.
    openvdb::Vec3f n(0.3f, 0.9f, 0.1f), out;
    n.normalize();
    EXPECT_NO_THROW(queryJob(bake, &p, &n, nullptr, &out, 1));
}

std::string bytesOf(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SaveBakeJob, ABakeSavedAfterwardsIsTheFileTheBakeWrites) {
    test::TempDir dir;
    const Scene scene = loadSceneJob(test::cornellScenePath());
    BakeJobOptions written = smallBake(1);
    written.voxelize.output = dir.path("written.vdb");
    bakeJob(scene, written);
    BakeJobOptions kept = smallBake(1);
    kept.keepAlbedo = true;
    const BakeJobResult bake = bakeJob(scene, kept);
    EXPECT_EQ(bake.clusterAlbedo.size(), bake.cache->clusters().size());
    saveBakeJob(bake, dir.path("saved.vdb"));
    std::string a = bytesOf(dir.path("written.vdb")), b = bytesOf(dir.path("saved.vdb"));
    ASSERT_GT(a.size(), 1000u);
    // The same bytes but for the 36-character UUID OpenVDB draws for every file it writes
    // (after the 21-byte header: magic, file and library versions, offsets flag).
    EXPECT_NE(a.substr(21, 36), b.substr(21, 36));
    a.replace(21, 36, 36, '-');
    b.replace(21, 36, 36, '-');
    EXPECT_TRUE(a == b) << a.size() << " vs " << b.size() << " bytes";

    // Interrupted: no file.
    Interrupter stop;
    stop.interrupt();
    JobContext c;
    c.interrupter = &stop;
    EXPECT_THROW(saveBakeJob(bake, dir.path("stopped.vdb"), {}, c), Interrupted);
    EXPECT_FALSE(test::fileExists(dir.path("stopped.vdb")));
    // A kd-tree bake is written by the bake itself.
    BakeJobOptions knn = smallBake();
    knn.backend = CacheBackend::KdTreeKnn;
    knn.voxelize = {};  // the grid and MIP levels are the octree's (refused with a kd-tree backend)
    try {
        saveBakeJob(bakeJob(scene, knn), dir.path("map.vdb"));
        ADD_FAILURE() << "no error";
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "save: a kdtree-knn bake is written by the bake itself (its output), "
                               "not saved afterwards");
    }
}

}  // namespace
}  // namespace vdb_bake
