// Photon shard files (`.vdbshard`): the exact int64 fixed-point sums of the photons of
// one photon range of a bake, so bakes of disjoint ranges — on other processes or machines — merge
// into bits identical to one bake of all photons (`vdb_bake merge`, pipeline/merge_job.h).
//
// Pipeline position: photons (PhotonAccumulator, cache/splat.h) -> **shard file** -> merge ->
// cache file (cache_io.h). Not a VDB file: a .vdb keeps only float irradiance, which cannot be
// summed exactly. The layout is in docs/CACHE_FORMAT.md ("Photon shard files"):
//   "VDBSHARD", u32 format version, u32 header length, the header as JSON (sorted keys, no
//   blanks), u64 hash of the header bytes, u64 value count, u32 chunk count, per chunk (u32 raw
//   bytes, u32 stored bytes, u64 hash of the raw bytes, the Blosc-compressed bytes), "SHARDEND".
// All integers little-endian. The file holds no time, host or path other than the scene path
// the bake was given, so baking the same shard again writes the same bytes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/splat.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

inline constexpr uint32_t kShardFormatVersion = 1;
/// The first 8 bytes of every shard file.
inline constexpr char kShardMagic[9] = "VDBSHARD";

/// Photon indices [first, last).
struct PhotonRange {
    uint64_t first = 0, last = 0;
    uint64_t count() const { return last - first; }
    bool operator==(const PhotonRange& o) const { return first == o.first && last == o.last; }
};
/// "[first, last)".
std::string formatRange(const PhotonRange& r);

/// An input of a partial merge: the shard file (as named to merge) and its ranges.
struct ShardSource {
    std::string file;
    std::vector<PhotonRange> ranges;
};

/// What a shard holds and everything that changes its bits (merge compares these field by field).
struct ShardHeader {
    std::string version;  ///< vdb_bake version that traced it
    std::string build;    ///< compiler and target ISA (buildInfo()); the float maths depends on it
    std::string sceneFile;   ///< scene path as given to the bake (the merge loads it)
    uint64_t sceneHash = 0;  ///< Scene::contentHash()
    double metersPerUnit = 1.0;
    double gridVoxelSize = 0.0;  ///< --voxel-size as given (0: from --resolution)
    int gridResolution = 0;      ///< --resolution as given
    double voxelSize = 0.0;      ///< resulting voxel side, world units
    int resolution = 0;          ///< resulting voxels along the longest axis
    uint64_t layoutHash = 0;     ///< cacheLayoutHash() of the voxelized cache
    uint64_t voxels = 0, clusters = 0;
    uint64_t photons = 0;  ///< N of the whole bake (--photons)
    uint64_t seed = 0;
    int maxDepth = 0;
    double radius = 0.0;  ///< footprint radius used, world units
    bool radiusAutomatic = false;
    double irradianceQuantum = 0.0, weightQuantum = 0.0;  ///< fixed-point steps (splat.h)
    /// Photon ranges summed, sorted, disjoint, adjacent ones joined (a partial merge of
    /// non-adjacent shards holds several).
    std::vector<PhotonRange> ranges;
    std::vector<ShardSource> mergedFrom;  ///< partial merges: the shards summed into it

    uint64_t photonsHeld() const;
};

/// "gcc 12.2.0, x86-64 sse2" and the like: the compiler and the ISA extensions compiled in.
std::string buildInfo();

/// 64-bit hash of the cache's layout: voxel coordinates in tree order, each cluster's normal,
/// area and list link, the pieces and the grid transform. Equal for equal voxelizations.
uint64_t cacheLayoutHash(const OctreeCache& cache);

/// The first field in which @p a and @p b differ among those that must agree for a merge
/// ("seed (seed) 1 vs 2", the option that set it marked as util/error.h marks options, for the
/// error it goes into), or "" when they may be merged. Ranges and mergedFrom are not compared.
std::string headerDifference(const ShardHeader& a, const ShardHeader& b);

/// The header as the JSON text stored in the file (also `inspect --json`).
std::string headerJson(const ShardHeader& h);

/// Writes @p header and the sums of @p sums (header.clusters clusters) to @p path atomically
/// (util/atomic_file.h; with @p group the commit is left to it). Throws InputError on failure.
/// @return the file's size in bytes
uint64_t saveShard(const ShardHeader& header, const PhotonAccumulator& sums,
                   const std::string& path, const Interrupter* interrupter = nullptr,
                   OutputGroup* group = nullptr);

/// True when the file at @p path starts with kShardMagic.
bool isShardFile(const std::string& path);

/// Reads one shard: the header at open, the sums chunk by chunk (one chunk in memory).
class ShardReader {
public:
    /// Opens @p path and reads its header. Throws InputError naming the file when it is missing,
    /// not a shard, of another format version, truncated or its header is corrupt.
    explicit ShardReader(const std::string& path);
    ~ShardReader();
    ShardReader(const ShardReader&) = delete;
    ShardReader& operator=(const ShardReader&) = delete;

    const ShardHeader& header() const { return mHeader; }
    uint64_t fileBytes() const { return mFileBytes; }
    /// Adds the file's sums into @p acc (header().clusters clusters), checking every add: throws
    /// InputError naming the file on a corrupt or truncated chunk and on an int64 overflow
    /// (naming the cluster). Reads the file once; @p interrupter is polled between chunks.
    void addTo(PhotonAccumulator& acc, const Interrupter* interrupter = nullptr);

private:
    std::string mPath;
    ShardHeader mHeader;
    uint64_t mFileBytes = 0;
    void* mFile = nullptr;  // FILE*
};

}  // namespace vdb_bake
