// The merge job (pipeline/merge_job.h) as a library caller runs it: shards baked in-process by
// bakeJob (BakeJobOptions::shardPath with a photon range) and merged by mergeJob give the sums
// and the cache of one bake of all photons, bit for bit; a partial merge gives the whole range's
// shard; a gap, an overlap, another layout and every validate(MergeJobOptions) refusal are
// refused by their message, writing nothing. (tests/integration/shard_test.cpp runs the same
// through the executable.)
#include "vdb_bake/pipeline/merge_job.h"

#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/shard_file.h"

namespace vdb_bake {
namespace {

// The Cornell box (split clusters, splats that trace visibility rays) at resolution 16 with 6000
// photons; shards [0, 2500) and [2500, 6000) split batch 2 (photons 2048 ... 3071) in two.
constexpr uint64_t kPhotons = 6000;

BakeJobOptions bakeOptions(uint64_t first = 0, uint64_t last = 0, const std::string& shard = "") {
    BakeJobOptions o;
    o.voxelize.grid.resolution = 16;
    o.photons.photons = kPhotons;
    o.photons.seed = 3;
    o.photons.first = first;
    o.photons.last = last;
    o.shardPath = shard;
    return o;
}

PhotonAccumulator sumsOf(const std::vector<std::string>& shards) {
    const ShardHeader h = ShardReader(shards.front()).header();
    PhotonAccumulator acc(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    for (const std::string& s : shards) ShardReader(s).addTo(acc);
    return acc;
}

template <typename E>
void expectError(const std::function<void()>& f, const std::string& message) {
    try {
        f();
        ADD_FAILURE() << "no error; expected: " << message;
    } catch (const E& e) {
        EXPECT_EQ(std::string(e.what()), message);
    } catch (const std::exception& e) {
        ADD_FAILURE() << "another error type: " << e.what() << "; expected: " << message;
    }
}

class MergeJobTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir = new test::TempDir;
        scene = new std::string(test::cornellScenePath());
        bakeJob(*scene, bakeOptions(0, 2500, a()));
        bakeJob(*scene, bakeOptions(2500, kPhotons, b()));
        bakeJob(*scene, bakeOptions(0, kPhotons, whole()));
        bakeJob(*scene, bakeOptions(2000, 3000, overlap()));
        single = new BakeJobResult(bakeJob(*scene, bakeOptions()));  // in memory, all photons
    }
    static void TearDownTestSuite() {
        delete single;
        delete scene;
        delete dir;
    }
    static std::string a() { return dir->path("a.vdbshard"); }
    static std::string b() { return dir->path("b.vdbshard"); }
    static std::string whole() { return dir->path("whole.vdbshard"); }
    static std::string overlap() { return dir->path("c.vdbshard"); }
    static MergeJobOptions merge(std::vector<std::string> shards, const std::string& output) {
        MergeJobOptions o;
        o.shards = std::move(shards);
        o.output = dir->path(output);
        return o;
    }
    static test::TempDir* dir;
    static std::string* scene;
    static BakeJobResult* single;
};
test::TempDir* MergeJobTest::dir = nullptr;
std::string* MergeJobTest::scene = nullptr;
BakeJobResult* MergeJobTest::single = nullptr;

TEST_F(MergeJobTest, TwoShardsMergeIntoTheSumsAndCacheOfOneBake) {
    // The sums: the two shards add up to the shard of [0, N), value for value.
    const PhotonAccumulator parts = sumsOf({a(), b()});
    const PhotonAccumulator all = sumsOf({whole()});
    EXPECT_TRUE(parts == all);
    EXPECT_FALSE(sumsOf({a()}) == all);  // the comparison sees a missing part
    EXPECT_EQ(ShardReader(a()).header().ranges.front().last, 2500u);
    // The cache: in either order, the merge's cache is the in-memory bake's, clusters (irradiance
    // and weights of both sides), voxels, pieces and info.
    for (const auto& order : {std::vector<std::string>{a(), b()}, std::vector<std::string>{b(), a()}}) {
        MergeJobOptions o = merge(order, "merged.vdb");
        o.statsPath = dir->path("merge.json");
        const MergeJobResult r = mergeJob(o);
        ASSERT_TRUE(r.cache);
        EXPECT_TRUE(*r.cache == *single->cache);
        EXPECT_TRUE(loadCache(o.output) == *single->cache) << "the file written";
        EXPECT_EQ(r.stats.shards, 2u);
        EXPECT_EQ(r.stats.photonsMerged, kPhotons);
        ASSERT_EQ(r.stats.ranges.size(), 1u);
        EXPECT_TRUE(r.stats.ranges[0] == (PhotonRange{0, kPhotons}));
        EXPECT_TRUE(test::fileExists(o.statsPath));
    }
    // The comparison has teeth: the bake is lit, has pieces, and another seed differs.
    const OctreeCache& c = *single->cache;
    size_t lit = 0;
    for (const Cluster& cl : c.clusters())
        lit += cl.irradiance[kFront][0] + cl.irradiance[kBack][0] > 0.f;
    EXPECT_GT(lit, c.clusterCount() / 2);
    EXPECT_FALSE(c.pieces().empty());
    BakeJobOptions seed4 = bakeOptions();
    seed4.photons.seed = 4;
    EXPECT_FALSE(*bakeJob(*scene, seed4).cache == c);
}

TEST_F(MergeJobTest, APartialMergeIsTheShardOfTheUnionOfItsRanges) {
    MergeJobOptions o = merge({b(), a()}, "ab.vdbshard");
    o.partial = true;
    const MergeJobResult r = mergeJob(o);
    EXPECT_FALSE(r.cache);
    EXPECT_TRUE(sumsOf({o.output}) == sumsOf({whole()}));
    const ShardReader p(o.output);
    ASSERT_EQ(p.header().ranges.size(), 1u);
    EXPECT_TRUE(p.header().ranges[0] == (PhotonRange{0, kPhotons}));
    ASSERT_EQ(p.header().mergedFrom.size(), 2u);  // in photon order
    EXPECT_EQ(p.header().mergedFrom[0].file, a());
    EXPECT_EQ(p.header().mergedFrom[1].file, b());
    EXPECT_EQ(headerDifference(p.header(), ShardReader(whole()).header()), "");
    // It merges like any shard.
    const MergeJobResult m = mergeJob(merge({o.output}, "from_partial.vdb"));
    EXPECT_TRUE(*m.cache == *single->cache);
}

TEST_F(MergeJobTest, AGapAndAnOverlapAreRefusedByMessage) {
    const std::string out = dir->path("refused.vdb");
    expectError<InputError>([&] { mergeJob(merge({a()}, "refused.vdb")); },
                            "merge: photons [2500, 6000) are missing: no shard given holds them (bake "
                            "them with photon_range 2500:3500, or merge partial)");
    expectError<InputError>([&] { mergeJob(merge({b()}, "refused.vdb")); },
                            "merge: photons [0, 2500) are missing: no shard given holds them (bake "
                            "them with photon_range 0:2500, or merge partial)");
    expectError<InputError>([&] { mergeJob(merge({b(), overlap(), a()}, "refused.vdb")); },
                            a() + " and " + overlap() +
                                ": both hold photons [2000, 2500) (overlapping shards would count "
                                "them twice)");
    expectError<InputError>([&] { mergeJob(merge({whole(), b()}, "refused.vdb")); },
                            whole() + " and " + b() +
                                ": both hold photons [2500, 6000) (overlapping shards would count "
                                "them twice)");
    EXPECT_FALSE(test::fileExists(out));
    // A partial merge takes a gap, never an overlap.
    MergeJobOptions p = merge({overlap(), a()}, "refused.vdbshard");
    p.partial = true;
    expectError<InputError>([&] { mergeJob(p); },
                            a() + " and " + overlap() +
                                ": both hold photons [2000, 2500) (overlapping shards would count "
                                "them twice)");
    EXPECT_FALSE(test::fileExists(p.output));
    p.shards = {a()};
    p.output = dir->path("gap.vdbshard");
    EXPECT_NO_THROW(mergeJob(p));
    // More MIP levels than the shards' grid holds (resolution 16: at most 3).
    MergeJobOptions mip = merge({a(), b()}, "refused.vdb");
    mip.mipLevels = 4;
    expectError<UsageError>([&] { mergeJob(mip); },
                            "mip_levels: at most 3 for a grid of resolution 16 (a level-L voxel is 2^L "
                            "voxels wide and the coarsest level must keep 2 across the scene), got 4");
    EXPECT_FALSE(test::fileExists(out));
}

// Shards whose layout hash is not the scene's voxelization: refused against each other (the
// first input is the reference) and, when they agree, against the grid the merge voxelizes.
TEST_F(MergeJobTest, AnotherLayoutIsRefusedByMessage) {
    const std::string a2 = dir->path("a2.vdbshard"), b2 = dir->path("b2.vdbshard");
    ShardHeader ha, hb;
    for (const auto& [from, to, h] : {std::make_tuple(a(), a2, &ha), std::make_tuple(b(), b2, &hb)}) {
        ShardReader r(from);
        *h = r.header();
        PhotonAccumulator sums(size_t(h->clusters), h->irradianceQuantum, h->weightQuantum);
        r.addTo(sums);
        h->layoutHash ^= 1;
        saveShard(*h, sums, to);
    }
    auto hex = [](uint64_t v) {
        char buf[17];
        std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)v);
        return std::string(buf);
    };
    const uint64_t layout = ShardReader(a()).header().layoutHash;
    expectError<InputError>([&] { mergeJob(merge({a2, b()}, "refused.vdb")); },
                            b() + ": not a shard of the same bake as " + a2 + ": layout_hash " +
                                hex(layout) + " vs " + hex(layout ^ 1));
    const std::string clusters = std::to_string(ha.clusters);
    expectError<InputError>([&] { mergeJob(merge({a2, b2}, "refused.vdb")); },
                            *scene + ": voxelizes to another layout than the shards' (layout hash " +
                                hex(layout) + ", " + clusters + " clusters; shards " + hex(layout ^ 1) +
                                ", " + clusters + ")");
    EXPECT_FALSE(test::fileExists(dir->path("refused.vdb")));
    // A partial merge reads no scene: it cannot tell, and keeps the shards' layout.
    MergeJobOptions p = merge({a2, b2}, "ab2.vdbshard");
    p.partial = true;
    EXPECT_EQ(mergeJob(p).header.layoutHash, layout ^ 1);
}

