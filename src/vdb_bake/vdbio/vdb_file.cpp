#include "vdb_bake/vdbio/vdb_file.h"

#include <cctype>
#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <streambuf>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/Compression.h>
#include <openvdb/io/DelayedLoadMetadata.h>
#include <openvdb/io/GridDescriptor.h>
#include <openvdb/tools/Count.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/cache/cache.h"

namespace vdb_bake {

// Not in an anonymous namespace: VdbGridWriter::Impl holds one (GCC's -Wsubobject-linkage in a
// unity build, where this file is included into another).
namespace vdb_file_detail {
// io::File's writer with our own stream: Archive::write is what File::write calls, protected,
// and so are the header and per-grid compression VdbGridWriter writes the way it does.
class CheckedVdbWriter : public openvdb::io::File {
public:
    explicit CheckedVdbWriter(const std::string& path) : openvdb::io::File(path) {}
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids,
                 const openvdb::MetaMap& meta) const {
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, meta);
    }
    void header(std::ostream& os) const { writeHeader(os, /*seekable=*/true); }
    void gridCompression(std::ostream& os, const openvdb::GridBase& g) const {
        setGridCompression(os, g);
    }
};
}  // namespace vdb_file_detail
using vdb_file_detail::CheckedVdbWriter;

namespace {

// An ostream appending to a std::string: one chunk of a grid's leaf buffers.
class StringBuf : public std::streambuf {
public:
    std::string data;

protected:
    std::streamsize xsputn(const char* s, std::streamsize n) override {
        data.append(s, size_t(n));
        return n;
    }
    int_type overflow(int_type c) override {
        if (c != traits_type::eof()) data.push_back(char(c));
        return c;
    }
};

// The bytes writeCompressedValues() puts before writeData()'s (the per-leaf metadata byte, the
// inactive values and the selection mask it keeps): what the delayed-load size leaves out.
template <typename ValueT>
size_t compressedHeaderBytes(int8_t maskMeta, bool maskCompress) {
    namespace io = openvdb::io;
    if (!maskCompress) return 1;
    size_t n = 1;
    if (maskMeta == io::NO_MASK_AND_ONE_INACTIVE_VAL || maskMeta == io::MASK_AND_ONE_INACTIVE_VAL)
        n += sizeof(ValueT);
    if (maskMeta == io::MASK_AND_TWO_INACTIVE_VALS) n += 2 * sizeof(ValueT);
    if (maskMeta == io::MASK_AND_NO_INACTIVE_VALS || maskMeta == io::MASK_AND_ONE_INACTIVE_VAL ||
        maskMeta == io::MASK_AND_TWO_INACTIVE_VALS)
        n += openvdb::util::NodeMask<3>::memUsage();
    return n;
}

float absMax(float m, float v) {
    return std::max(m, std::abs(v));
}
float absMax(float m, const openvdb::Vec3f& v) {
    for (int k = 0; k < 3; ++k) m = std::max(m, std::abs(v[k]));
    return m;
}
}  // namespace

