// checkVdbFileStructure: a truncated or corrupt .vdb is refused before OpenVDB reads it (OpenVDB
// reads lengths left uninitialised by a failed read and allocates gigabytes; see the header).
#include "vdb_bake/vdbio/vdb_file_check.h"

#include <cstring>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

std::string checkError(const std::string& path) {
    try {
        checkVdbFileStructure(path);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

class VdbFileCheck : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        sDir = new test::TempDir;
        VoxelizeOptions opt;
        opt.resolution = 24;
        saveCache(voxelize(loadScene(test::cornellScenePath()), opt), sDir->path("full.vdb"));
        sBytes = new std::string(readBytes(sDir->path("full.vdb")));
    }
    static void TearDownTestSuite() {
        delete sBytes;
        delete sDir;
    }
    static test::TempDir* sDir;
    static std::string* sBytes;
};
test::TempDir* VdbFileCheck::sDir = nullptr;
std::string* VdbFileCheck::sBytes = nullptr;

TEST_F(VdbFileCheck, CompleteFileAndForeignFilesPass) {
    EXPECT_EQ(checkError(sDir->path("full.vdb")), "");
    EXPECT_EQ(checkError(test::sourceDir() + "/tests/fuzz/corpus/cache_load/other_tool.vdb"), "");
}

// Every cut through the header, the metadata and the grid descriptors, and a sweep of cuts
// through the grid data, is reported as truncated; none reaches OpenVDB.
TEST_F(VdbFileCheck, EveryTruncationIsRefused) {
    const std::string p = sDir->path("cut.vdb");
    const size_t n = sBytes->size();
    size_t checked = 0;
    for (size_t cut = 0; cut < n; cut += (cut < 4096 ? 1 : 997)) {
        std::ofstream(p, std::ios::binary | std::ios::trunc) << sBytes->substr(0, cut);
        const std::string err = checkError(p);
        ASSERT_EQ(err.rfind(p + ": not a readable VDB file (", 0), 0u) << "cut at " << cut << ": '" << err << "'";
        if (cut >= 8) {
            ASSERT_NE(err.find("truncated"), std::string::npos) << "cut at " << cut << ": " << err;
        }
        ++checked;
    }
    EXPECT_GT(checked, 4096u);
    // The whole-file loader reports the same line.
    std::ofstream(p, std::ios::binary | std::ios::trunc) << sBytes->substr(0, n / 2);
    try {
        loadCache(p);
        FAIL() << "loadCache accepted a truncated file";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind(p + ": not a readable VDB file (truncated: grid '", 0), 0u) << e.what();
    }
}

TEST_F(VdbFileCheck, CorruptLengthsAndOffsetsAreRefused) {
    const std::string p = sDir->path("bad.vdb");
    auto withBytes = [&](size_t at, const void* v, size_t len) {
        std::string b = *sBytes;
        std::memcpy(b.data() + at, v, len);
        std::ofstream(p, std::ios::binary | std::ios::trunc) << b;
        return checkError(p);
    };
    const int64_t notMagic = 0x12345678;
    EXPECT_EQ(withBytes(0, &notMagic, 8), p + ": not a readable VDB file (no VDB magic number)");
    // Header: magic 8, version 4, library version 8, grid-offset flag 1, UUID 36 = 57 bytes; then
    // the file metadata count and the first name's length.
    const uint32_t hugeCount = 0x7fffffff;
    EXPECT_NE(withBytes(57, &hugeCount, 4)
                  .find("(truncated or corrupt: 2147483647 file metadata entries need 25769803764+ bytes, the file has "),
              std::string::npos);
    const uint32_t hugeLength = 0xfffffff0u;
    EXPECT_NE(withBytes(61, &hugeLength, 4).find("truncated: file metadata name at byte 65 needs 4294967280 bytes"),
              std::string::npos);
    std::ofstream(p, std::ios::binary | std::ios::trunc) << "";
    EXPECT_EQ(checkError(p), p + ": not a readable VDB file (file is empty)");
}

// ---- Trees: the check walks every grid to its last byte, the way OpenVDB 10 reads it. ----

