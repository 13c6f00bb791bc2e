#include "vdb_bake/cache/vdb_file_check.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <vector>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

// OpenVDB 10 file layout (io/Archive.cc, io/File.cc, io/GridDescriptor.cc, MetaMap.cc).
constexpr int64_t kMagic = 0x56444220;
constexpr uint32_t kFirstKnownVersion = 211;  // library version numbers stored from here on
constexpr uint32_t kLastKnownVersion = 224;   // OPENVDB_FILE_VERSION_MULTIPASS_IO
constexpr uint32_t kGridOffsetsFlag = 212;
constexpr uint32_t kGridInstancing = 216;
constexpr uint32_t kAsciiUuid = 218;
constexpr uint32_t kSelectiveCompression = 220;
constexpr uint32_t kNodeMaskCompression = 222;

class Reader {
public:
    Reader(const std::string& path) : mPath(path), mIn(path, std::ios::binary | std::ios::ate) {
        if (!mIn) fail("cannot open for reading");
        mSize = uint64_t(mIn.tellg());
        mIn.seekg(0);
    }
    uint64_t size() const { return mSize; }
    uint64_t pos() const { return mPos; }

    [[noreturn]] void fail(const std::string& why) const {
        throw InputError(mPath + ": not a readable VDB file (" + why + ")");
    }
    void need(uint64_t n, const char* what) {
        if (n > mSize - mPos)
            fail(std::string("truncated: ") + what + " at byte " + std::to_string(mPos) +
                 " needs " + std::to_string(n) + " bytes, the file has " +
                 std::to_string(mSize - mPos) + " left");
    }
    template <typename T>
    T read(const char* what) {
        need(sizeof(T), what);
        T v;
        mIn.read(reinterpret_cast<char*>(&v), sizeof v);
        if (!mIn) fail(std::string("read error in ") + what);
        mPos += sizeof v;
        return v;
    }
    void skip(uint64_t n, const char* what) {
        need(n, what);
        mPos += n;
        mIn.seekg(std::streamoff(mPos));
    }
    /// A length-prefixed string (uint32 size, then the bytes), as io::readString reads it.
    std::string readString(const char* what) {
        const uint32_t n = read<uint32_t>(what);
        need(n, what);
        std::string s(n, '\0');
        mIn.read(s.data(), std::streamsize(n));
        if (!mIn) fail(std::string("read error in ") + what);
        mPos += n;
        return s;
    }
    void seek(uint64_t p, const char* what) {
        if (p > mSize)
            fail(std::string("truncated: ") + what + " at byte " + std::to_string(p) +
                 ", the file has " + std::to_string(mSize) + " bytes");
        mPos = p;
        mIn.seekg(std::streamoff(p));
    }

private:
    std::string mPath;
    std::ifstream mIn;
    uint64_t mSize = 0;
    uint64_t mPos = 0;
};

}  // namespace

void checkVdbFileStructure(const std::string& path) {
    Reader r(path);
    if (r.size() < sizeof(int64_t)) r.fail(r.size() == 0 ? "file is empty" : "too short to be a VDB file");
    if (r.read<int64_t>("magic number") != kMagic) r.fail("no VDB magic number");
    const uint32_t version = r.read<uint32_t>("file format version");
    if (version < kFirstKnownVersion || version > kLastKnownVersion) return;  // OpenVDB decides
    r.skip(2 * sizeof(uint32_t), "library version");
    bool hasGridOffsets = true;
    if (version >= kGridOffsetsFlag) hasGridOffsets = r.read<char>("header flags") != 0;
    if (version >= kSelectiveCompression && version < kNodeMaskCompression) r.skip(1, "header flags");
    r.skip(version >= kAsciiUuid ? 36 : 16, "file UUID");

    // File metadata: count, then (name, type name, uint32 byte count + value) per entry.
    const uint32_t metaCount = r.read<uint32_t>("file metadata count");
    if (metaCount > (r.size() - r.pos()) / 12)
        r.fail("truncated or corrupt: " + std::to_string(metaCount) + " file metadata entries need " +
               std::to_string(uint64_t(metaCount) * 12) + "+ bytes, the file has " +
               std::to_string(r.size() - r.pos()) + " left");
    for (uint32_t i = 0; i < metaCount; ++i) {
        r.readString("file metadata name");
        r.readString("file metadata type");
        r.skip(r.read<uint32_t>("file metadata size"), "file metadata value");
    }
    if (!hasGridOffsets) return;  // a stream-written file: grids follow inline, OpenVDB reads them

    const int32_t gridCount = r.read<int32_t>("grid count");
    if (gridCount < 0 || uint64_t(gridCount) > (r.size() - r.pos()) / 32)
        r.fail("truncated or corrupt: grid count " + std::to_string(gridCount) + ", the file has " +
               std::to_string(r.size() - r.pos()) + " bytes left");
    for (int32_t i = 0; i < gridCount; ++i) {
        const std::string name = r.readString("grid name");
        const std::string type = r.readString("grid type");
        if (type.empty()) r.fail("grid '" + name + "' has an empty type name");
        if (version >= kGridInstancing) r.readString("grid instance parent");
        const int64_t gridPos = r.read<int64_t>("grid offsets");
        const int64_t blockPos = r.read<int64_t>("grid offsets");
        const int64_t endPos = r.read<int64_t>("grid offsets");
        if (gridPos < int64_t(r.pos()) || blockPos < gridPos || endPos < blockPos)
            r.fail("grid '" + name + "' has inconsistent byte offsets");
        if (uint64_t(endPos) > r.size())
            r.fail("truncated: grid '" + name + "' ends at byte " + std::to_string(endPos) +
                   ", the file has " + std::to_string(r.size()) + " bytes");
        r.seek(uint64_t(endPos), "next grid descriptor");
    }
}

}  // namespace vdb_bake