namespace {

// gridValueChecksum's mixing (a multiply-xorshift, as splitmix64's finalizer).
uint64_t mixChecksum(uint64_t h, uint64_t v) {
    h = (h ^ v) * 0x9E3779B97F4A7C15ull;
    return h ^ (h >> 31);
}

uint64_t mixValue(uint64_t h, float v) {
    uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return mixChecksum(h, b);
}
uint64_t mixValue(uint64_t h, const openvdb::Vec3f& v) {
    return mixValue(mixValue(mixValue(h, v[0]), v[1]), v[2]);
}

// One leaf's checksum: its origin, its value mask and its active values' bits.
template <typename LeafT, typename ValueT>
uint64_t leafChecksum(const LeafT& leaf, const ValueT* values) {
    const openvdb::Coord o = leaf.origin();
    uint64_t h =
        mixChecksum(0x5EEDull, uint64_t(uint32_t(o.x())) | (uint64_t(uint32_t(o.y())) << 32));
    h = mixChecksum(h, uint64_t(uint32_t(o.z())));
    for (openvdb::Index w = 0; w < LeafT::NodeMaskType::WORD_COUNT; ++w)
        h = mixChecksum(h, leaf.valueMask().template getWord<uint64_t>(w));
    for (auto on = leaf.valueMask().beginOn(); on; ++on) h = mixValue(h, values[on.pos()]);
    return h;
}

// The leaves' checksums folded in tree order, with their count.
uint64_t foldChecksums(const std::vector<uint64_t>& leaves) {
    uint64_t h = mixChecksum(0xC0FFEEull, leaves.size());
    for (uint64_t l : leaves) h = mixChecksum(h, l);
    return h;
}

template <typename GridT>
uint64_t valueChecksum(const GridT& grid) {
    std::vector<const typename GridT::TreeType::LeafNodeType*> leaves;
    for (auto it = grid.constTree().cbeginLeaf(); it; ++it) leaves.push_back(&*it);
    std::vector<uint64_t> sums(leaves.size());
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t i) {
        sums[i] = leafChecksum(*leaves[i], leaves[i]->buffer().data());
    });
    return foldChecksums(sums);
}

template <typename GridT>
void checkChecksum(const std::string& path, const GridT& grid) {
    const auto m = grid[kValueChecksumKey];
    if (!m) return;
    const auto typed = openvdb::DynamicPtrCast<const openvdb::StringMetadata>(m);
    if (!typed || typed->value() != hashHex(valueChecksum(grid)))
        throw InputError(path + ": grid '" + conciseMessage(grid.getName(), 60) +
                         "' does not match its checksum (the file is corrupt: a value or its "
                         "place in the grid changed after it was written)");
}

}  // namespace

uint64_t gridValueChecksum(const openvdb::FloatGrid& grid) {
    return valueChecksum(grid);
}
uint64_t gridValueChecksum(const openvdb::Vec3fGrid& grid) {
    return valueChecksum(grid);
}
void checkValueChecksum(const std::string& path, const openvdb::FloatGrid& grid) {
    checkChecksum(path, grid);
}
void checkValueChecksum(const std::string& path, const openvdb::Vec3fGrid& grid) {
    checkChecksum(path, grid);
}

struct VdbGridWriter::Impl {
    std::string name;  // the final path, for messages
    std::ofstream os;
    CheckedVdbWriter archive;
    openvdb::io::StreamMetadata::Ptr fileStream;
    int32_t gridCount = 0, written = 0;
    std::set<std::string> names;

    Impl(AtomicOutput& out) : name(out.finalPath()), archive(out.tempPath()) {}

