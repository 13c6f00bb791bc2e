// Peak-memory estimates made before any large allocation, for `--memory-limit`: one place for
// every backend and stage (voxelize, octree bake, photon dump, MIP levels, kd-tree photon maps,
// cache load, render).
//
// Pipeline position: uses the scene, the voxel grid choice (voxelize), a short pilot trace of
// the photon pass and the cache file format; called by the jobs after loading the scene and
// building its BVH, before the first allocation that scales with voxels, photons or pixels.
//
// How the estimate is made. The jobs check RSS now + the bytes estimated here, so the process's
// baseline (OpenVDB, Embree, TBB and their static data, ~40 MiB on the CLI; OpenImageIO's module
// and the libraries it brings, ~90 MiB more, once an image is read or a render will write one:
// util/image_codec.h, pipeline/render_job.cpp loadImageSupport), the scene
// and its BVH are measured, not estimated. That includes a textured scene's UVs (24 bytes per
// triangle) and its decoded textures (scene/texture.h), which are decoded whole while the scene
// loads, after textureDecodeBytes has been checked against the limit. The bytes here replay the
// allocations the job will make, in the job's order, with counts predicted from the scene:
//  * voxels, clusters and OpenVDB nodes: the surface-area rules of voxelize/voxel_prediction.h,
//    with the sizes of the node types themselves. A leaf holds 512 values whatever its fill, so
//    a wall costs ~650 bytes per voxel in the file grids.
//  * the stages' own records (a voxelize touch, a pending photon hit, an accumulator's sums per
//    cluster, a kd-tree index, ...) at the sizes their owners export (voxelize/voxelize.h,
//    photons/photon_tracer.h, cache/splat.h, baseline/photon_map.h, ...).
//  * per thread: every splat thread holds a 64-byte-per-cluster accumulator and a hit buffer
//    (cache/splat.h, photons/photon_tracer.h).
//  * photon hits: the first kPilotPhotons photons of the bake are traced (the same paths the
//    bake traces); their mean hit count plus two standard errors scales to the bake.
// The replay runs on the model of glibc malloc in util/malloc_model.h (thresholds pinned by
// pinMallocThresholds, util/memory_budget.h; every estimate here pins them first). It is meant
// as an upper bound of the peak: what depends on the thread timing is taken at its
// worst (the split of the work between the main thread's arena and the workers', over a grid of
// splits), the estimate's own arrays are replayed, and the RSS at exit is the peak before it
// plus the finalizers' pages. Measured under load (docs/RELIABILITY.md, "Memory budget"): 3-33 %
// above the peak. Freed space that was reserved but never written (the photon pass's pending-hit
// buffers, reserved for kPendingHits hits) is not resident, and the replay places later blocks
// there first, faulting their pages in. Knowingly high: the kd-tree backends' merge of their hit
// buffers (counted all kept), image-dominated renders (the image is counted at 27 bytes per
// pixel, about twice what the render and OIIO take), a --dump-limit above the bake's hits (the
// dump is counted at its limit). Knowingly low: planes lying exactly on voxel faces or through
// voxel edges (voxel_prediction.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vdb_bake/cache/backend.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {

struct MemoryEstimate {
    uint64_t voxels = 0;     ///< estimated active voxels (all levels)
    uint64_t clusters = 0;   ///< estimated normal clusters (all levels)
    uint64_t leaves = 0;     ///< estimated 8^3 leaf nodes of a grid over the voxels (all levels)
    uint64_t bytes = 0;      ///< estimated peak bytes the stages add to the process (all *Bytes
                             ///< and estimate* functions include the ~13 MiB of code it pages in)
    uint64_t dumpBytes = 0;  ///< of which the photon dump (estimateBakeMemory with a dump)
    /// e.g. "~1.7M voxels, ~1.7M clusters: 950 MiB"
    std::string describe() const;
};

/// What an octree job does after the estimate, for estimateBakeMemory.
struct OctreeWork {
    uint64_t photons = 0;     ///< photons traced into the cache; 0 = voxelize only
    double photonHits = 0.0;  ///< surface hits they make in total (expectedPhotonHits)
    bool save = true;         ///< written with saveCache (cluster grids and display grids)
    bool albedo = false;      ///< the cluster albedo is kept without saving (keepAlbedo)
    uint64_t dumpLimit = 0;   ///< --dump-photons limit; 0 = no dump
    int maxDepth = 100;       ///< hits per photon at most (the dump is bounded by photons x this)
    bool query = false;       ///< rendered: the query table of level 0 is built
    bool queryMips = false;   ///< rendered with --filter mip: the MIP levels' tables too
    int threads = 1;          ///< threads of the job (one accumulator and hit buffer each)
    bool sharedAccumulator = false;  ///< the photon pass shares one accumulator (AccumulatorMode)
    bool rounds = false;             ///< --target-error: the sums of all rounds are kept besides
    uint64_t imageBytes = 0;         ///< rendered: the image (imageBytes), allocated last
    /// `--voxels`: the unlit cache read instead of voxelizing (its load is replayed from the
    /// file's grid statistics, in place of the voxelization); empty: voxelize.
    std::string voxels;
};

