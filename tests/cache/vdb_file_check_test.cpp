// checkVdbFileStructure: a truncated or corrupt .vdb is refused before OpenVDB reads it (OpenVDB
// reads lengths left uninitialised by a failed read and allocates gigabytes; see the header).
#include "vdb_bake/cache/vdb_file_check.h"

#include <cstring>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/cache/cache_io.h"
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
    EXPECT_EQ(checkError(std::string(VDB_BAKE_SOURCE_DIR) + "/tests/fuzz/corpus/cache_load/other_tool.vdb"), "");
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

}  // namespace
}  // namespace vdb_bake
