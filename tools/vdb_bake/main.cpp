// vdb_bake command-line tool: argument parsing only; the work is in the library.
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <unistd.h>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/baseline/photon_map_io.h"
#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/inspect.h"
#include "vdb_bake/cache/memory_estimate.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/inspect/slice.h"
#include "vdb_bake/inspect/slice_image.h"
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/run_log.h"
#include "vdb_bake/version.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

// The command line as typed (shell-quoted where needed), recorded in every file's metadata.
std::string gCommandLine;

std::string quoteArg(const std::string& a) {
    if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                          "0123456789-_=+,./:@%") == std::string::npos)
        return a;
    std::string q = "'";
    for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

struct Common {
    int threads = 0;
    bool quiet = false;
    bool verbose = false;
    std::string memoryLimit;  ///< --memory-limit text; empty = no limit
};

RunLog runLog(const Common& c) {
    return RunLog(c.verbose ? Verbosity::Verbose : c.quiet ? Verbosity::Quiet : Verbosity::Normal);
}

size_t activeThreads() {
    return tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
}

void logThreads(const RunLog& log, const Common& c) {
    log.detail("threads: %zu (%s)", activeThreads(), c.threads ? "--threads" : "all cores");
}

void logMemory(const RunLog& log, uint64_t estimate, uint64_t limit, const std::string& what) {
    log.detail("memory estimate: %s peak (%s)%s%s", formatBytes(estimate).c_str(), what.c_str(),
               limit ? ", --memory-limit " : ", no --memory-limit",
               limit ? formatBytes(limit).c_str() : "");
}

uint64_t memoryLimit(const Common& c) {
    return c.memoryLimit.empty() ? 0 : parseByteSize(c.memoryLimit, "--memory-limit");
}

// The process's memory now (libraries, scene) plus what the coming stages are estimated to add;
// refused before they allocate when over --memory-limit.
uint64_t checkBudget(uint64_t limit, uint64_t stageBytes, const std::string& what) {
    const uint64_t total = currentRssBytes() + stageBytes;
    checkMemoryBudget(total, limit, what);
    return total;
}

std::unique_ptr<tbb::global_control> limitThreads(int threads) {
    if (threads < 0) throw UsageError("--threads: must be >= 0 (0 = all cores)");
    if (threads == 0) return nullptr;
    return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                 size_t(threads));
}

struct VoxelizeArgs {
    std::string scene, output;
    double voxelSize = 0.0;
    int resolution = 0;
    int mipLevels = 0;  ///< --mip-levels: MIP levels built after the bake (mip.h)
    Common common;
    std::string gridStyle;  ///< --grid-style; empty = blender
    bool half = false;      ///< --half: float grids stored as half
};

// Options of the written cache file; @p albedo per cluster from voxelize().
CacheWriteOptions writeOptions(const VoxelizeArgs& a, const std::vector<openvdb::Vec3f>* albedo) {
    CacheWriteOptions w;
    w.gridStyle = parseGridStyle(a.gridStyle.empty() ? "blender" : a.gridStyle);
    w.half = a.half;
    w.clusterAlbedo = albedo;
    w.commandLine = gCommandLine;
    return w;
}

VoxelizeOptions voxelizeOptions(const VoxelizeArgs& a) {
    VoxelizeOptions opt;
    if (a.voxelSize != 0.0 && a.resolution != 0)
        throw UsageError("--voxel-size and --resolution are mutually exclusive");
    if (a.voxelSize != 0.0) {
        if (!(a.voxelSize > 0.0)) throw UsageError("--voxel-size: must be > 0");
        opt.voxelSize = a.voxelSize;
    }
    if (a.resolution != 0) opt.resolution = a.resolution;
    return opt;
}

// Degenerate (zero-area) triangles are dropped at import, not fatal; say how many.
void warnDegenerate(const Scene& scene, bool quiet) {
    if (!quiet && scene.skippedDegenerate)
        std::fprintf(stderr, "vdb_bake: warning: %s: %zu degenerate (zero-area) triangle%s skipped\n",
                     scene.sourcePath.c_str(), scene.skippedDegenerate,
                     scene.skippedDegenerate == 1 ? "" : "s");
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Scene import cannot report progress: a terminal shows the elapsed time instead.
Scene loadSceneLogged(const std::string& path, RunLog& log) {
    const auto t = std::chrono::steady_clock::now();
    Activity activity("load", log.quiet());
    Scene scene = loadScene(path);
    activity.finish();
    log.stage("load", secondsSince(t));
    const Bounds b = scene.bounds();
    size_t emissive = 0;
    for (const auto& m : scene.materials) emissive += m.isEmissive();
    log.detail("scene %s: %zu triangles, %zu materials (%zu emissive), %zu point lights, %zu cameras, "
               "bbox (%.6g, %.6g, %.6g)..(%.6g, %.6g, %.6g), %.6g m per unit",
               path.c_str(), scene.triangleCount(), scene.materials.size(), emissive,
               scene.pointLights.size(), scene.cameras.size(), b.lo.x, b.lo.y, b.lo.z, b.hi.x,
               b.hi.y, b.hi.z, scene.metersPerUnit);
    return scene;
}

OctreeCache voxelizeLogged(const Scene& scene, const VoxelizeOptions& opt, VoxelizeStats& st,
                           RunLog& log, std::vector<openvdb::Vec3f>* albedo) {
    Progress progress("voxelize", 1000, log.quiet());
    OctreeCache cache = voxelize(scene, opt, &st, albedo, [&](uint64_t d, uint64_t total) {
        progress.update(d * 1000 / std::max<uint64_t>(total, 1));
    });
    progress.finish();
    log.stage("voxelize", st.seconds);
    const openvdb::CoordBBox bb = cache.indexGrid().evalActiveVoxelBoundingBox();
    const openvdb::Vec3d o = cache.transform().indexToWorld(openvdb::Vec3d(0.0));
    log.detail("grid: voxel size %.6g world units (%s), resolution %d, voxel (0,0,0) centred at "
               "(%.6g, %.6g, %.6g), index bbox [%d,%d,%d]..[%d,%d,%d]",
               cache.voxelSize(), opt.voxelSize > 0 ? "--voxel-size" : "from --resolution",
               cache.info.resolution, o.x(), o.y(), o.z(), bb.min().x(), bb.min().y(),
               bb.min().z(), bb.max().x(), bb.max().y(), bb.max().z());
    log.detail("voxelize: %zu triangles, %zu exact triangle-box tests, %zu voxel touches, "
               "%zu voxels, %zu clusters (%.3f per voxel), cache %s",
               st.triangles, st.candidates, st.touches, st.voxels, st.clusters,
               st.voxels ? double(st.clusters) / double(st.voxels) : 0.0,
               formatBytes(cache.memoryBytes()).c_str());
    return cache;
}

// OpenVDB writes the file in one call, without progress: a terminal shows the elapsed time.
template <typename Write>
double writeLogged(const std::string& path, RunLog& log, Write&& write) {
    const auto t = std::chrono::steady_clock::now();
    Activity activity("write", log.quiet());
    write();
    activity.finish();
    const double seconds = secondsSince(t);
    log.stage("write", seconds);
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec) log.detail("wrote %s: %s", path.c_str(), formatBytes(uint64_t(size)).c_str());
    return seconds;
}

// --mip-levels before anything is loaded: a negative count (the grid decides the most).
void checkMipLevelsSign(int levels) {
    if (levels < 0) validateMipLevels(levels, kMaxResolution);
}

// --mip-levels against the grid @p scene gets with the grid options (usage error when too many).
void checkMipLevels(const VoxelizeArgs& a, const Scene& scene) {
    if (a.mipLevels == 0) return;
    validateMipLevels(a.mipLevels, chooseGrid(scene.bounds(), voxelizeOptions(a)).resolution);
}

// Builds @p levels MIP levels of @p cache and says so; returns the seconds taken.
double buildMips(OctreeCache& cache, int levels, bool quiet) {
    if (levels == 0) return 0.0;
    const auto t = std::chrono::steady_clock::now();
    buildMipLevels(cache, levels);
    const double seconds = secondsSince(t);
    if (!quiet) {
        size_t voxels = 0, clusters = 0;
        for (const auto& m : cache.mipLevels()) voxels += m.voxelCount(), clusters += m.clusterCount();
        std::printf("  %d MIP levels (voxel %.4g ... %.4g world units): %zu voxels, %zu clusters, %.2fs\n",
                    levels, cache.mipLevels().front().voxelSize(), cache.mipLevels().back().voxelSize(),
                    voxels, clusters, seconds);
    }
    return seconds;
}

