// The render job (`vdb_bake render`): an image of a scene from a saved bake, from a bake made in
// memory first, or by path tracing, written to one or more image files.
//
// Pipeline position: cache -> **render** -> image files. Options in, the image, the camera and
// the stats out (pipeline/job.h for the context). One bake serves any number of cameras: call
// renderJob(scene, bake, ...) once per camera on a BakeJobResult kept in memory, or renderJob()
// with a cache path per camera.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/render/image_io.h"
#include "vdb_bake/render/render.h"

namespace vdb_bake {

/// Which camera renders: one from the command line (eye and target), a named one of the scene,
/// or the scene's first.
struct CameraSelection {
    std::string name;                          ///< a camera of the scene; empty = its first
    std::optional<glm::vec3> eye, target, up;  ///< world space; eye and target together
    std::optional<double> fovDegrees;          ///< (0, 180); unset = the camera's
};

/// The camera @p selection picks in @p scene; throws UsageError naming the flag (an unknown
/// name lists the scene's cameras).
Camera chooseCamera(const CameraSelection& selection, const Scene& scene);

struct RenderJobOptions {
    RenderOptions render;
    CameraSelection camera;
    std::string cachePath;                ///< a bake file; empty = bake in memory with `bake`
    std::optional<CacheBackend> backend;  ///< unset: the file's backend, else octree
    /// kd-tree backends: photons per k-NN estimate of the file or the in-memory bake (unset:
    /// kDefaultKnn). Refused with the octree backend and in path mode, which use no k.
    std::optional<int> knn;
    /// The in-memory bake's options (without cachePath; unset: BakeJobOptions' defaults). Refused
    /// with cachePath and in path mode; its seed is render.seed, its backend `backend`, its k
    /// `knn` and its MIP levels `mipLevels`, so it sets none of them, nor any output.
    std::optional<BakeJobOptions> bake;
    /// --filter mip with an in-memory bake: its MIP levels (unset: as many as the grid allows).
    std::optional<int> mipLevels;
    CacheFilter filter = CacheFilter::Nearest;
    std::optional<double> mipBias;     ///< --filter mip: levels added to every footprint's
    std::vector<std::string> outputs;  ///< .png / .exr files; none: the image stays in memory
    bool half = false;                 ///< .exr as half float (refused without an .exr output)
    std::string statsPath;             ///< also write the stats JSON here (empty: none)
};

/// Throws UsageError naming the option for invalid options and combinations that cannot apply
/// (a filter in path mode, mip_bias without the mip filter, gather_rays outside gather mode,
/// half without an .exr output, a backend in path mode, an in-memory bake's options that the
/// bake refuses for its backend, ...). Does not read files.
void validate(const RenderJobOptions& options);

/// The options of the bake a render without a cache makes: options.bake (or the defaults) with
/// the render's seed, backend (octree when unset) and k.
BakeJobOptions inMemoryBake(const RenderJobOptions& options);

struct RenderJobStats : ResourceStats {
    std::string scene;
    RenderMode mode = RenderMode::Gather;
    CacheBackend backend = CacheBackend::Octree;
    std::string cacheFile;  ///< empty: baked in memory (or path mode)
    std::string camera;
    int width = 0, height = 0, spp = 0, gatherRays = 0;
    int shadeSpp = 0;  ///< camera rays per pixel that were shaded (resolved: <= spp)
    CacheFilter filter = CacheFilter::Nearest;
    int mipLevels = 0;
    double mipBias = 0.0;
    RenderStats render;
    size_t cachePoints = 0;  ///< kd-tree file: points its tree was rebuilt over
    std::vector<std::string> outputs;
    struct Seconds {
        double load = 0, cache = 0, render = 0, write = 0, total = 0;
    } seconds;
    double raysPerSecond() const;
    /// Share of the render's thread time spent in cache queries.
    double cacheQueryShare() const;
};

struct RenderJobResult {
    Image image;
    Camera camera;
    RenderJobStats stats;
};

/// Renders @p scene (already loaded) as @p options say.
RenderJobResult renderJob(const Scene& scene, const RenderJobOptions& options,
                          const JobContext& context = {});
/// Loads the scene at @p scenePath (pipeline/scene_job.h) and renders it.
RenderJobResult renderJob(const std::string& scenePath, const RenderJobOptions& options,
                          const JobContext& context = {});
/// Renders @p scene from @p bake, an earlier bakeJob() of the same scene kept in memory
/// (options.cachePath, backend, bake and mipLevels are not used). Refused as the CLI's
/// --cache is: in path mode (which reads no cache) and for an unlit (voxelized) cache.
RenderJobResult renderJob(const Scene& scene, const BakeJobResult& bake,
                          const RenderJobOptions& options, const JobContext& context = {});

}  // namespace vdb_bake
