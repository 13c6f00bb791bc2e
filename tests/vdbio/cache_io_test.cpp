#include "vdb_bake/vdbio/cache_io.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_edit.h"
#include "vdb_bake/inspect/file_report.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/vdbio/vdb_file_check.h"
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
    EXPECT_EQ(types["cluster_count"], "float");  // cache_format 2
    EXPECT_EQ(types["normal_1"], "vec3s");
    EXPECT_EQ(r.metadata["cache_format"], "2");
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

TEST(CacheIo, RoundTripWithMipLevelsIsExact) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(64);
    buildMipLevels(a, 4);
    ASSERT_GE(a.mipLevels()[1].maxClustersPerVoxel(), 3);  // extra-cluster grids at a MIP level
    saveCache(a, dir.path("a.vdb"));
    EXPECT_EQ(cacheFileMipLevels(dir.path("a.vdb")), 4);
    OctreeCache b = loadCache(dir.path("a.vdb"));
    ASSERT_EQ(b.mipLevelCount(), 4);
    EXPECT_TRUE(a == b);
    for (int l = 0; l < 4; ++l) {
        EXPECT_TRUE(a.mipLevels()[size_t(l)] == b.mipLevels()[size_t(l)]) << l;
        EXPECT_EQ(b.mipLevels()[size_t(l)].info.voxelSize, a.info.voxelSize * double(2 << l));
    }
    // The comparison sees the levels: one changed value in level 3 is noticed.
    b.mipLevels()[2].clusters()[5].irradiance[0][1] += 1e-3f;
    EXPECT_FALSE(a == b);
    // A cache without levels says so, and loads with none.
    OctreeCache c = cornellWithRandomValues(16);
    saveCache(c, dir.path("c.vdb"));
    EXPECT_EQ(cacheFileMipLevels(dir.path("c.vdb")), 0);
    EXPECT_EQ(loadCache(dir.path("c.vdb")).mipLevelCount(), 0);
}

TEST(CacheIo, MipLevelGridsAndMetadata) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 3);
    saveCache(a, dir.path("a.vdb"));
    FileReport r = inspectFile(dir.path("a.vdb"));
    std::map<std::string, std::string> types;
    for (const auto& g : r.grids) types[g.name] = g.valueType;
    for (const char* l : {"_mip1", "_mip2", "_mip3"}) {
        EXPECT_EQ(types[std::string("cluster_count") + l], "float") << l;
        EXPECT_EQ(types[std::string("irradiance") + l], "vec3s") << l;
        EXPECT_EQ(types[std::string("irradiance_back") + l], "vec3s") << l;
        EXPECT_EQ(types[std::string("normal") + l], "vec3s") << l;
        EXPECT_EQ(types[std::string("area") + l], "float") << l;
        EXPECT_EQ(types[std::string("weight_back") + l], "float") << l;
    }
    EXPECT_EQ(types["irradiance_1_mip1"], "vec3s");  // the extra cluster layer at level 1
    EXPECT_EQ(r.metadata["mip_levels"], "3");
    EXPECT_EQ(std::stod(r.metadata["mip2_voxel_size"]), std::stod(r.metadata["voxel_size"]) * 4);
    EXPECT_EQ(r.metadata["mip1_cluster_layers"], std::to_string(a.mipLevels()[0].maxClustersPerVoxel()));
    // Each level's grids: its own transform and per-grid voxel_size / mip_level.
    openvdb::io::File f(dir.path("a.vdb"));
    f.open();
    auto g = f.readGrid("irradiance_mip2");
    f.close();
    EXPECT_DOUBLE_EQ(g->voxelSize()[0], 4 * a.voxelSize());
    EXPECT_NEAR((g->transform().indexToWorld(openvdb::Vec3d(0.0)) - mipOrigin(a, 2)).length(), 0.0, 1e-9);
    EXPECT_EQ(g->metaValue<int32_t>("mip_level"), 2);
    EXPECT_DOUBLE_EQ(g->metaValue<double>("voxel_size"), 4 * a.voxelSize());
    // The level-0 report is unchanged by the levels.
    EXPECT_EQ(r.voxels, a.voxelCount());
}

