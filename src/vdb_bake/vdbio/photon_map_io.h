// Saving and loading kd-tree photon-map bakes (`bake --cache-backend kdtree-knn|kdtree-1nn`).
//
// Pipeline position: photons -> **baseline cache file** -> image. The octree bake stores
// irradiance on voxels (cache_io.h); a photon-map bake stores points, as OpenVDB PointDataGrids
// that Houdini, Blender and vdb_print read:
//  * kdtree-knn: grid `photons`, one point per stored photon hit, attributes `P` (world space),
//    `N` (unit normal on the side the photon arrived from) and `power` (Vec3f, W).
//  * kdtree-1nn: grid `irradiance_points`, one point per precomputed estimate (every
//    `precompute_stride`-th photon), attributes `P`, `N` and `irradiance` (Vec3f, W/m^2).
// File metadata: vdb_bake_version, cache_backend, scene_file, scene_hash, meters_per_unit,
// photons (emitted), stored_points, knn, max_radius (world units), precompute_stride, seed,
// max_depth, units, and vdb_bake_points_fnv1a (a checksum of the point grid's bytes: a point
// grid is read back only when it matches; vdbio/vdb_file_check.h). The kd-tree itself is rebuilt
// when the file is loaded (nanoflann has no portable on-disk form); that build time is what `render
// --stats` reports as "cache".
#pragma once

#include <string>
#include <vector>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {

struct PhotonMapInfo {
    CacheBackend backend = CacheBackend::KdTreeKnn;  ///< a photon-map backend
    std::string sceneFile;
    uint64_t sceneHash = 0;
    double metersPerUnit = 1.0;
    uint64_t photons = 0;      ///< photons emitted
    int knn = 50;              ///< photons per k-NN estimate
    double maxRadius = 0.0;    ///< k-NN search radius cap, world units
    int precomputeStride = 4;  ///< kdtree-1nn: every n-th photon carries an estimate
    uint64_t seed = 0;
    int maxDepth = 0;
    std::string version;
};

struct PhotonMapFile {
    PhotonMapInfo info;
    /// kdtree-knn: the photons (power in W); kdtree-1nn: the precomputed points (the `power`
    /// member holds irradiance in W/m^2).
    std::vector<StoredPhoton> points;
};

/// Writes @p file to @p path atomically. Throws InputError on failure.
void savePhotonMap(const PhotonMapFile& file, const std::string& path,
                   const Interrupter* interrupter = nullptr, OutputGroup* group = nullptr);

/// Reads a file written by savePhotonMap. Throws InputError naming the file when it is missing,
/// unreadable, not a photon-map bake, or has missing or mistyped grids or attributes.
PhotonMapFile loadPhotonMap(const std::string& path);

/// The `cache_backend` a vdb_bake file was baked with: Octree for voxel caches (files without
/// that metadata), else the photon-map backend. Throws InputError when @p path is missing, not
/// a readable VDB file, or names an unknown backend.
CacheBackend cacheBackendOfFile(const std::string& path);

/// The kd-tree photon map of a saved bake, its tree rebuilt from the file's points (kdtree-knn
/// with @p k photons per estimate and the file's radius cap; kdtree-1nn from the precomputed
/// points). The returned bake's trace times are zero; buildSeconds is the rebuild.
PhotonMapBake photonMapFromFile(PhotonMapFile file, int k, double metersPerUnit);

}  // namespace vdb_bake