TEST_F(MergeJobTest, ValidateRefusesByMessage) {
    struct Case {
        std::function<void(MergeJobOptions&)> edit;
        std::string message;
    };
    const std::string out = dir->path("out.vdb");
    const std::vector<Case> cases = {
        {[](MergeJobOptions& o) { o.shards.clear(); }, "merge: no shard files given"},
        {[](MergeJobOptions& o) { o.output.clear(); },
         "output: required (the merged .vdb, or with partial a .vdbshard)"},
        {[](MergeJobOptions& o) { o.output = "out.png"; },
         "output: out.png must end in .vdb (the merged cache is an OpenVDB file)"},
        {[](MergeJobOptions& o) { o.output = "x/.vdb"; },
         "output: x/.vdb has no file name before .vdb (the merged cache is an OpenVDB file)"},
        {[](MergeJobOptions& o) { o.partial = true; },
         "output: " + out + " must end in .vdbshard (with partial the merge writes a photon shard)"},
        {[](MergeJobOptions& o) { o.shards = {a(), b(), a()}; }, "merge: " + a() + " is given twice"},
        {[](MergeJobOptions& o) { o.shards = {a(), dir->path("./a.vdbshard")}; },
         "merge: " + dir->path("./a.vdbshard") + " is given twice (as " + a() + ")"},
        {[](MergeJobOptions& o) {
             o.partial = true;
             o.output = b();
         },
         "output: " + b() + " is also an input shard"},
        {[](MergeJobOptions& o) { o.statsPath = a(); }, "stats: " + a() + " is also an input shard"},
        {[&](MergeJobOptions& o) { o.statsPath = out; }, "stats: " + out + " is also the file given to output"},
        {[&](MergeJobOptions& o) { o.scenePath = out; }, "output: " + out + " is also the scene file"},
        {[&](MergeJobOptions& o) {
             o.scenePath = *scene;
             o.statsPath = *scene;
         },
         "stats: " + *scene + " is also the scene file"},
        {[](MergeJobOptions& o) { o.mipLevels = -1; }, "mip_levels: must be >= 0, got -1"},
        {[](MergeJobOptions& o) {
             o.partial = true;
             o.output = "ab.vdbshard";
             o.mipLevels = 2;
         },
         "mip_levels: not with partial (a partial merge writes a shard)"},
        {[](MergeJobOptions& o) {
             o.partial = true;
             o.output = "ab.vdbshard";
             o.file.half = true;
         },
         "grid_style/half: not with partial (a partial merge writes a shard)"},
        {[&](MergeJobOptions& o) {
             o.partial = true;
             o.output = "ab.vdbshard";
             o.scenePath = *scene;
         },
         "scene: not with partial (a partial merge reads no scene)"},
    };
    for (const Case& c : cases) {
        MergeJobOptions o = merge({a(), b()}, "out.vdb");
        c.edit(o);
        expectError<UsageError>([&] { validate(o); }, c.message);
        // The job checks the same before reading anything.
        expectError<UsageError>([&] { mergeJob(o); }, c.message);
    }
    EXPECT_FALSE(test::fileExists(out));
    // What validate accepts: the options of the merges above.
    MergeJobOptions ok = merge({a(), b()}, "out.vdb");
    ok.mipLevels = 2;
    ok.scenePath = *scene;
    ok.statsPath = dir->path("s.json");
    ok.file.half = true;
    EXPECT_NO_THROW(validate(ok));
}

}  // namespace
}  // namespace vdb_bake
