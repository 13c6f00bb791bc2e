// The voxelize job (`vdb_bake voxelize`): a scene into an unlit octree cache, with its MIP
// levels, written as a .vdb.
//
// Pipeline position: scene -> **voxelize** -> cache file. Options in, the cache and its stats
// out (pipeline/job.h for the context).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {

struct VoxelizeJobOptions {
    VoxelizeOptions grid;
    /// MIP levels built after voxelizing (cache/mip.h); unset: none.
    std::optional<int> mipLevels;
    /// Grid style and half floats of the written file (refused without one).
    CacheFileStyle file;
    std::string output;     ///< .vdb written atomically; empty = the cache stays in memory only
    std::string statsPath;  ///< also write the stats JSON here (empty: none)
};

/// Throws UsageError naming the flag for options that are invalid whatever the scene.
void validate(const VoxelizeJobOptions& options);

struct VoxelizeJobStats : ResourceStats {
    std::string scene, output;
    size_t triangles = 0;
    size_t degenerateSkipped = 0;  ///< at import and in voxelization
    VoxelizeStats voxelize;
    double voxelSize = 0.0;  ///< world units
    int resolution = 0;
    int mipLevels = 0;
    double mipVoxelMin = 0.0, mipVoxelMax = 0.0;  ///< voxel sizes of MIP levels 1 and K
    uint64_t cacheMemoryBytes = 0, fileBytes = 0;
    struct Seconds {
        double load = 0, voxelize = 0, mip = 0, write = 0, total = 0;
    } seconds;
};

struct VoxelizeJobResult {
    OctreeCache cache;
    VoxelizeJobStats stats;
};

/// Voxelizes @p scene (already loaded; stats.seconds.load stays 0).
VoxelizeJobResult voxelizeJob(const Scene& scene, const VoxelizeJobOptions& options,
                              const JobContext& context = {});
/// Loads the scene at @p scenePath (pipeline/scene_job.h) and voxelizes it.
VoxelizeJobResult voxelizeJob(const std::string& scenePath, const VoxelizeJobOptions& options,
                              const JobContext& context = {});

}  // namespace vdb_bake