/// One grid of each volume tree type the check walks, with two root children, root tiles,
/// internal-node tiles, inactive values that exercise each mask-compression flag, a half-float
/// grid, an instance, a frustum and an affine transform, and metadata of several types.
openvdb::GridPtrVec everyTreeType() {
    using namespace openvdb;
    auto f = FloatGrid::create(0.5f);
    f->setName("f");
    for (int i = 0; i < 40; ++i) f->tree().setValue(Coord(i, 2 * i, -i), float(i));
    f->tree().setValue(Coord(5000, -5000, 9000), 7.f);
    f->tree().addTile(1, Coord(8192, 0, 0), 3.f, true);            // a tile in an upper node
    f->tree().addTile(3, Coord(-4096 * 3, 0, 0), 2.f, true);        // a root tile
    f->tree().setValueOff(Coord(1, 0, 0), -0.5f);                   // -background: flag 1/3
    f->tree().setValueOff(Coord(2, 0, 0), 9.f);                     // another value: flag 4/5
    f->tree().setValueOff(Coord(3, 0, 0), 11.f);
    for (int i = 0; i < 8; ++i) f->tree().setValueOff(Coord(i, 7, 7), float(100 + i));  // flag 6
    f->insertMeta("a_float", FloatMetadata(1.5f));
    f->insertMeta("a_string", StringMetadata("text"));
    f->insertMeta("a_bool", BoolMetadata(true));
    f->insertMeta("a_vec3i", Vec3IMetadata(Vec3i(1, 2, 3)));
    f->insertMeta("a_mat4d", Mat4DMetadata(math::Mat4d::identity()));
    GridPtrVec grids{f};
    auto add = [&](GridBase::Ptr g, const char* name) {
        g->setName(name);
        grids.push_back(g);
    };
    auto d = DoubleGrid::create(0.0);
    d->tree().setValue(Coord(1, 2, 3), 4.0);
    d->setTransform(math::Transform::createFrustumTransform(BBoxd(Vec3d(0), Vec3d(10)), 0.5, 2.0, 0.1));
    add(d, "d");
    auto i32 = Int32Grid::create(-1);
    for (int i = 0; i < 600; ++i) i32->tree().setValue(Coord(i % 9, i / 9, 3), i);
    add(i32, "i32");
    auto i64 = Int64Grid::create(0);
    i64->tree().setValue(Coord(-9, 0, 9), int64_t(1) << 40);
    add(i64, "i64");
    auto v3i = Vec3IGrid::create(Vec3i(0));
    v3i->tree().setValue(Coord(0), Vec3i(1, 2, 3));
    add(v3i, "v3i");
    auto v3s = Vec3SGrid::create(Vec3s(0.f));
    for (int i = 0; i < 50; ++i) v3s->tree().setValue(Coord(i, 0, 0), Vec3s(float(i), 1.f, 2.f));
    math::Mat4d rot = math::Mat4d::identity();
    rot.preRotate(math::Y_AXIS, 0.3);
    v3s->setTransform(math::Transform::createLinearTransform(rot));
    add(v3s, "v3s");
    auto v3d = Vec3DGrid::create(Vec3d(0.0));
    v3d->tree().setValue(Coord(4, 4, 4), Vec3d(1.0));
    add(v3d, "v3d");
    auto half = FloatGrid::create(0.f);
    for (int i = 0; i < 30; ++i) half->tree().setValue(Coord(0, i, 0), 0.25f * float(i));
    half->setSaveFloatAsHalf(true);
    add(half, "half");
    auto halfVec = Vec3SGrid::create(Vec3s(0.f));
    halfVec->tree().setValue(Coord(0, 0, 9), Vec3s(1.f, 2.f, 3.f));
    halfVec->setSaveFloatAsHalf(true);
    add(halfVec, "half_vec");
    auto b = BoolGrid::create(false);
    for (int i = 0; i < 20; ++i) b->tree().setValue(Coord(i, i, 0), i % 2 == 0);
    b->tree().addTile(2, Coord(0, 0, 4096), true, true);
    add(b, "b");
    auto m = MaskGrid::create(false);
    for (int i = 0; i < 20; ++i) m->tree().setValueOn(Coord(0, i, 100));
    add(m, "m");
    add(f->copyGrid(), "f_instance");  // shares f's tree: written as an instance
    add(FloatGrid::create(1.f), "empty");
    return grids;
}

