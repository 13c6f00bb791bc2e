#include "vdb_bake/vdbio/vdb_file_check.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <set>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/Metadata.h>
#include <openvdb/io/GridDescriptor.h>
#include <openvdb/points/StreamCompression.h>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

// OpenVDB 10 file layout (io/Archive.cc, io/File.cc, io/GridDescriptor.cc, MetaMap.cc,
// math/Transform.cc, math/Maps.h, tree/{Tree,RootNode,InternalNode,LeafNode}.h,
// io/Compression.{h,cc}, io/DelayedLoadMetadata.cc; for point grids Grid.h (multi-pass buffers),
// points/PointDataGrid.h, points/AttributeSet.{h,cc}, points/AttributeArray.h).
constexpr int64_t kMagic = 0x56444220;
constexpr uint32_t kFirstVersion = 222;  // OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION (OpenVDB 3.0)
constexpr uint32_t kLastVersion = 224;   // OPENVDB_FILE_VERSION_MULTIPASS_IO (OpenVDB 10)
constexpr uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;
constexpr int8_t kNoMaskAndAllVals = 6;  // io::NO_MASK_AND_ALL_VALS; 0..5 are the other flags
constexpr uint32_t kBloscHeaderBytes = 16;
constexpr char kHalfSuffix[] = "_HalfFloat";
constexpr char kPointDataTree[] = "Tree_ptdataidx32_5_4_3";

/// Reads a file with every read bounded by a byte limit (the file, or the current grid's range).
class Reader {
public:
    explicit Reader(const std::string& path) : mPath(path), mBuffer(1 << 20) {
        // A large stream buffer, and skips within it read through rather than seek (a seek drops
        // the buffer): a cache is mostly small chunks, walked one header at a time.
        mIn.rdbuf()->pubsetbuf(mBuffer.data(), std::streamsize(mBuffer.size()));
        mIn.open(path, std::ios::binary | std::ios::ate);
        if (!mIn) fail("cannot open for reading");
        mSize = uint64_t(mIn.tellg());
        mLimit = mSize;
        mIn.seekg(0);
    }
    uint64_t size() const { return mSize; }
    uint64_t pos() const { return mPos; }
    uint64_t left() const { return mLimit - mPos; }
    uint64_t limit() const { return mLimit; }
    void setLimit(uint64_t l) { mLimit = l; }

    [[noreturn]] void fail(const std::string& why) const {
        throw InputError(mPath + ": not a readable VDB file (" + why + ")");
    }
    /// Names the part being read in every message ("grid 'density' "), until reset.
    void setContext(std::string c) { mContext = std::move(c); }
    const std::string& context() const { return mContext; }
    void need(uint64_t n, const char* what) {
        if (n > left()) {
            if (mLimit == mSize)
                fail("truncated: " + mContext + what + " at byte " + std::to_string(mPos) +
                     " needs " + std::to_string(n) + " bytes, the file has " +
                     std::to_string(left()) + " left");
            fail("corrupt: " + mContext + what + " at byte " + std::to_string(mPos) + " needs " +
                 std::to_string(n) + " bytes, " + std::to_string(left()) +
                 " are left before byte " + std::to_string(mLimit));
        }
    }
    void bytes(void* dst, uint64_t n, const char* what) {
        need(n, what);
        mIn.read(static_cast<char*>(dst), std::streamsize(n));
        if (!mIn) fail("read error in " + mContext + what);
        mPos += n;
    }
    template <typename T>
    T read(const char* what) {
        T v;
        bytes(&v, sizeof v, what);
        return v;
    }
    void skip(uint64_t n, const char* what) {
        need(n, what);
        mPos += n;
        if (n <= 64 * 1024)
            mIn.ignore(std::streamsize(n));
        else
            mIn.seekg(std::streamoff(mPos));
        if (!mIn) fail("read error in " + mContext + what);
    }
    /// A length-prefixed string (uint32 size, then the bytes), as io::readString reads it.
    std::string readString(const char* what) {
        const uint32_t n = read<uint32_t>(what);
        need(n, what);
        std::string s(n, '\0');
        bytes(s.data(), n, what);
        return s;
    }
    void seek(uint64_t p, const char* what) {
        if (p > mSize)
            fail("truncated: " + mContext + what + " at byte " + std::to_string(p) +
                 ", the file has " + std::to_string(mSize) + " bytes");
        mPos = p;
        mIn.seekg(std::streamoff(p));
    }

private:
    std::string mPath, mContext;
    std::vector<char> mBuffer;
    std::ifstream mIn;
    uint64_t mSize = 0, mLimit = 0, mPos = 0;
};

/// The value types of the volume trees the check walks: bytes per value as stored, and as stored
/// by a grid saved with saveFloatAsHalf (0: not a real type, stored at full size anyway).
/// Bool and mask trees keep their leaf values as bit masks (LeafNodeBool.h, LeafNodeMask.h).
enum class LeafKind { Values, Bool, Mask };
struct ValueType {
    const char* tree;
    uint32_t bytes;
    uint32_t halfBytes;
    LeafKind leaf;
};
constexpr std::array<ValueType, 10> kValueTypes{{
    {"Tree_float_5_4_3", 4, 2, LeafKind::Values},
    {"Tree_double_5_4_3", 8, 2, LeafKind::Values},
    {"Tree_int32_5_4_3", 4, 0, LeafKind::Values},
    {"Tree_int64_5_4_3", 8, 0, LeafKind::Values},
    {"Tree_vec3i_5_4_3", 12, 0, LeafKind::Values},
    {"Tree_vec3s_5_4_3", 12, 6, LeafKind::Values},
    {"Tree_vec3d_5_4_3", 24, 6, LeafKind::Values},
    {"Tree_bool_5_4_3", 1, 0, LeafKind::Bool},
    {"Tree_mask_5_4_3", 1, 0, LeafKind::Mask},
    // PointDataGrid: internal nodes and the root store PointDataIndex32 values like a volume
    // tree; its leaves are walked by GridWalker::pointBuffers.
    {kPointDataTree, 4, 0, LeafKind::Values},
}};

