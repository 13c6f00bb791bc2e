// Peak-memory estimates made before any large allocation, for `--memory-limit`: one place for
// every backend and stage (octree bake, kd-tree photon maps, photon dump, cache load, image).
//
// Pipeline position: uses the scene, the voxel grid choice (voxelize), the photon pass's mean
// path length and the cache file format; called by the jobs between loading the scene and the
// first large allocation.
//
// The voxel count is estimated from the surface area: a plane of area A with unit normal n
// crosses about A (|nx| + |ny| + |nz|) / s^2 voxels of side s; each triangle adds one voxel for
// its border, and the total is capped by the voxels of the bounding box. Bytes per voxel and
// per cluster are measured peaks (voxelization, photon accumulator and the file grids built by
// saveCache, which dominate) on the Cornell box at resolutions 256-1024 (~570 B per voxel with
// ~1.0 cluster per voxel), whose walls fill OpenVDB leaves sparsely — dense geometry costs
// less per voxel. The estimates are expected within ~25% for surface-like scenes. Planes lying
// exactly on voxel faces or through voxel edges touch more voxels (closed-box tie rule, up to
// 2x for a wall on a face plane); the Cornell walls lie on voxel centres and are not affected.
#pragma once

#include <cstdint>
#include <string>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {

struct MemoryEstimate {
    uint64_t voxels = 0;    ///< estimated active voxels
    uint64_t clusters = 0;  ///< estimated normal clusters
    uint64_t bytes = 0;     ///< estimated peak bytes the stage adds to the process
    /// e.g. "~1.7M voxels, ~1.7M clusters: 950 MiB"
    std::string describe() const;
};

/// Peak bytes per active voxel and per cluster of voxelize + bake + saveCache (see above).
inline constexpr uint64_t kPeakBytesPerVoxel = 120;
inline constexpr uint64_t kPeakBytesPerCluster = 450;
/// Scene arrays plus Embree's BVH, per triangle.
inline constexpr uint64_t kBytesPerTriangle = 300;

/// Estimated counts and peak bytes of voxelizing (and baking and saving) @p scene with
/// @p options, and building @p mipLevels MIP levels (mip.h). Throws UsageError for invalid
/// options, like voxelize().
MemoryEstimate estimateBakeMemory(const Scene& scene, const VoxelizeOptions& options, int mipLevels = 0);

/// Estimated peak bytes of loadCache(@p path), from the grid statistics OpenVDB stores in the
/// file header (nothing else is read). Files without them are estimated from the file size; a
/// file that cannot be read gets estimate 0 and is reported by loadCache.
MemoryEstimate estimateCacheLoadMemory(const std::string& path);

/// Mean number of surface hits per photon under Russian roulette on the (area-weighted) albedo
/// of @p scene, capped by @p maxDepth.
double meanPhotonHits(const Scene& scene, int maxDepth);

/// Photon hits a bake of @p photons photons is expected to store (meanPhotonHits each).
double expectedPhotonHits(const Scene& scene, uint64_t photons, int maxDepth);

/// Peak bytes a kd-tree photon-map bake adds: the stored hits in the per-batch buffers and the
/// merged array, the kd-tree index, the 1-NN points and the file writer's point arrays.
uint64_t photonMapBakeBytes(double hits);
/// Peak bytes of a kd-tree photon map built in memory for a render (hits, index, 1-NN points).
uint64_t photonMapRenderBytes(double hits);
/// Peak bytes of a saved photon map loaded for a render: its points (the file's size, roughly)
/// plus their kd-tree index; 0 when the file cannot be read (the load reports it).
uint64_t photonMapLoadBytes(const std::string& path);

/// Bytes a photon dump of @p limit hits can hold at its peak: the kept hits, their sorted copy,
/// the attribute arrays and the point grid (measured ~40 bytes per point).
uint64_t photonDumpBytes(uint64_t limit);

/// Bytes of a rendered image of @p width x @p height: the float film, an 8-bit copy per PNG and
/// OIIO's scanline buffers.
uint64_t imageBytes(int width, int height);

}  // namespace vdb_bake