std::string writeGrids(const std::string& path, const openvdb::GridPtrVec& grids, uint32_t compression) {
    openvdb::io::File file(path);
    file.setCompression(compression);
    file.write(grids);
    file.close();
    return path;
}

TEST(VdbFileCheckTrees, EveryVolumeTreeTypeIsWalkedToItsEnd) {
    initOpenVdb();
    test::TempDir dir;
    const std::pair<uint32_t, const char*> codecs[] = {
        {openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK, "blosc"},
        {openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK, "zip"},
        {openvdb::io::COMPRESS_ACTIVE_MASK, "mask"},
        {openvdb::io::COMPRESS_NONE, "none"}};
    for (const auto& [codec, label] : codecs) {
        SCOPED_TRACE(label);
        const std::string p = writeGrids(dir.path(std::string(label) + ".vdb"), everyTreeType(), codec);
        const std::vector<VdbGridEntry> entries = checkVdbFileStructure(p);
        ASSERT_EQ(entries.size(), 13u);
        for (const VdbGridEntry& e : entries) {
            const VdbTreeCheck want = e.name == "f_instance" ? VdbTreeCheck::Instance : VdbTreeCheck::Walked;
            EXPECT_EQ(int(e.tree), int(want)) << e.name << " " << e.type;
        }
        EXPECT_EQ(findVdbGrid(entries, "half")->type, "Tree_float_5_4_3");  // suffix stripped
        EXPECT_EQ(findVdbGrid(entries, "nope"), nullptr);
        // And OpenVDB reads what the check accepted.
        openvdb::io::File file(p);
        file.open(false);
        EXPECT_EQ(file.getGrids()->size(), 13u);
    }
}

/// Where the last leaf's value chunk starts in a file whose last grid is one leaf of floats:
/// the chunk is the file's tail, after its int64 byte count.
size_t lastChunkSizeAt(const std::string& bytes) {
    for (size_t p = bytes.size() - 8; p > 0; --p) {
        int64_t n;
        std::memcpy(&n, bytes.data() + p, 8);
        if (n > 0 && p + 8 + size_t(n) == bytes.size()) return p;
    }
    return 0;
}

