// Photon shards and their merge through the executable (issue #18): `bake --shard` of K shards
// split inside 1024-photon batches, `merge` into a cache whose grids are bit-identical to one bake
// of all photons (the Cornell box, whose clusters have pieces and whose splats trace visibility
// rays), merge trees, a re-run shard reproducing its bytes, and every refusal by its message.
#include <gtest/gtest.h>

#include <climits>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_bake/pipeline/merge_job.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/shard_file.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Every grid of a .vdb serialised on its own, with the file metadata that legitimately differs
// between a merged and a single bake (the command line, the shard list) removed; so equal maps
// mean equal trees, values, transforms and all other metadata, bit for bit.
std::map<std::string, std::string> gridBytes(const std::string& path,
                                             std::string* fileMeta = nullptr,
                                             bool treesOnly = false) {
    openvdb::initialize();
    openvdb::io::File f(path);
    f.open(false);
    std::map<std::string, std::string> out;
    openvdb::GridPtrVecPtr grids = f.getGrids();
    for (const openvdb::GridBase::Ptr& g : *grids) {
        g->removeMeta("command_line");
        g->removeMeta("merged_shards");
        // The grid's parts, not io::Stream (whose archive header holds a random UUID).
        std::ostringstream os(std::ios::binary);
        if (!treesOnly) {
            g->writeMeta(os);
            g->transform().write(os);
        }
        g->writeTopology(os);
        g->writeBuffers(os);
        out[g->getName()] = os.str();
    }
    if (fileMeta) {
        openvdb::MetaMap::Ptr m = f.getMetadata();
        m->removeMeta("command_line");
        m->removeMeta("merged_shards");
        *fileMeta = m->str();
    }
    f.close();
    return out;
}

// The Cornell box at resolution 32, 10000 photons: shards of 2500 split inside batches.
const std::string kGrid = " --resolution 32 --photons 10000 --seed 3";

class Shards : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir = new test::TempDir;
        scene = test::cornellScenePath();
        for (int i = 0; i < 4; ++i) {
            const CmdResult r = run("bake " + scene + kGrid + " --shard-index " +
                                        std::to_string(i) + "/4 --shard " + shard(i) + " --quiet",
                                    *dir);
            ASSERT_EQ(r.code, 0) << r.err;
        }
        const CmdResult b = run(
            "bake " + scene + kGrid + " --mip-levels 2 -o " + dir->path("single.vdb") + " --quiet",
            *dir);
        ASSERT_EQ(b.code, 0) << b.err;
    }
    static void TearDownTestSuite() {
        delete dir;
        dir = nullptr;
    }
    static std::string shard(int i) { return dir->path("s" + std::to_string(i) + ".vdbshard"); }
    static std::string shards(std::initializer_list<int> ids) {
        std::string s;
        for (int i : ids) s += " " + shard(i);
        return s;
    }
    static test::TempDir* dir;
    static std::string scene;
};
test::TempDir* Shards::dir = nullptr;
std::string Shards::scene;