    // Archive::writeGrid() for one grid whose leaf values come from @p fill.
    template <typename GridT>
    void writeGrid(const GridT& grid, const Fill<GridT>& fill, const Check& check, bool checksum) {
        namespace io = openvdb::io;
        using TreeT = typename GridT::TreeType;
        using LeafT = typename TreeT::LeafNodeType;
        using ValueT = typename GridT::ValueType;
        using MaskT = typename LeafT::NodeMaskType;
        VDB_BAKE_CHECK(written < gridCount, "VdbGridWriter: more grids than announced");
        const std::string gridName = grid.getName();
        VDB_BAKE_CHECK(!gridName.empty() && names.insert(gridName).second,
                       "VdbGridWriter: grid names must be unique and non-empty");
        const TreeT& tree = grid.constTree();
        const bool toHalf = grid.saveFloatAsHalf();

        // Per-grid stream state, as Archive::writeGrid sets it (restored on exit).
        io::StreamMetadata::Ptr gridStream(new io::StreamMetadata(*fileStream));
        gridStream->setHalfFloat(toHalf);
        gridStream->gridMetadata() = static_cast<const openvdb::MetaMap&>(grid);
        io::setStreamMetadataPtr(os, gridStream, /*transfer=*/false);
        struct Restore {
            Impl& w;
            ~Restore() {
                io::setStreamMetadataPtr(w.os, w.fileStream, /*transfer=*/false);
                io::setDataCompression(w.os, w.archive.compression());
            }
        } restore{*this};

        // The leaf buffers first, into memory (the delayed-load metadata written before them
        // holds their sizes): chunks of leaves in parallel, each leaf as LeafNode::writeBuffers.
        std::vector<const LeafT*> leaves;
        leaves.reserve(tree.leafCount());
        for (auto it = tree.cbeginLeaf(); it; ++it) leaves.push_back(&*it);
        const uint32_t fileCompression = archive.compression();
        const uint32_t compression = [&] {
            // setGridCompression() drops what does not suit the grid's class; read it back.
            std::ostringstream probe;
            archive.gridCompression(probe, grid);
            return io::getDataCompression(probe);
        }();
        const bool sizes = fileCompression & (io::COMPRESS_BLOSC | io::COMPRESS_ZIP);
        const ValueT background = tree.background();
        constexpr size_t kChunk = VdbGridWriter::kLeafChunk;
        const size_t chunks = (leaves.size() + kChunk - 1) / kChunk;
        std::vector<std::string> bytes(chunks);
        std::vector<int8_t> maskMeta(leaves.size());
        std::vector<int64_t> compressedSize(sizes ? leaves.size() : 0);
        std::vector<float> chunkMax(chunks, 0.f);
        std::vector<uint64_t> leafSums(checksum ? leaves.size() : 0);
        tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
            StringBuf buf;
            std::ostream cs(&buf);
            io::setDataCompression(cs, compression);
            io::setGridBackgroundValuePtr(cs, &background);
            ValueT values[LeafT::SIZE];
            float m = 0.f;
            for (size_t i = c * kChunk; i < std::min(leaves.size(), (c + 1) * kChunk); ++i) {
                const LeafT& leaf = *leaves[i];
                std::fill(values, values + LeafT::SIZE, background);
                fill(i, leaf, values);
                if (check)
                    for (auto on = leaf.valueMask().beginOn(); on; ++on)
                        m = absMax(m, values[on.pos()]);
                if (checksum) {
                    // The values as a reader holds them: a half grid's rounded to half.
                    if (toHalf) {
                        ValueT stored[LeafT::SIZE];
                        for (auto on = leaf.valueMask().beginOn(); on; ++on)
                            stored[on.pos()] =
                                ValueT(io::RealToHalf<ValueT>::convert(values[on.pos()]));
                        leafSums[i] = leafChecksum(leaf, stored);
                    } else {
                        leafSums[i] = leafChecksum(leaf, values);
                    }
                }
                const size_t start = buf.data.size();
                leaf.valueMask().save(cs);
                // The grid's inactive values are the background (whatever fill left there), so
                // MaskCompress would find NO_MASK_OR_INACTIVE_VALS: writeCompressedValues'
                // metadata byte and active values, written as it writes them, without its scan
                // of the inactive ones.
                const int8_t maskMetadata = io::NO_MASK_OR_INACTIVE_VALS;
                if (compression & io::COMPRESS_ACTIVE_MASK) {
                    cs.write(reinterpret_cast<const char*>(&maskMetadata), 1);
                    ValueT active[LeafT::SIZE];
                    openvdb::Index n = 0;
                    for (auto on = leaf.valueMask().beginOn(); on; ++on)
                        active[n++] = values[on.pos()];
                    if (toHalf)
                        io::HalfWriter<io::RealToHalf<ValueT>::isReal, ValueT>::write(cs, active, n,
                                                                                      compression);
                    else
                        io::writeData(cs, active, n, compression);
                } else {
                    for (auto off = leaf.valueMask().beginOff(); off; ++off)
                        values[off.pos()] = background;
                    io::writeCompressedValues(cs, values, LeafT::SIZE, leaf.valueMask(), MaskT(),
                                              toHalf);
                }
                maskMeta[i] = maskMetadata;
                if (!sizes) continue;
                if (compression == fileCompression) {
                    compressedSize[i] =
                        int64_t(buf.data.size() - start - MaskT::memUsage() -
                                compressedHeaderBytes<ValueT>(
                                    maskMetadata, compression & io::COMPRESS_ACTIVE_MASK));
                } else {  // sized with the file's flags, as populateDelayedLoadMetadata does
                    compressedSize[i] = int64_t(io::writeCompressedValuesSize(
                                            values, LeafT::SIZE, leaf.valueMask(),
                                            uint8_t(maskMetadata), toHalf, fileCompression)) +
                                        8;
                }
            }
            bytes[c] = std::move(buf.data);
            chunkMax[c] = m;
        });
        if (check) {
            float m = 0.f;
            for (float v : chunkMax) m = std::max(m, v);
            check(m);
        }

        io::GridDescriptor gd(gridName, grid.type(), toHalf);
        gd.writeHeader(os);
        const int64_t offsetPos = int64_t(os.tellp());
        gd.writeStreamPos(os);
        gd.setGridPos(os.tellp());
        archive.gridCompression(os, grid);

        // Metadata: the grid's, the delayed-load sizes, the statistics (Grid::addStatsMetadata,
        // with the memory of the tree as if its leaves held buffers, as the written one would).
        const openvdb::GridBase::Ptr meta =
            openvdb::ConstPtrCast<openvdb::GridBase>(grid.copyGrid());
        meta->insertMeta(openvdb::GridBase::META_FILE_DELAYED_LOAD, io::DelayedLoadMetadata());
        auto delayed =
            meta->getMetadata<io::DelayedLoadMetadata>(openvdb::GridBase::META_FILE_DELAYED_LOAD);
        if (!leaves.empty()) {
            delayed->resizeMask(leaves.size());
            if (sizes) delayed->resizeCompressedSize(leaves.size());
            for (size_t i = 0; i < leaves.size(); ++i) {
                delayed->setMask(i, maskMeta[i]);
                if (sizes) delayed->setCompressedSize(i, compressedSize[i]);
            }
        }
        if (io::getWriteGridStatsMetadata(os)) {
            const openvdb::CoordBBox bbox = grid.evalActiveVoxelBoundingBox();
            meta->removeMeta(openvdb::GridBase::META_FILE_BBOX_MIN);
            meta->removeMeta(openvdb::GridBase::META_FILE_BBOX_MAX);
            meta->removeMeta(openvdb::GridBase::META_FILE_MEM_BYTES);
            meta->removeMeta(openvdb::GridBase::META_FILE_VOXEL_COUNT);
            meta->insertMeta(openvdb::GridBase::META_FILE_BBOX_MIN,
                             openvdb::Vec3IMetadata(bbox.min().asVec3i()));
            meta->insertMeta(openvdb::GridBase::META_FILE_BBOX_MAX,
                             openvdb::Vec3IMetadata(bbox.max().asVec3i()));
            meta->insertMeta(
                openvdb::GridBase::META_FILE_MEM_BYTES,
                openvdb::Int64Metadata(int64_t(openvdb::tools::memUsageIfLoaded(tree))));
            meta->insertMeta(openvdb::GridBase::META_FILE_VOXEL_COUNT,
                             openvdb::Int64Metadata(int64_t(grid.activeVoxelCount())));
            meta->insertMeta(
                openvdb::GridBase::META_FILE_COMPRESSION,
                openvdb::StringMetadata(io::compressionToString(io::getDataCompression(os))));
        }
        if (checksum) {
            meta->removeMeta(kValueChecksumKey);
            meta->insertMeta(kValueChecksumKey,
                             openvdb::StringMetadata(hashHex(foldChecksums(leafSums))));
        }
        meta->writeMeta(os);
        grid.writeTransform(os);
        grid.writeTopology(os);
        gd.setBlockPos(os.tellp());
        for (std::string& b : bytes) {
            os.write(b.data(), std::streamsize(b.size()));
            std::string().swap(b);
        }
        gd.setEndPos(os.tellp());
        os.seekp(offsetPos, std::ios_base::beg);
        gd.writeStreamPos(os);
        gd.seekToEnd(os);
        ++written;
    }
};

