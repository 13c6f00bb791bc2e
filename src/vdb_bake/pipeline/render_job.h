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
    std::string name;                         ///< a camera of the scene; empty = its first
    std::optional<glm::vec3> eye, target, up; ///< world space; eye and target together
    std::optional<double> fovDegrees;         ///< (0, 180); unset = the camera's
};

/// The camera @p selection picks in @p scene; throws UsageError naming the flag (an unknown
/// name lists the scene's cameras).
Camera chooseCamera(const CameraSelection& selection, const Scene& scene);

/// Which of the mode-specific options of RenderOptions the caller set (the CLI: the flags
/// given; Python: the keywords not None), so that validate() refuses one the mode does not use
/// instead of ignoring it.
struct RenderOptionsGiven {
    bool gatherRays = false;    ///< gather mode only
    bool lightSamples = false;  ///< gather mode only
    bool pathDepth = false;     ///< path mode only (RenderOptions::maxDepth)
};

struct RenderJobOptions {
    RenderOptions render;
    RenderOptionsGiven given;
    CameraSelection camera;
    std::string cachePath;                ///< a bake file; empty = bake in memory with `bake`
    std::optional<CacheBackend> backend;  ///< unset: the file's backend, else octree
    /// kd-tree backends: photons per k-NN estimate (unset: BakeJobOptions' default). Refused
    /// with the octree backend and in path mode, which use no k.
    std::optional<int> knn;
    /// The in-memory bake without cachePath (its output, dump and stats path are not used).
    BakeJobOptions bake;
    /// --filter mip with an in-memory bake: its MIP levels (unset: as many as the grid allows).
    std::optional<int> mipLevels;
    CacheFilter filter = CacheFilter::Nearest;
    std::optional<double> mipBias;        ///< --filter mip: levels added to every footprint's
    std::vector<std::string> outputs;     ///< .png / .exr files; none: the image stays in memory
    bool half = false;                    ///< .exr as half float (refused without an .exr output)
    std::string statsPath;                ///< also write the stats JSON here (empty: none)
};

/// Throws UsageError naming the flag for invalid options and combinations that cannot apply
/// (a filter in path mode, --mip-bias without --filter mip, --gather-rays outside gather mode,
/// --half without an .exr output, a --cache-backend in path mode, ...). Does not read files.
/// The in-memory bake's seed is the render's (RenderOptions::seed; BakeJobOptions' is not used).
void validate(const RenderJobOptions& options);

struct RenderJobStats {
    std::string scene;
    RenderMode mode = RenderMode::Gather;
    CacheBackend backend = CacheBackend::Octree;
    std::string cacheFile;      ///< empty: baked in memory (or path mode)
    std::string camera;
    int width = 0, height = 0, spp = 0, gatherRays = 0;
    int shadeSpp = 0;           ///< camera rays per pixel that were shaded (resolved: <= spp)
    CacheFilter filter = CacheFilter::Nearest;
    int mipLevels = 0;
    double mipBias = 0.0;
    RenderStats render;
    int threads = 0;
    uint64_t peakRssBytes = 0, memoryEstimateBytes = 0, memoryLimitBytes = 0;
    size_t cachePoints = 0;     ///< kd-tree file: points its tree was rebuilt over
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