// Rewrites a cache with MIP levels with grids dropped or replaced and metadata changed.
std::string rewriteMips(const test::TempDir& dir, const std::string& drop, openvdb::GridBase::Ptr replacement,
                        const std::function<void(openvdb::MetaMap&)>& editMeta = {}) {
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 2);
    saveCache(a, dir.path("m.vdb"));
    openvdb::io::File in(dir.path("m.vdb"));
    in.open(/*delayLoad=*/false);  // grids outlive the file (and m.vdb is rewritten)
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    openvdb::GridPtrVec kept;
    for (auto& g : *grids)
        if (g->getName() != drop) kept.push_back(g);
    if (replacement) kept.push_back(replacement);
    if (editMeta) editMeta(*meta);
    openvdb::io::File(dir.path("bad.vdb")).write(kept, *meta);
    return dir.path("bad.vdb");
}

// A cache_format 1 file (before the key existed: int32 cluster counts) of the same cache.
void writeFormat1(const std::string& from, const std::string& to) {
    openvdb::io::File in(from);
    in.open(/*delayLoad=*/false);
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    meta->removeMeta("cache_format");
    openvdb::GridPtrVec out;
    for (auto& g : *grids) {
        g->removeMeta("cache_format");
        auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
        if (!f || g->getName().rfind("cluster_count", 0) != 0) {
            out.push_back(g);
            continue;
        }
        auto i = openvdb::Int32Grid::create(0);
        i->setName(g->getName());
        i->setTransform(g->transform().copy());
        for (auto it = f->cbeginValueOn(); it; ++it) i->tree().setValueOn(it.getCoord(), int32_t(*it));
        out.push_back(i);
    }
    openvdb::io::File(to).write(out, *meta);
}

TEST(CacheIo, ReadsCacheFormat1FilesWithInt32Counts) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 2);
    saveCache(a, dir.path("v2.vdb"));
    writeFormat1(dir.path("v2.vdb"), dir.path("v1.vdb"));
    OctreeCache b = loadCache(dir.path("v1.vdb"));
    EXPECT_TRUE(a == b);
    ASSERT_EQ(b.mipLevelCount(), 2);
    EXPECT_TRUE(a.mipLevels()[1] == b.mipLevels()[1]);
    EXPECT_TRUE(inspectFile(dir.path("v1.vdb")).isCache);
}

// A file written by vdb_bake 0.1.0 before cache_format existed (the fuzz corpus seed).
TEST(CacheIo, ReadsARealCacheFormat1File) {
    const std::string p = test::sourceDir() + "/tests/fuzz/corpus/cache_load/bake4.vdb";
    OctreeCache c = loadCache(p);
    EXPECT_EQ(c.voxelCount(), 33u);
    EXPECT_EQ(c.clusterCount(), 39u);
    EXPECT_EQ(inspectFile(p).clusterHistogram.at(2), 6u);
}