VdbGridWriter::VdbGridWriter(AtomicOutput& out, const openvdb::MetaMap& fileMeta, int32_t gridCount)
    : mImpl(std::make_unique<Impl>(out)) {
    Impl& w = *mImpl;
    w.gridCount = gridCount;
    w.os.open(out.tempPath(), std::ios::out | std::ios::binary | std::ios::trunc);
    if (!w.os) throw InputError(w.name + ": cannot write: cannot open " + out.tempPath());
    errno = 0;
    try {
        // Archive::write's start.
        namespace io = openvdb::io;
        w.fileStream.reset(new io::StreamMetadata);
        io::setStreamMetadataPtr(w.os, w.fileStream, /*transfer=*/false);
        io::setDataCompression(w.os, w.archive.compression());
        io::setWriteGridStatsMetadata(w.os, w.archive.isGridStatsMetadataEnabled());
        w.archive.header(w.os);
        fileMeta.writeMeta(w.os);
        w.os.write(reinterpret_cast<const char*>(&gridCount), sizeof(int32_t));
    } catch (const std::exception& e) {
        throw InputError(w.name + ": cannot write VDB: " + conciseMessage(e.what()));
    }
}

VdbGridWriter::~VdbGridWriter() = default;

namespace {
template <typename Fn>
void guardedWrite(const std::string& name, Fn&& fn) {
    try {
        fn();
    } catch (const Error&) {  // a check's InputError, an InternalError: as they are
        throw;
    } catch (const std::exception& e) {
        throw InputError(name + ": cannot write VDB: " + conciseMessage(e.what()));
    }
}
}  // namespace

