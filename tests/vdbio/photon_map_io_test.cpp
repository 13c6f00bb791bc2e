// Saving and loading photon-map bakes (PointDataGrids).
#include "vdb_bake/vdbio/photon_map_io.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>

#include "test_util.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/inspect/file_report.h"
#include "vdb_bake/vdbio/vdb_file_check.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/point_file.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

PhotonMapFile smallFile(CacheBackend backend) {
    Scene s = loadScene(test::cornellScenePath());
    EmbreeScene rt(s);
    LightSet lights(s);
    PhotonOptions po;
    po.photons = 3000;
    PhotonMapFile f;
    f.info.backend = backend;
    f.info.sceneFile = s.sourcePath;
    f.info.sceneHash = s.contentHash();
    f.info.metersPerUnit = s.metersPerUnit;
    f.info.photons = po.photons;
    f.info.knn = 17;
    f.info.maxRadius = 12.5;
    f.info.seed = po.seed;
    f.info.maxDepth = po.maxDepth;
    f.info.version = "test";
    f.points = collectPhotons(rt, lights, po);
    return f;
}

// Every point comes back with its normal and value exact and its position to float rounding
// of a voxel-local offset; the metadata exactly.
TEST(PhotonMapIo, RoundTripKeepsEveryPointAndTheMetadata) {
    for (const CacheBackend backend : {CacheBackend::KdTreeKnn, CacheBackend::KdTree1nn}) {
        test::TempDir dir;
        const PhotonMapFile f = smallFile(backend);
        ASSERT_GT(f.points.size(), 3000u);
        savePhotonMap(f, dir.path("p.vdb"));
        EXPECT_EQ(cacheBackendOfFile(dir.path("p.vdb")), backend);
        const PhotonMapFile g = loadPhotonMap(dir.path("p.vdb"));
        EXPECT_EQ(g.info.backend, backend);
        EXPECT_EQ(g.info.sceneHash, f.info.sceneHash);
        EXPECT_EQ(g.info.knn, 17);
        EXPECT_EQ(g.info.maxRadius, 12.5);
        EXPECT_EQ(g.info.photons, 3000u);
        EXPECT_EQ(g.info.version, "test");
        ASSERT_EQ(g.points.size(), f.points.size());
        // The file groups points by voxel: sort both by the exact fields (and whole-unit
        // positions), then compare positions with a tolerance.
        std::vector<StoredPhoton> a = f.points, b = g.points;
        auto exactKey = [](const StoredPhoton& p) {
            return std::make_tuple(p.power.x(), p.power.y(), p.power.z(), p.normal.x(), p.normal.y(),
                                   p.normal.z(), std::round(p.position.x()), std::round(p.position.y()),
                                   std::round(p.position.z()));
        };
        auto byExact = [&](const StoredPhoton& x, const StoredPhoton& y) { return exactKey(x) < exactKey(y); };
        std::sort(a.begin(), a.end(), byExact);
        std::sort(b.begin(), b.end(), byExact);
        size_t close = 0;
        for (size_t i = 0; i < a.size(); ++i) {
            EXPECT_EQ(a[i].power, b[i].power);
            EXPECT_EQ(a[i].normal, b[i].normal);
            close += (a[i].position - b[i].position).length() < 1e-3f;  // mm scene: 1 micron
        }
        // Rounding positions to whole mm for the sort can split a tie; nearly all match in place.
        EXPECT_GT(close, a.size() * 99 / 100);
    }
}

TEST(PhotonMapIo, OctreeCacheIsNotAPhotonMap) {
    test::TempDir dir;
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 16;
    saveCache(voxelize(s, vo), dir.path("c.vdb"));
    EXPECT_EQ(cacheBackendOfFile(dir.path("c.vdb")), CacheBackend::Octree);
    try {
        loadPhotonMap(dir.path("c.vdb"));
        FAIL() << "no exception";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(dir.path("c.vdb") + ": not a photon-map bake"), std::string::npos)
            << e.what();
    }
}

