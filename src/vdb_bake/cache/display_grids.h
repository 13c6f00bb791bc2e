// Display grids: what Blender and Houdini show of a bake, written next to the cache grids.
//
// Pipeline position: cache -> **display grids** -> .vdb file (cache_io.cpp writes them). The
// cache grids (irradiance per cluster and side) are what `render --cache` needs; a lighting
// artist opening the file in a DCC wants a volume that looks like the lit scene:
//  * `density` (float, class fog volume): kShellOpticalDepth / voxel_size (world units^-1) on
//    every surface voxel, 0 elsewhere, so one voxel of the shell has optical depth
//    kShellOpticalDepth (95 % opaque) whatever the scene's units, and the shell reads as the
//    surfaces with a volume shader's default density multiplier of 1.
//  * `emission` (vec3s, class unknown, vector type invariant; the same name in every grid
//    style): outgoing radiance of the surfaces in the voxel, W/(sr m^2), linear RGB: per
//    cluster albedo/pi * E, E the irradiance of the cluster's brighter side (a wall lit on one
//    face shows that face), averaged over the voxel's clusters by their area. A piece of a
//    split cluster (cache.h) that received no photon while another piece of it did — the
//    ceiling hidden above the lamp, the floor under a block — is left out, so the voxel shows
//    the surface one can see. Emitted light is what a volume shader's emission input wants.
//  * `color` (Blender style) or `Cd` (Houdini style) (vec3s, invariant): the clusters' diffuse
//    albedo, area-averaged the same way (hidden pieces left out too), so emission / color * pi
//    recovers the displayed irradiance. Both DCCs read that name as a volume's scattering /
//    diffuse colour (Blender's Principled Volume "Color Attribute", Houdini's `Cd`), which is
//    what an albedo is. (Until cache_format 2 `color`/`Cd` held the radiance and a grid
//    `albedo` the albedo: docs/CACHE_FORMAT.md.)
// All three are active exactly on the cache's voxels and use its transform (world space: voxel
// (0,0,0) centred on the scene bbox minimum), so they line up with the cache grids.
#pragma once

#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

/// Naming convention of the display colour grid.
enum class GridStyle { Blender, Houdini };
inline constexpr EnumName<GridStyle> kGridStyleNames[] = {{GridStyle::Blender, "blender"},
                                                          {GridStyle::Houdini, "houdini"}};

/// "blender" or "houdini"; throws UsageError naming --grid-style otherwise.
GridStyle parseGridStyle(const std::string& name);
const char* gridStyleName(GridStyle style);
/// `color` (Blender) or `Cd` (Houdini): the albedo grid.
const char* colorGridName(GridStyle style);

/// The radiance grid, in every style.
inline constexpr const char* kEmissionGridName = "emission";

/// Optical depth of one voxel of the display shell.
inline constexpr double kShellOpticalDepth = 3.0;

/// The `density` value on surface voxels, world units^-1, for a grid of @p voxelSize world units.
inline float shellDensity(double voxelSize) {
    return float(kShellOpticalDepth / voxelSize);
}

/// Outgoing radiance, W/(sr m^2), of cluster @p c with albedo @p albedo: albedo/pi times the
/// irradiance of its brighter side (by luminance, ties to the front).
openvdb::Vec3f clusterRadiance(const Cluster& c, const openvdb::Vec3f& albedo);

struct DisplayGrids {
    openvdb::FloatGrid::Ptr density;
    openvdb::Vec3fGrid::Ptr emission;  ///< outgoing radiance, kEmissionGridName
    openvdb::Vec3fGrid::Ptr color;     ///< albedo, named by colorGridName()
};

/// The display grids of @p cache without values: names, classes, vector types and transform
/// as makeDisplayGrids() sets them, empty trees; `emission`/`color` only with @p withColor.
DisplayGrids displayGridHeaders(const OctreeCache& cache, GridStyle style, bool withColor);

/// What makeDisplayGrids() stores at the voxel whose first cluster is @p first: the
/// area-averaged outgoing radiance @p emission and albedo @p color (one albedo per cluster in
/// @p clusterAlbedo, which must not be empty).
void displayVoxel(const OctreeCache& cache, const std::vector<openvdb::Vec3f>& clusterAlbedo,
                  int32_t first, openvdb::Vec3f& emission, openvdb::Vec3f& color);

/// Builds the display grids of @p cache (names, classes and vector types set, transform
/// shared). @p clusterAlbedo holds one albedo per cluster in cache.clusters() order (from
/// voxelize()); when empty, albedo is unknown and `emission`/`color` are left out (a cache
/// loaded from a file).
DisplayGrids makeDisplayGrids(const OctreeCache& cache,
                              const std::vector<openvdb::Vec3f>& clusterAlbedo, GridStyle style);

}  // namespace vdb_bake