int runVoxelize(const VoxelizeArgs& a) {
    const auto t0 = std::chrono::steady_clock::now();
    checkWritable(a.output);
    const VoxelizeOptions opt = voxelizeOptions(a);
    writeOptions(a, nullptr);  // flag errors before the work
    checkMipLevelsSign(a.mipLevels);
    const uint64_t limit = memoryLimit(a.common);
    auto control = limitThreads(a.common.threads);
    RunLog log = runLog(a.common);
    logThreads(log, a.common);
    Scene scene = loadSceneLogged(a.scene, log);
    warnDegenerate(scene, a.common.quiet);
    checkMipLevels(a, scene);
    const MemoryEstimate est = estimateBakeMemory(scene, opt, a.mipLevels);
    const uint64_t estimate = checkBudget(limit, est.bytes, "voxel cache " + est.describe());
    logMemory(log, estimate, limit, "RSS now + voxel cache " + est.describe());
    VoxelizeStats st;
    std::vector<openvdb::Vec3f> albedo;
    OctreeCache cache = voxelizeLogged(scene, opt, st, log, &albedo);
    buildMips(cache, a.mipLevels, true);
    writeLogged(a.output, log, [&] { saveCache(cache, a.output, writeOptions(a, &albedo)); });
    log.stage("total", secondsSince(t0));
    log.detail("peak RSS %s", formatBytes(peakRssBytes()).c_str());
    if (!a.common.quiet) {
        std::printf("voxelized %s: %zu triangles", a.scene.c_str(), st.triangles);
        if (scene.skippedDegenerate + st.skippedDegenerate)
            std::printf(" (%zu degenerate skipped)", scene.skippedDegenerate + st.skippedDegenerate);
        std::printf("\n  voxel size %.6g world units, resolution %d\n", cache.info.voxelSize,
                    cache.info.resolution);
        std::printf("  %zu voxels, %zu clusters, %zu exact tests, %.3f s, peak RSS %.1f MiB\n",
                    st.voxels, st.clusters, st.candidates, st.seconds, peakRssBytes() / 1048576.0);
        if (cache.mipLevelCount())
            std::printf("  %d MIP levels (voxel %.4g ... %.4g world units)\n", cache.mipLevelCount(),
                        cache.mipLevels().front().voxelSize(), cache.mipLevels().back().voxelSize());
        std::printf("  wrote %s\n", a.output.c_str());
    }
    return 0;
}

struct BakeArgs {
    VoxelizeArgs vox;  // scene, output, grid, threads, quiet
    double photons = 1e6;
    double radius = 0.0;
    int maxDepth = 100;
    uint64_t seed = 1;
    std::string statsPath;
    std::string backend;  ///< empty: octree (bake) or the --cache file's backend (render)
    int knn = 50;
    std::string dumpPath;     ///< --dump-photons
    double dumpLimit = 0.0;   ///< --dump-limit, when dumpLimitGiven
    bool dumpLimitGiven = false;
};

// --dump-limit: hits kept in the photon dump.
uint64_t dumpLimit(const BakeArgs& a) {
    if (!a.dumpLimitGiven) return kDefaultDumpLimit;
    if (a.dumpPath.empty()) throw UsageError("--dump-limit: only with --dump-photons");
    if (!(a.dumpLimit >= 1.0) || a.dumpLimit != std::floor(a.dumpLimit) || a.dumpLimit > 1e9)
        throw UsageError("--dump-limit: must be a whole number in [1, 1e9]");
    return uint64_t(a.dumpLimit);
}

// Bytes a dump of @p limit hits can hold at its peak: the kept hits, their sorted copy, the
// attribute arrays and the point grid (measured ~40 bytes per point).
uint64_t dumpBytes(uint64_t limit) { return limit * (2 * sizeof(DumpedHit) + 40 + 40); }

PhotonOptions photonOptions(const BakeArgs& a) {
    PhotonOptions popt;
    if (!(a.photons >= 1.0) || a.photons != std::floor(a.photons))
        throw UsageError("--photons: must be a whole number >= 1");
    if (a.photons > double(kMaxPhotons)) throw UsageError("--photons: at most 2^40 photons per bake");
    popt.photons = uint64_t(a.photons);
    if (!(a.radius > 0.0) && a.radius != 0.0) throw UsageError("--radius: must be > 0");
    popt.radius = a.radius;
    popt.maxDepth = a.maxDepth;
    popt.seed = a.seed;
    validate(popt);
    return popt;
}

struct BakeTimes {
    double voxelize = 0, trace = 0, mip = 0;
};

// Voxelizes and bakes @p scene (rt built over it) into a new cache; @p albedo receives the
// clusters' albedo (for the display grids), @p dump a sample of the photon hits.
OctreeCache bakeCache(const BakeArgs& a, const Scene& scene, const EmbreeScene& rt,
                      const LightSet& lights, PhotonStats& pst, BakeTimes& times, RunLog& log,
                      std::vector<openvdb::Vec3f>* albedo = nullptr, PhotonDump* dump = nullptr) {
    using clock = std::chrono::steady_clock;
    const bool quiet = a.vox.common.quiet;
    PhotonOptions popt = photonOptions(a);
    auto t = clock::now();
    VoxelizeStats vst;
    OctreeCache cache = voxelizeLogged(scene, voxelizeOptions(a.vox), vst, log, albedo);
    times.voxelize = secondsSince(t);
    const double radius = popt.radius > 0 ? popt.radius : automaticRadius(cache, popt.photons);
    if (log.verbose()) {
        double area = 0.0;
        for (const auto& c : cache.clusters()) area += c.area;
        if (popt.radius > 0)
            log.detail("radius: %.6g world units (--radius), kernel h = radius + voxel/2 = %.6g",
                       radius, radius + 0.5 * cache.voxelSize());
        else
            log.detail("radius: %.6g world units, automatic: h = sqrt(%g * A / (pi * N)) = %.6g with "
                       "surface area A = %.6g units^2 and N = %llu photons, radius = max(h - voxel/2, "
                       "voxel/2); kernel h %.6g",
                       radius, kPhotonsPerKernel,
                       std::sqrt(kPhotonsPerKernel * area / (M_PI * double(popt.photons))), area,
                       (unsigned long long)popt.photons, radius + 0.5 * cache.voxelSize());
        log.detail("photons: %llu, max depth %d, seed %llu, kernel w = 3/(pi h^2) (1 - d^2/h^2)^2",
                   (unsigned long long)popt.photons, popt.maxDepth, (unsigned long long)popt.seed);
    }
    if (!quiet)
        std::printf("baking %s: %zu triangles, %zu voxels (voxel %.4g), %zu clusters, %llu photons, "
                    "radius %.4g%s (kernel h %.4g) world units\n",
                    a.vox.scene.c_str(), scene.triangleCount(), cache.voxelCount(),
                    cache.voxelSize(), cache.clusterCount(), (unsigned long long)popt.photons,
                    radius, popt.radius > 0 ? "" : " (automatic)", radius + 0.5 * cache.voxelSize());
    std::fflush(stdout);
    t = clock::now();
    {
        Progress progress("photons", popt.photons, quiet);
        popt.radius = radius;
        PhotonAccumulator acc = tracePhotons(rt, lights, cache, popt, &pst,
                                             [&](uint64_t d, uint64_t) { progress.update(d); }, dump);
        progress.finish();
        acc.writeTo(cache);
        cache.info.photons = popt.photons;
        cache.info.radius = radius;
        cache.info.seed = popt.seed;
        cache.info.maxDepth = popt.maxDepth;
    }
    times.trace = secondsSince(t);
    log.stage("trace+splat", times.trace);
    log.detail("photon pass: %llu hits splatted (%llu without receiver), %llu cluster updates, "
               "%zu splat threads, %.3g photons/s",
               (unsigned long long)pst.hits, (unsigned long long)pst.lostHits,
               (unsigned long long)pst.receivers, size_t(pst.splatThreads),
               pst.seconds > 0 ? double(pst.emitted) / pst.seconds : 0.0);
    times.mip = buildMips(cache, a.vox.mipLevels, quiet);
    return cache;
}

