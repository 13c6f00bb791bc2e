#include "vdb_bake/cache/cache_io.h"

#include <random>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_bake/cache/inspect.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

OctreeCache cornellWithRandomValues(int resolution) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions opt;
    opt.resolution = resolution;
    OctreeCache cache = voxelize(s, opt);
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> u(0.f, 100.f);
    for (auto& c : cache.clusters()) {
        for (int side = 0; side < 2; ++side) {
            c.irradiance[side] = openvdb::Vec3f(u(rng), u(rng), u(rng));
            c.weight[side] = u(rng);
        }
    }
    return cache;
}

std::string expectInputError(const std::string& path) {
    try {
        loadCache(path);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << "loadCache(" << path << ") did not throw InputError";
    return "";
}

TEST(CacheIo, RoundTripIsExact) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(64);
    ASSERT_GE(a.maxClustersPerVoxel(), 3);  // exercises the extra-cluster grids
    saveCache(a, dir.path("a.vdb"));
    OctreeCache b = loadCache(dir.path("a.vdb"));
    EXPECT_TRUE(a == b);
    EXPECT_EQ(b.info.resolution, 64);
    EXPECT_EQ(b.info.sceneHash, a.info.sceneHash);
    // And the comparison can fail: one changed bit is noticed.
    b.clusters()[b.clusterCount() / 2].irradiance[1][2] += 1e-3f;
    EXPECT_FALSE(a == b);
    // No temp files are left next to the output.
    size_t files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir.path(""))) (void)e, ++files;
    EXPECT_EQ(files, 1u);
}

TEST(CacheIo, FileHasNamedGridsAndMetadata) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    saveCache(a, dir.path("a.vdb"));
    FileReport r = inspectFile(dir.path("a.vdb"));
    EXPECT_TRUE(r.isCache);
    std::map<std::string, std::string> types;
    for (const auto& g : r.grids) types[g.name] = g.valueType;
    EXPECT_EQ(types["irradiance"], "vec3s");
    EXPECT_EQ(types["normal"], "vec3s");
    EXPECT_EQ(types["weight"], "float");
    EXPECT_EQ(types["cluster_count"], "int32");
    EXPECT_EQ(types["normal_1"], "vec3s");
    EXPECT_EQ(r.metadata["resolution"], "32");
    EXPECT_EQ(r.metadata["vdb_bake_version"], a.info.version);
    EXPECT_EQ(r.metadata["scene_file"], test::cornellScenePath());
    EXPECT_EQ(r.voxels, a.voxelCount());
    uint64_t sum = 0, clusters = 0;
    for (auto [n, v] : r.clusterHistogram) sum += v, clusters += uint64_t(n) * v;
    EXPECT_EQ(sum, a.voxelCount());
    EXPECT_EQ(clusters, a.clusterCount());
}

TEST(CacheIo, MissingFile) {
    EXPECT_EQ(expectInputError("/nonexistent/x.vdb"), "/nonexistent/x.vdb: no such file");
}

TEST(CacheIo, NotAVdbFile) {
    test::TempDir dir;
    std::string p = dir.write("text.vdb", "this is not a vdb file\n");
    EXPECT_NE(expectInputError(p).find("text.vdb: not a readable VDB file"), std::string::npos);
}

TEST(CacheIo, TruncatedFile) {
    test::TempDir dir;
    saveCache(cornellWithRandomValues(32), dir.path("a.vdb"));
    std::ifstream in(dir.path("a.vdb"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string p = dir.write("cut.vdb", bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(expectInputError(p).find("cut.vdb: not a readable VDB file"), std::string::npos);
}

TEST(CacheIo, VdbFromAnotherTool) {
    test::TempDir dir;
    initOpenVdb();
    auto g = openvdb::FloatGrid::create();
    g->setName("density");
    g->tree().setValue(openvdb::Coord(1, 2, 3), 1.f);
    openvdb::io::File(dir.path("other.vdb")).write({g});
    EXPECT_EQ(expectInputError(dir.path("other.vdb")),
              dir.path("other.vdb") + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
}

// Rewrites a cache file with one grid removed or replaced.
std::string rewriteWith(const test::TempDir& dir, const std::string& drop,
                        openvdb::GridBase::Ptr replacement) {
    saveCache(cornellWithRandomValues(32), dir.path("a.vdb"));
    openvdb::io::File in(dir.path("a.vdb"));
    in.open();
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    openvdb::GridPtrVec kept;
    for (auto& g : *grids)
        if (g->getName() != drop) kept.push_back(g);
    if (replacement) kept.push_back(replacement);
    openvdb::io::File(dir.path("b.vdb")).write(kept, *meta);
    return dir.path("b.vdb");
}

TEST(CacheIo, MissingGrid) {
    test::TempDir dir;
    std::string p = rewriteWith(dir, "normal_1", nullptr);
    EXPECT_EQ(expectInputError(p), p + ": grid 'normal_1' is missing");
}

TEST(CacheIo, MistypedGrid) {
    test::TempDir dir;
    auto wrong = openvdb::FloatGrid::create();
    wrong->setName("irradiance");
    std::string p = rewriteWith(dir, "irradiance", wrong);
    EXPECT_EQ(expectInputError(p), p + ": grid 'irradiance' has type float, expected vec3s");
}

TEST(CacheIo, UnwritableOutput) {
    OctreeCache a = cornellWithRandomValues(16);
    try {
        saveCache(a, "/nonexistent-dir/a.vdb");
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "/nonexistent-dir/a.vdb: directory '/nonexistent-dir' does not exist");
    }
}

}  // namespace
}  // namespace vdb_bake