/// Photons traced by expectedPhotonHits to measure the mean hits per photon.
inline constexpr uint64_t kPilotPhotons = 4096;

/// Estimated counts and peak bytes of voxelizing @p scene with @p options, building
/// @p mipLevels MIP levels (mip.h) and doing @p work with the cache. Throws UsageError for
/// invalid options, like voxelize().
MemoryEstimate estimateBakeMemory(const Scene& scene, const VoxelizeOptions& options,
                                  int mipLevels = 0, const OctreeWork& work = {});

/// Estimated peak bytes of loadCache(@p path) and, when @p query, of the query tables a
/// render builds (@p queryMips: of every MIP level too) and its @p image bytes, from the grid
/// statistics OpenVDB stores in the file header (nothing else is read). Files without them are
/// estimated from the file size; a file that cannot be read gets estimate 0 and is reported by
/// loadCache.
MemoryEstimate estimateCacheLoadMemory(const std::string& path, bool query = false,
                                       bool queryMips = false, uint64_t image = 0);

/// Surface hits a bake of @p options is expected to make in total: the first kPilotPhotons
/// photons of the range are traced through @p rt (each photon's path depends only on its index)
/// and their mean hit count plus two standard errors is scaled to the range; exact for ranges
/// of at most kPilotPhotons photons.
double expectedPhotonHits(const EmbreeScene& rt, const LightSet& lights,
                          const PhotonOptions& options);

/// Peak bytes a kd-tree photon-map bake of @p photons photons making @p hits hits adds: the
/// per-batch hit buffers and the merged array, the kd-tree index, the 1-NN points, and with
/// @p save the copies and point grids savePhotonMap builds.
uint64_t photonMapBakeBytes(double hits, uint64_t photons, CacheBackend backend, bool save,
                            int threads);
/// Peak bytes of a kd-tree photon map built in memory for a render, and its @p image bytes.
uint64_t photonMapRenderBytes(double hits, uint64_t photons, CacheBackend backend, int threads,
                              uint64_t image);
/// Peak bytes of a saved photon map loaded for a render: the file's point grid (its stored
/// size), the points read from it and their kd-tree index, and the @p image bytes; 0 when the
/// file cannot be read (the load reports it).
uint64_t photonMapLoadBytes(const std::string& path, uint64_t image);
/// Bytes the query tables a render of the in-memory @p cache builds add (each level it reads,
/// @p mips: its MIP levels too, that has no table yet), as estimateCacheLoadMemory counts them
/// for a cache file.
uint64_t queryTableBytes(const OctreeCache& cache, bool mips);
/// Peak bytes a render of a bake in memory adds (renderJob(scene, bake, ...)): the code it pages
/// in, the query tables (queryTableBytes; none for a photon map, @p cache null) and its @p image
/// bytes.
uint64_t bakedRenderBytes(const OctreeCache* cache, bool mips, uint64_t image);
/// Peak bytes of a path-traced render (no cache): its @p image bytes.
uint64_t pathRenderBytes(uint64_t image);

/// Bytes counted for a rendered image of @p width x @p height: 27 per pixel (the float film, a
/// float copy, an 8-bit copy). About twice what the render and OIIO take (measured ~15 per pixel
/// writing a PNG, ~14 an EXR), so image-dominated renders are overestimated.
uint64_t imageBytes(int width, int height);

/// Peak bytes decoding the textures of @p headers adds (scene/texture.h, read from the image
/// headers before any pixel): every image as it is kept (TextureHeader::keptBytes), plus the
/// reader's buffers while the largest is decoded (two ~64 MiB scanline chunks; an interlaced
/// PNG's whole image). 0 for no textures.
uint64_t textureDecodeBytes(const std::vector<TextureHeader>& headers);

/// The BVH and the per-triangle arrays of the ray tracer (scene/embree_scene.h), per triangle.
inline constexpr uint64_t kBytesPerTriangle = 300;

}  // namespace vdb_bake