/// Attribute array types (value type, codec) the point walk knows, and bytes per stored value.
struct AttributeType {
    const char* type;
    const char* codec;
    uint32_t bytes;
};
constexpr std::array<AttributeType, 7> kAttributeTypes{{
    {"vec3s", "null", 12},
    {"float", "null", 4},
    {"int32", "null", 4},
    {"int64", "null", 8},
    {"double", "null", 8},
    {"vec3d", "null", 24},
    {"vec3i", "null", 12},
}};
constexpr uint8_t kAttrConstantStride = 0x8;  // AttributeArray::CONSTANTSTRIDE
constexpr uint8_t kWriteStrided = 0x1, kWriteUniform = 0x2, kWritePaged = 0x8;  // SerializationFlag
constexpr uint32_t kLeafVoxels = 512;
// OpenVDB allocates a Blosc chunk's decompressed size as its header says (twice over for pages):
// pages above this (OpenVDB writes 1 MiB pages, larger only for one leaf's array of more than
// ~87k points) are not followed, so a crafted header cannot make a read allocate gigabytes.
constexpr uint64_t kMaxBloscBytes = 256ull << 20;

/// Thrown inside a point grid's walk at a layout the check does not follow (Blosc-paged
/// attributes, an unknown attribute type, ...): the grid is then reported NotWalked.
struct NotFollowed {
    std::string why;
};

// Node layout of the standard 5-4-3 tree.
constexpr uint32_t kLog2[3] = {5, 4, 3};    // internal (upper), internal (lower), leaf
constexpr uint32_t kTotal[3] = {12, 7, 3};  // log2 of each node's width in voxels
uint32_t nodeValues(int level) {
    return 1u << (3 * kLog2[level]);
}
uint32_t maskBytes(int level) {
    return nodeValues(level) / 8;
}

using Mask = std::vector<uint64_t>;
using Coord = std::array<int32_t, 3>;
struct Leaf {
    Mask mask;
    Coord origin;
};

uint32_t countOn(const Mask& m) {
    uint32_t n = 0;
    for (uint64_t w : m) n += uint32_t(__builtin_popcountll(w));
    return n;
}

/// A Blosc chunk's header (blosc.h: version, versionlz, flags, typesize, nbytes, blocksize,
/// cbytes). OpenVDB gives Blosc no input length, Blosc trusts cbytes: it must be the chunk's size.
/// The sizes Blosc header @p h (nullptr: none) states, against the chunk's and the expected size.
void bloscSizes(const Reader& r, const std::string& where, const uint8_t* h, uint64_t chunkBytes,
                uint64_t expectBytes) {
    uint32_t nbytes = 0, cbytes = 0;
    if (h) {
        std::memcpy(&nbytes, h + 4, 4);
        std::memcpy(&cbytes, h + 12, 4);
    }
    if (!h || nbytes != expectBytes || cbytes != chunkBytes)
        r.fail("corrupt: " + r.context() + where + " is a Blosc chunk of " +
               std::to_string(chunkBytes) + " bytes whose header says " + std::to_string(cbytes) +
               " bytes holding " + std::to_string(nbytes) + ", " + std::to_string(expectBytes) +
               " are expected");
}

void bloscHeader(Reader& r, const std::string& where, uint64_t chunkBytes, uint64_t expectBytes) {
    if (chunkBytes < kBloscHeaderBytes)
        r.fail("corrupt: " + r.context() + where + " is a " + std::to_string(chunkBytes) +
               "-byte Blosc chunk, shorter than a Blosc header");
    uint8_t h[kBloscHeaderBytes];
    r.bytes(h, sizeof h, "Blosc chunk header");
    bloscSizes(r, where, h, chunkBytes, expectBytes);
}

void metaMap(Reader& r, const std::string& owner);

/// Walks one grid from its compression flags to its end, as Archive::readGrid reads it.
class GridWalker {
public:
    GridWalker(Reader& reader, std::string grid, const ValueType* vt, bool saveAsHalf)
        : r(reader), mGrid(std::move(grid)), mType(vt), mHalf(saveAsHalf) {}

    void compressionFlags() { mCompression = r.read<uint32_t>("compression flags"); }

    void transform() {
        const std::string type = r.readString("transform type");
        mapData(type, 0);
    }