TEST(CacheIo, CacheFormatErrors) {
    test::TempDir dir;
    // A format 2 file must hold a float count, a format 1 file an int32 one.
    auto i32 = openvdb::Int32Grid::create(0);
    i32->setName("cluster_count");
    std::string p = rewriteWith(dir, "cluster_count", i32);
    EXPECT_EQ(expectInputError(p), p + ": grid 'cluster_count' has type int32, expected float (cache_format 2)");
    p = rewriteMips(dir, "", nullptr, [](openvdb::MetaMap& m) { m.removeMeta("cache_format"); });
    EXPECT_EQ(expectInputError(p), p + ": grid 'cluster_count' has type float, expected int32 (cache_format 1)");
    p = rewriteMips(dir, "", nullptr, [](openvdb::MetaMap& m) {
        m.removeMeta("cache_format");
        m.insertMeta("cache_format", openvdb::Int32Metadata(3));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'cache_format' = 3 (this vdb_bake reads 1 to 2)");
    // A count that is not a whole number.
    {
        openvdb::io::File in(dir.path("m.vdb"));
        in.open(false);
        auto count = openvdb::gridPtrCast<openvdb::FloatGrid>(in.readGrid("cluster_count")->deepCopyGrid());
        in.close();
        const openvdb::Coord c = count->cbeginValueOn().getCoord();
        count->tree().setValueOn(c, 1.5f);
        count->removeMeta(kValueChecksumKey);  // as a tool rewriting the grid (else: the checksum's error)
        p = rewriteMips(dir, "cluster_count", count);
        EXPECT_EQ(expectInputError(p), p + ": voxel (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " +
                                           std::to_string(c.z()) + ") has cluster_count 1.5, not a whole number");
    }
}

TEST(CacheIo, MipLevelErrors) {
    test::TempDir dir;
    std::string p = rewriteMips(dir, "irradiance_back_mip2", nullptr);
    EXPECT_EQ(expectInputError(p), p + ": grid 'irradiance_back_mip2' is missing");
    // A level grid on the wrong transform (shifted by a fine voxel: not aligned with level 0).
    {
        openvdb::io::File in(dir.path("m.vdb"));
        in.open(/*delayLoad=*/false);  // a delay-loaded copy would point into the freed source tree
        openvdb::GridBase::Ptr count = in.readGrid("cluster_count_mip1")->deepCopyGrid();
        in.close();
        count->transform().postTranslate(openvdb::Vec3d(count->voxelSize()[0] * 0.5, 0, 0));
        p = rewriteMips(dir, "cluster_count_mip1", count);
    }
    EXPECT_EQ(expectInputError(p), p + ": grid 'irradiance_mip1' has a different transform from 'cluster_count_mip1'");
    p = rewriteMips(dir, "", nullptr, [](openvdb::MetaMap& m) {
        m.removeMeta("mip2_voxel_size");
        m.insertMeta("mip2_voxel_size", openvdb::DoubleMetadata(1.0));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'mip2_voxel_size' is not 2^2 x 'voxel_size'");
    p = rewriteMips(dir, "", nullptr, [](openvdb::MetaMap& m) { m.removeMeta("mip1_cluster_layers"); });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'mip1_cluster_layers' is missing");
    p = rewriteMips(dir, "", nullptr, [](openvdb::MetaMap& m) {
        m.removeMeta("mip_levels");
        m.insertMeta("mip_levels", openvdb::Int32Metadata(-2));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'mip_levels' = -2 is out of range");
    // Every grid of level 1 moved together, off the level-0 lattice.
    {
        openvdb::io::File in(dir.path("m.vdb"));
        in.open(/*delayLoad=*/false);
        auto meta = in.getMetadata();
        auto grids = in.getGrids();
        in.close();
        for (auto& g : *grids)
            if (g->getName().find("_mip1") != std::string::npos)
                g->transform().postTranslate(openvdb::Vec3d(0, g->voxelSize()[0] * 0.25, 0));
        openvdb::io::File(dir.path("shifted.vdb")).write(*grids, *meta);
    }
    p = dir.path("shifted.vdb");
    EXPECT_EQ(expectInputError(p), p + ": grid 'cluster_count_mip1' is not aligned with level 0 (its voxels "
                                       "must cover 2^1 level-0 voxels each)");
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


// ---- values a load refuses (issue #28: NaN, Inf, negative irradiance, zero or NaN normals,
// an infinite voxel size and two grids of one name loaded, and rendered NaN or black) ----

std::string coordText(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " + std::to_string(c.z()) + ")";
}

// Rewrites the cache with MIP levels (rewriteMips) with the first active voxel of grid @p name
// set to @p value; returns the file and the voxel.
template <typename GridT>
std::pair<std::string, openvdb::Coord> withValue(const test::TempDir& dir, const std::string& name,
                                                 const typename GridT::ValueType& value) {
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 2);
    saveCache(a, dir.path("m.vdb"));
    return {dir.path("bad.vdb"),
            test::withFirstVoxelSet<GridT>(dir.path("m.vdb"), dir.path("bad.vdb"), name, value)};
}

TEST(CacheIo, ValuesNoBakeWritesAreRefusedNamingTheGridAndVoxel) {
    test::TempDir dir;
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    struct Vec3Case {
        std::string grid;
        openvdb::Vec3f value;
        std::string text, expected;
    };
    const std::string amounts = "expected finite numbers >= 0";
    const std::vector<Vec3Case> vec3 = {
        {"irradiance", {nan, 1.f, 1.f}, "(nan, 1, 1)", amounts},
        {"irradiance", {1.f, inf, 1.f}, "(1, inf, 1)", amounts},
        {"irradiance_back", {1.f, 1.f, -0.5f}, "(1, 1, -0.5)", amounts},
        {"irradiance_1", {-inf, 0.f, 0.f}, "(-inf, 0, 0)", amounts},
        {"irradiance_mip2", {nan, nan, nan}, "(nan, nan, nan)", amounts},
        {"normal", {0.f, 0.f, 0.f}, "(0, 0, 0)", "expected a unit normal"},
        {"normal_1", {nan, 0.f, 1.f}, "(nan, 0, 1)", "expected a unit normal"},
        {"normal_mip1", {0.f, 0.5f, 0.f}, "(0, 0.5, 0)", "expected a unit normal"},
    };
    for (const Vec3Case& c : vec3) {
        const auto [p, at] = withValue<openvdb::Vec3fGrid>(dir, c.grid, c.value);
        EXPECT_EQ(expectInputError(p), p + ": grid '" + c.grid + "' holds " + c.text + " at voxel " +
                                           coordText(at) + " (" + c.expected + ")");
    }
    struct FloatCase {
        std::string grid;
        float value;
        std::string text;
    };
    const std::vector<FloatCase> scalars = {
        {"weight", -1.f, "-1"}, {"weight_back", nan, "nan"}, {"area", inf, "inf"}, {"area_mip1", -2.f, "-2"}};
    for (const FloatCase& c : scalars) {
        const auto [p, at] = withValue<openvdb::FloatGrid>(dir, c.grid, c.value);
        EXPECT_EQ(expectInputError(p), p + ": grid '" + c.grid + "' holds " + c.text + " at voxel " +
                                           coordText(at) + " (expected a finite number >= 0)");
    }
    // What a bake writes loads: zeros, and a normal rounded to half precision.
    const auto [zero, at0] = withValue<openvdb::Vec3fGrid>(dir, "irradiance", openvdb::Vec3f(0.f));
    EXPECT_NO_THROW(loadCache(zero));
    const auto [half, at1] = withValue<openvdb::Vec3fGrid>(dir, "normal", openvdb::Vec3f(0.5774f, 0.5774f, 0.5774f));
    EXPECT_NO_THROW(loadCache(half));
}

// Of several bad voxels a load reports the first in the count grid's order, whatever the
// threads copying the grids leaf by leaf: a missing value ("lacks") and a refused one ("holds")
// alike, in the layer grids and in the cluster albedo.
TEST(CacheIo, OfSeveralBadVoxelsTheFirstIsReported) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    std::vector<openvdb::Vec3f> albedo(a.clusters().size(), openvdb::Vec3f(0.5f));
    CacheWriteOptions opt;
    opt.clusterAlbedo = &albedo;
    opt.storeClusterAlbedo = true;
    saveCache(a, dir.path("a.vdb"), opt);
    std::vector<openvdb::Coord> order;  // the count grid's order
    for (auto it = a.indexGrid().tree().cbeginValueOn(); it; ++it) order.push_back(it.getCoord());
    ASSERT_GT(order.size(), 100u);
    const openvdb::Coord first = order[7], last = order[order.size() - 3];
    // Rewrites grid @p name with @p bad set at @p at and the voxel @p off switched off.
    const auto edit = [&](const std::string& name, const openvdb::Coord& at,
                          const openvdb::Vec3f& bad, const openvdb::Coord& off) {
        openvdb::io::File in(dir.path("a.vdb"));
        in.open(false);
        auto meta = in.getMetadata();
        auto grids = in.getGrids();
        in.close();
        for (auto& g : *grids)
            if (g->getName() == name) {
                auto typed = openvdb::gridPtrCast<openvdb::Vec3fGrid>(g);
                typed->tree().setValueOn(at, bad);
                typed->tree().setValueOff(off);
                typed->removeMeta(kValueChecksumKey);
            }
        const std::string p = dir.path("bad.vdb");
        openvdb::io::File(p).write(*grids, *meta);
        return p;
    };
    const openvdb::Vec3f nan(std::numeric_limits<float>::quiet_NaN());
    std::string p = edit("irradiance", last, nan, first);
    EXPECT_EQ(expectInputError(p),
              p + ": voxel " + coordText(first) + " lacks cluster 0 in the layer-0 grids");
    p = edit("irradiance", first, nan, last);
    EXPECT_EQ(expectInputError(p), p + ": grid 'irradiance' holds (nan, nan, nan) at voxel " +
                                       coordText(first) + " (expected finite numbers >= 0)");
    p = edit("cluster_albedo", last, openvdb::Vec3f(2.f), first);
    const std::string lacks =
        p + ": voxel " + coordText(first) + " lacks cluster 0 in grid 'cluster_albedo'";
    std::vector<openvdb::Vec3f> loaded;
    CacheLoadOptions withAlbedo;
    withAlbedo.clusterAlbedo = &loaded;
    for (int way = 0; way < 2; ++way) try {
            if (way == 0) loadClusterAlbedo(p, loadCache(p));
            if (way == 1) loadCache(p, withAlbedo);
            ADD_FAILURE() << "no error";
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()), lacks);
        }
    p = edit("cluster_albedo", first, openvdb::Vec3f(2.f), last);
    try {
        loadCache(p, withAlbedo);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), p + ": grid 'cluster_albedo' holds (2, 2, 2) at voxel " +
                                             coordText(first) + " (expected an albedo in [0, 1])");
    }
}

