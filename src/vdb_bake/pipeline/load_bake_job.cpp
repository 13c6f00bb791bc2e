#include "vdb_bake/pipeline/load_bake_job.h"

#include <cstdio>

#include "vdb_bake/vdbio/photon_map_io.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/pipeline/bake_internal.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {

void checkBakeMatchesScene(const std::string& bakePath, uint64_t fileHash, const Scene& scene) {
    if (fileHash == scene.contentHash()) return;
    char buf[160];
    std::snprintf(buf, sizeof buf, " (cache scene hash %016llx, %s has %016llx)",
                  (unsigned long long)fileHash, scene.sourcePath.c_str(),
                  (unsigned long long)scene.contentHash());
    throw InputError(bakePath + ": cache was baked from a different scene" + std::string(buf) +
                     "; re-bake it");
}

namespace detail {

BakeJobResult loadBake(const std::string& path, CacheBackend backend, const Scene* scenePtr,
                       int knn, const JobReport& report) {
    if (!scenePtr && isPhotonMap(backend))
        throw InputError(path + ": a " + std::string(cacheBackendName(backend)) +
                         " bake is read with its scene (its tree is built in the scene's units)");
    static const Scene kNoScene;
    const Scene& scene = scenePtr ? *scenePtr : kNoScene;
    const auto t0 = std::chrono::steady_clock::now();
    BakeJobResult r;
    r.backend = backend;
    BakeJobStats& st = r.stats;
    st.backend = r.backend;
    st.scene = scene.sourcePath;
    st.output = path;
    st.triangles = scene.triangleCount();
    if (isPhotonMap(r.backend)) {
        validateKnn(knn);
        const auto t = std::chrono::steady_clock::now();
        ProgressScope reading(report, "read", 0);
        PhotonMapFile file = loadPhotonMap(path);
        reading.finish();
        report.stage("read", secondsSince(t));
        checkBakeMatchesScene(path, file.info.sceneHash, scene);
        r.sceneHash = file.info.sceneHash;
        st.photonsEmitted = file.info.photons;
        st.seed = file.info.seed;
        st.maxDepth = file.info.maxDepth;
        st.knn = knn;
        r.map = photonMapFromFile(std::move(file), knn, scene.metersPerUnit);
        st.photonsStored = r.map.storedPhotons;
        st.maxRadius = r.map.maxRadius;
        st.mapMemoryBytes = r.map.peakMapBytes;
        st.seconds.build = r.map.buildSeconds;
    } else {
        ProgressScope reading(report, "read", 0);
        r.cache = std::make_unique<OctreeCache>(loadCache(path));
        reading.finish();
        const OctreeCache& c = *r.cache;
        r.sceneHash = c.info.sceneHash;
        if (scenePtr)
            checkBakeMatchesScene(path, c.info.sceneHash, scene);
        else
            st.scene = c.info.sceneFile;  // as recorded in the file
        report.detail(
            "cache %s: %zu voxels, %zu clusters, voxel %.6g world units, %llu photons, "
            "radius %.6g, %s in memory",
            path.c_str(), c.voxelCount(), c.clusterCount(), c.voxelSize(),
            (unsigned long long)c.info.photons, c.info.radius,
            formatBytes(c.memoryBytes()).c_str());
        st.photonsEmitted = c.info.photons;
        st.seed = c.info.seed;
        st.maxDepth = c.info.maxDepth;
        st.voxels = c.voxelCount();
        st.clusters = c.clusterCount();
        st.voxelSize = c.voxelSize();
        st.radius = c.info.radius;
        st.mipLevels = c.mipLevelCount();
        st.cacheMemoryBytes = c.memoryBytes();
    }
    st.seconds.total = secondsSince(t0);
    return r;
}

// The budget of a load (Python's Cache.load, with or without memory_limit): the file's estimate
// as a render of it makes it (the query tables of every MIP level; no image), checked against
// the limit and the machine before the file is read.
void checkLoadBudget(const std::string& path, const JobContext& context, const JobReport& report) {
    const MemoryEstimate est = estimateCacheLoadMemory(path, true, true, 0);
    const uint64_t total = checkBudget(context.memoryLimit, est.bytes, path + " " + est.describe());
    reportMemory(report, total, context.memoryLimit, "RSS now + " + path + " " + est.describe());
}

}  // namespace detail

BakeJobResult loadBakeJob(const std::string& path, const Scene& scene, int knn,
                          const JobContext& context) {
    using namespace detail;
    return runJob(
        context, [&] { validateKnn(knn); },
        [&](std::chrono::steady_clock::time_point, const JobReport& report) {
            const CacheBackend backend = cacheBackendOfFile(path);
            checkLoadBudget(path, context, report);
            return loadBake(path, backend, &scene, knn, report);
        });
}

BakeJobResult loadCacheJob(const std::string& path, const JobContext& context) {
    using namespace detail;
    return runJob(
        context, [] {},
        [&](std::chrono::steady_clock::time_point, const JobReport& report) {
            const CacheBackend backend = cacheBackendOfFile(path);
            checkLoadBudget(path, context, report);
            return loadBake(path, backend, nullptr, 0, report);
        });
}

}  // namespace vdb_bake