void VdbGridWriter::write(const openvdb::FloatGrid& grid, const Fill<openvdb::FloatGrid>& fill,
                          const Check& check) {
    guardedWrite(mImpl->name, [&] { mImpl->writeGrid(grid, fill, check, mChecksums); });
}

void VdbGridWriter::write(const openvdb::Vec3fGrid& grid, const Fill<openvdb::Vec3fGrid>& fill,
                          const Check& check) {
    guardedWrite(mImpl->name, [&] { mImpl->writeGrid(grid, fill, check, mChecksums); });
}

uint64_t VdbGridWriter::finish() {
    Impl& w = *mImpl;
    VDB_BAKE_CHECK(w.written == w.gridCount, "VdbGridWriter: fewer grids than announced");
    w.os.seekp(0, std::ios::end);
    const std::streamoff end = w.os.tellp();
    w.os.close();
    if (w.os.fail() || end <= 0) {
        const int err = errno;
        throw InputError(
            w.name + ": cannot write: " +
            (err ? std::string(std::strerror(err)) : "the write failed (disk full or I/O error)"));
    }
    return uint64_t(end);
}

uint64_t writeVdbFile(AtomicOutput& out, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& meta) {
    const std::string& name = out.finalPath();
    std::ofstream os(out.tempPath(), std::ios::out | std::ios::binary | std::ios::trunc);
    if (!os) throw InputError(name + ": cannot write: cannot open " + out.tempPath());
    errno = 0;
    try {
        CheckedVdbWriter(out.tempPath()).writeTo(os, grids, meta);
    } catch (const std::exception& e) {
        throw InputError(name + ": cannot write VDB: " + conciseMessage(e.what()));
    }
    os.seekp(0, std::ios::end);
    const std::streamoff end = os.tellp();
    os.close();
    if (os.fail() || end <= 0) {
        // The stream keeps no reason; errno still holds the failed write's (ENOSPC, EIO...).
        const int err = errno;
        throw InputError(
            name + ": cannot write: " +
            (err ? std::string(std::strerror(err)) : "the write failed (disk full or I/O error)"));
    }
    return uint64_t(end);
}