// A count outside [1, layers] is refused after the layer grids' headers are checked, as when the
// counts were read into voxel lists after those checks: a missing grid is named first.
TEST(CacheIo, ACountOutOfRangeIsRefusedAfterTheLayerGridHeaders) {
    test::TempDir dir;
    rewriteMips(dir, "", nullptr);  // writes m.vdb
    openvdb::io::File in(dir.path("m.vdb"));
    in.open(false);
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    openvdb::Coord at;
    int layers = 0;
    for (auto& g : *grids)
        if (g->getName() == "cluster_count") {
            auto count = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
            at = count->cbeginValueOn().getCoord();
            count->tree().setValueOn(at, 0.f);
            count->removeMeta(kValueChecksumKey);
            layers = g->metaValue<int32_t>("cluster_layers");
        }
    ASSERT_GE(layers, 2);
    const std::string zero = dir.path("zero.vdb"), missing = dir.path("missing.vdb");
    openvdb::io::File(zero).write(*grids, *meta);
    openvdb::GridPtrVec kept;
    for (auto& g : *grids)
        if (g->getName() != "area_1") kept.push_back(g);
    openvdb::io::File(missing).write(kept, *meta);
    EXPECT_EQ(expectInputError(zero), zero + ": voxel " + coordText(at) +
                                          " has cluster_count 0 outside [1, " +
                                          std::to_string(layers) + "]");
    EXPECT_EQ(expectInputError(missing), missing + ": grid 'area_1' is missing");
}