    void tree() {
        r.read<int32_t>("tree buffer count");  // OpenVDB only warns when it is not 1
        const uint32_t vb = mType->bytes;
        value("background value");
        const uint32_t numTiles = r.read<uint32_t>("root tile count");
        const uint32_t numChildren = r.read<uint32_t>("root child count");
        if (uint64_t(numTiles) * (12 + vb + 1) > r.left())
            r.fail("corrupt: grid '" + mGrid + "' has " + std::to_string(numTiles) +
                   " root tiles, more than its bytes can hold");
        std::set<Coord> keys;
        auto rootKey = [&](const char* what) {
            Coord c;
            r.bytes(c.data(), sizeof c, what);
            const int32_t align = int32_t(1u << kTotal[0]) - 1;
            if ((c[0] & align) || (c[1] & align) || (c[2] & align))
                r.fail("corrupt: grid '" + mGrid + "' has a " + what + " at (" +
                       std::to_string(c[0]) + "," + std::to_string(c[1]) + "," +
                       std::to_string(c[2]) + "), not on a root-node boundary");
            if (!keys.insert(c).second)
                r.fail("corrupt: grid '" + mGrid + "' has two root entries at (" +
                       std::to_string(c[0]) + "," + std::to_string(c[1]) + "," +
                       std::to_string(c[2]) + ")");
            return c;
        };
        for (uint32_t i = 0; i < numTiles; ++i) {
            rootKey("root tile");
            value("root tile value");
            const uint8_t active = r.read<uint8_t>("root tile state");
            if (active > 1)
                r.fail("corrupt: grid '" + mGrid + "' has a root tile whose active flag is " +
                       std::to_string(active));
        }
        // RootNode keeps its children in a std::map: buffers are read in coordinate order.
        std::vector<std::pair<Coord, std::vector<Leaf>>> children;
        for (uint32_t i = 0; i < numChildren; ++i) {
            const Coord origin = rootKey("root child");
            std::vector<Leaf> leaves;
            internalTopology(0, origin, leaves);
            children.emplace_back(origin, std::move(leaves));
        }
        std::sort(children.begin(), children.end(),
                  [](const auto& a, const auto& b) { return a.first < b.first; });
        mTopologyEnd = r.pos();
        std::vector<Leaf> leaves;  // in the order their buffers are stored
        for (auto& child : children)
            for (Leaf& leaf : child.second) leaves.push_back(std::move(leaf));
        if (mType->tree == std::string(kPointDataTree)) return pointBuffers(leaves);
        for (const Leaf& leaf : leaves) leafBuffer(leaf);
    }

    uint64_t topologyEnd() const { return mTopologyEnd; }

private:
    /// A value stored raw (RootNode reads them with sizeof(ValueType), half or not). A bool is
    /// read into a C++ bool, where anything but 0 or 1 is undefined behaviour.
    void value(const char* what) {
        if (mType->leaf == LeafKind::Values) return r.skip(mType->bytes, what);
        const uint8_t b = r.read<uint8_t>(what);
        if (b > 1)
            r.fail("corrupt: grid '" + mGrid + "' has a bool " + what + " of " + std::to_string(b));
    }

    void mapData(const std::string& type, int depth) {
        // Bytes each math::Map's read() takes (Maps.h): Mat4d; five or six Vec3d.
        if (type == "AffineMap" || type == "UnitaryMap") return r.skip(128, "transform");
        if (type == "ScaleMap" || type == "UniformScaleMap") return r.skip(120, "transform");
        if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap")
            return r.skip(144, "transform");
        if (type == "TranslationMap") return r.skip(24, "transform");
        if (type == "NonlinearFrustumMap" && depth == 0) {
            r.skip(48 + 16, "frustum transform");  // BBoxd, taper, depth
            return mapData(r.readString("frustum transform's second map type"), depth + 1);
        }
        r.fail("grid '" + mGrid + "' has a transform of unknown type '" + conciseMessage(type, 60) +
               "'");
    }

    Mask readMask(int level, const char* what) {
        Mask m(maskBytes(level) / 8);
        r.bytes(m.data(), maskBytes(level), what);
        return m;
    }

    void internalTopology(int level, const Coord& origin, std::vector<Leaf>& leaves) {
        const Mask childMask = readMask(level, "node child mask");
        const Mask valueMask = readMask(level, "node value mask");
        for (size_t w = 0; w < childMask.size(); ++w)
            if (childMask[w] & valueMask[w])
                r.fail("corrupt: grid '" + mGrid +
                       "' has a node whose child and value masks overlap");
        compressedValues(nodeValues(level), valueMask, false);
        const uint32_t children = countOn(childMask);
        // Each child needs at least its masks: refuse an impossible count before recursing.
        const uint64_t minChild = level == 1 ? maskBytes(2) : 2ull * maskBytes(level + 1);
        if (uint64_t(children) * minChild > r.left())
            r.fail("corrupt: grid '" + mGrid + "' has a node with " + std::to_string(children) +
                   " children, more than its bytes can hold");
        const uint32_t log2 = kLog2[level], childTotal = kTotal[level + 1];
        for (uint32_t i = 0; i < nodeValues(level); ++i) {
            if (!(childMask[i / 64] >> (i % 64) & 1)) continue;
            // InternalNode::offsetToLocalCoord, scaled to the child's width.
            const Coord c{origin[0] + int32_t((i >> (2 * log2)) << childTotal),
                          origin[1] + int32_t(((i >> log2) & ((1u << log2) - 1)) << childTotal),
                          origin[2] + int32_t((i & ((1u << log2) - 1)) << childTotal)};
            if (level == 1)
                leaves.push_back({readMask(2, "leaf value mask"), c});
            else
                internalTopology(level + 1, c, leaves);
        }
    }

    void leafBuffer(const Leaf& leaf) {
        // LeafNode::readBuffers: the value mask again (seeked over or reloaded, depending on the
        // stream; OpenVDB writes the same mask twice, a file where they differ is refused so
        // whichever one OpenVDB uses is the one counted below), then the values. Bool and mask
        // leaves store their origin too (read into the node: it must be where the node is), and
        // bool leaves their values as one more bit mask.
        if (readMask(2, "leaf buffer mask") != leaf.mask)
            r.fail("corrupt: grid '" + mGrid +
                   "' has a leaf whose buffer mask differs from its topology mask");
        if (mType->leaf == LeafKind::Values)
            return compressedValues(nodeValues(2), leaf.mask, true);
        Coord origin;
        r.bytes(origin.data(), sizeof origin, "leaf origin");
        if (origin != leaf.origin)
            r.fail("corrupt: grid '" + mGrid + "' has a leaf stored with origin (" +
                   std::to_string(origin[0]) + "," + std::to_string(origin[1]) + "," +
                   std::to_string(origin[2]) + ") at (" + std::to_string(leaf.origin[0]) + "," +
                   std::to_string(leaf.origin[1]) + "," + std::to_string(leaf.origin[2]) + ")");
        if (mType->leaf == LeafKind::Bool) r.skip(maskBytes(2), "leaf values");
    }