// Mean number of surface hits per photon under Russian roulette on the (area-weighted) albedo.
double meanPhotonHits(const Scene& scene, int maxDepth) {
    double area = 0.0, q = 0.0;
    for (size_t i = 0; i < scene.triangleCount(); ++i) {
        const double ai = 0.5 * glm::length(scene.geometricNormal(i));
        const glm::vec3& al = scene.materials[scene.triangleMaterial[i]].albedo;
        area += ai;
        q += ai * double(std::max(al.x, std::max(al.y, al.z)));
    }
    const double mean = area > 0 ? q / area : 0.0;
    return std::min(double(maxDepth), 1.0 / std::max(1.0 - mean, 1e-3));
}

// Traces photons into a kd-tree photon map (@p a.backend) over @p scene.
PhotonMapBake bakeMap(const BakeArgs& a, const Scene& scene, const EmbreeScene& rt,
                      const LightSet& lights, RunLog& log) {
    const PhotonOptions popt = photonOptions(a);
    const bool quiet = a.vox.common.quiet;
    if (!quiet) {
        std::printf("baking %s into a %s photon map: %zu triangles, %llu photons, k = %d\n",
                    a.vox.scene.c_str(), a.backend.c_str(), scene.triangleCount(),
                    (unsigned long long)popt.photons, a.knn);
        std::fflush(stdout);
    }
    Progress progress("photons", popt.photons, quiet);
    PhotonMapBake b = bakePhotonMap(rt, lights, popt, a.backend, a.knn, 0.0,
                                    [&](uint64_t d, uint64_t) { progress.update(d); });
    progress.finish();
    log.stage("trace", b.traceSeconds);
    log.stage("kd-tree build", b.buildSeconds);
    if (b.nn) log.stage("precompute", b.precomputeSeconds);
    log.detail("photon map: %s, %zu photons, max depth %d, seed %llu, k = %d, radius cap %.6g "
               "world units, %zu hits stored, %s",
               a.backend.c_str(), size_t(popt.photons), popt.maxDepth,
               (unsigned long long)popt.seed, a.knn, b.maxRadius, b.storedPhotons,
               formatBytes(b.peakMapBytes).c_str());
    if (!quiet) {
        std::printf("  %zu photon hits stored; trace %.2fs, kd-tree build %.2fs", b.storedPhotons,
                    b.traceSeconds, b.buildSeconds);
        if (b.nn) std::printf(", precompute %.2fs (%zu points)", b.precomputeSeconds, b.nn->size());
        std::printf("; radius cap %.4g world units\n", b.maxRadius);
    }
    return b;
}

int runBakePhotonMap(const BakeArgs& a, std::chrono::steady_clock::time_point t0) {
    using clock = std::chrono::steady_clock;
    validatePhotonMapBackend(a.backend);
    if (!a.dumpPath.empty())
        throw UsageError("--dump-photons: only with the octree backend (a " + a.backend +
                         " bake writes its photons as points to -o already)");
    if (!a.vox.gridStyle.empty() || a.vox.half)
        throw UsageError("--cache-backend " + a.backend +
                         ": --grid-style/--half apply to the octree backend only");
    if (a.knn < 1 || a.knn > 100000) throw UsageError("--knn: must be in [1, 100000]");
    if (a.vox.voxelSize != 0.0 || a.vox.resolution != 0)
        throw UsageError("--cache-backend " + a.backend +
                         ": --voxel-size/--resolution apply to the octree backend only");
    if (a.vox.mipLevels != 0)
        throw UsageError("--cache-backend " + a.backend + ": --mip-levels applies to the octree backend only");
    const PhotonOptions popt = photonOptions(a);
    const uint64_t limit = memoryLimit(a.vox.common);
    auto control = limitThreads(a.vox.common.threads);
    const bool quiet = a.vox.common.quiet;
    RunLog log = runLog(a.vox.common);
    logThreads(log, a.vox.common);
    auto t = clock::now();
    Scene scene = loadSceneLogged(a.vox.scene, log);
    warnDegenerate(scene, quiet);
    LightSet lights(scene);
    // Stored hits in the per-batch buffers and the merged array, the kd-tree index, the
    // 1-NN points, and the point arrays of the file writer.
    const double hits = double(popt.photons) * meanPhotonHits(scene, popt.maxDepth);
    const uint64_t estimate = checkBudget(
        limit, uint64_t(hits * double(sizeof(StoredPhoton) * 4 + 16)) + scene.triangleCount() * kBytesPerTriangle,
        a.backend + " photon map of ~" + std::to_string(uint64_t(hits)) + " photon hits");
    logMemory(log, estimate, limit,
              "RSS now + " + a.backend + " photon map of ~" + std::to_string(uint64_t(hits)) + " photon hits");
    const double tLoad = secondsSince(t);
    t = clock::now();
    EmbreeScene rt(scene);
    const double tBvh = secondsSince(t);
    log.stage("bvh", tBvh);
    PhotonMapBake b = bakeMap(a, scene, rt, lights, log);

    PhotonMapFile file;
    file.info.backend = a.backend;
    file.info.sceneFile = scene.sourcePath;
    file.info.sceneHash = scene.contentHash();
    file.info.metersPerUnit = scene.metersPerUnit;
    file.info.photons = popt.photons;
    file.info.knn = a.knn;
    file.info.maxRadius = b.maxRadius;
    file.info.seed = popt.seed;
    file.info.maxDepth = popt.maxDepth;
    file.info.version = kVersion;
    file.points = b.nn ? b.nn->points() : b.knn->photons();
    const double tWrite = writeLogged(a.vox.output, log, [&] { savePhotonMap(file, a.vox.output); });
    const double tTotal = secondsSince(t0);
    log.stage("total", tTotal);

    nlohmann::ordered_json st;
    st["scene"] = a.vox.scene;
    st["output"] = a.vox.output;
    st["cache_backend"] = a.backend;
    st["photons_emitted"] = popt.photons;
    st["photons_stored"] = b.storedPhotons;
    st["points_written"] = file.points.size();
    st["photons_per_second"] = b.traceSeconds > 0 ? double(popt.photons) / b.traceSeconds : 0.0;
    st["knn"] = a.knn;
    st["max_radius"] = b.maxRadius;
    st["seed"] = popt.seed;
    st["max_depth"] = popt.maxDepth;
    st["threads"] = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    st["map_memory_bytes"] = b.peakMapBytes;
    st["memory_estimate_bytes"] = estimate;
    st["peak_rss_bytes"] = peakRssBytes();
    st["seconds"] = {{"load", tLoad},          {"bvh", tBvh},
                     {"trace", b.traceSeconds}, {"build", b.buildSeconds},
                     {"precompute", b.precomputeSeconds}, {"write", tWrite},
                     {"total", tTotal}};
    if (!a.statsPath.empty()) writeFileAtomic(a.statsPath, st.dump(2) + "\n");
    if (!quiet) {
        std::printf("  time: load %.2fs, bvh %.2fs, trace %.2fs, build %.2fs, precompute %.2fs, "
                    "write %.2fs, total %.2fs\n", tLoad, tBvh, b.traceSeconds, b.buildSeconds,
                    b.precomputeSeconds, tWrite, tTotal);
        std::printf("  photon map %.1f MiB, peak RSS %.1f MiB\n", b.peakMapBytes / 1048576.0,
                    peakRssBytes() / 1048576.0);
        std::printf("  wrote %s\n", a.vox.output.c_str());
    }
    return 0;
}