// loadCache with its options is cacheFileSummary, loadCache and loadClusterAlbedo in one open.
TEST(CacheIo, LoadWithOptionsIsTheThreeCallsInOne) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 2);
    std::vector<openvdb::Vec3f> albedo(a.clusters().size());
    for (size_t c = 0; c < albedo.size(); ++c)
        albedo[c] = openvdb::Vec3f(float(c % 7) / 7.f, float(c % 5) / 5.f, float(c % 3) / 3.f);
    CacheWriteOptions opt;
    opt.clusterAlbedo = &albedo;
    opt.storeClusterAlbedo = true;
    const std::string p = dir.path("a.vdb");
    saveCache(a, p, opt);
    std::vector<openvdb::Vec3f> loaded;
    CacheLoadOptions o;
    bool checked = false;
    const CacheFileSummary expected = cacheFileSummary(p);
    o.checkSummary = [&](const CacheFileSummary& s) {
        checked = true;
        EXPECT_EQ(s.voxelSize, expected.voxelSize);
        EXPECT_EQ(s.resolution, expected.resolution);
        EXPECT_EQ(s.sceneHash, expected.sceneHash);
    };
    o.clusterAlbedo = &loaded;
    const OctreeCache b = loadCache(p, o);
    EXPECT_TRUE(checked);
    EXPECT_TRUE(a == b);
    EXPECT_TRUE(b == loadCache(p));
    EXPECT_EQ(loaded, loadClusterAlbedo(p, b));
    EXPECT_EQ(loaded, albedo);  // saveCache kept the clusters' order
    // A refusal of the summary comes before any grid is read.
    o.checkSummary = [](const CacheFileSummary&) { throw InputError("refused"); };
    EXPECT_THROW(loadCache(p, o), InputError);
    // Without the albedo grids, the albedo's error comes after the cache loaded.
    saveCache(a, dir.path("lit.vdb"));
    o.checkSummary = nullptr;
    try {
        loadCache(dir.path("lit.vdb"), o);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), dir.path("lit.vdb") +
                                             ": no per-cluster albedo (grid 'cluster_albedo'): not "
                                             "an unlit cache written by `vdb_bake voxelize`");
    }
}