    /// One attribute array of one leaf, as AttributeArray::readMetadata leaves it.
    struct Array {
        uint32_t bytesPerValue;
        bool uniform;
        bool paged;
        uint64_t storedBytes;  // the bytes its buffer pass reads (or takes from its page)
        uint64_t dataBytes;    // the bytes OpenVDB uses (and Blosc must produce)
        uint32_t size;         // points in the array
    };

    /// compression::PagedInputStream of one attribute: Blosc pages shared by consecutive leaves'
    /// arrays. Page headers come in the attribute's size pass, page data in its values pass.
    struct Page {
        int32_t compressed;     // > 0 a Blosc chunk of that many bytes, else -(raw bytes)
        uint32_t uncompressed;  // bytes the page holds
    };
    struct PageStream {
        std::vector<Page> pages;
        uint64_t index = 0, uncompressed = 0;  // PagedInputStream's mByteIndex, mUncompressedBytes
    };

    /// PagedInputStream::createHandle (size pass): a new page header whenever the current page
    /// is used up; the array must fit in its page (PageHandle::read copies it out unchecked).
    void pageHandle(PageStream& s, const Array& a) {
        if (s.index == s.uncompressed) {
            const int32_t c = r.read<int32_t>("attribute page size");
            int64_t u = c > 0 ? r.read<int32_t>("attribute page uncompressed size") : -int64_t(c);
            if (u <= 0 || u > std::numeric_limits<int32_t>::max())
                r.fail("corrupt: point grid '" + mGrid + "' has an attribute page of " +
                       std::to_string(u) + " bytes");
            s.pages.push_back({c, uint32_t(u)});
            s.index = 0;
            s.uncompressed = uint64_t(u);
        }
        if (s.index + a.storedBytes > s.uncompressed)
            r.fail("corrupt: point grid '" + mGrid + "' has an attribute array of " +
                   std::to_string(a.storedBytes) + " bytes beyond the end of its " +
                   std::to_string(s.uncompressed) + "-byte page");
        s.index += a.storedBytes;
    }

    /// PagedInputStream::read (values pass): each page's data when its first array comes, a raw
    /// block or a Blosc chunk (Page::decompress sizes its buffer by the chunk's own header).
    void pageRead(PageStream& s, size_t& nextPage, const Array& a) {
        if (s.index == s.uncompressed) {
            if (nextPage >= s.pages.size())
                r.fail("corrupt: point grid '" + mGrid +
                       "' reads more attribute pages than it has");
            const Page& page = s.pages[nextPage++];
            if (page.compressed > 0) {
                // bloscCompress pads blocks of 48-127 bytes to 128 (BLOSC_PAD_BYTES).
                const uint64_t padded = page.uncompressed < 128 ? 128 : page.uncompressed;
                bloscChunk(uint64_t(page.compressed), "attribute page", padded);
            } else {
                r.skip(page.uncompressed, "attribute page");
            }
            s.uncompressed = page.uncompressed;
            s.index = 0;
        }
        s.index += a.storedBytes;
    }

    /// Grid::readBuffers for a multi-pass (point) tree and PointDataLeafNode::readBuffers: a
    /// pass count, then pass by pass every leaf's part: 0 the voxel-buffer size, 1 the attribute
    /// descriptor (once when shared) and each array's metadata, 2..n+1 page sizes (none unless
    /// paged), n+2 the voxel offsets, n+3..2n+2 each attribute's values, then cleanup passes.
    /// Each leaf's voxel offsets must rise to the size of every one of its arrays: OpenVDB
    /// indexes the arrays by those offsets unchecked.
    void pointBuffers(const std::vector<Leaf>& leaves) {
        const uint32_t passes = r.read<uint16_t>("point buffer pass count");
        if (passes < 4 || passes % 2)
            r.fail("corrupt: point grid '" + mGrid + "' has " + std::to_string(passes) +
                   " buffer passes, a point grid has 4 plus 2 per attribute");
        const uint32_t attributes = (passes - 4) / 2;
        for (size_t i = 0; i < leaves.size(); ++i) r.skip(2, "point voxel buffer size");

        std::vector<std::vector<Array>> arrays(leaves.size());
        std::vector<uint32_t> shared;  // bytes per value of the shared descriptor's attributes
        bool haveShared = false;
        for (size_t i = 0; i < leaves.size(); ++i) {
            std::vector<uint32_t> types = shared;
            if (!haveShared) {
                const uint8_t header = r.read<uint8_t>("point leaf header");
                types = descriptor(attributes);
                if (header & 2)
                    r.skip(r.read<uint64_t>("point leaf skip size"), "point leaf skipped bytes");
                if (header > 3)
                    r.fail("corrupt: point grid '" + mGrid +
                           "' has a leaf header with unknown flags " + std::to_string(header));
                if (header & 1) {
                    shared = types;
                    haveShared = true;
                }
            }
            for (uint32_t bytes : types) arrays[i].push_back(arrayMetadata(bytes));
        }

        // Size passes: the page headers of each attribute's paged arrays.
        std::vector<PageStream> streams(attributes);
        for (uint32_t attr = 0; attr < attributes; ++attr) {
            for (size_t i = 0; i < leaves.size(); ++i)
                if (arrays[i][attr].paged) pageHandle(streams[attr], arrays[i][attr]);
            // The values pass starts where this one ends: a last page not filled to its end
            // would never be read, and its arrays copied from nothing.
            if (streams[attr].index != streams[attr].uncompressed)
                r.fail("corrupt: point grid '" + mGrid +
                       "' has an attribute page larger than its arrays");
        }
        std::vector<uint32_t> points(leaves.size());
        for (size_t i = 0; i < leaves.size(); ++i) points[i] = voxelOffsets(leaves[i]);
        for (size_t i = 0; i < leaves.size(); ++i)
            for (const Array& a : arrays[i])
                if (a.size != points[i])
                    r.fail("corrupt: point grid '" + mGrid + "' has a leaf of " +
                           std::to_string(points[i]) + " points with an attribute array of " +
                           std::to_string(a.size));
        for (uint32_t attr = 0; attr < attributes; ++attr) {
            size_t nextPage = 0;
            for (size_t i = 0; i < leaves.size(); ++i) {
                const Array& a = arrays[i][attr];
                if (a.paged)
                    pageRead(streams[attr], nextPage, a);
                else
                    arrayValues(a);
            }
        }
    }

