// Photon shards and their exact merge: `vdb_bake bake --shard` traces one photon range
// of a bake and writes its fixed-point sums (vdbio/shard_file.h) instead of a cache; `vdb_bake
// merge` adds the sums of shards covering [0, N) and writes the cache through the bake's writer,
// bit-identical to one bake of all N photons (`merge --partial` writes a shard again, for merge
// trees). Engine-independent: a farm (Slurm, docs/USER_GUIDE.md) runs K shard bakes and one merge.
//
// Pipeline position: photons -> shard files -> **merge** -> cache file. Options in, the cache (or
// the partial shard's header) and stats out (pipeline/job.h for the context).
//
// Exactness: photon i draws from its own RNG stream Rng(seed, i), batches are cut by photon index,
// and every splat is quantised to int64 with steps set by the scene (cache/splat.h), so the sums
// of any partition of [0, N) add up to the sums of one bake, whatever the split (inside a
// 1024-photon batch too), the thread counts or the order of the adds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/shard_file.h"

namespace vdb_bake {

/// The photon range of a shard bake from its flags, each given as typed (empty: not given):
/// `--shard-index I/K` (photons [floor(I N / K), floor((I + 1) N / K))) or `--photon-range
/// START:COUNT`, both needing `--shard`, of @p photons = N. Throws UsageError naming the flag.
/// With neither flag and no @p shardPath, returns the whole range [0, N).
PhotonRange resolveShardRange(const std::string& shardIndex, const std::string& photonRange,
                              const std::string& shardPath, uint64_t photons);

/// Shard @p index of @p count of @p photons photons: [floor(i N / K), floor((i + 1) N / K)).
PhotonRange shardIndexRange(uint64_t index, uint64_t count, uint64_t photons);

struct MergeJobOptions {
    std::vector<std::string> shards;  ///< shard files, any order
    /// The merged cache (.vdb), or with `partial` the merged shard (.vdbshard); atomic.
    std::string output;
    /// Write a shard of the union of the inputs' ranges (may have gaps) instead of a cache.
    bool partial = false;
    /// The scene to voxelize again (empty: the shards' scene_file, from the current directory);
    /// must have the shards' scene hash. Not read by a partial merge.
    std::string scenePath;
    std::optional<int> mipLevels;  ///< MIP levels of the merged cache (as bake's); unset: none
    CacheFileStyle file;           ///< the merged cache's grid style and half floats
    std::string statsPath;         ///< also write the stats JSON here (empty: none)
    /// The unlit cache of `vdb_bake voxelize` of the scene to merge into instead of voxelizing
    /// it again (`--voxels`; empty: voxelize); checked against the scene and the shards' layout.
    /// Not read by a partial merge.
    std::string voxels;
};

/// Throws UsageError naming the flag or file: no shards, a file given twice, an output that is
/// an input, and options a partial merge does not take.
void validate(const MergeJobOptions& options);

struct MergeJobStats : ResourceStats {
    std::string output, scene;
    bool partial = false;
    size_t shards = 0;
    uint64_t photons = 0;             ///< N of the bake
    uint64_t photonsMerged = 0;       ///< photons the inputs hold
    std::vector<PhotonRange> ranges;  ///< of the output
    uint64_t shardBytes = 0;          ///< the inputs' file sizes, summed
    uint64_t fileBytes = 0;           ///< the output's size
    size_t voxels = 0, clusters = 0;
    int mipLevels = 0;
    struct Seconds {
        double load = 0, voxelize = 0, read = 0, mip = 0, write = 0, total = 0;
    } seconds;
};

struct MergeJobResult {
    std::unique_ptr<OctreeCache> cache;  ///< the merged cache (not for a partial merge)
    ShardHeader header;  ///< the header of the output shard (partial) or the inputs'
    MergeJobStats stats;
};

/// Checks the shards' headers against each other (one-line errors naming the files: another
/// scene or setting, naming the field; overlapping ranges; for a full merge, the missing
/// photon ranges), then adds their sums one shard at a time (one accumulator and one chunk of
/// one shard in memory, every add checked for int64 overflow) and writes the output.
MergeJobResult mergeJob(const MergeJobOptions& options, const JobContext& context = {});

}  // namespace vdb_bake