int runBake(const BakeArgs& a) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    checkWritable(a.vox.output);
    if (!a.statsPath.empty()) checkWritable(a.statsPath);
    const uint64_t limitDump = dumpLimit(a);
    if (!a.dumpPath.empty()) {
        checkWritable(a.dumpPath);
        if (std::filesystem::weakly_canonical(a.dumpPath) == std::filesystem::weakly_canonical(a.vox.output))
            throw UsageError("--dump-photons: " + a.dumpPath + " is also the -o output");
    }
    if (!a.backend.empty() && a.backend != "octree") return runBakePhotonMap(a, t0);
    const VoxelizeOptions vopt = voxelizeOptions(a.vox);
    const PhotonOptions popt = photonOptions(a);
    writeOptions(a.vox, nullptr);  // flag errors before the work
    checkMipLevelsSign(a.vox.mipLevels);
    const uint64_t limit = memoryLimit(a.vox.common);
    auto control = limitThreads(a.vox.common.threads);
    const bool quiet = a.vox.common.quiet;
    RunLog log = runLog(a.vox.common);
    logThreads(log, a.vox.common);

    auto t = clock::now();
    Scene scene = loadSceneLogged(a.vox.scene, log);
    warnDegenerate(scene, quiet);
    LightSet lights(scene);  // fails early on a scene without lights
    checkMipLevels(a.vox, scene);
    const MemoryEstimate est = estimateBakeMemory(scene, vopt, a.vox.mipLevels);
    const uint64_t stageBytes = est.bytes + (a.dumpPath.empty() ? 0 : dumpBytes(limitDump));
    const uint64_t estimate = checkBudget(
        limit, stageBytes,
        "voxel cache " + est.describe() +
            (a.dumpPath.empty() ? "" : ", photon dump of <= " + std::to_string(limitDump) +
                                           " hits " + formatBytes(dumpBytes(limitDump))));
    logMemory(log, estimate, limit,
              "RSS now + voxel cache " + est.describe() +
                  (a.dumpPath.empty() ? "" : ", photon dump of <= " + std::to_string(limitDump) +
                                                 " hits " + formatBytes(dumpBytes(limitDump))));
    const double tLoad = secondsSince(t);
    t = clock::now();
    EmbreeScene rt(scene);
    const double tBvh = secondsSince(t);
    log.stage("bvh", tBvh);
    PhotonStats pst;
    BakeTimes bt;
    std::vector<openvdb::Vec3f> albedo;
    std::unique_ptr<PhotonDump> dump;
    if (!a.dumpPath.empty()) dump = std::make_unique<PhotonDump>(limitDump);
    OctreeCache cache = bakeCache(a, scene, rt, lights, pst, bt, log, &albedo, dump.get());
    const double tVoxelize = bt.voxelize, tTrace = bt.trace;
    const double radius = cache.info.radius;

    const double tWrite = writeLogged(a.vox.output, log, [&] {
        saveCache(cache, a.vox.output, writeOptions(a.vox, &albedo));
        if (dump) {
            PhotonDumpInfo di;
            di.sceneFile = scene.sourcePath;
            di.sceneHash = scene.contentHash();
            di.metersPerUnit = scene.metersPerUnit;
            di.photons = popt.photons;
            di.seed = popt.seed;
            di.maxDepth = popt.maxDepth;
            di.radius = radius;
            di.kernelH = pst.kernelRadius;
            di.commandLine = gCommandLine;
            savePhotonDump(*dump, di, a.dumpPath);
        }
    });
    if (dump) log.detail("photon dump %s", a.dumpPath.c_str());
    const double tTotal = secondsSince(t0);
    log.stage("total", tTotal);
    log.detail("peak RSS %s (estimated %s)", formatBytes(peakRssBytes()).c_str(),
               formatBytes(estimate).c_str());

    nlohmann::ordered_json st;
    st["scene"] = a.vox.scene;
    st["output"] = a.vox.output;
    st["photons_emitted"] = pst.emitted;
    st["hits_splatted"] = pst.hits;
    st["hits_without_receiver"] = pst.lostHits;
    st["cluster_updates"] = pst.receivers;
    st["splat_threads"] = pst.splatThreads;
    st["photons_per_second"] = pst.seconds > 0 ? double(pst.emitted) / pst.seconds : 0.0;
    st["triangles"] = scene.triangleCount();
    st["voxels"] = cache.voxelCount();
    st["clusters"] = cache.clusterCount();
    st["voxel_size"] = cache.voxelSize();
    st["radius"] = radius;
    st["kernel_h"] = pst.kernelRadius;
    st["seed"] = popt.seed;
    st["max_depth"] = popt.maxDepth;
    st["cache_backend"] = "octree";
    st["mip_levels"] = cache.mipLevelCount();
    st["threads"] = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    st["cache_memory_bytes"] = cache.memoryBytes();
    st["peak_rss_bytes"] = peakRssBytes();
    st["memory_estimate_bytes"] = estimate;
    st["memory_limit_bytes"] = limit;
    st["seconds"] = {{"load", tLoad}, {"voxelize", tVoxelize}, {"bvh", tBvh},
                     {"trace_splat", tTrace}, {"mip", bt.mip}, {"write", tWrite}, {"total", tTotal}};
    if (dump) {
        const uint64_t kept = dump->sorted().size();
        st["photon_dump"] = {{"file", a.dumpPath},      {"limit", dump->limit()},
                             {"points", kept},          {"total_hits", dump->totalHits()},
                             {"dropped", dump->totalHits() - kept},
                             {"stride", dump->stride()}, {"truncated", dump->truncated()}};
    }
    if (!a.statsPath.empty()) writeFileAtomic(a.statsPath, st.dump(2) + "\n");
    if (!quiet) {
        std::printf("  %llu photons, %llu hits splatted (%llu without receiver), %.3g photons/s\n",
                    (unsigned long long)pst.emitted, (unsigned long long)pst.hits,
                    (unsigned long long)pst.lostHits, st["photons_per_second"].get<double>());
        std::printf("  time: load %.2fs, voxelize %.2fs, bvh %.2fs, trace+splat %.2fs, write %.2fs, "
                    "total %.2fs\n", tLoad, tVoxelize, tBvh, tTrace, tWrite, tTotal);
        std::printf("  cache %.1f MiB, peak RSS %.1f MiB (estimated %.1f MiB)\n",
                    cache.memoryBytes() / 1048576.0, peakRssBytes() / 1048576.0,
                    estimate / 1048576.0);
        std::printf("  wrote %s\n", a.vox.output.c_str());
        if (dump)
            std::printf("  wrote %s: %llu of %llu photon hits (every %llu%s photon)%s\n",
                        a.dumpPath.c_str(), (unsigned long long)st["photon_dump"]["points"].get<uint64_t>(),
                        (unsigned long long)dump->totalHits(), (unsigned long long)dump->stride(),
                        dump->stride() == 1 ? "st" : "th",
                        dump->truncated() ? "; truncated: one photon path exceeds --dump-limit" : "");
    }
    return 0;
}

struct RenderArgs {
    BakeArgs bake;  // scene, threads, quiet, and the bake flags used without --cache
    std::string cachePath;
    std::vector<std::string> outputs;
    std::string mode = "gather", cameraName, statsPath;
    std::vector<double> eye, target, up;
    double fov = 0.0;
    RenderOptions opt;
    bool half = false;
    std::string filter = "nearest";  ///< --filter: nearest | trilinear | mip
    double mipBias = 0.0;            ///< --mip-bias, levels
    bool mipBiasGiven = false, mipLevelsGiven = false;
};

glm::vec3 vec3Flag(const std::vector<double>& v, const char* flag) {
    if (v.size() != 3) throw UsageError(std::string(flag) + ": expected x,y,z");
    return glm::vec3(float(v[0]), float(v[1]), float(v[2]));
}

Camera chooseCamera(const RenderArgs& a, const Scene& scene) {
    Camera cam;
    if (!a.eye.empty() || !a.target.empty()) {
        if (!a.cameraName.empty()) throw UsageError("--camera cannot be combined with --eye/--target");
        if (a.eye.empty() || a.target.empty()) throw UsageError("--eye and --target must be given together");
        cam.name = "command line";
        cam.eye = vec3Flag(a.eye, "--eye");
        cam.target = vec3Flag(a.target, "--target");
        if (!a.up.empty()) cam.up = vec3Flag(a.up, "--up");
    } else if (!a.cameraName.empty()) {
        const Camera* c = scene.findCamera(a.cameraName);
        if (!c) {
            std::string names;
            for (const auto& k : scene.cameras) names += (names.empty() ? "" : ", ") + k.name;
            throw UsageError("--camera: no camera named '" + a.cameraName + "' in " + scene.sourcePath +
                             (names.empty() ? " (it has none)" : " (it has: " + names + ")"));
        }
        cam = *c;
    } else if (!scene.cameras.empty()) {
        cam = scene.cameras.front();
    } else {
        throw UsageError("no camera: " + scene.sourcePath + " defines none; give --eye and --target");
    }
    if (a.fov != 0.0) cam.fovDegrees = float(a.fov);
    return cam;
}

// Image: the float film, an 8-bit copy per PNG and OIIO's scanline buffers.
uint64_t imageBytes(const RenderArgs& a) {
    const uint64_t px = uint64_t(a.opt.width) * uint64_t(a.opt.height);
    return px * 3 * (sizeof(float) + sizeof(float) + 1);
}


