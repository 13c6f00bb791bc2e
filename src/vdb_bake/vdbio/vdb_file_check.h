// Structural check of a .vdb file before OpenVDB reads it.
//
// OpenVDB's reader trusts every length, count and offset in a file. On a truncated file a read
// past the end leaves a length variable uninitialised, so the next std::string or buffer is
// allocated with whatever was on the stack: runs were seen allocating (and touching) 12-15 GB and
// being OOM-killed on a 5 kB truncated cache. Inside a grid, a corrupt compressed-chunk length is
// passed straight to `new char[n]` (io::bloscFromStream), and a corrupt Blosc header makes Blosc
// read past its input. This check walks everything io::File reads for a volume grid -- header,
// file metadata, grid descriptors, and per grid its metadata, transform, tree topology and every
// node's value chunk -- the way OpenVDB 10 reads it (file format 222-224), with every length
// bounded by the bytes that remain in the grid's byte range, and throws a one-line InputError.
//
// Point data grids are walked too (format 224, attributes of plain value types with the null
// codec, constant stride, in Blosc pages or per leaf): topology, the attribute descriptor, every
// array's metadata, the page headers and pages, every array's values, and each leaf's voxel
// offsets, which must rise to every array's length. Other point layouts (codecs such as
// fixed-point positions, strided arrays, older formats) and other tree types are reported
// NotWalked, with what was not followed; readers then read their metadata only. vdb_bake's own
// point files also carry a checksum of their point grids' bytes, and vdb_bake reads a point grid
// only when it matches (docs/RELIABILITY.md, "What the VDB check covers").
#pragma once

#include <string>
#include <vector>

namespace vdb_bake {

/// How far the check got into one grid.
enum class VdbTreeCheck {
    Walked,     ///< a volume tree of a type the check knows, walked to its last byte
    Instance,   ///< an instance of another grid: no tree of its own
    Points,     ///< a point data grid, walked to its last byte (its attribute arrays too)
    NotWalked,  ///< another tree type or point layout: header, metadata and transform only
};

struct VdbGridEntry {
    std::string name;  ///< the unique name stored in the file
    std::string type;  ///< the tree type name, without the "_HalfFloat" suffix
    VdbTreeCheck tree = VdbTreeCheck::NotWalked;
    uint64_t begin = 0, end = 0;  ///< the grid's bytes in the file (from its descriptor)
    std::string unchecked;        ///< for NotWalked: what the check does not follow
};

/// Throws InputError "PATH: not a readable VDB file (WHY)" when the file is not a VDB file, is
/// truncated, is of a format version other than 222-224, was written as a stream (no grid
/// offsets), or holds a length, offset, count or compressed chunk inconsistent with its bytes.
/// Returns the grids in file order with how far each was checked; a caller that reads a grid's
/// tree must read only Walked (or Instance) grids, or say why it reads another kind.
std::vector<VdbGridEntry> checkVdbFileStructure(const std::string& path);

/// File metadata (a string of 16 hex digits) in which vdb_bake's point files carry the
/// 64-bit FNV-1a hash of their point grids' bytes (pointGridsChecksum).
inline constexpr const char kPointsChecksumMeta[] = "vdb_bake_points_fnv1a";

/// FNV-1a (64-bit) over the bytes of every Points grid in @p grids, in file order.
uint64_t pointGridsChecksum(const std::string& path, const std::vector<VdbGridEntry>& grids);

/// Empty when @p grids holds no point grid or @p storedHex (the kPointsChecksumMeta value, empty
/// when the file has none) matches their bytes; else why the point grids must not be read.
std::string pointGridsUnvouched(const std::string& path, const std::vector<VdbGridEntry>& grids,
                                const std::string& storedHex);

/// Writes the checksum of @p path's point grids into its kPointsChecksumMeta metadata, which
/// must hold 16 placeholder characters (the file keeps its size and layout). Errors name
/// @p displayName (default: @p path), e.g. the final name of a temporary file.
void stampPointGridsChecksum(const std::string& path, const std::string& displayName = "");

/// The entry for grid @p name (a grid's name or its unique name in the file), or nullptr.
const VdbGridEntry* findVdbGrid(const std::vector<VdbGridEntry>& grids, const std::string& name);

}  // namespace vdb_bake
