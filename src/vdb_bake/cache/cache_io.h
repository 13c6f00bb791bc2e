// Saving and loading the octree texture as a .vdb file.
//
// File layout (readable by vdb_print, pyopenvdb, Blender and Houdini):
//  * `cluster_count` (int32): number of normal clusters in each active voxel.
//  * Cluster 0 of every voxel: `irradiance` (Vec3f, W/m^2, front side), `irradiance_back`
//    (Vec3f, back side), `normal` (Vec3f, unit, world space), `weight` and `weight_back` (float),
//    `area` (float, world units^2 of the cluster's surface inside the voxel).
//  * Cluster k >= 1 ("extra list channel"): the same six grids with suffix `_k`
//    (`irradiance_1`, `normal_1`, ...), active only in voxels with more than k clusters.
//  * All grids share one linear transform (voxel size in world units, voxel (0,0,0) centred on
//    the scene bbox minimum) and carry the file metadata: vdb_bake_version, voxel_size,
//    resolution, scene_file, scene_hash, meters_per_unit, units, cluster_layers, clustering,
//    photons, radius, kernel_h, seed, max_depth, kernel.
// Values are stored at full float precision, so load(save(x)) == x exactly.
#pragma once

#include <string>

#include "vdb_bake/cache/cache.h"

namespace vdb_bake {

/// Writes @p cache to @p path atomically (temp file + rename). Throws InputError on failure.
void saveCache(const OctreeCache& cache, const std::string& path);

/// Reads a cache written by saveCache. Throws InputError naming the file when it is missing,
/// not a VDB file, not a vdb_bake cache, or has missing or mistyped grids.
OctreeCache loadCache(const std::string& path);

}  // namespace vdb_bake