TEST_F(Shards, FourShardsMergeIntoTheGridsOfOneBake) {
    // Shard i holds [floor(i N / 4), floor((i + 1) N / 4)): 2500 is inside batch 2.
    const ShardReader r1(shard(1));
    ASSERT_EQ(r1.header().ranges.size(), 1u);
    EXPECT_EQ(r1.header().ranges[0].first, 2500u);
    EXPECT_EQ(r1.header().ranges[0].last, 5000u);
    EXPECT_EQ(r1.header().photons, 10000u);
    // In any order.
    const CmdResult m = run("merge" + shards({2, 0, 3, 1}) + " -o " + dir->path("merged.vdb") +
                                " --mip-levels 2 --stats " + dir->path("merge.json"),
                            *dir);
    ASSERT_EQ(m.code, 0) << m.err;
    EXPECT_NE(m.out.find("4 shards, 10000 of 10000 photons: [0, 10000)"), std::string::npos)
        << m.out;
    const OctreeCache single = loadCache(dir->path("single.vdb"));
    const OctreeCache merged = loadCache(dir->path("merged.vdb"));
    size_t lit = 0;  // the comparison has teeth: the caches are lit, and have pieces
    for (const Cluster& c : single.clusters()) lit += c.irradiance[0][0] + c.irradiance[1][0] > 0.f;
    EXPECT_GT(lit, single.clusterCount() / 2);
    EXPECT_FALSE(single.pieces().empty());
    EXPECT_TRUE(merged == single);
    std::string metaSingle, metaMerged;
    const auto a = gridBytes(dir->path("single.vdb"), &metaSingle);
    const auto b = gridBytes(dir->path("merged.vdb"), &metaMerged);
    EXPECT_GT(a.size(), 10u);
    EXPECT_TRUE(a == b);
    EXPECT_EQ(metaSingle, metaMerged);
    // The comparison sees values: another seed changes the irradiance grids, not the normals.
    ASSERT_EQ(run("bake " + scene + " --resolution 32 --photons 10000 --seed 4 --mip-levels 2 -o " +
                      dir->path("seed4.vdb") + " --quiet",
                  *dir)
                  .code,
              0);
    const auto other = gridBytes(dir->path("seed4.vdb"), nullptr, true);
    const auto trees = gridBytes(dir->path("merged.vdb"), nullptr, true);
    EXPECT_NE(other.at("irradiance"), trees.at("irradiance"));
    EXPECT_NE(other.at("irradiance_mip2"), trees.at("irradiance_mip2"));
    EXPECT_EQ(other.at("normal"), trees.at("normal"));
    // What differs: the command line, and the shard list the merge records.
    openvdb::io::File f(dir->path("merged.vdb"));
    f.open(false);
    const std::string list = f.getMetadata()->metaValue<std::string>("merged_shards");
    f.close();
    EXPECT_NE(list.find(shard(0) + " [0, 2500); " + shard(1) + " [2500, 5000)"), std::string::npos)
        << list;
    std::ifstream js(dir->path("merge.json"));
    const nlohmann::json st = nlohmann::json::parse(js);
    EXPECT_EQ(st["shards"].get<int>(), 4);
    EXPECT_EQ(st["photons_merged"].get<uint64_t>(), 10000u);
    // A different photon split gives the same file (ranges of any size, not multiples of 1024).
    const CmdResult c = run("bake " + scene + kGrid + " --photon-range 0:1 --shard " +
                                dir->path("p0.vdbshard") + " --quiet && " + test::vdbBakeExe() +
                                " bake " + scene + kGrid + " --photon-range 1:9999 --shard " +
                                dir->path("p1.vdbshard") + " --quiet --threads 1",
                            *dir);
    ASSERT_EQ(c.code, 0) << c.err;
    const CmdResult m2 = run("merge " + dir->path("p1.vdbshard") + " " + dir->path("p0.vdbshard") +
                                 " -o " + dir->path("merged2.vdb") + " --mip-levels 2 --quiet",
                             *dir);
    ASSERT_EQ(m2.code, 0) << m2.err;
    EXPECT_TRUE(gridBytes(dir->path("merged2.vdb")) == a);
}

// Voxelize once (issue #33): `voxelize` writes the unlit cache with each cluster's albedo, and a
// bake, the shards and the merge read it instead of voxelizing: the grids of one bake, bit for bit.
TEST_F(Shards, VoxelizeOnceForTheShardsAndTheMerge) {
    const std::string vox = dir->path("vox.vdb");
    ASSERT_EQ(run("voxelize " + scene + " --resolution 32 -o " + vox + " --quiet", *dir).code, 0);
    // A bake into the voxels: the single bake's grids.
    const CmdResult b =
        run("bake " + scene + " --voxels " + vox + " --photons 10000 --seed 3 --mip-levels 2 -o " +
                dir->path("from_voxels.vdb") + " --verbose",
            *dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.err.find("instead of voxelizing"), std::string::npos) << b.err;
    std::string metaSingle, metaVoxels;
    const auto single = gridBytes(dir->path("single.vdb"), &metaSingle);
    EXPECT_TRUE(gridBytes(dir->path("from_voxels.vdb"), &metaVoxels) == single);
    EXPECT_EQ(metaSingle, metaVoxels);
    // Shards into the voxels (no grid flag: the file's), merged into the voxels.
    std::string list;
    for (int i = 0; i < 2; ++i) {
        const std::string out = dir->path("v" + std::to_string(i) + ".vdbshard");
        const CmdResult r =
            run("bake " + scene + " --voxels " + vox + " --photons 10000 --seed 3 --shard-index " +
                    std::to_string(i) + "/2 --shard " + out + " --quiet",
                *dir);
        ASSERT_EQ(r.code, 0) << r.err;
        list += " " + out;
    }
    const CmdResult m = run("merge" + list + " --voxels " + vox + " -o " +
                                dir->path("merged_voxels.vdb") + " --mip-levels 2 --quiet",
                            *dir);
    ASSERT_EQ(m.code, 0) << m.err;
    EXPECT_TRUE(gridBytes(dir->path("merged_voxels.vdb")) == single);
    // The same shards merged by voxelizing again, and the four shards of the fixture (baked
    // without --voxels) merged into the voxels: the same file too.
    ASSERT_EQ(
        run("merge" + list + " -o " + dir->path("merged_revox.vdb") + " --mip-levels 2 --quiet",
            *dir)
            .code,
        0);
    EXPECT_TRUE(gridBytes(dir->path("merged_revox.vdb")) == single);
    ASSERT_EQ(run("merge" + shards({0, 1, 2, 3}) + " --voxels " + vox + " -o " +
                      dir->path("merged_fixture.vdb") + " --mip-levels 2 --quiet",
                  *dir)
                  .code,
              0);
    EXPECT_TRUE(gridBytes(dir->path("merged_fixture.vdb")) == single);
}