uint64_t cacheStageBytes(const RenderArgs& a, const Scene& scene, MemoryEstimate* est) {
    if (a.opt.mode == RenderMode::Path) return 0;
    if (a.bake.backend != "octree" && !a.cachePath.empty()) {
        // A saved photon map: its points (the file's size, roughly) plus their kd-tree index.
        std::error_code ec;
        const auto size = std::filesystem::file_size(a.cachePath, ec);
        return ec ? 0 : uint64_t(size) * 2;
    }
    if (a.bake.backend != "octree") {
        // Stored hits plus the kd-tree index and, for 1-NN, a precomputed irradiance per hit.
        const double hits = double(photonOptions(a.bake).photons) * meanPhotonHits(scene, a.bake.maxDepth);
        return uint64_t(hits * double(sizeof(StoredPhoton) * 2 + 16));
    }
    *est = a.cachePath.empty() ? estimateBakeMemory(scene, voxelizeOptions(a.bake.vox), a.bake.vox.mipLevels)
                               : estimateCacheLoadMemory(a.cachePath);
    return est->bytes;
}

// Estimated bytes the render adds (cache or photon map, BVH, image), and what they are.
std::pair<uint64_t, std::string> renderMemoryEstimate(const RenderArgs& a, const Scene& scene) {
    MemoryEstimate est;
    const uint64_t cacheBytes = cacheStageBytes(a, scene, &est);
    const uint64_t bytes = cacheBytes + imageBytes(a) + scene.triangleCount() * kBytesPerTriangle;
    std::string what = "image " + formatBytes(imageBytes(a));
    if (a.opt.mode == RenderMode::Path) return {bytes, what};
    if (a.bake.backend != "octree")
        return {bytes, what + ", " + a.bake.backend + " photon map " + formatBytes(cacheBytes)};
    return {bytes, what + ", " + (a.cachePath.empty() ? "in-memory bake " : a.cachePath + " ") + est.describe()};
}

int runRender(RenderArgs& a) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    if (a.outputs.empty()) throw UsageError("-o: at least one output image is required");
    for (const auto& o : a.outputs) {
        checkWritable(o);
        checkImageExtension(o);
    }
    if (!a.statsPath.empty()) checkWritable(a.statsPath);
    a.opt.mode = parseRenderMode(a.mode);
    validate(a.opt);
    std::string& backend = a.bake.backend;
    if (!backend.empty() && backend != "octree") validatePhotonMapBackend(backend);
    if (a.bake.knn < 1 || a.bake.knn > 100000) throw UsageError("--knn: must be in [1, 100000]");
    if (!a.cachePath.empty() && a.opt.mode != RenderMode::Path) {
        // The file says which backend baked it; an explicit --cache-backend must agree.
        const std::string fileBackend = cacheBackendOfFile(a.cachePath);
        if (!backend.empty() && backend != fileBackend)
            throw UsageError("--cache-backend " + backend + ": " + a.cachePath + " is a " +
                             fileBackend + " bake");
        backend = fileBackend;
    }
    if (backend.empty()) backend = "octree";
    // Cache filtering (filtered_query.h): octree caches only, and mip needs levels.
    const CacheFilter filter = parseCacheFilter(a.filter);
    if (filter != CacheFilter::Nearest && a.opt.mode == RenderMode::Path)
        throw UsageError("--filter " + a.filter + ": path mode does not read the cache");
    if (filter != CacheFilter::Nearest && backend != "octree")
        throw UsageError("--filter " + a.filter + ": applies to the octree backend only, not " + backend);
    if (a.mipBiasGiven && filter != CacheFilter::Mip)
        throw UsageError("--mip-bias: applies to --filter mip only");
    if (!(std::abs(a.mipBias) <= double(kMaxMipBias)))
        throw UsageError("--mip-bias: must be in [-16, 16] levels");
    if (a.mipLevelsGiven) {
        if (!a.cachePath.empty())
            throw UsageError("--mip-levels: applies to the in-memory bake; " + a.cachePath +
                             " brings its own MIP levels");
        if (filter != CacheFilter::Mip) throw UsageError("--mip-levels: only used with --filter mip");
        checkMipLevelsSign(a.bake.vox.mipLevels);
    }
    if (filter == CacheFilter::Mip && !a.cachePath.empty() && cacheFileMipLevels(a.cachePath) == 0)
        throw UsageError("--filter mip: " + a.cachePath + " has no MIP levels (bake it with --mip-levels K)");
    if (a.fov != 0.0 && !(a.fov > 0.0 && a.fov < 180.0)) throw UsageError("--fov: must be in (0, 180) degrees");
    if (a.cachePath.empty() && a.opt.mode != RenderMode::Path) {
        voxelizeOptions(a.bake.vox);
        photonOptions(a.bake);
    }
    const uint64_t limit = memoryLimit(a.bake.vox.common);
    auto control = limitThreads(a.bake.vox.common.threads);
    const bool quiet = a.bake.vox.common.quiet;
    RunLog log = runLog(a.bake.vox.common);
    logThreads(log, a.bake.vox.common);

    auto t = clock::now();
    Scene scene = loadSceneLogged(a.bake.vox.scene, log);
    warnDegenerate(scene, quiet);
    if (filter == CacheFilter::Mip && a.cachePath.empty()) {
        // In-memory bake: the levels asked for, else as many as the grid allows.
        if (a.mipLevelsGiven) checkMipLevels(a.bake.vox, scene);
        else a.bake.vox.mipLevels = maxMipLevels(chooseGrid(scene.bounds(), voxelizeOptions(a.bake.vox)).resolution);
    }
    const Camera cam = chooseCamera(a, scene);
    PinholeCamera camera(cam, a.opt.width, a.opt.height);
    LightSet lights(scene);
    const auto [stageBytes, what] = renderMemoryEstimate(a, scene);
    const uint64_t estimate = checkBudget(limit, stageBytes, what);
    logMemory(log, estimate, limit, "RSS now + " + what);
    const auto tBvh = clock::now();
    EmbreeScene rt(scene);
    log.stage("bvh", secondsSince(tBvh));
    const double tLoad = secondsSince(t);
    log.detail("camera '%s': eye (%.6g, %.6g, %.6g), target (%.6g, %.6g, %.6g), up (%.6g, %.6g, %.6g), "
               "fov %.4g degrees", cam.name.c_str(), cam.eye.x, cam.eye.y, cam.eye.z, cam.target.x,
               cam.target.y, cam.target.z, cam.up.x, cam.up.y, cam.up.z, cam.fovDegrees);
    log.detail("render: mode %s, %dx%d, %d spp, %d gather rays, %d light samples, path depth %d, "
               "seed %llu, cache %s (%s)",
               renderModeName(a.opt.mode), a.opt.width, a.opt.height, a.opt.spp, a.opt.gatherRays,
               a.opt.lightSamples, a.opt.maxDepth, (unsigned long long)a.opt.seed,
               a.opt.mode == RenderMode::Path ? "none (path mode)"
               : a.cachePath.empty()          ? "baked in memory"
                                              : a.cachePath.c_str(),
               backend.c_str());

    std::unique_ptr<OctreeCache> cache;
    PhotonMapBake map;
    std::unique_ptr<IrradianceSource> source;
    double tCache = 0.0;
    auto checkSceneHash = [&](uint64_t fileHash) {
        if (fileHash == scene.contentHash()) return;
        char buf[160];
        std::snprintf(buf, sizeof buf, " (cache scene hash %016llx, %s has %016llx)",
                      (unsigned long long)fileHash, scene.sourcePath.c_str(),
                      (unsigned long long)scene.contentHash());
        throw InputError(a.cachePath + ": cache was baked from a different scene" +
                         std::string(buf) + "; re-bake it");
    };
    if (a.opt.mode != RenderMode::Path && backend != "octree" && !a.cachePath.empty()) {
        // A saved photon-map bake: the kd-tree is rebuilt from its points.
        t = clock::now();
        Activity reading("read", quiet);
        PhotonMapFile file = loadPhotonMap(a.cachePath);
        reading.finish();
        log.stage("read", secondsSince(t));
        checkSceneHash(file.info.sceneHash);
        map.backend = backend;
        map.maxRadius = file.info.maxRadius;
        map.storedPhotons = file.points.size();
        if (backend == "kdtree-1nn")
            map.nn = std::make_unique<PrecomputedIrradianceMap>(std::move(file.points));
        else
            map.knn = std::make_unique<KnnPhotonMap>(std::move(file.points), a.bake.knn,
                                                     file.info.maxRadius, scene.metersPerUnit);
        source = map.source();
        tCache = secondsSince(t);
        if (!quiet)
            std::printf("loaded %s: %s over %zu points, kd-tree built in %.2fs\n",
                        a.cachePath.c_str(), backend.c_str(), map.storedPhotons, tCache);
    } else if (a.opt.mode != RenderMode::Path && backend != "octree") {
        // Same tracer and photons as the octree bake; only the cache differs.
        t = clock::now();
        map = bakeMap(a.bake, scene, rt, lights, log);
        source = map.source();
        tCache = secondsSince(t);
    } else if (a.opt.mode != RenderMode::Path) {
        t = clock::now();
        if (!a.cachePath.empty()) {
            Activity reading("read", quiet);
            cache = std::make_unique<OctreeCache>(loadCache(a.cachePath));
            reading.finish();
            checkSceneHash(cache->info.sceneHash);
            log.detail("cache %s: %zu voxels, %zu clusters, voxel %.6g world units, %llu photons, "
                       "radius %.6g, %s in memory", a.cachePath.c_str(), cache->voxelCount(),
                       cache->clusterCount(), cache->voxelSize(),
                       (unsigned long long)cache->info.photons, cache->info.radius,
                       formatBytes(cache->memoryBytes()).c_str());
        } else {
            PhotonStats pst;
            BakeTimes bt;
            cache = std::make_unique<OctreeCache>(bakeCache(a.bake, scene, rt, lights, pst, bt, log));
        }
        source = std::make_unique<OctreeSource>(*cache, filter, float(a.mipBias));
        tCache = secondsSince(t);
    }
    if (a.opt.mode != RenderMode::Path) log.stage("cache", tCache);

    if (!quiet) {
        std::printf("rendering %s: %s, camera '%s', %dx%d, %d spp", a.bake.vox.scene.c_str(),
                    renderModeName(a.opt.mode), cam.name.c_str(), a.opt.width, a.opt.height, a.opt.spp);
        if (a.opt.mode == RenderMode::Gather) std::printf(", %d gather rays", a.opt.gatherRays);
        if (filter != CacheFilter::Nearest) std::printf(", %s filter", cacheFilterName(filter));
        if (filter == CacheFilter::Mip)
            std::printf(" (%d levels, bias %g)", cache->mipLevelCount(), a.mipBias);
        std::printf("\n");
        std::fflush(stdout);
    }
    t = clock::now();
    RenderStats rs;
    Image img;
    {
        Progress progress("render", uint64_t(a.opt.height), quiet);
        img = renderImage(rt, lights, source.get(), camera, a.opt, &rs,
                          [&](uint64_t d, uint64_t) { progress.update(d); });
        progress.finish();
    }
    const double tRender = secondsSince(t);
    log.stage("render", tRender);
    log.detail("rays: %llu primary, %llu shadow, %llu gather, %llu path; %.3g rays/s; %llu cache queries",
               (unsigned long long)rs.primaryRays, (unsigned long long)rs.shadowRays,
               (unsigned long long)rs.gatherRays, (unsigned long long)rs.pathRays,
               rs.seconds > 0 ? double(rs.rays()) / rs.seconds : 0.0,
               (unsigned long long)rs.cacheQueries);
    t = clock::now();
    for (const auto& o : a.outputs) writeImage(img, o, a.half);
    const double tWrite = secondsSince(t);
    log.stage("write", tWrite);
    log.stage("total", secondsSince(t0));
    log.detail("peak RSS %s (estimated %s)", formatBytes(peakRssBytes()).c_str(),
               formatBytes(estimate).c_str());

    nlohmann::ordered_json st;
    st["scene"] = a.bake.vox.scene;
    st["mode"] = renderModeName(a.opt.mode);
    st["cache_backend"] = backend;
    st["camera"] = cam.name;
    st["width"] = a.opt.width;
    st["height"] = a.opt.height;
    st["spp"] = a.opt.spp;
    st["gather_rays"] = a.opt.gatherRays;
    st["filter"] = cacheFilterName(filter);
    st["mip_levels"] = cache ? cache->mipLevelCount() : 0;
    st["mip_bias"] = a.mipBias;
    st["mip_level_mean"] = rs.mipLevelMean();  // mean level read by --filter mip lookups (0 otherwise)
    st["rays"] = {{"primary", rs.primaryRays}, {"shadow", rs.shadowRays}, {"gather", rs.gatherRays},
                  {"path", rs.pathRays}, {"total", rs.rays()}};
    st["rays_per_second"] = rs.seconds > 0 ? double(rs.rays()) / rs.seconds : 0.0;
    st["cache_queries"] = rs.cacheQueries;
    st["cache_query_seconds"] = rs.cacheQuerySeconds;  // summed over threads
    const unsigned threads = unsigned(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
    st["threads"] = threads;
    st["cache_query_share"] = rs.seconds > 0 ? rs.cacheQuerySeconds / (rs.seconds * threads) : 0.0;
    st["peak_rss_bytes"] = peakRssBytes();
    st["memory_estimate_bytes"] = estimate;
    st["memory_limit_bytes"] = limit;
    st["seconds"] = {{"load", tLoad}, {"cache", tCache}, {"render", tRender}, {"write", tWrite},
                     {"total", secondsSince(t0)}};
    if (!a.statsPath.empty()) writeFileAtomic(a.statsPath, st.dump(2) + "\n");
    if (!quiet) {
        std::printf("  rays: %llu primary, %llu shadow, %llu gather, %llu path; %.3g rays/s\n",
                    (unsigned long long)rs.primaryRays, (unsigned long long)rs.shadowRays,
                    (unsigned long long)rs.gatherRays, (unsigned long long)rs.pathRays,
                    st["rays_per_second"].get<double>());
        if (rs.cacheQueries && a.opt.mode == RenderMode::Gather)
            std::printf("  cache queries: %llu, %.3fs summed over threads (%.1f%% of render time)\n",
                        (unsigned long long)rs.cacheQueries, rs.cacheQuerySeconds,
                        100.0 * st["cache_query_share"].get<double>());
        else if (rs.cacheQueries)
            std::printf("  cache queries: %llu (timed in gather mode only)\n",
                        (unsigned long long)rs.cacheQueries);
        if (rs.mipLookups)
            std::printf("  MIP lookups: %llu, mean level %.2f of %d (--mip-bias shifts it)\n",
                        (unsigned long long)rs.mipLookups, rs.mipLevelMean(), cache->mipLevelCount());
        std::printf("  time: load %.2fs, cache %.2fs, render %.2fs, write %.2fs, total %.2fs\n",
                    tLoad, tCache, tRender, tWrite, secondsSince(t0));
        std::printf("  peak RSS %.1f MiB (estimated %.1f MiB)\n", peakRssBytes() / 1048576.0,
                    estimate / 1048576.0);
        for (const auto& o : a.outputs) std::printf("  wrote %s\n", o.c_str());
    }
    return 0;
}

