// The bake job's stages, shared by bakeJob() and the render job's in-memory bake
// (pipeline/render_job.cpp). Internal to the pipeline.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/vdbio/shard_file.h"

namespace vdb_bake::detail {

std::vector<OutputFile> voxelizeOutputs(const VoxelizeJobOptions& o);
void checkOutputs(const VoxelizeJobOptions& o);
void checkMipLevels(const VoxelizeJobOptions& o, const Scene& scene);
OctreeCache voxelizeReported(const Scene& scene, const VoxelizeOptions& opt, VoxelizeStats& st,
                             const JobReport& report, const JobContext& context,
                             std::vector<openvdb::Vec3f>* albedo);
/// The unlit cache of `vdb_bake voxelize` at @p path in place of voxelizing @p scene on @p opt's
/// grid (`bake --voxels`, `merge --voxels`), as the `voxelize` stage: the same cache and cluster
/// albedo voxelize() gives (the file holds every value at full float precision), its MIP levels
/// dropped. Throws InputError naming the file: not a cache, a bake (photons traced), half
/// floats, no per-cluster albedo, another scene (scene hash); UsageError naming voxel_size or
/// resolution when one was given and the file's grid is another.
OctreeCache loadVoxelsReported(const std::string& path, const Scene& scene,
                               const VoxelizeOptions& opt, VoxelizeStats& st,
                               const JobReport& report, std::vector<openvdb::Vec3f>* albedo);
/// The grid options that voxelize @p scene as the voxels file at @p path was (its resolution when
/// that gives its voxel size, else its voxel size), from its metadata alone; UsageError as
/// loadVoxelsReported when @p given names another grid.
VoxelizeOptions voxelFileGrid(const std::string& path, const Scene& scene,
                              const VoxelizeOptions& given);
/// Builds @p levels MIP levels as the `mip` stage; returns its seconds.
double buildMipsReported(OctreeCache& cache, int levels, const JobReport& report);
/// Runs @p write as the `write` stage and reports the size of @p path.
/// Times @p write (which adds @p path to @p outputs) and reports the size it wrote.
double writeReported(const std::string& path, const JobReport& report,
                     const std::function<void()>& write, const OutputGroup& outputs,
                     uint64_t* fileBytes = nullptr);
CacheWriteOptions fileOptions(const VoxelizeJobOptions& o, const JobContext& context,
                              const std::vector<openvdb::Vec3f>* albedo, OutputGroup& outputs);

/// Voxelizes and bakes @p scene (@p rt built over it) into a new octree cache, filling the
/// octree fields and voxelize/trace/mip times of @p st. @p albedo receives the clusters' albedo
/// (for the display grids), @p dump a sample of the photon hits. With @p shardSums (a shard
/// bake) the sums of photons [o.photons.first, o.photons.last) go there, not into the cache.
OctreeCache bakeOctree(const Scene& scene, const EmbreeScene& rt, const LightSet& lights,
                       const BakeJobOptions& o, const JobContext& context, const JobReport& report,
                       BakeJobStats& st, std::vector<openvdb::Vec3f>* albedo = nullptr,
                       PhotonDump* dump = nullptr,
                       std::optional<PhotonAccumulator>* shardSums = nullptr);

/// The header of a shard bake's file (pipeline/merge_job.h): @p cache is the voxelized cache,
/// @p sums the range's sums, @p radius the footprint radius used.
ShardHeader shardHeaderFor(const Scene& scene, const OctreeCache& cache, const BakeJobOptions& o,
                           double radius, const PhotonAccumulator& sums);

/// loadBakeJob() for a file whose backend the caller has read already; @p scene null: the
/// octree cache alone, checked against no scene (loadCacheJob), a kd-tree bake refused.
BakeJobResult loadBake(const std::string& path, CacheBackend backend, const Scene* scene, int knn,
                       const JobReport& report);

/// Traces photons into a kd-tree photon map (@p o.backend), filling the kd-tree fields and
/// trace/build/precompute times of @p st.
PhotonMapBake bakeMap(const Scene& scene, const EmbreeScene& rt, const LightSet& lights,
                      const BakeJobOptions& o, const JobContext& context, const JobReport& report,
                      BakeJobStats& st);

}  // namespace vdb_bake::detail