TEST_F(Shards, VoxelsOfAnotherBakeOrGridAreRefusedByName) {
    const std::string vox = dir->path("vox_r.vdb"), half = dir->path("vox_half.vdb");
    ASSERT_EQ(run("voxelize " + scene + " --resolution 32 -o " + vox + " --quiet", *dir).code, 0);
    ASSERT_EQ(
        run("voxelize " + scene + " --resolution 32 --half -o " + half + " --quiet", *dir).code, 0);
    test::TempDir other;
    other.write("m.mtl", "newmtl l\nKd 0.5 0.5 0.5\nKe 1 1 1\n");
    other.write("lit.obj", "mtllib m.mtl\nusemtl l\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string out = dir->path("refused.vdb");
    struct Case {
        std::string args;
        int code;
        std::string message;
    };
    const std::vector<Case> cases = {
        {"bake " + other.path("lit.obj") + " --voxels " + vox + " -o " + out, 1,
         vox + ": voxelized from another scene than " + other.path("lit.obj") + " (scene hash "},
        {"bake " + scene + " --voxels " + dir->path("single.vdb") + " -o " + out, 1,
         dir->path("single.vdb") +
             ": --voxels takes the unlit cache of `vdb_bake voxelize`, not a bake (10000 photons"},
        {"bake " + scene + " --voxels " + half + " -o " + out, 1,
         half + ": --voxels: stored as half floats (voxelize --half)"},
        {"bake " + scene + " --voxels " + vox + " --resolution 48 -o " + out, 2,
         "--resolution contradicts --voxels " + vox + " (voxel "},
        {"bake " + scene + " --voxels " + vox + " --cache-backend kdtree-knn -o " + out, 2,
         "--cache-backend kdtree-knn: --voxels applies to the octree backend only"},
        {"bake " + scene + " --voxels " + dir->path("missing.vdb") + " -o " + out, 1,
         dir->path("missing.vdb")},
        {"bake " + scene + " --voxels " + vox + " -o " + vox, 2,
         "-o: " + vox + " is also the voxels file"},
        {"merge" + shards({0, 1, 2, 3}) + " --voxels " + vox + " --partial -o " +
             dir->path("refused.vdbshard"),
         2, "--voxels: not with --partial"},
    };
    for (const Case& c : cases) {
        const CmdResult r = run(c.args, *dir);
        EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << "\n" << r.err;
        EXPECT_FALSE(test::fileExists(out)) << c.args;
    }
    // Voxels of another grid than the shards' are refused by the layout.
    const std::string vox48 = dir->path("vox48.vdb");
    ASSERT_EQ(run("voxelize " + scene + " --resolution 48 -o " + vox48 + " --quiet", *dir).code, 0);
    const CmdResult m =
        run("merge" + shards({0, 1, 2, 3}) + " --voxels " + vox48 + " -o " + out, *dir);
    EXPECT_EQ(m.code, 1) << m.err;
    EXPECT_NE(m.err.find(vox48 + ": holds another layout than the shards'"), std::string::npos)
        << m.err;
    EXPECT_FALSE(test::fileExists(out));
}

TEST_F(Shards, MergeTreeEqualsTheFlatMerge) {
    const std::string p01 = dir->path("p01.vdbshard"), p23 = dir->path("p23.vdbshard");
    ASSERT_EQ(run("merge --partial" + shards({0, 1}) + " -o " + p01 + " --quiet", *dir).code, 0);
    ASSERT_EQ(run("merge --partial" + shards({3, 2}) + " -o " + p23 + " --quiet", *dir).code, 0);
    const CmdResult t =
        run("merge " + p01 + " " + p23 + " -o " + dir->path("tree.vdb") + " --quiet", *dir);
    ASSERT_EQ(t.code, 0) << t.err;
    const CmdResult f =
        run("merge" + shards({0, 1, 2, 3}) + " -o " + dir->path("flat.vdb") + " --quiet", *dir);
    ASSERT_EQ(f.code, 0) << f.err;
    EXPECT_TRUE(gridBytes(dir->path("tree.vdb")) == gridBytes(dir->path("flat.vdb")));
    // A partial merge of non-adjacent shards keeps a range list, and completes like any shard.
    const std::string p02 = dir->path("p02.vdbshard");
    ASSERT_EQ(run("merge --partial" + shards({2, 0}) + " -o " + p02 + " --quiet", *dir).code, 0);
    const ShardReader r(p02);
    ASSERT_EQ(r.header().ranges.size(), 2u);
    EXPECT_EQ(formatRange(r.header().ranges[0]), "[0, 2500)");
    EXPECT_EQ(formatRange(r.header().ranges[1]), "[5000, 7500)");
    ASSERT_EQ(r.header().mergedFrom.size(), 2u);
    EXPECT_EQ(r.header().mergedFrom[0].file, shard(0));
    const CmdResult g = run("merge " + p02 + shards({1}) + " -o " + dir->path("gap.vdb"), *dir);
    EXPECT_EQ(g.code, 1);
    EXPECT_NE(g.err.find("merge: photons [7500, 10000) are missing"), std::string::npos) << g.err;
    const CmdResult c =
        run("merge " + p02 + shards({3, 1}) + " -o " + dir->path("tree2.vdb") + " --quiet", *dir);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_TRUE(gridBytes(dir->path("tree2.vdb")) == gridBytes(dir->path("flat.vdb")));
    // The partial shard overlaps shard 2, which it holds.
    const CmdResult o = run("merge " + p02 + shards({1, 2, 3}) + " -o " + dir->path("o.vdb"), *dir);
    EXPECT_EQ(o.code, 1);
    EXPECT_NE(
        o.err.find(": both hold photons [5000, 7500) (overlapping shards would count them twice)"),
        std::string::npos)
        << o.err;
}

TEST_F(Shards, ARequeuedShardReproducesItsFileByteForByte) {
    const std::string again = dir->path("again.vdbshard");
    // Another thread count, and the file overwritten in place (a requeued task).
    ASSERT_EQ(run("bake " + scene + kGrid + " --shard-index 1/4 --shard " + again +
                      " --quiet --threads 1",
                  *dir)
                  .code,
              0);
    EXPECT_EQ(readBytes(again), readBytes(shard(1)));
    std::ofstream(again, std::ios::binary | std::ios::trunc) << "partial garbage";
    ASSERT_EQ(
        run("bake " + scene + kGrid + " --shard-index 1/4 --shard " + again + " --quiet", *dir)
            .code,
        0);
    EXPECT_EQ(readBytes(again), readBytes(shard(1)));
    EXPECT_NE(readBytes(shard(0)), readBytes(shard(1)));
}

TEST_F(Shards, MergeRefusesGapsOverlapsAndOtherBakes) {
    const std::string out = dir->path("refused.vdb");
    auto merge = [&](const std::string& inputs) {
        const CmdResult r = run("merge" + inputs + " -o " + out, *dir);
        EXPECT_NE(r.code, 0);
        EXPECT_FALSE(test::fileExists(out));
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        return r.err;
    };
    EXPECT_EQ(merge(shards({0, 1, 3})),
              "vdb_bake: error: merge: photons [5000, 7500) are missing: no shard given holds them "
              "(bake them with --photon-range 5000:2500, or merge --partial)\n");
    EXPECT_NE(merge(shards({0, 3})).find("merge: photons [2500, 7500) are missing"),
              std::string::npos);
    EXPECT_NE(merge(shards({1}))
                  .find("merge: photons [0, 2500) are missing and 1 more range, 7500 of "
                        "10000 photons in all"),
              std::string::npos);
    // Overlap: an explicit range across shards 0 and 1.
    const std::string ov = dir->path("ov.vdbshard");
    ASSERT_EQ(
        run("bake " + scene + kGrid + " --photon-range 2000:1000 --shard " + ov + " --quiet", *dir)
            .code,
        0);
    EXPECT_EQ(merge(shards({0, 1, 2, 3}) + " " + ov),
              "vdb_bake: error: " + shard(0) + " and " + ov +
                  ": both hold photons [2000, 2500) (overlapping shards would count them twice)\n");
    // Another seed, radius, resolution, photon count, depth, scene.
    struct Other {
        std::string flags, field;
    };
    const std::string cornellCopy = dir->path("cornell2.json");
    {
        std::string text = readBytes(scene);
        const std::string dirOf = scene.substr(0, scene.rfind('/') + 1);
        text.replace(text.find("cornell_box.obj"), 15, dirOf + "cornell_box.obj");
        text.replace(text.find("0.001"), 5, "0.002");
        std::ofstream(cornellCopy) << text;
    }
    for (const Other& o :
         {Other{" --resolution 32 --photons 10000 --seed 4", "seed (--seed) 4 vs 3"},
          Other{kGrid + " --radius 20", "radius (--radius) 20 vs "},
          Other{" --resolution 24 --photons 10000 --seed 3", "resolution (--resolution) 24"},
          Other{" --resolution 32 --photons 20000 --seed 3", "photons (--photons) 20000 vs 10000"},
          Other{kGrid + " --max-depth 3", "max_depth (--max-depth) 3 vs 100"}}) {
        const std::string other = dir->path("other.vdbshard");
        ASSERT_EQ(run("bake " + scene + o.flags + " --photon-range 7500:2500 --shard " + other +
                          " --quiet",
                      *dir)
                      .code,
                  0);
        const std::string err = merge(shards({0, 1, 2}) + " " + other);
        EXPECT_NE(
            err.find(other + ": not a shard of the same bake as " + shard(0) + ": " + o.field),
            std::string::npos)
            << err;
    }
    const std::string other = dir->path("scene2.vdbshard");
    ASSERT_EQ(run("bake " + cornellCopy + kGrid + " --photon-range 7500:2500 --shard " + other +
                      " --quiet",
                  *dir)
                  .code,
              0);
    EXPECT_NE(merge(shards({0, 1, 2}) + " " + other).find(": scene_hash "), std::string::npos);
    // The scene the merge voxelizes must be the shards'.
    const CmdResult s =
        run("merge" + shards({0, 1, 2, 3}) + " --scene " + cornellCopy + " -o " + out, *dir);
    EXPECT_EQ(s.code, 1);
    EXPECT_NE(s.err.find(cornellCopy + ": not the scene the shards were baked from"),
              std::string::npos)
        << s.err;
    // The same file twice; no file at all.
    EXPECT_NE(merge(shards({0, 0, 1, 2, 3})).find("merge: " + shard(0) + " is given twice"),
              std::string::npos);
    EXPECT_EQ(run("merge -o " + out, *dir).code, 2);
    MergeJobOptions none;
    none.output = out;
    try {
        validate(none);
        ADD_FAILURE() << "no error";
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "merge: no shard files given");
    }
}

