#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "vdb_bake/cache/octree_source.h"
#include "vdb_bake/vdbio/photon_map_io.h"
#include "vdb_bake/pipeline/bake_internal.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/vdbio/photon_dump_io.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/version.h"

namespace vdb_bake {

double BakeJobStats::photonsPerSecond() const {
    if (isPhotonMap(backend))
        return seconds.trace > 0 ? double(photonsEmitted) / seconds.trace : 0.0;
    return photons.seconds > 0 ? double(photons.emitted) / photons.seconds : 0.0;
}

void checkLit(const BakeJobResult& bake) {
    if (bake.cache && bake.cache->info.photons == 0)
        throw InputError((bake.stats.output.empty() ? std::string("cache") : bake.stats.output) +
                         ": an unlit cache (voxelized, no photons traced); bake it with "
                         "`vdb_bake bake`");
}

uint64_t photonCount(double v) {
    if (std::isfinite(v) && v > double(kMaxPhotons))
        throw UsageError(VDB_OPT("photons") ": at most 2^40 photons per bake");
    if (!(v >= 1.0 && v <= double(kMaxPhotons)) || v != std::floor(v))  // NaN and inf too
        throw UsageError(VDB_OPT("photons") ": must be a whole number >= 1");
    return uint64_t(v);
}

void validate(const BakeJobOptions& o) {
    const std::string name = cacheBackendName(o.backend);
    const VoxelizeJobOptions& v = o.voxelize;
    const bool gridGiven = v.grid.voxelSize || v.grid.resolution;
    detail::checkOutputExtension(o.shardPath, VDB_OPT("shard"), ".vdbshard",
                                 "a photon shard, read by `vdb_bake merge`");
    detail::checkOutputExtension(o.dumpPath, VDB_OPT("dump_photons"), ".vdb",
                                 "the dump is an OpenVDB points file");
    if (o.dumpLimit && o.dumpPath.empty())
        throw UsageError(VDB_OPT("dump_limit") ": only with " VDB_OPT("dump_photons"));
    if (o.dumpLimitOrDefault() < 1 || o.dumpLimitOrDefault() > kMaxDumpLimit)
        throw UsageError(VDB_OPT("dump_limit") ": must be a whole number in [1, 1e9]");
    if (!o.shardPath.empty()) {
        if (!v.output.empty())
            throw UsageError(VDB_OPT("output") ": not with " VDB_OPT(
                "shard") " (a shard bake writes only the shard; "
                         "`vdb_bake merge` writes the .vdb)");
        if (isPhotonMap(o.backend))
            throw UsageError(VDB_OPT("shard") ": applies to the octree backend only");
        if (o.photons.targetError > 0.0)
            throw UsageError(VDB_OPT("target_error") ": not with " VDB_OPT(
                "shard") " (rounds stop at a photon count "
                         "known only after the error estimate, so they cannot be split "
                         "into shards)");
        if (!o.dumpPath.empty())
            throw UsageError(VDB_OPT("dump_photons") ": not with " VDB_OPT("shard"));
        if (v.mipLevels)
            throw UsageError(VDB_OPT("mip_levels") ": not with " VDB_OPT(
                "shard") " (give it to `vdb_bake merge`, "
                         "which writes the .vdb)");
        if (v.file.given())
            throw UsageError(VDB_OPT("grid_style") "/" VDB_OPT("half") ": not with " VDB_OPT(
                "shard") " (give them to `vdb_bake "
                         "merge`, which writes the .vdb)");
    }
    if (v.file.given() && v.output.empty() && o.shardPath.empty())
        throw UsageError(VDB_OPT("grid_style") "/" VDB_OPT(
            "half") ": apply to the written cache, and no output (" VDB_OPT("output") ") is given");
    if (o.photons.targetError > 0.0 && isPhotonMap(o.backend))
        throw UsageError(
            VDB_OPT("target_error") ": applies to the octree backend only (a " + name +
            " estimate's noise is set by " VDB_OPT("knn") ", not by the photon count)");
    if (o.photons.targetError > 0.0 && !o.dumpPath.empty())
        throw UsageError(VDB_OPT("dump_photons") ": not with " VDB_OPT(
            "target_error") " (the dump's sample and powers "
                            "are set by a photon count known up front)");
    if (isPhotonMap(o.backend)) {
        if (!o.dumpPath.empty())
            throw UsageError(
                VDB_OPT("dump_photons") ": only with the octree backend (a " + name +
                " bake writes its photons as points to " VDB_OPT("output") " already)");
        if (v.file.given())
            throw UsageError(
                VDB_OPT("cache_backend") " " + name +
                ": " VDB_OPT("grid_style") "/" VDB_OPT("half") " apply to the octree backend only");
        validateKnn(o.knnOrDefault());
        if (o.photons.accumulator != AccumulatorMode::Auto)
            throw UsageError(VDB_OPT("accumulator") " " +
                             std::string(accumulatorModeName(o.photons.accumulator)) +
                             ": applies to the octree backend only (a " + name +
                             " bake stores photons, not sums)");
        if (gridGiven)
            throw UsageError(VDB_OPT("cache_backend") " " + name +
                             ": " VDB_OPT("voxel_size") "/" VDB_OPT(
                                 "resolution") " apply to the octree backend only");
        if (v.mipLevels)
            throw UsageError(VDB_OPT("cache_backend") " " + name +
                             ": " VDB_OPT("mip_levels") " applies to the octree backend only");
        if (!o.voxels.empty())
            throw UsageError(VDB_OPT("cache_backend") " " + name +
                             ": " VDB_OPT("voxels") " applies to the octree backend only");
    } else {
        if (!o.voxels.empty() && !v.output.empty())
            checkNotOverwriting(v.output, VDB_OPT("output"), o.voxels, "the voxels file");
        if (o.knn)
            throw UsageError(VDB_OPT("knn") ": applies to the kd-tree backends (" VDB_OPT(
                "cache_backend") " kdtree-knn or "
                                 "kdtree-1nn), not octree");
        validate(v);
    }
    validate(o.photons);
}

namespace detail {

namespace {
// Kernel reach (voxels) beyond which a given --radius gets a warning: 32 voxels is ~3,200
// voxel updates per hit, ~100x an automatic radius at the default photon count.
constexpr double kSlowKernelReach = 32.0;

std::string shortNumber(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
}
}  // namespace

OctreeCache bakeOctree(const Scene& scene, const EmbreeScene& rt, const LightSet& lights,
                       const BakeJobOptions& o, const JobContext& context, const JobReport& report,
                       BakeJobStats& st, std::vector<openvdb::Vec3f>* albedo, PhotonDump* dump,
                       std::optional<PhotonAccumulator>* shardSums) {
    PhotonOptions popt = o.photons;
    auto t = std::chrono::steady_clock::now();
    VoxelizeStats vst;
    OctreeCache cache =
        o.voxels.empty()
            ? voxelizeReported(scene, o.voxelize.grid, vst, report, context, albedo)
            : loadVoxelsReported(o.voxels, scene, o.voxelize.grid, vst, report, albedo);
    st.seconds.voxelize = secondsSince(t);
    // Under --target-error the radius is fixed for every round (photon_rounds.h).
    const bool rounds = popt.targetError > 0.0;
    const uint64_t radiusPhotons =
        rounds ? std::min(popt.photons, kTargetErrorRadiusPhotons) : popt.photons;
    // A --radius the photon pass refuses is refused before the "baking ..." line (it read as a
    // start, then the error came).
    checkRadius(popt.radius, cache.voxelSize() * cache.info.resolution, cache.voxelSize());
    const double radius = popt.radius > 0 ? popt.radius : automaticRadius(cache, radiusPhotons);
    if (report.details()) {
        double area = 0.0;
        for (const auto& c : cache.clusters()) area += c.area;
        if (popt.radius > 0)
            report.detail("radius: %.6g world units (" VDB_OPT(
                              "radius") "), kernel h = radius + voxel/2 = %.6g",
                          radius, radius + 0.5 * cache.voxelSize());
        else
            report.detail(
                "radius: %.6g world units, automatic: h = sqrt(%g * A / (pi * N)) = %.6g "
                "with surface area A = %.6g units^2 and N = %llu photons, radius = "
                "max(h - voxel/2, voxel/2); kernel h %.6g",
                radius, kPhotonsPerKernel,
                std::sqrt(kPhotonsPerKernel * area / (kPi * double(radiusPhotons))), area,
                (unsigned long long)radiusPhotons, radius + 0.5 * cache.voxelSize());
        report.detail(
            "photons: %llu, max depth %d, seed %llu, kernel w = 3/(pi h^2) (1 - d^2/h^2)^2",
            (unsigned long long)popt.photons, popt.maxDepth, (unsigned long long)popt.seed);
        if (rounds)
            report.detail("target error: %.17g (rounds of doubling photon counts; " VDB_OPT(
                              "photons") " is the cap; the radius is fixed for all rounds)",
                          popt.targetError);
    }
    report.notice(
        "baking %s: %zu triangles, %zu voxels (voxel %.4g), %zu clusters, %s%llu photons, "
        "radius %.4g%s (kernel h %.4g) world units",
        scene.sourcePath.c_str(), scene.triangleCount(), cache.voxelCount(), cache.voxelSize(),
        cache.clusterCount(), rounds ? "at most " : "", (unsigned long long)popt.photons, radius,
        popt.radius > 0 ? "" : " (automatic)", radius + 0.5 * cache.voxelSize());
    if (rounds)
        report.notice(
            "  target error %.6g: rounds of %llu, %llu, %llu, ... photons until the "
            "estimated relative error is <= the target",
            popt.targetError, (unsigned long long)roundEnd(0, popt.photons),
            (unsigned long long)roundEnd(1, popt.photons),
            (unsigned long long)roundEnd(2, popt.photons));
    // Each hit visits the voxels of a disc of radius h: ~pi (h/voxel)^2 of them.
    const double reach = (radius + 0.5 * cache.voxelSize()) / cache.voxelSize();
    if (popt.radius > 0 && reach > kSlowKernelReach)
        report.notice("  " VDB_OPT("radius") " %.4g reaches %.0f voxels from each photon hit "
                      "(~%.3g voxel updates per hit): the bake will be slow, its cost grows as "
                      "radius^2",
                      popt.radius, reach, kPi * reach * reach);
    t = std::chrono::steady_clock::now();
    {
        const uint64_t traced = (popt.last ? popt.last : popt.photons) - popt.first;
        ProgressScope progress(report, "photons", traced);
        popt.radius = radius;
        if (rounds) {
            const PhotonRoundsResult rr = bakePhotonRounds(
                rt, lights, cache, popt, &st.photons, progress.fn(),
                [&](const PhotonRound& round) {
                    if (round.errorEstimate < 0.0)
                        report.notice(
                            "  round %zu: %llu photons, %.2fs (no estimate before the "
                            "second round)",
                            st.rounds.size() + 1, (unsigned long long)round.photons, round.seconds);
                    else
                        report.notice("  round %zu: %llu photons, error estimate %.4g, %.2fs",
                                      st.rounds.size() + 1, (unsigned long long)round.photons,
                                      round.errorEstimate, round.seconds);
                    st.rounds.push_back(round);
                },
                context.interrupter);
            st.converged = rr.converged;
            progress.finish();
            if (rr.converged)
                report.notice("  converged after %llu photons: error estimate %.4g <= %.4g",
                              (unsigned long long)rr.photons, rr.rounds.back().errorEstimate,
                              popt.targetError);
            else if (rr.rounds.back().errorEstimate < 0.0)
                report.warning("not converged: the " VDB_OPT("photons") " cap of " +
                               std::to_string(rr.photons) + " photons allows one round, so no " +
                               "error estimate (a second round needs " +
                               std::to_string(roundEnd(1, kMaxPhotons)) + " photons)");
            else
                report.warning("not converged: the " VDB_OPT("photons") " cap of " +
                               std::to_string(rr.photons) + " photons was reached with error " +
                               "estimate " + shortNumber(rr.rounds.back().errorEstimate) +
                               " above " VDB_OPT("target_error") " " +
                               shortNumber(popt.targetError));
        } else if (shardSums) {
            shardSums->emplace(tracePhotons(rt, lights, cache, popt, &st.photons, progress.fn(),
                                            nullptr, context.interrupter));
            cache.info.photons = popt.photons;
            cache.info.radius = st.photons.radius;
            cache.info.seed = popt.seed;
            cache.info.maxDepth = popt.maxDepth;
            progress.finish();
        } else {
            bakePhotons(rt, lights, cache, popt, &st.photons, progress.fn(), dump,
                        context.interrupter);
            progress.finish();
        }
    }
    st.targetError = popt.targetError;
    st.seconds.trace = secondsSince(t);
    report.stage("trace+splat", st.seconds.trace);
    const PhotonStats& pst = st.photons;
    report.detail(
        "photon pass: %llu hits splatted (%llu without receiver), %llu cluster updates, "
        "%zu splat threads (%s accumulator), %.3g photons/s",
        (unsigned long long)pst.hits, (unsigned long long)pst.lostHits,
        (unsigned long long)pst.receivers, size_t(pst.splatThreads),
        pst.sharedAccumulator ? "shared" : "per-thread",
        pst.seconds > 0 ? double(pst.emitted) / pst.seconds : 0.0);
    st.seconds.mip = buildMipsReported(cache, o.voxelize.mipLevels.value_or(0), report);
    st.triangles = scene.triangleCount();
    st.photonsEmitted = pst.emitted;
    st.voxels = cache.voxelCount();
    st.clusters = cache.clusterCount();
    st.voxelSize = cache.voxelSize();
    st.radius = cache.info.radius;
    st.radiusAutomatic = !(o.photons.radius > 0);
    st.kernelH = pst.kernelRadius;
    st.mipLevels = cache.mipLevelCount();
    if (st.mipLevels) {
        st.mipVoxelMin = cache.mipLevels().front().voxelSize();
        st.mipVoxelMax = cache.mipLevels().back().voxelSize();
        for (const auto& m : cache.mipLevels())
            st.mipVoxels += m.voxelCount(), st.mipClusters += m.clusterCount();
        report.notice(
            "  %d MIP levels (voxel %.4g ... %.4g world units): %zu voxels, %zu clusters, %.2fs",
            st.mipLevels, st.mipVoxelMin, st.mipVoxelMax, st.mipVoxels, st.mipClusters,
            st.seconds.mip);
    }
    st.cacheMemoryBytes = cache.memoryBytes();
    st.seed = popt.seed;
    st.maxDepth = popt.maxDepth;
    return cache;
}

PhotonMapBake bakeMap(const Scene& scene, const EmbreeScene& rt, const LightSet& lights,
                      const BakeJobOptions& o, const JobContext& context, const JobReport& report,
                      BakeJobStats& st) {
    const PhotonOptions& popt = o.photons;
    if (popt.targetError > 0.0)  // validate() refuses it; a library caller may skip validate()
        throw UsageError(VDB_OPT("target_error") ": applies to the octree backend only");
    const glm::dvec3 extent = scene.bounds().extent();
    checkRadius(popt.radius, std::max(extent.x, std::max(extent.y, extent.z)), 0.0);
    const char* name = cacheBackendName(o.backend);
    report.notice("baking %s into a %s photon map: %zu triangles, %llu photons, k = %d",
                  scene.sourcePath.c_str(), name, scene.triangleCount(),
                  (unsigned long long)popt.photons, o.knnOrDefault());
    ProgressScope progress(report, "photons", popt.photons);
    PhotonMapBake b = bakePhotonMap(rt, lights, popt, o.backend, o.knnOrDefault(), 0.0,
                                    progress.fn(), context.interrupter);
    progress.finish();
    report.stage("trace", b.traceSeconds);
    report.stage("kd-tree build", b.buildSeconds);
    if (b.nn) report.stage("precompute", b.precomputeSeconds);
    report.detail(
        "photon map: %s, %zu photons, max depth %d, seed %llu, k = %d, radius cap %.6g "
        "world units, %zu hits stored, %s",
        name, size_t(popt.photons), popt.maxDepth, (unsigned long long)popt.seed, o.knnOrDefault(),
        b.maxRadius, b.storedPhotons, formatBytes(b.peakMapBytes).c_str());
    char extra[96] = "";
    if (b.nn)
        std::snprintf(extra, sizeof extra, ", precompute %.2fs (%zu points)", b.precomputeSeconds,
                      b.nn->size());
    report.notice(
        "  %zu photon hits stored; trace %.2fs, kd-tree build %.2fs%s; radius cap %.4g "
        "world units",
        b.storedPhotons, b.traceSeconds, b.buildSeconds, extra, b.maxRadius);
    st.triangles = scene.triangleCount();
    st.photonsEmitted = popt.photons;
    st.photonsStored = b.storedPhotons;
    st.precomputedPoints = b.nn ? b.nn->size() : 0;
    st.knn = o.knnOrDefault();
    st.maxRadius = b.maxRadius;
    st.mapMemoryBytes = b.peakMapBytes;
    st.seed = popt.seed;
    st.maxDepth = popt.maxDepth;
    st.seconds.trace = b.traceSeconds;
    st.seconds.build = b.buildSeconds;
    st.seconds.precompute = b.precomputeSeconds;
    return b;
}

namespace {

std::vector<OutputFile> bakeOutputs(const BakeJobOptions& o) {
    std::vector<OutputFile> out;
    if (!o.voxelize.output.empty()) out.push_back({o.voxelize.output, VDB_OPT("output")});
    if (!o.dumpPath.empty()) out.push_back({o.dumpPath, VDB_OPT("dump_photons")});
    if (!o.shardPath.empty()) out.push_back({o.shardPath, VDB_OPT("shard")});
    if (!o.statsPath.empty()) out.push_back({o.statsPath, VDB_OPT("stats")});
    return out;
}

using Clock = std::chrono::steady_clock;

void checkBeforeLoading(const BakeJobOptions& o) {
    validate(o);
    if (!o.voxelize.output.empty()) checkWritable(o.voxelize.output, VDB_OPT("output"));
    if (!o.statsPath.empty()) checkWritable(o.statsPath, VDB_OPT("stats"));
    if (!o.dumpPath.empty()) checkWritable(o.dumpPath, VDB_OPT("dump_photons"));
    if (!o.shardPath.empty()) checkWritable(o.shardPath, VDB_OPT("shard"));
    checkDistinctOutputs(bakeOutputs(o));
}

// The bake after the scene is loaded; @p t0 is the job's start (the `load` seconds of the stats
// run from it to the BVH build).
BakeJobResult bakeLoaded(const Scene& scene, const BakeJobOptions& given, const JobContext& context,
                         const JobReport& report, Clock::time_point t0) {
    BakeJobOptions o = given;  // the accumulator mode is resolved below
    BakeJobResult r;
    r.backend = o.backend;
    r.sceneHash = scene.contentHash();
    BakeJobStats& st = r.stats;
    st.backend = o.backend;
    st.scene = scene.sourcePath;
    st.output = o.voxelize.output;
    st.memoryLimitBytes = context.memoryLimit;
    const std::string name = cacheBackendName(o.backend);
    checkOutputsAgainstScene(bakeOutputs(o), scene);
    // --voxels: the file's grid stands for the grid options (the estimate, the MIP check and a
    // shard's header see what a voxelization would have been asked for).
    if (!o.voxels.empty()) o.voxelize.grid = voxelFileGrid(o.voxels, scene, o.voxelize.grid);
    const LightSet lights(scene);  // fails early on a scene without lights
    if (!isPhotonMap(o.backend)) checkMipLevels(o.voxelize, scene);
    st.seconds.load = secondsSince(t0);
    // The BVH before the memory estimate: the estimate traces its pilot photons through it.
    auto t = std::chrono::steady_clock::now();
    const EmbreeScene rt(scene);
    st.seconds.bvh = secondsSince(t);
    report.stage("bvh", st.seconds.bvh);
    const double hits = expectedPhotonHits(rt, lights, o.photons);
    if (isPhotonMap(o.backend)) {
        const std::string what =
            name + " photon map of ~" + std::to_string(uint64_t(hits)) + " photon hits";
        const uint64_t bytes = photonMapBakeBytes(hits, o.photons.photons, o.backend,
                                                  !o.voxelize.output.empty(), jobThreads());
        st.memoryEstimateBytes = checkBudget(context.memoryLimit, bytes, what);
        reportMemory(report, st.memoryEstimateBytes, context.memoryLimit, "RSS now + " + what);
    } else {
        OctreeWork work;
        // A shard traces its range only and writes sums, not cache grids (the shard writer's
        // chunk buffers are a few MiB).
        work.photons = (o.photons.last ? o.photons.last : o.photons.photons) - o.photons.first;
        work.photonHits = hits;
        work.save = !o.voxelize.output.empty();
        work.albedo = o.keepAlbedo;
        work.dumpLimit = o.dumpPath.empty() ? 0 : o.dumpLimitOrDefault();
        work.maxDepth = o.photons.maxDepth;
        work.rounds = o.photons.targetError > 0.0;
        work.threads = jobThreads();
        work.voxels = o.voxels;
        MemoryEstimate est =
            estimateBakeMemory(scene, o.voxelize.grid, o.voxelize.mipLevels.value_or(0), work);
        // The accumulator (photon_tracer.h, AccumulatorMode): automatic picks the shared one
        // when the per-thread copies would not fit a quarter of the machine, or --memory-limit
        // where the shared one does.
        AccumulatorMode& mode = o.photons.accumulator;
        bool shared = useSharedAccumulator(mode, est.clusters, work.threads);
        if (!shared && mode == AccumulatorMode::Auto && context.memoryLimit &&
            currentRssBytes() + est.bytes > context.memoryLimit && work.threads > 1) {
            OctreeWork one = work;
            one.sharedAccumulator = true;
            const MemoryEstimate alt =
                estimateBakeMemory(scene, o.voxelize.grid, o.voxelize.mipLevels.value_or(0), one);
            if (currentRssBytes() + alt.bytes <= context.memoryLimit) shared = true;
        }
        if (shared && !work.sharedAccumulator) {
            work.sharedAccumulator = true;
            est =
                estimateBakeMemory(scene, o.voxelize.grid, o.voxelize.mipLevels.value_or(0), work);
        }
        mode = shared ? AccumulatorMode::Shared : AccumulatorMode::PerThread;
        std::string what = "voxel cache " + est.describe();
        if (!o.dumpPath.empty())
            what += ", of which photon dump of <= " + std::to_string(o.dumpLimitOrDefault()) +
                    " hits " + formatBytes(est.dumpBytes);
        st.memoryEstimateBytes = checkBudget(context.memoryLimit, est.bytes, what);
        reportMemory(report, st.memoryEstimateBytes, context.memoryLimit, "RSS now + " + what);
    }

    const std::string& output = o.voxelize.output;
    OutputGroup outputs(context.interrupter);
    if (isPhotonMap(o.backend)) {
        r.map = bakeMap(scene, rt, lights, o, context, report, st);
        if (!output.empty()) {
            PhotonMapFile file;
            file.info.backend = o.backend;
            file.info.sceneFile = scene.sourcePath;
            file.info.sceneHash = scene.contentHash();
            file.info.metersPerUnit = scene.metersPerUnit;
            file.info.photons = o.photons.photons;
            file.info.knn = o.knnOrDefault();
            file.info.maxRadius = r.map.maxRadius;
            file.info.seed = o.photons.seed;
            file.info.maxDepth = o.photons.maxDepth;
            file.info.version = kVersion;
            file.points = r.map.nn ? r.map.nn->points() : r.map.knn->photons();
            st.pointsWritten = file.points.size();
            st.seconds.write = writeReported(
                output, report, [&] { savePhotonMap(file, output, context.interrupter, &outputs); },
                outputs);
        }
    } else {
        std::vector<openvdb::Vec3f> albedo;
        std::unique_ptr<PhotonDump> dump;
        if (!o.dumpPath.empty()) dump = std::make_unique<PhotonDump>(o.dumpLimitOrDefault());
        std::optional<PhotonAccumulator> shardSums;
        r.cache = std::make_unique<OctreeCache>(
            bakeOctree(scene, rt, lights, o, context, report, st,
                       output.empty() && !o.keepAlbedo ? nullptr : &albedo, dump.get(),
                       o.shardPath.empty() ? nullptr : &shardSums));
        if (shardSums) {
            const ShardHeader header = shardHeaderFor(scene, *r.cache, o, st.radius, *shardSums);
            st.seconds.write = writeReported(
                o.shardPath, report,
                [&] { saveShard(header, *shardSums, o.shardPath, context.interrupter, &outputs); },
                outputs, &st.shardBytes);
            st.shard = o.shardPath;
            st.shardFirst = header.ranges.front().first;
            st.shardLast = header.ranges.front().last;
        }
        if (!output.empty() || dump)
            st.seconds.write = writeReported(
                output.empty() ? o.dumpPath : output, report,
                [&] {
                    if (!output.empty())
                        saveCache(*r.cache, output,
                                  fileOptions(o.voxelize, context, &albedo, outputs));
                    if (dump) {
                        PhotonDumpInfo di;
                        di.sceneFile = scene.sourcePath;
                        di.sceneHash = scene.contentHash();
                        di.metersPerUnit = scene.metersPerUnit;
                        di.photons = o.photons.photons;
                        di.seed = o.photons.seed;
                        di.maxDepth = o.photons.maxDepth;
                        di.radius = r.cache->info.radius;
                        di.kernelH = st.photons.kernelRadius;
                        di.commandLine = context.commandLine;
                        savePhotonDump(*dump, di, o.dumpPath, context.interrupter, &outputs);
                    }
                },
                outputs);
        if (dump) {
            report.detail("photon dump %s", o.dumpPath.c_str());
            st.dumped = true;
            st.dump.file = o.dumpPath;
            st.dump.limit = dump->limit();
            st.dump.points = dump->sorted().size();
            st.dump.totalHits = dump->totalHits();
            st.dump.stride = dump->stride();
            st.dump.truncated = dump->truncated();
        }
        if (o.keepAlbedo) r.clusterAlbedo = std::move(albedo);
    }
    st.threads = jobThreads();
    st.seconds.total = secondsSince(t0);
    report.stage("total", st.seconds.total);
    st.peakRssBytes = peakRssBytes();
    if (!isPhotonMap(o.backend))
        report.detail("peak RSS %s (estimated %s)", formatBytes(st.peakRssBytes).c_str(),
                      formatBytes(st.memoryEstimateBytes).c_str());
    if (!o.statsPath.empty())
        writeFileAtomic(o.statsPath, statsJson(st), context.interrupter, &outputs);
    if (context.observer) context.observer->beforeCommit();  // job.h
    outputs.commit();
    return r;
}

}  // namespace
}  // namespace detail

std::unique_ptr<IrradianceSource> BakeJobResult::source(CacheFilter filter, float mipBias) const {
    if (isPhotonMap(backend)) return map.source();
    VDB_BAKE_CHECK(cache != nullptr, "octree bake without a cache");
    return std::make_unique<OctreeSource>(*cache, filter, mipBias);
}

openvdb::Vec3f BakeJobResult::irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const {
    openvdb::Vec3f e(0.f);
    source()->makeLookup()->lookupBatch(&p, &n, &e, 1);
    return e;
}

BakeJobResult bakeJob(const Scene& scene, const BakeJobOptions& options,
                      const JobContext& context) {
    using namespace detail;
    return runJob(
        context, [&] { checkBeforeLoading(options); },
        [&](Clock::time_point t0, const JobReport& report) {
            return bakeLoaded(scene, options, context, report, t0);
        });
}

BakeJobResult bakeJob(const std::string& scenePath, const BakeJobOptions& options,
                      const JobContext& context) {
    using namespace detail;
    return runJob(
        context, [&] { checkBeforeLoading(options); },
        [&](Clock::time_point t0, const JobReport& report) {
            const Scene scene = loadJobScene(scenePath, context, report);
            return bakeLoaded(scene, options, context, report, t0);
        });
}

}  // namespace vdb_bake