// A value changed after the write (a flipped bit that still decompresses; issue #28's sweep: 1 of
// 150 single-bit flips changed a value by 0.002 W/m^2 unnoticed) is refused by the grid's value
// checksum, down to one ulp; an unchanged cache, a half one too, loads.
TEST(CacheIo, AValueChangedAfterTheWriteIsRefusedByItsChecksum) {
    test::TempDir dir;
    OctreeCache a = cornellWithRandomValues(32);
    buildMipLevels(a, 2);
    saveCache(a, dir.path("m.vdb"));
    EXPECT_NO_THROW(loadCache(dir.path("m.vdb")));
    CacheWriteOptions half;
    half.half = true;
    saveCache(a, dir.path("h.vdb"), half);
    EXPECT_NO_THROW(loadCache(dir.path("h.vdb")));
    const auto firstValue = [&](const std::string& file, const std::string& grid) {
        openvdb::io::File f(file);
        f.open(false);
        auto g = openvdb::gridPtrCast<openvdb::Vec3fGrid>(f.readGrid(grid));
        f.close();
        return g->cbeginValueOn().getValue();
    };
    for (const std::string grid : {"irradiance", "normal_mip1"}) {
        openvdb::Vec3f v = firstValue(dir.path("m.vdb"), grid);
        v[1] = std::nextafter(v[1], 2.f);  // one ulp: still a valid value
        const std::string p = dir.path("flipped.vdb");
        test::withFirstVoxelSet<openvdb::Vec3fGrid>(dir.path("m.vdb"), p, grid, v, /*keepChecksum=*/true);
        EXPECT_EQ(expectInputError(p), p + ": grid '" + grid + "' does not match its checksum (the file is "
                                           "corrupt: a value or its place in the grid changed after it was "
                                           "written)");
    }
    // Without the checksum (a file written before it) the value checks still apply, and a valid
    // value loads: ValuesNoBakeWritesAreRefusedNamingTheGridAndVoxel.
}

TEST(CacheIo, MetadataValuesOutOfRangeAreRefused) {
    test::TempDir dir;
    const double inf = std::numeric_limits<double>::infinity();
    std::string p = rewriteMips(dir, "", nullptr, [&](openvdb::MetaMap& m) {
        m.removeMeta("voxel_size");
        m.insertMeta("voxel_size", openvdb::DoubleMetadata(inf));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'voxel_size' = inf (must be finite and > 0)");
    p = rewriteMips(dir, "", nullptr, [&](openvdb::MetaMap& m) {
        m.removeMeta("meters_per_unit");
        m.insertMeta("meters_per_unit", openvdb::DoubleMetadata(std::nan("")));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'meters_per_unit' = nan (must be finite and > 0)");
    p = rewriteMips(dir, "", nullptr, [&](openvdb::MetaMap& m) {
        m.removeMeta("radius");
        m.insertMeta("radius", openvdb::DoubleMetadata(-1.0));
    });
    EXPECT_EQ(expectInputError(p), p + ": metadata 'radius' = -1 (must be finite and >= 0)");
}

// OpenVDB reads the first of two grids of one name; the second was silently ignored.
TEST(CacheIo, TwoGridsOfOneNameAreRefused) {
    test::TempDir dir;
    auto extra = openvdb::Vec3fGrid::create();
    extra->setName("irradiance");
    const std::string p = rewriteWith(dir, "", extra);
    EXPECT_EQ(expectInputError(p), p + ": two grids are named 'irradiance' (a cache holds each grid once)");
}

// A flipped byte inside a compressed block passes the structure check (which reads the
// chunks' headers, not their payload) and failed in OpenVDB with "Expected to decompress N
// bytes, got -1 bytes": the message names the file and the grid.
TEST(CacheIo, ACompressedBlockThatDoesNotDecompressNamesTheGrid) {
    test::TempDir dir;
    saveCache(cornellWithRandomValues(32), dir.path("a.vdb"));
    const auto entries = checkVdbFileStructure(dir.path("a.vdb"));
    const VdbGridEntry* g = findVdbGrid(entries, "irradiance");
    ASSERT_TRUE(g);
    std::string bytes;
    {
        std::ifstream in(dir.path("a.vdb"), std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    // Flip bytes from the grid's end backwards (its last leaves' compressed values) until a
    // load fails to decompress; every load must fail with an InputError or succeed.
    const std::string p = dir.path("flipped.vdb");
    std::string found;
    for (uint64_t at = g->end - 1; at > g->begin && at + 400 > g->end && found.empty(); --at) {
        std::string b = bytes;
        b[at] = char(b[at] ^ 0xff);
        std::ofstream(p, std::ios::binary) << b;
        try {
            loadCache(p);
        } catch (const InputError& e) {
            if (std::string(e.what()).find("decompress") != std::string::npos) found = e.what();
        }
    }
    ASSERT_FALSE(found.empty()) << "no flipped byte in the last 400 of grid 'irradiance' failed to decompress";
    EXPECT_EQ(found, p + ": grid 'irradiance' is corrupt (a compressed block does not decompress)");
}
}  // namespace
}  // namespace vdb_bake