TEST_F(Shards, CorruptTruncatedAndForeignFilesAreRefusedByName) {
    const std::string out = dir->path("bad.vdb");
    const std::string good = readBytes(shard(3));
    const std::string bad = dir->path("bad.vdbshard");
    auto refused = [&](const std::string& bytes) {
        std::ofstream(bad, std::ios::binary | std::ios::trunc) << bytes;
        const CmdResult r = run("merge" + shards({0, 1, 2}) + " " + bad + " -o " + out, *dir);
        EXPECT_EQ(r.code, 1);
        EXPECT_FALSE(test::fileExists(out));
        const CmdResult i = run("inspect " + bad, *dir);
        EXPECT_EQ(i.code, 1);
        EXPECT_NE(i.err.find(bad + ": "), std::string::npos) << i.err;
        return r.err;
    };
    std::string flipped = good;
    flipped[flipped.size() - 100] ^= 0x10;  // inside the compressed sums
    EXPECT_NE(refused(flipped).find(bad + ": corrupt shard file (chunk 1 of 1)"),
              std::string::npos);
    EXPECT_NE(refused(good.substr(0, good.size() - 9)).find(bad + ": truncated shard file"),
              std::string::npos);
    EXPECT_NE(
        refused(good.substr(0, good.size() - 1)).find(bad + ": truncated shard file (no SHARDEND"),
        std::string::npos);
    EXPECT_NE(refused(good.substr(0, 40)).find(bad + ": truncated shard file (header)"),
              std::string::npos);
    std::string header = good;
    header[30] ^= 0x01;  // inside the JSON header
    EXPECT_NE(refused(header).find(bad + ": corrupt shard header (hash mismatch)"),
              std::string::npos);
    EXPECT_NE(refused("not a shard at all").find(bad + ": not a vdb_bake photon shard"),
              std::string::npos);
    EXPECT_NE(refused(good + "x").find(bad + ": corrupt shard file (bytes after SHARDEND)"),
              std::string::npos);
}