void addVerbosityFlags(CLI::App* c, Common& common) {
    auto* q = c->add_flag("--quiet", common.quiet, "Print nothing on success");
    c->add_flag("--verbose", common.verbose,
                "Also print (to stderr) resolved settings, threads, memory estimate and stage times")
        ->excludes(q);
}

void addGridOptions(CLI::App* c, VoxelizeArgs& v) {
    c->add_option("scene", v.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    c->add_option("-o,--output", v.output, "Output .vdb")->required();
    auto* optVs = c->add_option("--voxel-size", v.voxelSize, "Voxel side, world units");
    c->add_option("--resolution", v.resolution, "Voxels along the longest bbox axis (default 256)")
        ->excludes(optVs);
    c->add_option("--threads", v.common.threads, "Worker threads (0 = all cores)");
    c->add_option("--memory-limit", v.common.memoryLimit,
                  "Refuse to start when the estimated peak memory exceeds SIZE (e.g. 512M, 4G)");
    addVerbosityFlags(c, v.common);
    c->add_option("--mip-levels", v.mipLevels,
                  "Also write K coarser MIP levels (voxels 2^1 ... 2^K wide) for render --filter mip (default 0)");
}

struct InspectArgs {
    std::string path;
    bool json = false;
    Common common;
    std::string slice, output, grid = "irradiance", component = "auto", colormap = "viridis";
    std::vector<double> range;
    bool log = false, raw = false, noLegend = false;
    static constexpr int kUnset = INT_MIN;
    int pixelsPerVoxel = kUnset, width = kUnset;
};

std::string sliceSummaryText(const Slice& s, const SliceStyle& style, const SliceScale& scale,
                             const SliceLayout& l, const InspectArgs& a) {
    const char* u = axisName(s.uAxis);
    const char* v = axisName(s.vAxis);
    const char* ax = axisName(s.axis);
    const size_t empty = size_t(s.width) * size_t(s.height) - s.activeCount - s.invalidCount;
    const std::string unit = s.unit.empty() ? "" : " " + s.unit;
    char buf[1024];
    std::string o;
    std::snprintf(buf, sizeof buf, "slice %s of %s: grid '%s' (%s%s%s), voxels %s=@%d (world %s = %.6g)\n",
                  a.slice.c_str(), s.file.c_str(), s.grid.c_str(), s.valueType.c_str(),
                  s.channels == 3 || s.valueType.rfind("vec3", 0) == 0 ? ", " : "",
                  s.valueType.rfind("vec3", 0) == 0 ? sliceComponentName(s.component) : "", ax,
                  s.index, ax, s.world);
    o += buf;
    std::snprintf(buf, sizeof buf, "  frame: %s @%d..@%d (right), %s @%d..@%d (up), %dx%d voxels: %zu active, "
                  "%zu NaN/Inf, %zu empty\n", u, s.uMin, s.uMin + s.width - 1, v, s.vMin,
                  s.vMin + s.height - 1, s.width, s.height, s.activeCount, s.invalidCount, empty);
    o += buf;
    if (a.raw) {
        std::snprintf(buf, sizeof buf, "  values: min %.6g, max %.6g%s; raw values, one pixel per voxel (%dx%d)\n",
                      s.minValue, s.maxValue, unit.c_str(), s.width, s.height);
        o += buf;
    } else {
        std::snprintf(buf, sizeof buf, "  values: min %.6g, max %.6g%s; shown %s %.6g .. %.6g, %s\n",
                      s.minValue, s.maxValue, unit.c_str(), scale.log ? "log" : "linear", scale.lo,
                      scale.hi, s.channels == 3 ? "true colour" : colorMapName(style.map));
        o += buf;
        std::snprintf(buf, sizeof buf, "  image: %dx%d px (slice %dx%d px%s)\n", l.imageWidth,
                      l.imageHeight, l.sliceWidth, l.sliceHeight, style.legend ? ", legend below" : "");
        o += buf;
    }
    return o + "  wrote " + a.output + "\n";
}

int runInspect(const InspectArgs& a) {
    const auto t0 = std::chrono::steady_clock::now();
    RunLog log = runLog(a.common);
    if (a.slice.empty()) {
        if (!a.output.empty()) throw UsageError("-o: inspect writes an image only with --slice");
        Activity reading("read", a.common.quiet);
        FileReport r = inspectFile(a.path);
        reading.finish();
        log.stage("read", secondsSince(t0));
        if (!a.common.quiet)
            std::fputs((a.json ? formatReportJson(r) : formatReportText(r)).c_str(), stdout);
        return 0;
    }
    if (a.output.empty()) throw UsageError("--slice: needs -o FILE (.png or .exr)");
    checkSliceOutput(a.output, a.raw);
    checkWritable(a.output);
    SliceRequest req;
    req.plane = parseSlicePlane(a.slice);
    req.grid = a.grid;
    req.component = parseSliceComponent(a.component);
    SliceStyle style;
    style.map = parseColorMap(a.colormap);
    style.log = a.log;
    style.legend = !a.noLegend;
    const bool ppvGiven = a.pixelsPerVoxel != InspectArgs::kUnset;
    const bool widthGiven = a.width != InspectArgs::kUnset;
    if (ppvGiven && (a.pixelsPerVoxel < 1 || a.pixelsPerVoxel > 1024))
        throw UsageError("--pixels-per-voxel: must be in [1, 1024]");
    if (widthGiven && (a.width < 1 || a.width > kMaxSliceImageSide))
        throw UsageError("--width: must be in [1, " + std::to_string(kMaxSliceImageSide) + "]");
    style.pixelsPerVoxel = ppvGiven ? a.pixelsPerVoxel : 0;
    style.width = widthGiven ? a.width : 0;
    if (!a.range.empty()) {
        if (a.range.size() != 2) throw UsageError("--range: expected MIN,MAX");
        style.haveRange = true;
        style.rangeMin = a.range[0];
        style.rangeMax = a.range[1];
    }
    if (a.raw && (a.log || !a.range.empty() || a.noLegend || ppvGiven || widthGiven ||
                  a.colormap != "viridis"))
        throw UsageError("--raw: writes the values themselves; --log, --range, --colormap, "
                         "--no-legend, --width and --pixels-per-voxel do not apply");

    auto t = std::chrono::steady_clock::now();
    Activity reading("read", a.common.quiet);
    const Slice slice = sampleSlice(a.path, req);
    reading.finish();
    log.stage("read", secondsSince(t));
    log.detail("slice: grid '%s' (%s), plane %s=@%d, frame %dx%d voxels from (%s=@%d, %s=@%d), "
               "voxel size %.6g x %.6g x %.6g world units", slice.grid.c_str(),
               slice.valueType.c_str(), axisName(slice.axis), slice.index, slice.width,
               slice.height, axisName(slice.uAxis), slice.uMin, axisName(slice.vAxis), slice.vMin,
               slice.voxelSize[0], slice.voxelSize[1], slice.voxelSize[2]);

    t = std::chrono::steady_clock::now();
    SliceScale scale;
    SliceLayout layout;
    if (a.raw) {
        writeSliceValues(slice, a.output);
    } else {
        scale = chooseScale(slice, style);
        layout = layoutSlice(slice, style);
        const Canvas canvas = renderSliceImage(slice, style);
        char desc[512];
        std::snprintf(desc, sizeof desc, "vdb_bake slice of %s: grid %s (%s), %s=%.6g (@%d), %s %.6g..%.6g, %s",
                      a.path.c_str(), slice.grid.c_str(), sliceComponentName(slice.component),
                      axisName(slice.axis), slice.world, slice.index, scale.log ? "log" : "linear",
                      scale.lo, scale.hi, slice.channels == 3 ? "rgb" : colorMapName(style.map));
        writeSliceImage(canvas, a.output, desc);
    }
    log.stage("write", secondsSince(t));
    log.stage("total", secondsSince(t0));
    if (a.common.quiet) return 0;
    if (!a.json) {
        std::fputs(sliceSummaryText(slice, style, scale, layout, a).c_str(), stdout);
        return 0;
    }
    nlohmann::ordered_json j;
    j["file"] = a.path;
    j["grid"] = slice.grid;
    j["type"] = slice.valueType;
    j["component"] = sliceComponentName(slice.component);
    j["unit"] = slice.unit;
    j["axis"] = axisName(slice.axis);
    j["index"] = slice.index;
    j["world"] = slice.world;
    j["u_axis"] = axisName(slice.uAxis);
    j["v_axis"] = axisName(slice.vAxis);
    j["u_min"] = slice.uMin;
    j["v_min"] = slice.vMin;
    j["width_voxels"] = slice.width;
    j["height_voxels"] = slice.height;
    j["active_voxels"] = slice.activeCount;
    j["invalid_voxels"] = slice.invalidCount;
    j["min"] = slice.minValue;
    j["max"] = slice.maxValue;
    if (!a.raw) {
        j["scale"] = scale.log ? "log" : "linear";
        j["range"] = {scale.lo, scale.hi};
        j["colormap"] = slice.channels == 3 ? "rgb" : colorMapName(style.map);
        j["image_size"] = {layout.imageWidth, layout.imageHeight};
        j["slice_size"] = {layout.sliceWidth, layout.sliceHeight};
        j["legend"] = style.legend;
    }
    j["raw"] = a.raw;
    j["output"] = a.output;
    std::fputs((j.dump(2) + "\n").c_str(), stdout);
    return 0;
}

void addCacheWriteOptions(CLI::App* c, VoxelizeArgs& v) {
    c->add_option("--grid-style", v.gridStyle,
                  "Display colour grid name: blender (`color`, default) | houdini (`Cd`)");
    c->add_flag("--half", v.half, "Store float and vec3 grids as half (except the weights)");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"vdb_bake: diffuse global illumination baked into sparse OpenVDB octree textures"};
    app.set_version_flag("--version", std::string("vdb_bake ") + kVersion);
    app.require_subcommand(1);

    VoxelizeArgs vox;
    auto* cVox = app.add_subcommand("voxelize", "Voxelize a scene into an (unlit) cache .vdb");
    addGridOptions(cVox, vox);
    addCacheWriteOptions(cVox, vox);

    BakeArgs bake;
    auto* cBake = app.add_subcommand("bake", "Trace photons and splat them into the cache .vdb");
    addGridOptions(cBake, bake.vox);
    addCacheWriteOptions(cBake, bake.vox);
    cBake->add_option("--photons", bake.photons, "Photons to emit (default 1e6)");
    cBake->add_option("--radius", bake.radius,
                      "Photon footprint radius, world units (default: automatic, ~50 photons per kernel)");
    cBake->add_option("--max-depth", bake.maxDepth, "Cap on bounces per photon (default 100)");
    cBake->add_option("--seed", bake.seed, "Random seed (default 1)");
    cBake->add_option("--stats", bake.statsPath, "Write statistics as JSON to this file");
    cBake->add_option("--cache-backend", bake.backend,
                      "octree (default) | kdtree-knn | kdtree-1nn (baselines: photons as points)");
    cBake->add_option("--knn", bake.knn, "kd-tree backends: photons per k-NN estimate (default 50)");
    cBake->add_option("--dump-photons", bake.dumpPath,
                      "Also write a sample of the photon hits as a PointDataGrid .vdb (P, N, power, bounce)");
    auto* optDumpLimit = cBake->add_option(
        "--dump-limit", bake.dumpLimit, "Most photon hits in the dump (default 1e6; unbiased sample)");

    RenderArgs render;
    auto* cRender = app.add_subcommand("render", "Render an image from a cache (or bake one first)");
    cRender->add_option("scene", render.bake.vox.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    cRender->add_option("-o,--output", render.outputs, "Output image(s): .png (sRGB 8-bit), .exr (linear); repeatable")->required();
    cRender->add_option("--cache", render.cachePath, "Cache .vdb from `bake` (default: bake in memory)");
    cRender->add_option("--mode", render.mode, "direct | gather (default) | path");
    cRender->add_option("--cache-backend", render.bake.backend,
                        "octree | kdtree-knn | kdtree-1nn (default: the --cache file's, else octree)");
    cRender->add_option("--knn", render.bake.knn, "kd-tree backends: photons per k-NN estimate (default 50)");
    cRender->add_option("--camera", render.cameraName, "Named camera of the scene (default: its first)");
    cRender->add_option("--eye", render.eye, "Camera position x,y,z")->delimiter(',')->expected(3);
    cRender->add_option("--target", render.target, "Point looked at x,y,z")->delimiter(',')->expected(3);
    cRender->add_option("--up", render.up, "Up vector x,y,z (default 0,1,0)")->delimiter(',')->expected(3);
    cRender->add_option("--fov", render.fov, "Field of view along the shorter image axis, degrees");
    cRender->add_option("--width", render.opt.width, "Image width (default 512)");
    cRender->add_option("--height", render.opt.height, "Image height (default 512)");
    cRender->add_option("--spp", render.opt.spp, "Stratified samples per pixel (default 4)");
    cRender->add_option("--gather-rays", render.opt.gatherRays, "Gather rays per primary hit (default 64)");
    cRender->add_option("--light-samples", render.opt.lightSamples, "Shadow rays per primary hit in gather mode (default 4)");
    cRender->add_option("--path-depth", render.opt.maxDepth, "Path mode bounce cap (default 64)");
    cRender->add_flag("--half", render.half, "Store .exr as half float");
    cRender->add_option("--stats", render.statsPath, "Write statistics as JSON to this file");
    cRender->add_option("--threads", render.bake.vox.common.threads, "Worker threads (0 = all cores)");
    cRender->add_option("--memory-limit", render.bake.vox.common.memoryLimit,
                        "Refuse to start when the estimated peak memory exceeds SIZE (e.g. 512M, 4G)");
    addVerbosityFlags(cRender, render.bake.vox.common);
    cRender->add_option("--seed", render.bake.seed, "Random seed for the bake and the render (default 1)");
    auto* rVs = cRender->add_option("--voxel-size", render.bake.vox.voxelSize, "In-memory bake: voxel side, world units");
    cRender->add_option("--resolution", render.bake.vox.resolution, "In-memory bake: voxels along the longest axis (default 256)")->excludes(rVs);
    cRender->add_option("--photons", render.bake.photons, "In-memory bake: photons (default 1e6)");
    cRender->add_option("--radius", render.bake.radius, "In-memory bake: footprint radius, world units");
    cRender->add_option("--max-depth", render.bake.maxDepth, "In-memory bake: photon bounce cap (default 100)");
    cRender->add_option("--filter", render.filter,
                        "Cache lookups: nearest (default, the voxel hit) | trilinear | mip (by ray footprint, needs MIP levels)");
    auto* rBias = cRender->add_option("--mip-bias", render.mipBias,
                                      "--filter mip: levels added to the footprint's level (default 0; < 0 sharper)");
    auto* rMips = cRender->add_option("--mip-levels", render.bake.vox.mipLevels,
                                      "--filter mip, in-memory bake: MIP levels (default: as many as the grid allows)");

    InspectArgs ins;
    auto* cIns = app.add_subcommand("inspect", "Describe a .vdb file (grids, clusters, metadata), or draw a slice of a grid");
    cIns->add_option("file", ins.path, "A .vdb file")->required();
    cIns->add_flag("--json", ins.json, "Print JSON instead of text");
    addVerbosityFlags(cIns, ins.common);
    auto* sl = cIns->add_option("--slice", ins.slice,
                                "Draw the grid slice x|y|z=VALUE (world units) or x|y|z=@INDEX (voxel index)");
    cIns->add_option("-o,--output", ins.output, "--slice: output image, .png (8-bit sRGB RGBA) or .exr (linear float)");
    cIns->add_option("--grid", ins.grid, "--slice: grid to show (default irradiance)")->needs(sl);
    cIns->add_option("--component", ins.component,
                     "--slice: auto (luminance of vectors) | luminance | x|r | y|g | z|b | length | rgb (true colour)")
        ->needs(sl);
    cIns->add_option("--colormap", ins.colormap, "--slice: viridis (default) | inferno | gray")->needs(sl);
    cIns->add_flag("--log", ins.log, "--slice: logarithmic scale")->needs(sl);
    cIns->add_option("--range", ins.range, "--slice: MIN,MAX mapped to the colour map ends (default: the slice's)")
        ->delimiter(',')->expected(2)->needs(sl);
    auto* ppv = cIns->add_option("--pixels-per-voxel", ins.pixelsPerVoxel,
                                 "--slice: integer scale (default: longer side >= 512 px)")->needs(sl);
    cIns->add_option("--width", ins.width, "--slice: slice width in pixels (nearest voxel)")
        ->needs(sl)->excludes(ppv);
    cIns->add_flag("--no-legend", ins.noLegend, "--slice: image of the slice only")->needs(sl);
    cIns->add_flag("--raw", ins.raw, "--slice: write the values (.exr, one pixel per voxel) instead of colours")
        ->needs(sl);

    for (int i = 0; i < argc; ++i)
        gCommandLine += (i ? " " : "") + quoteArg(i == 0 ? std::string("vdb_bake") : std::string(argv[i]));
    try {
        app.parse(argc, argv);
        bake.dumpLimitGiven = optDumpLimit->count() > 0;
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "vdb_bake: error: %s (see --help)\n", e.what());
        return 2;
    }

    installInterruptHandlers();
    // Stages that cannot poll the signal flag still stop within a second (util/interrupt.h).
    startInterruptWatchdog(0.8, removePendingTempFiles);
    try {
        if (*cVox) return runVoxelize(vox);
        if (*cBake) return runBake(bake);
        if (*cRender) {
            render.opt.seed = render.bake.seed;
            render.mipBiasGiven = rBias->count() > 0;
            render.mipLevelsGiven = rMips->count() > 0;
            return runRender(render);
        }
        if (*cIns) return runInspect(ins);
    } catch (const Interrupted& e) {
        // Temporary files are gone (AtomicOutput destructors ran during unwinding).
        if (!claimInterruptExit()) for (;;) ::pause();  // the watchdog is exiting already
        std::fprintf(stderr, "vdb_bake: %s\n", e.what());
        return e.exitCode();
    } catch (const UsageError& e) {
        std::fprintf(stderr, "vdb_bake: error: %s\n", e.what());
        return 2;
    } catch (const Error& e) {
        std::fprintf(stderr, "vdb_bake: error: %s\n", e.what());
        return 1;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "vdb_bake: error: out of memory\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake: error: %s\n", conciseMessage(e.what()).c_str());
        return 1;
    }
    return 0;
}
