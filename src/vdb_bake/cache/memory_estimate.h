// Peak-memory estimates made before any large allocation, for `--memory-limit`.
//
// Pipeline position: uses the scene and the voxel grid choice (voxelize) and the cache file
// format; called by the CLI between loading the scene and voxelizing it.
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

}  // namespace vdb_bake