TEST(PhotonMapIo, MissingPointGridAndForeignFilesAreNamed) {
    test::TempDir dir;
    initOpenVdb();
    // A vdb_bake photon-map header over a float grid named like the point grid.
    openvdb::MetaMap meta;
    meta.insertMeta("vdb_bake_version", openvdb::StringMetadata("x"));
    meta.insertMeta("cache_backend", openvdb::StringMetadata("kdtree-knn"));
    meta.insertMeta("scene_file", openvdb::StringMetadata("s"));
    meta.insertMeta("scene_hash", openvdb::StringMetadata("0123456789abcdef"));
    meta.insertMeta("meters_per_unit", openvdb::DoubleMetadata(1.0));
    meta.insertMeta("photons", openvdb::Int64Metadata(10));
    meta.insertMeta("stored_points", openvdb::Int64Metadata(0));
    meta.insertMeta("knn", openvdb::Int32Metadata(5));
    meta.insertMeta("max_radius", openvdb::DoubleMetadata(1.0));
    meta.insertMeta("precompute_stride", openvdb::Int32Metadata(4));
    meta.insertMeta("seed", openvdb::Int64Metadata(1));
    meta.insertMeta("max_depth", openvdb::Int32Metadata(5));
    auto g = openvdb::FloatGrid::create();
    g->setName("photons");
    openvdb::io::File(dir.path("wrong.vdb")).write(openvdb::GridCPtrVec{g}, meta);
    auto expectMessage = [&](const std::string& file, const std::string& msg) {
        try {
            loadPhotonMap(file);
            FAIL() << "no exception for " << file;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(msg), std::string::npos) << e.what();
        }
    };
    expectMessage(dir.path("wrong.vdb"), dir.path("wrong.vdb") + ": grid 'photons' has type Tree_float_5_4_3, expected a PointDataGrid");
    g->setName("other");
    openvdb::io::File(dir.path("none.vdb")).write(openvdb::GridCPtrVec{g}, meta);
    expectMessage(dir.path("none.vdb"), dir.path("none.vdb") + ": grid 'photons' is missing");
    openvdb::io::File(dir.path("foreign.vdb")).write(openvdb::GridCPtrVec{g});
    expectMessage(dir.path("foreign.vdb"), dir.path("foreign.vdb") + ": not a vdb_bake cache");
    dir.write("text.vdb", "hello\n");
    expectMessage(dir.path("text.vdb"), dir.path("text.vdb") + ": not a readable VDB file");
    expectMessage(dir.path("absent.vdb"), dir.path("absent.vdb") + ": no such file");
}