    /// AttributeSet::Descriptor::read: types and codecs, names and positions, groups, metadata.
    /// Returns bytes per value of each attribute, in position order.
    std::vector<uint32_t> descriptor(uint32_t attributes) {
        const uint64_t count = r.read<uint64_t>("point attribute count");
        if (count != attributes)
            r.fail("corrupt: point grid '" + mGrid + "' has " + std::to_string(count) +
                   " attributes where its pass count says " + std::to_string(attributes));
        std::vector<uint32_t> bytes;
        for (uint64_t i = 0; i < count; ++i) {
            const std::string type = r.readString("point attribute type");
            const std::string codec = r.readString("point attribute codec");
            uint32_t b = 0;
            for (const AttributeType& t : kAttributeTypes)
                if (type == t.type && codec == t.codec) b = t.bytes;
            if (b == 0)
                throw NotFollowed{"an attribute of type " + conciseMessage(type, 30) +
                                  " with codec " + conciseMessage(codec, 30)};
            bytes.push_back(b);
        }
        std::set<std::string> names;
        std::set<uint64_t> positions;
        for (uint64_t i = 0; i < count; ++i) {
            const std::string name = r.readString("point attribute name");
            const uint64_t pos = r.read<uint64_t>("point attribute position");
            if (pos >= count || !positions.insert(pos).second || !names.insert(name).second)
                r.fail("corrupt: point grid '" + mGrid +
                       "' has attribute names and positions that do not "
                       "match its " +
                       std::to_string(count) + " attributes");
        }
        const uint64_t groups = r.read<uint64_t>("point group count");
        if (groups > r.left() / 12)
            r.fail("corrupt: point grid '" + mGrid + "' has " + std::to_string(groups) +
                   " point groups, more than its bytes can hold");
        for (uint64_t i = 0; i < groups; ++i) {
            r.readString("point group name");
            r.skip(8, "point group offset");
        }
        metaMap(r, "grid '" + mGrid + "' point attribute");
        return bytes;
    }

    /// TypedAttributeArray::readMetadata.
    Array arrayMetadata(uint32_t bytesPerValue) {
        const uint64_t bytes = r.read<uint64_t>("point attribute size");
        const uint8_t flags = r.read<uint8_t>("point attribute flags");
        const uint8_t serialization = r.read<uint8_t>("point attribute serialization flags");
        const uint32_t size = r.read<uint32_t>("point attribute length");
        if (serialization >= 0x10)
            r.fail("corrupt: point grid '" + mGrid +
                   "' has an attribute with unknown serialization flags " +
                   std::to_string(serialization));
        if ((serialization & kWriteStrided) || !(flags & kAttrConstantStride))
            throw NotFollowed{"strided attribute arrays"};
        if (bytes < 6)
            r.fail("corrupt: point grid '" + mGrid + "' has an attribute of " +
                   std::to_string(bytes) + " bytes, fewer than its header");
        Array a;
        a.bytesPerValue = bytesPerValue;
        a.uniform = serialization & kWriteUniform;
        a.paged = serialization & kWritePaged;
        a.storedBytes = bytes - 6;
        a.dataBytes = uint64_t(a.uniform ? 1 : size) * bytesPerValue;
        a.size = size;
        // A paged array is copied out of its page whole (PageHandle::read, an int size).
        if (a.paged && a.storedBytes != a.dataBytes)
            r.fail("corrupt: point grid '" + mGrid + "' has a paged attribute array of " +
                   std::to_string(a.storedBytes) + " bytes where " + std::to_string(a.dataBytes) +
                   " are expected");
        return a;
    }

    /// Pass n+2 of a point leaf: LeafNode::readBuffers with io::readCompressedValues specialised
    /// for PointDataIndex32 (a 16-bit chunk size, 0xffff for raw values). Returns the points.
    uint32_t voxelOffsets(const Leaf& leaf) {
        if (readMask(2, "point leaf buffer mask") != leaf.mask)
            r.fail("corrupt: grid '" + mGrid +
                   "' has a leaf whose buffer mask differs from its topology mask");
        constexpr uint32_t raw = kLeafVoxels * 4;
        const uint16_t chunk = r.read<uint16_t>("point voxel offsets size");
        std::vector<uint32_t> offsets(kLeafVoxels);
        if (chunk == std::numeric_limits<uint16_t>::max()) {
            r.bytes(offsets.data(), raw, "point voxel offsets");
        } else {
            std::memcpy(offsets.data(), bloscChunk(chunk, "point voxel offsets", raw).get(), raw);
        }
        for (uint32_t v = 1; v < kLeafVoxels; ++v)
            if (offsets[v] < offsets[v - 1])
                r.fail("corrupt: point grid '" + mGrid + "' has voxel offsets that decrease");
        return offsets.back();
    }

