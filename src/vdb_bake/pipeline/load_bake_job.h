// Reading a saved bake for rendering or queries: an octree cache (vdbio/cache_io.h) or a kd-tree
// photon map (vdbio/photon_map_io.h), whichever the file's `cache_backend` says.
//
// Pipeline position: cache file -> **bake in memory** -> render (pipeline/render_job.h) or
// irradiance queries (BakeJobResult::irradiance).
#pragma once

#include <cstdint>
#include <string>

#include "vdb_bake/pipeline/bake_job.h"

namespace vdb_bake {

/// Throws InputError naming @p bakePath when @p fileSceneHash is not @p scene's content hash
/// (the bake belongs to another scene, or the scene changed since).
void checkBakeMatchesScene(const std::string& bakePath, uint64_t fileSceneHash, const Scene& scene);

/// Reads the bake at @p path for @p scene (refused when it was baked from another scene). A
/// kd-tree bake's tree is rebuilt, kdtree-knn with @p knn photons per estimate. The result's
/// stats hold what the file records (backend, photons, seed, radius, counts) and the read time
/// as seconds.total.
BakeJobResult loadBakeJob(const std::string& path, const Scene& scene, int knn = 50,
                          const JobContext& context = {});

/// Reads the octree cache at @p path without its scene, for irradiance queries only (nothing is
/// checked against a scene; a render checks the file's `scene_hash` against the scene it is
/// given). A kd-tree bake is refused (InputError naming the file): its tree is built in the
/// scene's units, so it needs loadBakeJob with the scene.
BakeJobResult loadCacheJob(const std::string& path, const JobContext& context = {});

}  // namespace vdb_bake