// vdb_bake reads the point grids it wrote, vouched for by the checksum of their bytes in the file
// metadata, and no others; point layouts the VDB check does not walk are named.
TEST(PhotonMapIo, PointGridsAreReadOnlyWhenTheirChecksumMatches) {
    test::TempDir dir;
    const std::string p = dir.path("p.vdb");
    savePhotonMap(smallFile(CacheBackend::KdTreeKnn), p);
    std::vector<VdbGridEntry> grids = checkVdbFileStructure(p);
    ASSERT_EQ(grids.size(), 1u);
    EXPECT_EQ(int(grids[0].tree), int(VdbTreeCheck::Points));
    std::string bytes;
    {
        std::ifstream in(p, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    ASSERT_EQ(grids[0].end, bytes.size());
    // One changed byte in the middle of the point data.
    std::string bad = bytes;
    bad[size_t((grids[0].begin + grids[0].end) / 2)] ^= 0x40;
    std::ofstream(dir.path("bad.vdb"), std::ios::binary) << bad;
    try {
        loadPhotonMap(dir.path("bad.vdb"));
        FAIL() << "no exception";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), dir.path("bad.vdb") +
                  ": point grid 'photons' does not match its checksum: the file is corrupt or was modified");
    }
    // inspect still lists it, from the metadata only.
    const FileReport r = inspectFile(dir.path("bad.vdb"));
    ASSERT_EQ(r.grids.size(), 1u);
    EXPECT_FALSE(r.grids[0].treeRead);
    EXPECT_GT(r.grids[0].activeVoxels, 0u);  // from the grid statistics
    EXPECT_TRUE(inspectFile(p).grids[0].treeRead);

    // Another tool's point file (no checksum).
    initOpenVdb();
    const std::vector<openvdb::Vec3f> pos{{0.f, 0.f, 0.f}, {1.f, 2.f, 3.f}};
    const openvdb::points::PointAttributeVector<openvdb::Vec3f> wrap(pos);
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrap, *xf);
    auto points = openvdb::points::createPointDataGrid<openvdb::points::NullCodec, openvdb::points::PointDataGrid>(
        *index, wrap, *xf);
    points->setName("photons");
    auto loadError = [](const std::string& path) -> std::string {
        try {
            loadPhotonMap(path);
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    // Another tool's point file (no checksum), with OpenVDB's default compression (Blosc:
    // attribute arrays in pages shared by consecutive leaves) and without (arrays per leaf).
    openvdb::io::File(dir.path("paged.vdb")).write(openvdb::GridCPtrVec{points});
    {
        openvdb::io::File f(dir.path("foreign.vdb"));
        f.setCompression(openvdb::io::COMPRESS_ACTIVE_MASK);
        f.write(openvdb::GridCPtrVec{points});
    }
    for (const char* name : {"paged.vdb", "foreign.vdb"}) {
        EXPECT_EQ(int(checkVdbFileStructure(dir.path(name))[0].tree), int(VdbTreeCheck::Points)) << name;
        EXPECT_EQ(loadError(dir.path(name)), dir.path(name) +
                  ": point grid 'photons' has no vdb_bake checksum (another tool's or an older vdb_bake's "
                  "file), and vdb_bake reads only the point grids it wrote");
        EXPECT_FALSE(inspectFile(dir.path(name)).grids[0].treeRead);
    }
    // Positions in a fixed-point codec: a layout the check does not follow, named, not read.
    auto fixed = openvdb::points::createPointDataGrid<openvdb::points::FixedPointCodec<false>,
                                                      openvdb::points::PointDataGrid>(*index, wrap, *xf);
    fixed->setName("photons");
    openvdb::io::File(dir.path("fixed.vdb")).write(openvdb::GridCPtrVec{fixed});
    const openvdb::NamePair pType = fixed->tree().cbeginLeaf()->attributeSet().descriptor().type(0);
    const std::string notFollowed = "an attribute of type " + pType.first + " with codec " + pType.second;
    const std::vector<VdbGridEntry> fx = checkVdbFileStructure(dir.path("fixed.vdb"));
    EXPECT_EQ(int(fx[0].tree), int(VdbTreeCheck::NotWalked));
    EXPECT_EQ(fx[0].unchecked, notFollowed);
    EXPECT_EQ(loadError(dir.path("fixed.vdb")), dir.path("fixed.vdb") + ": point grid 'photons' holds " +
              notFollowed + ", which vdb_bake does not read (it reads the point files it writes)");
    EXPECT_FALSE(inspectFile(dir.path("fixed.vdb")).grids[0].treeRead);
    // A PointIndexGrid: not a point data tree.
    openvdb::io::File(dir.path("index.vdb")).write(openvdb::GridCPtrVec{index});
    const std::vector<VdbGridEntry> idx = checkVdbFileStructure(dir.path("index.vdb"));
    EXPECT_EQ(int(idx[0].tree), int(VdbTreeCheck::NotWalked));
    EXPECT_EQ(idx[0].unchecked, "a tree of type " + index->tree().type());
}

std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string checkError(const std::string& path) {
    try {
        checkVdbFileStructure(path);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

// Two points in one leaf with one attribute besides P (vdb_bake's writer: Blosc, so arrays in
// pages): a file small enough to cut everywhere.
std::string twoPointFile(const test::TempDir& dir) {
    const std::vector<openvdb::Vec3f> pos{{0.1f, 0.2f, 0.3f}, {0.4f, 0.2f, 0.1f}};
    const std::vector<openvdb::Vec3f> n{{0.f, 0.f, 1.f}, {0.f, 1.f, 0.f}};
    PointAttributes attrs;
    attrs.vec3 = {{"N", &n}};
    const std::string p = dir.path("two.vdb");
    writePointFile(p, "pts", pos, attrs, openvdb::MetaMap());
    return p;
}

/// @p bytes with the first @p from (an int32 or uint64) after byte @p after set to @p to; empty
/// when there is none.
template <typename T>
std::string replaced(const std::string& bytes, size_t after, T from, T to) {
    std::string f(sizeof(T), '\0'), t(sizeof(T), '\0');
    std::memcpy(f.data(), &from, sizeof(T));
    std::memcpy(t.data(), &to, sizeof(T));
    const size_t at = bytes.find(f, after);
    if (at == std::string::npos) return "";
    std::string out = bytes;
    out.replace(at, sizeof(T), t);
    return out;
}

// The point walk (vdbio/vdb_file_check): a point file cut anywhere is refused; so are an
// attribute page larger than its arrays (OpenVDB would never read it and copy the arrays from
// nothing) and an array longer than its leaf's voxel offsets say (OpenVDB would index it past
// its points).
TEST(PointFileCheck, EveryCutABadPageAndAnArrayLongerThanItsLeafAreRefused) {
    test::TempDir dir;
    const std::string p = twoPointFile(dir);
    const std::vector<VdbGridEntry> grids = checkVdbFileStructure(p);
    ASSERT_EQ(grids.size(), 1u);
    EXPECT_EQ(int(grids[0].tree), int(VdbTreeCheck::Points));
    const std::string bytes = readFile(p);
    // Cuts through the header and metadata are VdbFileCheck.EveryTruncationIsRefused's part; the
    // node masks (8 kB of topology) are sampled, the point buffers (the last 1.5 kB) cut everywhere.
    const size_t buffers = bytes.size() - 1500;
    for (size_t cut = size_t(grids[0].begin); cut < bytes.size(); cut += cut < buffers ? 61 : 1) {
        const std::string c = dir.write("cut.vdb", bytes.substr(0, cut));
        EXPECT_NE(checkError(c), "") << "cut at " << cut << " of " << bytes.size();
    }
    // P's page header: 24 bytes stored raw (too few for Blosc), written as -24.
    const std::string bigPage = dir.write("page.vdb", replaced<int32_t>(bytes, size_t(grids[0].begin), -24, -28));
    EXPECT_EQ(checkError(bigPage), bigPage + ": not a readable VDB file (corrupt: point grid 'pts' has an "
                                             "attribute page larger than its arrays)");

    // The same points without Blosc (arrays stored per leaf), P's array metadata: size 6 + 2 * 12
    // bytes, then flags, serialization flags, length 2 -> 3 (and its size to match).
    initOpenVdb();
    const std::vector<openvdb::Vec3f> pos{{0.1f, 0.2f, 0.3f}, {0.4f, 0.2f, 0.1f}};
    const openvdb::points::PointAttributeVector<openvdb::Vec3f> wrap(pos);
    auto xf = openvdb::math::Transform::createLinearTransform(1.0);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrap, *xf);
    auto grid = openvdb::points::createPointDataGrid<openvdb::points::NullCodec, openvdb::points::PointDataGrid>(
        *index, wrap, *xf);
    grid->setName("pts");
    {
        openvdb::io::File f(dir.path("unpaged.vdb"));
        f.setCompression(openvdb::io::COMPRESS_ACTIVE_MASK);
        f.write(openvdb::GridCPtrVec{grid});
    }
    const std::string unpaged = readFile(dir.path("unpaged.vdb"));
    const size_t begin = size_t(checkVdbFileStructure(dir.path("unpaged.vdb"))[0].begin);
    std::string longer = replaced<uint64_t>(unpaged, begin, 6 + 2 * 12, 6 + 3 * 12);
    ASSERT_FALSE(longer.empty());
    const size_t meta = longer.find(std::string("\x2a\0\0\0\0\0\0\0", 8), begin);
    ASSERT_NE(meta, std::string::npos);
    uint32_t length = 0;
    std::memcpy(&length, longer.data() + meta + 10, 4);
    ASSERT_EQ(length, 2u);
    length = 3;
    std::memcpy(longer.data() + meta + 10, &length, 4);
    const std::string bad = dir.write("longer.vdb", longer);
    EXPECT_EQ(checkError(bad), bad + ": not a readable VDB file (corrupt: point grid 'pts' has a leaf of 2 points "
                                     "with an attribute array of 3)");
}

// What libFuzzer did in session 5: corrupt a photon map's point grid and forge its checksum.
// Here the checksum is re-stamped after each corruption, so only the point walk stands between
// the bytes and OpenVDB: each file is refused with one line or read without harm (run under
// ASan+UBSan in CI).
TEST(PointFileCheck, CorruptPointBytesWithARestampedChecksumAreRefusedOrReadSafely) {
    test::TempDir dir;
    const std::string p = dir.path("p.vdb");
    PhotonMapFile small = smallFile(CacheBackend::KdTree1nn);
    small.points.resize(200);
    savePhotonMap(small, p);
    const std::vector<VdbGridEntry> grids = checkVdbFileStructure(p);
    const std::string bytes = readFile(p);
    std::mt19937 rng(7);
    std::uniform_int_distribution<uint64_t> where(grids[0].begin, grids[0].end - 1);
    int refused = 0, read = 0;
    for (int i = 0; i < 600; ++i) {
        std::string bad = bytes;
        for (int k = 0; k < 1 + i % 3; ++k) bad[size_t(where(rng))] = char(rng());
        const std::string f = dir.write("bad.vdb", bad);
        try {
            stampPointGridsChecksum(f);
            loadPhotonMap(f);
            ++read;
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
            ++refused;
        }
    }
    RecordProperty("refused", refused);
    RecordProperty("read", read);
    EXPECT_GT(refused, 100);  // most corruptions break the structure
    EXPECT_GT(read, 10);      // some only change values (positions, normals, powers)
}

// Fuzzing regression (cache_load, session 5): a photon map whose point grid libFuzzer corrupted
// and whose checksum it forged; OpenVDB then read a root tile's active flag of 2 into a bool
// (UBSan). The point walk refuses it.
TEST(PointFileCheck, FuzzFoundForgedChecksumOverCorruptTopologyIsRefused) {
    const std::string f = test::sourceDir() + "/tests/data/fuzz_forged_point_checksum.vdb";
    try {
        loadPhotonMap(f);
        FAIL() << "no exception";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), f + ": not a readable VDB file (corrupt: grid 'irradiance_points' has "
                                             "16777216 root tiles, more than its bytes can hold)");
    }
}

}  // namespace
}  // namespace vdb_bake
