// Opening a VDB file safely, and reading vdb_bake's metadata from it: the one sequence every
// reader uses (exists -> not a directory -> structure check -> OpenVDB open without delayed
// loading -> every OpenVDB error as one InputError naming the file).
//
// Pipeline position: the bottom of vdbio/; cache_io, photon_map_io, the cache-load memory
// estimate, inspect's file report and slices read files through it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/vdb_file_check.h"

namespace vdb_bake {

/// A VDB file whose bytes checkVdbFileStructure() walked, open for reading. Every failure is an
/// InputError naming the file: "no such file", "is a directory", the structure check's message,
/// "not a readable VDB file (OpenVDB's reason)".
class CheckedVdbFile {
public:
    explicit CheckedVdbFile(const std::string& path);
    ~CheckedVdbFile();
    CheckedVdbFile(const CheckedVdbFile&) = delete;
    CheckedVdbFile& operator=(const CheckedVdbFile&) = delete;

    const std::string& path() const { return mPath; }
    /// The structure check's entry for every grid, in file order.
    const std::vector<VdbGridEntry>& entries() const { return mEntries; }
    /// The file-level metadata (read when the file was opened).
    const openvdb::MetaMap& metadata() const { return *mMeta; }
    openvdb::MetaMap::Ptr metadataPtr() const { return mMeta; }
    /// Every grid with its tree.
    openvdb::GridPtrVecPtr grids();
    /// Every grid's header and metadata, no trees.
    openvdb::GridPtrVecPtr gridMetadata();
    /// One grid with its tree; InputError "cannot read grid 'NAME' (reason)".
    openvdb::GridBase::Ptr grid(const std::string& name);

private:
    template <typename Fn>
    auto guarded(Fn&& fn);
    std::string mPath;
    std::vector<VdbGridEntry> mEntries;
    openvdb::io::File mFile;
    openvdb::MetaMap::Ptr mMeta;
};

/// Metadata @p key of type T; InputError naming @p path and the key when it is missing or has
/// another type.
template <typename T>
T requireMeta(const std::string& path, const openvdb::MetaMap& meta, const std::string& key) {
    auto m = meta[key];
    if (!m) throw InputError(path + ": metadata '" + key + "' is missing");
    auto typed = openvdb::DynamicPtrCast<const openvdb::TypedMetadata<T>>(m);
    if (!typed) throw InputError(path + ": metadata '" + key + "' has type " + m->typeName());
    return typed->value();
}

/// Writes @p grids and the file metadata @p meta to @p out's temporary file, byte for byte as
/// openvdb::io::File::write() does, but through a stream whose errors are checked: io::File
/// ignores a failed write or close, so on a full disk it "succeeded" with a truncated file.
/// Returns the bytes written, for AtomicOutput::finish(). InputError naming out.finalPath().
uint64_t writeVdbFile(AtomicOutput& out, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& meta);

/// A VDB file written grid after grid, so a writer holds one grid at a time: byte for byte what
/// openvdb::io::File::write() writes for the same grids in the same order (header, file
/// metadata, grid count, then per grid its descriptor, metadata with the delayed-load and
/// statistics entries, transform, topology and leaf buffers; only the header's random UUID
/// differs), through a stream whose errors are checked (see writeVdbFile). A grid's tree needs
/// only its topology: leaves may have no buffer (LeafNode's PartialCreate constructor), their
/// values come from a fill function, leaf by leaf. Grid names must be unique and non-empty (no
/// instancing: every grid has its own tree bytes). Errors are InputErrors naming
/// out.finalPath(); an InputError from a check function passes through unchanged.
class VdbGridWriter {
public:
    /// Fills @p values (512 values, all zero on entry: the background) at the active voxels of
    /// leaf @p leaf, the @p index-th leaf of the grid's tree in tree order. Called in parallel.
    template <typename GridT>
    using Fill =
        std::function<void(size_t index, const typename GridT::TreeType::LeafNodeType& leaf,
                           typename GridT::ValueType* values)>;
    /// Called with the largest |component| of the grid's active values, once they are computed
    /// and before any byte of the grid is written; may throw to refuse the grid.
    using Check = std::function<void(float maxAbs)>;

    /// A grid's leaf buffers are written into memory first, in chunks of this many leaves (one
    /// string each, filled in parallel), then to the file.
    static constexpr size_t kLeafChunk = 256;

    /// Opens out's temporary file and writes the header, @p fileMeta and the count @p gridCount
    /// of the grids that follow.
    VdbGridWriter(AtomicOutput& out, const openvdb::MetaMap& fileMeta, int32_t gridCount);
    ~VdbGridWriter();
    VdbGridWriter(const VdbGridWriter&) = delete;
    VdbGridWriter& operator=(const VdbGridWriter&) = delete;

    /// From now on every written grid carries kValueChecksumKey: gridValueChecksum() of its
    /// values as stored (a half grid's rounded to half), so a reader can tell a corrupted value
    /// (the file is then no longer what io::File::write writes for the same grids).
    void addValueChecksums() { mChecksums = true; }

    void write(const openvdb::FloatGrid& grid, const Fill<openvdb::FloatGrid>& fill,
               const Check& check = {});
    void write(const openvdb::Vec3fGrid& grid, const Fill<openvdb::Vec3fGrid>& fill,
               const Check& check = {});
    /// Closes the file after the gridCount-th grid; returns its size, for AtomicOutput::finish().
    uint64_t finish();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
    bool mChecksums = false;
};

/// Grid metadata written by VdbGridWriter::addValueChecksums(): 16 hex digits.
inline constexpr const char* kValueChecksumKey = "vdb_bake_value_checksum";

/// A 64-bit checksum of a grid's leaves in tree order: each leaf's origin, value mask and the
/// bits of its active values, as they are in memory (a grid read back from a half file holds the
/// half values). Not cryptographic: it catches corruption (a flipped bit), not tampering.
uint64_t gridValueChecksum(const openvdb::FloatGrid& grid);
uint64_t gridValueChecksum(const openvdb::Vec3fGrid& grid);

/// When @p grid carries kValueChecksumKey, InputError naming @p path and the grid unless its
/// values match it. Grids without the key (files written before it existed) pass.
void checkValueChecksum(const std::string& path, const openvdb::FloatGrid& grid);
void checkValueChecksum(const std::string& path, const openvdb::Vec3fGrid& grid);

/// A scene hash as metadata: 16 lower-case hex digits.
std::string hashHex(uint64_t hash);
/// Metadata @p key holding a scene hash written by hashHex(); InputError naming @p path otherwise.
uint64_t requireHashMeta(const std::string& path, const openvdb::MetaMap& meta,
                         const std::string& key);

}  // namespace vdb_bake