    /// TypedAttributeArray::readBuffers (not paged): a Blosc flag unless uniform, then the bytes.
    void arrayValues(const Array& a) {
        const uint8_t blosc = a.uniform ? 0 : r.read<uint8_t>("point attribute compression flag");
        if (blosc > 1)
            r.fail("corrupt: point grid '" + mGrid + "' has an attribute compression flag of " +
                   std::to_string(blosc));
        if (blosc) {
            bloscChunk(a.storedBytes, "point attribute values", a.dataBytes);
            return;
        }
        if (a.storedBytes != a.dataBytes)
            r.fail("corrupt: point grid '" + mGrid + "' has " + std::to_string(a.storedBytes) +
                   " bytes of attribute values where " + std::to_string(a.dataBytes) +
                   " are expected");
        r.skip(a.storedBytes, "point attribute values");
    }

    /// A Blosc chunk of @p bytes that must decompress to @p expectBytes: the header checked, then
    /// decompressed, so a corrupt chunk is refused here rather than failing inside OpenVDB's
    /// reader (which then leaks the page handles of the arrays it has not read yet).
    std::unique_ptr<char[]> bloscChunk(uint64_t bytes, const char* where, uint64_t expectBytes) {
        if (expectBytes > kMaxBloscBytes)
            throw NotFollowed{"a Blosc block of " + std::to_string(expectBytes >> 20) +
                              " MiB (more than " + std::to_string(kMaxBloscBytes >> 20) + " MiB)"};
        r.need(bytes, where);
        std::vector<char> chunk(bytes);
        r.bytes(chunk.data(), bytes, where);
        const bool hasHeader = chunk.size() >= kBloscHeaderBytes;
        bloscSizes(r, where, hasHeader ? reinterpret_cast<const uint8_t*>(chunk.data()) : nullptr,
                   bytes, expectBytes);
        try {
            return openvdb::compression::bloscDecompress(chunk.data(), expectBytes, false);
        } catch (const std::exception& e) {
            r.fail("corrupt: point grid '" + mGrid + "' has " + where +
                   " Blosc cannot decompress (" + conciseMessage(e.what(), 80) + ")");
        }
    }

    /// io::readCompressedValues.
    void compressedValues(uint32_t count, const Mask& valueMask, bool leaf) {
        const char* what = leaf ? "leaf values" : "node values";
        const int8_t flag =
            r.read<int8_t>(leaf ? "leaf values compression flag" : "node values compression flag");
        if (flag < 0 || flag > kNoMaskAndAllVals)
            r.fail("corrupt: grid '" + mGrid + "' has " + what +
                   " with the unknown compression flag " + std::to_string(flag));
        const uint32_t vb = mType->bytes;
        if (flag == 2 || flag == 4 || flag == 5) value("inactive value");
        if (flag == 5) value("second inactive value");
        if (flag == 3 || flag == 4 || flag == 5) r.skip(count / 8, "selection mask");
        uint32_t n = count;
        if ((mCompression & kCompressActiveMask) && flag != kNoMaskAndAllVals)
            n = countOn(valueMask);
        const bool asHalf = mHalf && mType->halfBytes != 0;
        if (asHalf && n < 1) return;  // HalfReader reads nothing for no values
        data(uint64_t(n) * (asHalf ? mType->halfBytes : vb), leaf);
    }

    /// io::readData: a Blosc or zip chunk, or raw bytes.
    void data(uint64_t bytes, bool leaf) {
        const char* what = leaf ? "leaf values" : "node values";
        if (!(mCompression & (kCompressBlosc | kCompressZip))) return r.skip(bytes, what);
        const bool blosc = mCompression & kCompressBlosc;
        const int64_t n =
            r.read<int64_t>(leaf ? "leaf values chunk size" : "node values chunk size");
        if (n <= 0) {
            if (n == std::numeric_limits<int64_t>::min() || uint64_t(-n) != bytes)
                r.fail("corrupt: grid '" + mGrid + "' has an uncompressed chunk of " +
                       std::to_string(n) + " bytes where " + std::to_string(bytes) +
                       " are expected");
            return r.skip(bytes, what);
        }
        r.need(uint64_t(n), leaf ? "leaf values compressed chunk" : "node values compressed chunk");
        if (blosc) bloscHeader(r, what, uint64_t(n), bytes);
        r.skip(uint64_t(n) - (blosc ? kBloscHeaderBytes : 0), what);
    }

private:
    Reader& r;
    std::string mGrid;
    const ValueType* mType;
    bool mHalf;
    uint32_t mCompression = 0;
    uint64_t mTopologyEnd = 0;
};

