// Saving and loading the octree texture as a .vdb file.
//
// File layout (readable by vdb_print, pyopenvdb, Blender and Houdini):
//  * `cluster_count` (float, whole numbers; int32 in cache_format 1 files, which loadCache still
//    reads): number of normal clusters in each active voxel. File metadata `cache_format`.
//  * Cluster 0 of every voxel: `irradiance` (Vec3f, W/m^2, front side), `irradiance_back`
//    (Vec3f, back side), `normal` (Vec3f, unit, world space), `weight` and `weight_back` (float),
//    `area` (float, world units^2 of the cluster's surface inside the voxel).
//  * Cluster k >= 1 ("extra list channel"): the same six grids with suffix `_k`
//    (`irradiance_1`, `normal_1`, ...), active only in voxels with more than k clusters.
//  * Display grids for Blender and Houdini (cache/display_grids.h): `density` (fog volume),
//    `emission` (outgoing radiance) and `color` or `Cd` (albedo); loadCache ignores them.
//  * With CacheWriteOptions::storeClusterAlbedo (the unlit cache of `vdb_bake voxelize`): each
//    cluster's albedo, `cluster_albedo` (Vec3f, layer 0) and `cluster_albedo_k`, full float, so
//    a bake that reads the voxels instead of voxelizing (`bake --voxels`) writes the same display
//    grids (loadClusterAlbedo); loadCache ignores them.
//  * MIP levels (mip.h), when built: the same grids for level L with suffix `_mipL` after any
//    layer suffix (`cluster_count_mip1`, `irradiance_mip1`, `irradiance_1_mip1`, ...), each on
//    its level's transform (voxel size 2^L voxel_size, voxel (0,0,0) centred at
//    origin + voxel_size (2^L - 1)/2). File metadata `mip_levels` (0 when none),
//    `mipL_voxel_size`, `mipL_cluster_layers`; a level's grids also carry `mip_level` = L and
//    their own `voxel_size` and `cluster_layers`.
//  * Level-0 and display grids share one linear transform (voxel size in world units, voxel (0,0,0)
//  centred on
//    the scene bbox minimum) and carry the file metadata: vdb_bake_version, voxel_size,
//    resolution, scene_file, scene_hash, meters_per_unit, units, irradiance_units,
//    radiance_units, length_units, cluster_layers, clustering, photons, radius, kernel_h, seed,
//    max_depth, kernel, grid_style, color_grid, emission_grid, density_value, half_float,
//    command_line, cache_format.
// Values are stored at full float precision, so load(save(x)) == x exactly; with
// CacheWriteOptions::half every float and vec3 grid except the weights is stored as half.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

/// Version of the grid layout written (metadata `cache_format`): 1 (files without the key) had
/// an int32 `cluster_count`; 2 stores it as float. loadCache reads both.
inline constexpr int kCacheFormat = 2;

/// How a written cache stores its grids, as a job is asked for it. A job that writes no cache
/// refuses a style given (given()).
struct CacheFileStyle {
    std::optional<GridStyle> gridStyle;  ///< name of the colour grid; unset: GridStyle::Blender
    bool half = false;                   ///< CacheWriteOptions::half
    bool given() const { return gridStyle.has_value() || half; }
};

struct CacheWriteOptions {
    GridStyle gridStyle = GridStyle::Blender;  ///< name of the colour grid
    /// Store float and vec3 grids as 16-bit half (OpenVDB saveFloatAsHalf), except `weight*`:
    /// accumulated kernel weights (world units^-2) overflow half in metre-scale scenes.
    bool half = false;
    /// Albedo per cluster in cache order (voxelize()); null: no `color`/`albedo` grids.
    const std::vector<openvdb::Vec3f>* clusterAlbedo = nullptr;
    /// Also store clusterAlbedo itself, per cluster (`cluster_albedo` grids, above).
    bool storeClusterAlbedo = false;
    std::string commandLine;  ///< recorded as metadata `command_line`
    /// Further string metadata of the file (`vdb_bake merge`: `merged_shards`, the shard list).
    std::vector<std::pair<std::string, std::string>> extraMetadata;
    /// The write is not committed once this fired (util/interrupt.h); optional.
    const Interrupter* interrupter = nullptr;
    /// When given, the file is left to this group's commit (util/atomic_file.h); optional.
    OutputGroup* group = nullptr;
};

/// Writes @p cache to @p path atomically (temp file + rename). Throws InputError on failure,
/// and when a grid to be stored as half holds a value beyond kHalfMax (naming grid and value).
void saveCache(const OctreeCache& cache, const std::string& path,
               const CacheWriteOptions& options = {});

/// Reads a cache written by saveCache, with its MIP levels. Throws InputError naming the file
/// when it is missing, not a VDB file, not a vdb_bake cache, or has missing or mistyped grids.
OctreeCache loadCache(const std::string& path);

/// The albedo of each of @p cache's clusters (in cache order) from the `cluster_albedo` grids of
/// the file at @p path, which @p cache was loaded from (loadCache). Throws InputError naming the
/// file when the grids are missing (a file not written by `vdb_bake voxelize`), mistyped, lack a
/// cluster, or hold an albedo outside [0, 1].
std::vector<openvdb::Vec3f> loadClusterAlbedo(const std::string& path, const OctreeCache& cache);

/// What a cache file's metadata says of its grid and its bake, read without its grids.
struct CacheFileSummary {
    double voxelSize = 0.0;
    int resolution = 0;
    uint64_t sceneHash = 0;
    uint64_t photons = 0;
    bool half = false;  ///< `half_float`
};
/// The summary of the cache file at @p path from its metadata alone; InputError like loadCache
/// for a file that is missing, not a VDB file or not a vdb_bake cache.
CacheFileSummary cacheFileSummary(const std::string& path);

/// What a load checks and reads besides the cache, from its one open of the file (`bake
/// --voxels`: the file's summary checked against the scene, the cluster albedo).
struct CacheLoadOptions {
    /// Called with cacheFileSummary(path) before any grid is read; may throw to refuse the file.
    std::function<void(const CacheFileSummary&)> checkSummary;
    /// When given: set to loadClusterAlbedo(path, cache) once the cache and its MIP levels loaded
    /// (its errors come after every error of the cache's).
    std::vector<openvdb::Vec3f>* clusterAlbedo = nullptr;
};
/// loadCache(path), and what @p options ask for, with the same errors in the same order as
/// cacheFileSummary, loadCache and loadClusterAlbedo called one after the other.
OctreeCache loadCache(const std::string& path, const CacheLoadOptions& options);

/// The number of MIP levels in the cache file at @p path ('mip_levels'; 0 for files without),
/// reading only its metadata. Throws InputError like loadCache for missing or unreadable files.
int cacheFileMipLevels(const std::string& path);

}  // namespace vdb_bake