class VdbFileCheckCorrupt : public ::testing::Test {
protected:
    void SetUp() override {
        initOpenVdb();
        auto g = openvdb::FloatGrid::create(0.f);
        g->setName("leaf");
        for (int i = 0; i < 512; ++i) g->tree().setValue(openvdb::Coord(i % 8, (i / 8) % 8, i / 64), float(i % 7));
        g->insertMeta("a_float", openvdb::FloatMetadata(1.5f));
        path = writeGrids(dir.path("one.vdb"), {g}, openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
        bytes = readBytes(path);
        chunkAt = lastChunkSizeAt(bytes);
        ASSERT_GT(chunkAt, 0u);
        ASSERT_EQ(checkError(path), "");
    }
    std::string patched(size_t at, const void* v, size_t len, const std::string& from = "") {
        std::string b = from.empty() ? bytes : from;
        std::memcpy(b.data() + at, v, len);
        std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
        return checkError(path);
    }
    test::TempDir dir;
    std::string path, bytes;
    size_t chunkAt = 0;
};

// The fuzz finding: a leaf chunk length of 2^40 went to `new char[n]` in io::bloscFromStream.
TEST_F(VdbFileCheckCorrupt, ChunkLengthBeyondTheGridIsRefused) {
    const int64_t huge = int64_t(1) << 40;
    const std::string err = patched(chunkAt, &huge, 8);
    EXPECT_EQ(err, path + ": not a readable VDB file (truncated: grid 'leaf' leaf values compressed chunk at byte " +
                       std::to_string(chunkAt + 8) + " needs 1099511627776 bytes, the file has " +
                       std::to_string(bytes.size() - chunkAt - 8) + " left)");
    const int64_t wrongRaw = -7;  // an "uncompressed" chunk of the wrong size
    EXPECT_NE(patched(chunkAt, &wrongRaw, 8).find("has an uncompressed chunk of -7 bytes where 2048 are expected"),
              std::string::npos);
    EXPECT_THROW(loadCache(path), InputError);
}

// Blosc gets no input length and trusts the compressed size in its header.
TEST_F(VdbFileCheckCorrupt, BloscHeaderThatDisagreesWithItsChunkIsRefused) {
    const uint32_t cbytes = 1u << 30;
    EXPECT_NE(patched(chunkAt + 8 + 12, &cbytes, 4).find("whose header says 1073741824 bytes holding 2048"),
              std::string::npos);
    const uint32_t nbytes = 4096;
    EXPECT_NE(patched(chunkAt + 8 + 4, &nbytes, 4).find("holding 4096, 2048 are expected"), std::string::npos);
}

TEST_F(VdbFileCheckCorrupt, VersionsStreamsTransformsAndMetadataSizes) {
    const uint32_t v221 = 221;
    EXPECT_EQ(patched(8, &v221, 4),
              path + ": not a readable VDB file (file format version 221; vdb_bake reads 222-224 (OpenVDB 3.0 to 10);"
                     " re-save the file with a current OpenVDB)");
    const char noOffsets = 0;
    EXPECT_EQ(patched(20, &noOffsets, 1),
              path + ": not a readable VDB file (written as a stream, without grid offsets; vdb_bake reads only .vdb "
                     "files written with io::File)");
    const size_t map = bytes.find("UniformScaleMap");
    ASSERT_NE(map, std::string::npos);
    EXPECT_EQ(patched(map + 14, "q", 1),
              path + ": not a readable VDB file (grid 'leaf' has a transform of unknown type 'UniformScaleMaq')");
    // A float's stored size must be 4: OpenVDB reads 4 bytes whatever it says, then misreads the rest.
    const size_t meta = bytes.find("a_float");
    ASSERT_NE(meta, std::string::npos);
    const size_t sizeAt = meta + 7 + 4 + 5;  // name, type length, "float"
    ASSERT_EQ(bytes.compare(meta + 7 + 4, 5, "float"), 0);
    const uint32_t eight = 8;
    EXPECT_EQ(patched(sizeAt, &eight, 4),
              path + ": not a readable VDB file (corrupt: grid 'leaf' metadata 'a_float' of type float has 8 bytes, "
                     "the type has 4)");
}

// Every byte of a small cache changed to a few values: the check refuses the file with one line,
// or OpenVDB reads it (or throws) without touching memory it should not -- which only a
// sanitizer build can see (scripts/sanitize.sh asan runs this test). About 250 positions (each
// OpenVDB read of the 13 grids takes ~7 ms), an odd stride so they fall on every alignment;
// scripts/fuzz.sh cache_load does this at scale.
TEST_F(VdbFileCheck, CorruptBytesAreRefusedOrReadSafely) {
    const std::string p = sDir->path("mutant.vdb");
    size_t refused = 0, read = 0;
    const size_t stride = (sBytes->size() / 250) | 1;
    for (size_t at = 0; at < sBytes->size(); at += stride) {
        for (const uint8_t v : {uint8_t(0xff), uint8_t((*sBytes)[at] + 1)}) {
            std::string b = *sBytes;
            b[at] = char(v);
            std::ofstream(p, std::ios::binary | std::ios::trunc) << b;
            try {
                checkVdbFileStructure(p);
            } catch (const InputError& e) {
                ASSERT_EQ(std::string(e.what()).rfind(p + ": not a readable VDB file (", 0), 0u) << e.what();
                ++refused;
                continue;
            }
            try {
                openvdb::io::File file(p);
                file.open(false);
                file.getGrids();
                ++read;
            } catch (const std::exception&) {
                ++read;
            }
        }
    }
    EXPECT_GT(refused, 0u);
    EXPECT_GT(read, 0u);  // voxel values and most metadata bytes are not structure
}

}  // namespace
}  // namespace vdb_bake
