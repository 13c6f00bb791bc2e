// NanoVDB export: the octree cache as a `.nvdb` file for GPU renderers (issue #32, part 3).
//
// Pipeline position: cache (in memory, from a bake or loadCacheJob) -> **.nvdb** -> a CUDA/HIP
// renderer (export/nanovdb_lookup.h) or a GLSL/HLSL shader (PNanoVDB.h). The file holds, all on
// the cache's transform (world space; index-space voxel (0,0,0) centred on the scene bbox
// minimum):
//  * `cluster_count` (float): clusters per voxel, active on exactly the cache's voxels, with blind
//    data `vdb_bake_lookup` (nvdb::LookupParams: the query's constants);
//  * per cluster layer k (k = 0 unsuffixed, then `_1`, `_2`, ...): `normal` (Vec3f, unit, world
//    space, defines the front side), `irradiance` and `irradiance_back` (Vec3f, W/m^2);
//  * `cluster_pieces` (int32): on voxels holding a split cluster, the index of their first
//    record in blind data `piece_groups`, with `piece_planes` and `piece_masks` (the cache's
//    PieceGroups, cache.h);
//  * the display grids of cache/display_grids.h: `density` (float, fog volume) and, when the
//    albedo is known, `emission` and `color`/`Cd` (Vec3f).
// Values are float32 as held in memory (a `--half` cache's values, already rounded to half when
// it was loaded, are exported as those floats, so the lookup still equals the query's). MIP
// levels are not exported. The exporter holds no lighting rule: the lookup rule is CacheQuery's,
// and the display grids are makeDisplayGrids's. Layout in docs/CACHE_FORMAT.md, "NanoVDB
// export".
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

struct NanoVdbExportOptions {
    /// Albedo per cluster in cache order (voxelize(), BakeJobResult::clusterAlbedo): with it the
    /// display grids `emission` and `color`/`Cd` are made (makeDisplayGrids). Null, and no
    /// @ref displayGrids: `density` only.
    const std::vector<openvdb::Vec3f>* clusterAlbedo = nullptr;
    /// Display grids already made (readDisplayGrids() of the bake's .vdb, which keeps them when
    /// the albedo is gone): exported as given instead of made from @ref clusterAlbedo. Their
    /// transform must be the cache's.
    const DisplayGrids* displayGrids = nullptr;
    GridStyle gridStyle = GridStyle::Blender;  ///< name of the albedo grid: `color` or `Cd`
    /// The write is not committed once this fired (util/interrupt.h); optional.
    const Interrupter* interrupter = nullptr;
    /// When given, the file is left to this group's commit (util/atomic_file.h); optional.
    OutputGroup* group = nullptr;
};

/// What writeNanoVdb wrote.
struct NanoVdbExportStats {
    uint64_t bytes = 0;         ///< file size
    uint32_t grids = 0;         ///< NanoVDB grids in the file
    uint32_t layers = 0;        ///< cluster layers (the most clusters a voxel holds)
    uint32_t splitGroups = 0;   ///< split clusters (piece groups of >= 2 pieces)
    uint64_t voxels = 0;        ///< active voxels of `cluster_count`
    bool displayColor = false;  ///< `emission` and `color`/`Cd` written
};

/// Writes @p cache to @p path as a `.nvdb` file (the layout above), atomically (temporary file,
/// rename; nothing under @p path on failure). Throws InputError naming @p path when it cannot be
/// written, when the albedo does not have one entry per cluster, or when the display grids are
/// not on the cache's transform; Interrupted when the interrupter fired.
NanoVdbExportStats writeNanoVdb(const OctreeCache& cache, const std::string& path,
                                const NanoVdbExportOptions& options = {});

/// The display grids of the cache file at @p vdbPath (a .vdb written by bake or voxelize):
/// `density` and, when the file has them (cache_format 2: metadata `emission_grid` and
/// `color_grid`), the radiance and albedo grids. Throws InputError naming the file when it cannot
/// be read or a grid is missing or of another type.
DisplayGrids readDisplayGrids(const std::string& vdbPath);

}  // namespace vdb_bake
