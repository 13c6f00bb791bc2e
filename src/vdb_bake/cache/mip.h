// MIP levels of the octree texture: coarser copies of the cache for filtered lookups.
//
// Pipeline position: photons -> **cache** -> image. Built after the photon pass (or right after
// voxelization for an unlit cache) from the finished clusters; the renderer reads them through
// FilteredQuery (filtered_query.h) when asked for `--filter mip`.
//
// Geometry: level l has voxels 2^l times as wide as level 0's. Level-l voxel I covers the
// level-0 voxels 2^l I ... 2^l I + 2^l - 1 along each axis (index space), so its centre is the
// centre of those and its world-space origin (centre of voxel (0,0,0)) is
//     origin_l = origin_0 + voxel_size_0 (2^l - 1) / 2.
// Level l is built from level l - 1: a coarse voxel gathers the clusters of its 8 children.
//
// Merging (the paper's weight channel): the children's clusters are clustered again by normal
// with the voxelizer's rule (unoriented, 45 degrees, closest cluster; largest area first so
// big surfaces seed the clusters), and each merged cluster takes the area-weighted mean of its
// members: area is the averaging weight, so for every cluster
//     area_M = sum area_c,   E_M[side] = sum area_c E_c[side'] / area_M,
// where side' is the member's side facing the same way as the merged cluster's side (a member
// whose normal points the other way contributes its back to the front). The splat weights are
// averaged the same way. Hence sum(area * E) over any coarse voxel equals the sum over the
// fine voxels it covers — the power the photons deposited there is kept — and a surface of
// constant irradiance stays constant at every level. Front and back are never mixed.
//
// Coarse levels blend what a coarse voxel holds: parallel surfaces closer than a coarse voxel
// (a box top and the floor at level 5) share one cluster there, as in any prefiltered volume.
#pragma once

#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/cache.h"

namespace vdb_bake {

/// Most MIP levels a grid of @p resolution voxels along its longest axis can have: the coarsest
/// level must still have at least 2 voxels across, so 2^K < resolution, K = floor(log2(res - 1)).
int maxMipLevels(int resolution);

/// Throws UsageError naming --mip-levels when @p levels < 0 or > maxMipLevels(@p resolution).
void validateMipLevels(int levels, int resolution);

/// World-space centre of index-space voxel (0,0,0) of level @p level of @p cache.
openvdb::Vec3d mipOrigin(const OctreeCache& cache, int level);

/// The level above @p finer: voxels twice as wide, clusters merged as described above.
/// Its info is finer's with voxelSize doubled and resolution the number of coarse voxels
/// spanning finer's.
OctreeCache downsample(const OctreeCache& finer);

/// Replaces @p cache's MIP levels by levels 1 ... @p levels built from its clusters (0 removes
/// them). Call again after changing the clusters. Throws UsageError like validateMipLevels.
void buildMipLevels(OctreeCache& cache, int levels);

}  // namespace vdb_bake