/// DelayedLoadMetadata::readValue: a leaf count, the per-leaf mask flags (a Blosc chunk or raw)
/// and optionally the per-leaf compressed sizes (likewise), exactly @p numBytes in all.
void delayedLoadMetadata(Reader& r, const std::string& where, uint32_t numBytes) {
    if (numBytes == 0) return;
    const uint64_t end = r.pos() + numBytes;
    const uint64_t outer = r.limit();
    r.setLimit(end);
    const uint32_t count = r.read<uint32_t>((where + " leaf count").c_str());
    auto array = [&](uint32_t chunk, uint64_t bytes, const char* what) {
        if (chunk > 0) {
            r.need(chunk, (where + " " + what).c_str());
            // compression::bloscCompress (points/StreamCompression.cc) pads arrays shorter than
            // BLOSC_PAD_BYTES (128) to that size; shorter than 48 bytes it stores them raw.
            bloscHeader(r, where + " " + what, chunk, std::max<uint64_t>(bytes, 128));
            r.skip(chunk - kBloscHeaderBytes, (where + " " + what).c_str());
        } else {
            r.skip(bytes, (where + " " + what).c_str());
        }
    };
    array(r.read<uint32_t>((where + " mask size").c_str()), count, "masks");
    const uint32_t sizes = r.read<uint32_t>((where + " compressed-size size").c_str());
    if (sizes != std::numeric_limits<uint32_t>::max())
        array(sizes, uint64_t(count) * 8, "compressed sizes");
    if (r.pos() != end)
        r.fail("corrupt: " + where + " uses " + std::to_string(r.pos() + numBytes - end) +
               " of the " + std::to_string(numBytes) + " bytes its size says");
    r.setLimit(outer);
}

/// MetaMap::readMeta: a count, then per entry name, type name and a sized value. OpenVDB reads a
/// registered fixed-size type's value with its own size whatever the stored size says, so the
/// two must agree or the rest of the stream is misread.
void metaMap(Reader& r, const std::string& owner) {
    const uint32_t count = r.read<uint32_t>((owner + " metadata count").c_str());
    if (uint64_t(count) * 12 > r.left())
        r.fail("truncated or corrupt: " + std::to_string(count) + " " + owner +
               " metadata entries need " + std::to_string(uint64_t(count) * 12) +
               "+ bytes, the file has " + std::to_string(r.left()) + " left");
    for (uint32_t i = 0; i < count; ++i) {
        const std::string name = r.readString((owner + " metadata name").c_str());
        const std::string type = r.readString((owner + " metadata type").c_str());
        const std::string where = owner + " metadata '" + conciseMessage(name, 60) + "'";
        const uint32_t numBytes = r.read<uint32_t>((where + " size").c_str());
        r.need(numBytes, (where + " value").c_str());
        if (!openvdb::Metadata::isRegisteredType(type) || type == "string") {
            r.skip(numBytes,
                   (where + " value").c_str());  // UnknownMetadata / StringMetadata read numBytes
            continue;
        }
        if (type == openvdb::io::DelayedLoadMetadata::staticTypeName()) {
            delayedLoadMetadata(r, where, numBytes);
            continue;
        }
        const uint32_t expect = openvdb::Metadata::createMetadata(type)->size();
        if (numBytes != expect)
            r.fail("corrupt: " + where + " of type " + type + " has " + std::to_string(numBytes) +
                   " bytes, the type has " + std::to_string(expect));
        if (type == "bool") {
            if (r.read<uint8_t>((where + " value").c_str()) > 1)
                r.fail("corrupt: " + where + " is a bool that is neither 0 nor 1");
        } else {
            r.skip(numBytes, (where + " value").c_str());
        }
    }
}

}  // namespace

std::vector<VdbGridEntry> checkVdbFileStructure(const std::string& path) {
    openvdb::initialize();  // the metadata type registry
    Reader r(path);
    if (r.size() < sizeof(int64_t))
        r.fail(r.size() == 0 ? "file is empty" : "too short to be a VDB file");
    if (r.read<int64_t>("magic number") != kMagic) r.fail("no VDB magic number");
    const uint32_t version = r.read<uint32_t>("file format version");
    if (version < kFirstVersion || version > kLastVersion)
        r.fail("file format version " + std::to_string(version) + "; vdb_bake reads " +
               std::to_string(kFirstVersion) + "-" + std::to_string(kLastVersion) +
               " (OpenVDB 3.0 to 10); re-save the file with a current OpenVDB");
    r.skip(2 * sizeof(uint32_t), "library version");
    if (r.read<char>("header flags") == 0)
        r.fail(
            "written as a stream, without grid offsets; vdb_bake reads only .vdb files written "
            "with io::File");
    r.skip(36, "file UUID");
    metaMap(r, "file");

    const int32_t gridCount = r.read<int32_t>("grid count");
    if (gridCount < 0 || uint64_t(gridCount) > r.left() / 32)
        r.fail("truncated or corrupt: grid count " + std::to_string(gridCount) + ", the file has " +
               std::to_string(r.left()) + " bytes left");
    std::vector<VdbGridEntry> grids;
    for (int32_t i = 0; i < gridCount; ++i) {
        VdbGridEntry g;
        g.name = r.readString("grid name");
        g.type = r.readString("grid type");
        const std::string name =
            conciseMessage(openvdb::io::GridDescriptor::stripSuffix(g.name), 60);
        if (g.type.empty()) r.fail("grid '" + name + "' has an empty type name");
        bool asHalf = false;
        const size_t suffix = sizeof(kHalfSuffix) - 1;
        if (g.type.size() > suffix &&
            g.type.compare(g.type.size() - suffix, suffix, kHalfSuffix) == 0) {
            g.type.resize(g.type.size() - suffix);
            asHalf = true;
        }
        const bool instance = !r.readString("grid instance parent").empty();
        const int64_t gridPos = r.read<int64_t>("grid offsets");
        const int64_t blockPos = r.read<int64_t>("grid offsets");
        const int64_t endPos = r.read<int64_t>("grid offsets");
        const uint64_t next = r.pos();
        g.begin = uint64_t(gridPos);
        g.end = uint64_t(endPos);
        if (gridPos != int64_t(next) || endPos < gridPos ||
            (!instance && (blockPos < gridPos || endPos < blockPos)))
            r.fail("grid '" + name + "' has inconsistent byte offsets");
        if (uint64_t(endPos) > r.size())
            r.fail("truncated: grid '" + name + "' ends at byte " + std::to_string(endPos) +
                   ", the file has " + std::to_string(r.size()) + " bytes");

        const ValueType* vt = nullptr;
        for (const ValueType& t : kValueTypes)
            if (g.type == t.tree) vt = &t;
        const bool pointData = g.type == kPointDataTree;
        g.tree = instance    ? VdbTreeCheck::Instance
                 : !vt       ? VdbTreeCheck::NotWalked
                 : pointData ? VdbTreeCheck::Points
                             : VdbTreeCheck::Walked;
        if (!vt && !instance) g.unchecked = "a tree of type " + conciseMessage(g.type, 60);
        // Before format 224 point leaves were stored in one pass (not walked).
        if (pointData && !instance && version < kLastVersion) {
            g.tree = VdbTreeCheck::NotWalked;
            g.unchecked = "point data in file format " + std::to_string(version);
        }

        r.setLimit(uint64_t(endPos));
        GridWalker w(r, name, vt, asHalf);
        const std::string context = "grid '" + name + "' ";
        r.setContext(context);
        w.compressionFlags();
        r.setContext("");
        metaMap(r, "grid '" + name + "'");
        r.setContext(context);
        w.transform();
        if (g.tree == VdbTreeCheck::Walked || g.tree == VdbTreeCheck::Points) {
            try {
                w.tree();
            } catch (const NotFollowed& n) {
                g.tree = VdbTreeCheck::NotWalked;
                g.unchecked = n.why;
            }
        }
        if ((g.tree == VdbTreeCheck::Walked || g.tree == VdbTreeCheck::Points) &&
            w.topologyEnd() != uint64_t(blockPos))
            r.fail("corrupt: grid '" + name + "' topology ends at byte " +
                   std::to_string(w.topologyEnd()) + ", its descriptor says " +
                   std::to_string(blockPos));
        if (g.tree != VdbTreeCheck::NotWalked && r.pos() != uint64_t(endPos))
            r.fail("corrupt: grid '" + name + "' ends at byte " + std::to_string(r.pos()) +
                   ", its descriptor says " + std::to_string(endPos));
        r.setContext("");
        r.setLimit(r.size());
        r.seek(uint64_t(endPos), "next grid descriptor");
        grids.push_back(std::move(g));
    }
    return grids;
}

