// The bake job (`vdb_bake bake`, and the in-memory bake of `render` without --cache): voxelize,
// trace photons and splat them into the octree cache, or build a kd-tree photon-map baseline
// from the same photons; optionally write the result and a photon dump.
//
// Pipeline position: scene -> voxelize -> **photons + splat** -> cache. Options in, the cache
// (or photon map) and its stats out (pipeline/job.h for the context).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/backend.h"
#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/photons/photon_rounds.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/pipeline/voxelize_job.h"

namespace vdb_bake {

struct BakeJobOptions {
    CacheBackend backend = CacheBackend::Octree;
    /// Octree backend: the voxel grid, MIP levels and file options (as voxelizeJob).
    VoxelizeJobOptions voxelize;
    PhotonOptions photons;
    /// kd-tree backends: photons per k-NN estimate; unset: kDefaultKnn (refused with the octree).
    std::optional<int> knn;
    int knnOrDefault() const { return knn.value_or(kDefaultKnn); }
    std::string dumpPath;  ///< octree: also write a photon dump here (empty: none)
    /// Most hits in the dump; unset: kDefaultDumpLimit (refused without dumpPath).
    std::optional<uint64_t> dumpLimit;
    uint64_t dumpLimitOrDefault() const { return dumpLimit.value_or(kDefaultDumpLimit); }
    std::string statsPath;  ///< also write the stats JSON here (empty: none)
    /// Photon shard (pipeline/merge_job.h): trace photons [photons.first,
    /// photons.last) of photons.photons and write their sums here instead of a cache
    /// (voxelize.output stays empty). Empty: a normal bake.
    std::string shardPath;
    /// Octree: keep the clusters' albedo in BakeJobResult::clusterAlbedo (12 bytes a cluster),
    /// so the bake can be saved later with its display grids (pipeline/save_bake_job.h; the
    /// Python module's Cache.save). Without it the albedo is computed only to write `output`.
    bool keepAlbedo = false;
    /// Octree: the unlit cache of `vdb_bake voxelize` of this scene to bake into instead of
    /// voxelizing (`--voxels`; empty: voxelize): the same bits, checked against the scene (its
    /// hash) and the grid options (which may be left unset: the file's grid is used).
    std::string voxels;
};

/// Throws UsageError naming the option: out-of-range values and options that do not apply to
/// the backend (the grid, MIP levels, grid style, dump and voxels are the octree's) or to a
/// shard, an output that is the voxels file.
void validate(const BakeJobOptions& options);

/// The photon count given as a number (the CLI's --photons text, "1e6" included; a Python int or
/// float): a whole number in [1, 2^40], else a UsageError naming the option `photons`.
uint64_t photonCount(double value);

struct BakeJobStats : ResourceStats {
    std::string scene, output;
    CacheBackend backend = CacheBackend::Octree;
    size_t triangles = 0;
    PhotonStats photons;  ///< octree: the photon pass
    uint64_t photonsEmitted = 0;
    // octree
    size_t voxels = 0, clusters = 0;
    double voxelSize = 0.0, radius = 0.0, kernelH = 0.0;
    bool radiusAutomatic = false;
    int mipLevels = 0;
    double mipVoxelMin = 0.0, mipVoxelMax = 0.0;
    size_t mipVoxels = 0, mipClusters = 0;
    uint64_t cacheMemoryBytes = 0;
    // kd-tree
    size_t photonsStored = 0, pointsWritten = 0, precomputedPoints = 0;
    int knn = 0;
    double maxRadius = 0.0;
    uint64_t mapMemoryBytes = 0;
    // both
    uint64_t seed = 0;
    int maxDepth = 0;
    struct Dump {
        std::string file;
        uint64_t limit = 0, points = 0, totalHits = 0, stride = 0;
        bool truncated = false;
    };
    bool dumped = false;
    Dump dump;
    /// --target-error (octree): the target (0 = not set), the rounds, whether the last
    /// estimate reached the target (else the --photons cap stopped the bake).
    double targetError = 0.0;
    std::vector<PhotonRound> rounds;
    bool converged = false;
    /// Shard bakes: the shard file, its photon range and its size.
    std::string shard;
    uint64_t shardFirst = 0, shardLast = 0, shardBytes = 0;
    struct Seconds {
        double load = 0, voxelize = 0, bvh = 0, trace = 0, build = 0, precompute = 0, mip = 0,
               write = 0, total = 0;
    } seconds;
    double photonsPerSecond() const;
};

/// A finished bake: the octree cache or the kd-tree photon map, and what it cost.
struct BakeJobResult {
    CacheBackend backend = CacheBackend::Octree;
    std::unique_ptr<OctreeCache> cache;  ///< octree backend
    PhotonMapBake map;                   ///< kd-tree backends
    BakeJobStats stats;
    /// Octree with BakeJobOptions::keepAlbedo: each cluster's albedo in cache order (the
    /// display grids' `color`); else empty.
    std::vector<openvdb::Vec3f> clusterAlbedo;
    /// Scene::contentHash() of the scene it lights (baked or recorded in its file); 0: unknown.
    uint64_t sceneHash = 0;

    /// The irradiance source the renderer queries (the bake must outlive it). @p filter and
    /// @p mipBias apply to the octree cache only.
    std::unique_ptr<IrradianceSource> source(CacheFilter filter = CacheFilter::Nearest,
                                             float mipBias = 0.f) const;
    /// Irradiance (W/m^2) at world-space @p p on the side unit @p n faces, as a render's
    /// nearest lookup sees it (black where no cluster matches). For scripts and tests: it builds
    /// a lookup per call, so batch real work through source().
    openvdb::Vec3f irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const;
};

/// Bakes @p scene (already loaded).
/// Throws InputError naming the bake's file for an unlit cache (a voxelize output: clusters, no
/// photons), which would render and be queried as black: render and Cache.query refuse it.
void checkLit(const BakeJobResult& bake);

BakeJobResult bakeJob(const Scene& scene, const BakeJobOptions& options,
                      const JobContext& context = {});
/// Loads the scene at @p scenePath (pipeline/scene_job.h) and bakes it.
BakeJobResult bakeJob(const std::string& scenePath, const BakeJobOptions& options,
                      const JobContext& context = {});

}  // namespace vdb_bake