namespace {

// OpenVDB's message for a compressed chunk that does not decompress (io/Compression.cc: Blosc's
// "expected to decompress N bytes, got -1 bytes", zlib's "failed to decompress data"): the
// structure check (vdb_file_check.h) checks a volume grid's chunk headers, not its payload.
bool isDecompressFailure(const std::string& what) {
    std::string w = what;
    for (char& ch : w) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return w.find("decompress") != std::string::npos;
}

}  // namespace

template <typename Fn>
auto CheckedVdbFile::guarded(Fn&& fn) {
    try {
        return fn();
    } catch (const InputError&) {
        throw;
    } catch (const std::exception& e) {
        throw InputError(mPath + ": not a readable VDB file (" + conciseMessage(e.what()) + ")");
    }
}

CheckedVdbFile::CheckedVdbFile(const std::string& path) : mPath(path), mFile(path) {
    initOpenVdb();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw InputError(path + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory");
    // A FIFO would block the open below until a writer came (no interrupt reaches open(2)), and
    // a device has no size to bound the reads by: caches, dumps and maps are regular files.
    if (std::filesystem::status(path, ec).type() != std::filesystem::file_type::regular)
        throw InputError(path +
                         ": not a regular file (a device, FIFO or socket); .vdb files "
                         "must be regular files");
    mEntries = checkVdbFileStructure(path);
    guarded([&] {
        mFile.open(/*delayLoad=*/false);  // the check above walked the bytes OpenVDB reads now
        mMeta = mFile.getMetadata();
        return 0;
    });
}

CheckedVdbFile::~CheckedVdbFile() {
    try {
        if (mFile.isOpen()) mFile.close();
    } catch (...) {  // closing a file that was only read cannot lose data
    }
}

openvdb::GridPtrVecPtr CheckedVdbFile::grids() {
    try {
        return mFile.getGrids();
    } catch (const std::exception& e) {
        if (!isDecompressFailure(e.what()))
            throw InputError(mPath + ": not a readable VDB file (" + conciseMessage(e.what()) +
                             ")");
    }
    // Which grid: read them one by one (grid() names the one that fails).
    auto all = std::make_shared<openvdb::GridPtrVec>();
    for (const VdbGridEntry& g : mEntries) all->push_back(grid(g.name));
    return all;
}

openvdb::GridPtrVecPtr CheckedVdbFile::gridMetadata() {
    return guarded([&] { return mFile.readAllGridMetadata(); });
}

openvdb::GridBase::Ptr CheckedVdbFile::grid(const std::string& name) {
    try {
        return mFile.readGrid(name);
    } catch (const std::exception& e) {
        if (isDecompressFailure(e.what()))
            throw InputError(mPath + ": grid '" + conciseMessage(name, 60) +
                             "' is corrupt (a compressed block does not decompress)");
        throw InputError(mPath + ": cannot read grid '" + name + "' (" + conciseMessage(e.what()) +
                         ")");
    }
}

std::string hashHex(uint64_t h) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
    return buf;
}

uint64_t requireHashMeta(const std::string& path, const openvdb::MetaMap& meta,
                         const std::string& key) {
    const std::string hash = requireMeta<std::string>(path, meta, key);
    char* end = nullptr;
    const uint64_t h = std::strtoull(hash.c_str(), &end, 16);
    if (hash.size() != 16 || *end != '\0')
        throw InputError(path + ": metadata '" + key + "' is not a 16-digit hex number");
    return h;
}

}  // namespace vdb_bake