TEST_F(Shards, EveryAddIsCheckedForOverflow) {
    // Two crafted shards of the same bake whose sums add beyond int64 in cluster 5.
    const ShardReader ref(shard(0));
    ShardHeader h = ref.header();
    PhotonAccumulator big(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    std::vector<int64_t> v(PhotonAccumulator::kSlots, 0);
    v[6] = INT64_MAX / 2 + 1;
    ASSERT_EQ(big.addChecked(5 * PhotonAccumulator::kSlots, v.data(), v.size()), SIZE_MAX);
    h.ranges = {{0, 5000}};
    saveShard(h, big, dir->path("big0.vdbshard"));
    h.ranges = {{5000, 10000}};
    saveShard(h, big, dir->path("big1.vdbshard"));
    const CmdResult r = run("merge " + dir->path("big0.vdbshard") + " " +
                                dir->path("big1.vdbshard") + " -o " + dir->path("big.vdb"),
                            *dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err,
              "vdb_bake: error: " + dir->path("big1.vdbshard") +
                  ": int64 overflow adding the sums of cluster 5 (slot 6): more photons than "
                  "the fixed-point sums hold\n");
    EXPECT_FALSE(test::fileExists(dir->path("big.vdb")));
    // The accumulator is untouched where the add would overflow.
    EXPECT_EQ(big.addChecked(5 * PhotonAccumulator::kSlots, v.data(), v.size()), 5u * 8u + 6u);
    EXPECT_EQ(big.sums(5)[6], INT64_MAX / 2 + 1);
}

TEST_F(Shards, InspectPrintsTheHeader) {
    const CmdResult t = run("inspect " + shard(1), *dir);
    ASSERT_EQ(t.code, 0) << t.err;
    EXPECT_NE(t.out.find("vdb_bake photon shard"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("  photon_ranges: [2500, 5000)\n"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("  photons: 10000\n"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("  seed: 3\n"), std::string::npos) << t.out;
    const CmdResult j = run("inspect --json " + shard(1), *dir);
    ASSERT_EQ(j.code, 0) << j.err;
    const nlohmann::json js = nlohmann::json::parse(j.out);
    EXPECT_TRUE(js["is_photon_shard"].get<bool>());
    EXPECT_EQ(js["shard"]["photons"].get<uint64_t>(), 10000u);
    EXPECT_EQ(js["shard"]["photon_ranges"][0][0].get<uint64_t>(), 2500u);
    EXPECT_EQ(js["shard"]["resolution"].get<int>(), 32);
}

// --accumulator (the shared accumulator for caches too large for a copy per thread): a bad mode
// is refused by name, exit 2, nothing written.
TEST(AccumulatorFlag, BadModesAreRefusedByName) {
    test::TempDir dir;
    const std::string base = "bake " + test::cornellScenePath() +
                             " --resolution 16 --photons 1000 -o " + dir.path("x.vdb");
    const std::string e = "vdb_bake: error: --accumulator: ";
    for (const auto& [arg, msg] : std::vector<std::pair<std::string, std::string>>{
             {"''", "must not be empty"},
             {"Shared", "unknown mode 'Shared' (use auto, per-thread or shared)"},
             {"nan", "unknown mode 'nan' (use auto, per-thread or shared)"},
             {"1", "unknown mode '1' (use auto, per-thread or shared)"}}) {
        const CmdResult r = run(base + " --accumulator " + arg, dir);
        EXPECT_EQ(r.code, 2) << arg;
        EXPECT_EQ(r.err, e + msg + "\n") << arg;
        EXPECT_FALSE(test::fileExists(dir.path("x.vdb"))) << arg;
    }
}

TEST(ShardFlags, BadRangesAndCombinationsAreRefusedByName) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    const std::string base = "bake " + scene + " --resolution 16 --photons 10000";
    const std::string sh = " --shard " + dir.path("x.vdbshard");
    auto err = [&](const std::string& args) {
        const CmdResult r = run(args, dir);
        EXPECT_EQ(r.code, 2) << args;
        EXPECT_FALSE(test::fileExists(dir.path("x.vdbshard")));
        return r.err;
    };
    const std::string e = "vdb_bake: error: ";
    EXPECT_EQ(err(base + sh + " --shard-index 4/4"),
              e + "--shard-index 4/4: I must be in [0, K), shards are numbered from 0\n");
    EXPECT_EQ(err(base + sh + " --shard-index 0/0"), e + "--shard-index 0/0: K must be >= 1\n");
    EXPECT_EQ(err(base + sh + " --shard-index 3"),
              e + "--shard-index 3: expected I/K with whole numbers 0 <= I < K, e.g. 0/4\n");
    EXPECT_EQ(
        err(base + sh + " --shard-index 0/20000"),
        e + "--shard-index 0/20000: K must be <= --photons (10000), else a shard would be empty\n");
    EXPECT_EQ(err(base + sh + " --photon-range 9000:2000"),
              e + "--photon-range 9000:2000: START+COUNT must be <= --photons (10000)\n");
    EXPECT_EQ(err(base + sh + " --photon-range 5:0"),
              e + "--photon-range 5:0: COUNT must be >= 1\n");
    EXPECT_EQ(err(base + sh + " --photon-range x:5"),
              e + "--photon-range x:5: expected START:COUNT with whole numbers, e.g. 0:250000\n");
    EXPECT_EQ(err(base + sh + " --photon-range 0:5 --shard-index 0/2"),
              e + "--shard-index: not with --photon-range (give one of them)\n");
    EXPECT_EQ(err(base + " -o " + dir.path("a.vdb") + " --shard-index 0/2"),
              e + "--shard-index: needs --shard OUT.vdbshard\n");
    EXPECT_EQ(err(base + " -o " + dir.path("a.vdb") + " --photon-range 0:5"),
              e + "--photon-range: needs --shard OUT.vdbshard\n");
    EXPECT_EQ(err(base + sh),
              e + "--shard: needs --shard-index I/K or --photon-range START:COUNT\n");
    EXPECT_EQ(err(base + sh + " --shard-index 0/2 -o " + dir.path("a.vdb")),
              e + "-o: not with --shard (a shard bake writes only the shard; `vdb_bake merge` "
                  "writes the .vdb)\n");
    EXPECT_EQ(err(base), e + "-o: required (the baked .vdb; or --shard OUT.vdbshard for one shard "
                             "of a split bake)\n");
    EXPECT_EQ(err(base + sh + " --shard-index 0/2 --target-error 0.1")
                  .find(e + "--target-error: not with --shard ("),
              0u);
    EXPECT_EQ(err(base + sh + " --shard-index 0/2 --mip-levels 2"),
              e + "--mip-levels: not with --shard (give it to `vdb_bake merge`, which writes the "
                  ".vdb)\n");
    EXPECT_EQ(err(base + sh + " --shard-index 0/2 --half"),
              e + "--grid-style/--half: not with --shard (give them to `vdb_bake merge`, which "
                  "writes the .vdb)\n");
    EXPECT_EQ(err(base + sh + " --shard-index 0/2 --cache-backend kdtree-knn"),
              e + "--shard: applies to the octree backend only\n");
    EXPECT_FALSE(test::fileExists(dir.path("a.vdb")));
}

}  // namespace
}  // namespace vdb_bake
