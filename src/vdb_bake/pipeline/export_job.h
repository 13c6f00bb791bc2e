// The export job (`vdb_bake export BAKE.vdb [SCENE] -o OUT`): a bake made usable where people
// render, in the format the output's extension names: the scene's meshes with the baked light
// as vertex colours in binary glTF (`.glb`, export/gltf_export.h, for game engines and
// viewers), or a USD stage of the meshes with the light as a primvar and a volume of the bake's
// display grids (`.usda`, export/usd_export.h, for Solaris, Omniverse, usdview, Blender), or the
// octree cache and display grids as NanoVDB grids for GPU renderers (`.nvdb`,
// export/nanovdb_export.h, with the header-only lookup export/nanovdb_lookup.h).
//
// Pipeline position: cache file (+ its scene) -> load (load_bake_job.h) -> lit mesh
// (export/mesh_light.h) -> **exported file**. Options in, stats out (pipeline/job.h for the
// context).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/export/gltf_export.h"
#include "vdb_bake/export/lightmap.h"
#include "vdb_bake/export/mesh_light.h"
#include "vdb_bake/export/nanovdb_export.h"
#include "vdb_bake/export/usd_export.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/job.h"

namespace vdb_bake {

enum class ExportFormat : uint8_t { Glb, NanoVdb, Usda };

struct ExportJobOptions {
    std::string bake;    ///< the baked cache .vdb (octree or kd-tree bake)
    std::string scene;   ///< the scene it lights (needed by the mesh formats; checked for .nvdb)
    std::string output;  ///< its extension picks the format: .glb, .usda, .nvdb
    /// Refinement of the meshes (tolerance, max_triangles); min_edge is the bake's voxel size.
    MeshLightOptions light;
    /// How the octree cache is read at the corners: trilinear (the default, smooth) or nearest
    /// (the direct view's lookup); kd-tree bakes read their estimate.
    std::optional<CacheFilter> filter;
    std::optional<int> knn;  ///< kdtree-knn bakes: photons per estimate (unset: 50)
    /// .glb: objects with lightmap UVs (Scene::triangleLightmapUV) get a lightmap texture
    /// (export/lightmap.h) instead of vertex colours; false (`--no-lightmap`): vertex colours
    /// for every mesh.
    bool lightmaps = true;
    /// The lightmaps' size (`--lightmap-size`); a kd-tree bake, which has no voxel, sizes them
    /// for a voxel of 1/kDefaultResolution of the scene's largest extent.
    LightmapOptions lightmap;
    std::string statsPath;  ///< stats as JSON (`--stats`); empty: none
};

/// The format of output @p path by its extension (any letter case); UsageError naming the
/// output and the extensions known when there is none.
ExportFormat exportFormatOf(const std::string& path);

/// Throws UsageError naming the option: no bake or output, an output of no known format, a
/// mesh format without a scene, a filter other than nearest or trilinear, refinement options
/// out of range (mesh_light.h), lightmap options for another format than .glb or with
/// lightmaps off, an output that is the bake or a scene file.
void validate(const ExportJobOptions& options);

struct ExportJobStats : ResourceStats {
    ExportFormat format = ExportFormat::Glb;
    std::string bake, scene, output;
    float tolerance = 0.f;  ///< the refinement's, resolved
    int64_t maxTriangles = 0;
    bool refine = true;
    bool lightmaps = true;  ///< .glb: lightmaps drawn (no --no-lightmap)
    int lightmapSize = 0;   ///< --lightmap-size as given; 0: from the voxel size
    CacheFilter filter = CacheFilter::Trilinear;
    MeshLightStats light;
    LightmapStats lightmap;      ///< .glb
    GltfExportStats gltf;        ///< .glb
    UsdExportStats usd;          ///< .usda
    NanoVdbExportStats nanovdb;  ///< .nvdb
    uint64_t bytes = 0;          ///< the output's size
    double loadSeconds = 0.0, lightSeconds = 0.0, writeSeconds = 0.0, totalSeconds = 0.0;
};

struct ExportJobResult {
    ExportJobStats stats;
};

/// The light of a mesh from a bake in memory (what the Python module's Cache.light_mesh and the
/// Blender add-on's colour attributes use): lightMesh() on @p bake's irradiance source read
/// with @p filter (unset: trilinear for an octree cache, a kd-tree bake's estimate), edges no
/// shorter than the cache's voxel, on context.threads threads. Throws UsageError for a filter
/// other than nearest or trilinear (or not nearest on a kd-tree bake), InputError for an unlit
/// cache.
LitMesh lightMeshJob(const BakeJobResult& bake, const std::vector<glm::vec3>& positions,
                     const std::vector<std::array<uint32_t, 3>>& triangles,
                     const MeshLightOptions& options, std::optional<CacheFilter> filter,
                     MeshLightStats* stats = nullptr, const JobContext& context = {});

/// Loads the bake (checked against the scene), lights and refines the scene's meshes (.glb: draws
/// the lightmapped objects' lightmaps instead, unless options.lightmaps is false) and writes
/// options.output atomically (no file on error or interrupt). Stages `load`, `light`, `write`,
/// `total` and the export's warnings go to the context's observer.
ExportJobResult exportJob(const ExportJobOptions& options, const JobContext& context = {});

}  // namespace vdb_bake