uint64_t pointGridsChecksum(const std::string& path, const std::vector<VdbGridEntry>& grids) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    uint64_t h = 0xcbf29ce484222325ull;
    std::vector<char> buf(1 << 16);
    for (const VdbGridEntry& g : grids) {
        if (g.tree != VdbTreeCheck::Points) continue;
        in.seekg(std::streamoff(g.begin));
        for (uint64_t left = g.end - g.begin; left > 0;) {
            const size_t n = size_t(std::min<uint64_t>(left, buf.size()));
            if (!in.read(buf.data(), std::streamsize(n))) throw InputError(path + ": read error");
            for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(buf[i])) * 0x100000001b3ull;
            left -= n;
        }
    }
    return h;
}

namespace {
std::string hex16(uint64_t v) {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return b;
}
}  // namespace

std::string pointGridsUnvouched(const std::string& path, const std::vector<VdbGridEntry>& grids,
                                const std::string& storedHex) {
    std::string names;
    for (const VdbGridEntry& g : grids)
        if (g.tree == VdbTreeCheck::Points)
            names += (names.empty() ? "'" : ", '") +
                     conciseMessage(openvdb::io::GridDescriptor::stripSuffix(g.name), 60) + "'";
    if (names.empty()) return "";
    if (storedHex.empty())
        return "point grid " + names +
               " has no vdb_bake checksum (another tool's or an older vdb_bake's file), "
               "and vdb_bake reads only the point grids it wrote";
    if (storedHex != hex16(pointGridsChecksum(path, grids)))
        return "point grid " + names +
               " does not match its checksum: the file is corrupt or was modified";
    return "";
}

void stampPointGridsChecksum(const std::string& path, const std::string& displayName) {
    const std::string& name = displayName.empty() ? path : displayName;
    const std::vector<VdbGridEntry> grids = checkVdbFileStructure(path);
    const std::string hex = hex16(pointGridsChecksum(path, grids));
    // The metadata entry as MetaMap::writeMeta lays it out: name, type "string", size 16, value.
    std::string needle;
    auto u32 = [&](uint32_t v) { needle.append(reinterpret_cast<const char*>(&v), 4); };
    u32(uint32_t(std::strlen(kPointsChecksumMeta)));
    needle += kPointsChecksumMeta;
    u32(6);
    needle += "string";
    u32(16);
    const uint64_t headEnd = grids.empty() ? 0 : grids.front().begin;
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    std::string head(size_t(headEnd), '\0');
    if (!f || !f.read(head.data(), std::streamsize(head.size())))
        throw InputError(name + ": cannot read back the file to stamp its checksum");
    const size_t at = head.find(needle);
    VDB_BAKE_CHECK(at != std::string::npos && head.find(needle, at + 1) == std::string::npos,
                   "point file checksum placeholder");
    f.seekp(std::streamoff(at + needle.size()));
    f.write(hex.data(), 16);
    f.close();
    if (!f) throw InputError(name + ": cannot write the checksum into the file");
}

const VdbGridEntry* findVdbGrid(const std::vector<VdbGridEntry>& grids, const std::string& name) {
    for (const VdbGridEntry& g : grids)
        if (g.name == name) return &g;
    for (const VdbGridEntry& g : grids)
        if (openvdb::io::GridDescriptor::stripSuffix(g.name) == name) return &g;
    return nullptr;
}

}  // namespace vdb_bake
