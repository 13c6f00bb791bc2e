#include "vdb_bake/pipeline/voxelize_job.h"

#include <cstdio>

#include <filesystem>

#include "vdb_bake/cache/mip.h"
#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/version.h"

namespace vdb_bake {

namespace detail {

std::vector<OutputFile> voxelizeOutputs(const VoxelizeJobOptions& o) {
    std::vector<OutputFile> out;
    if (!o.output.empty()) out.push_back({o.output, VDB_OPT("output")});
    if (!o.statsPath.empty()) out.push_back({o.statsPath, VDB_OPT("stats")});
    return out;
}

void checkOutputs(const VoxelizeJobOptions& o) {
    for (const OutputFile& f : voxelizeOutputs(o)) checkWritable(f.path, f.flag.c_str());
    checkDistinctOutputs(voxelizeOutputs(o));
}

void checkMipLevels(const VoxelizeJobOptions& o, const Scene& scene) {
    if (o.mipLevels.value_or(0) == 0) return;
    validateMipLevels(*o.mipLevels,
                      chooseGrid(scene.bounds(), o.grid, scene.sourcePath).resolution);
}

OctreeCache voxelizeReported(const Scene& scene, const VoxelizeOptions& opt, VoxelizeStats& st,
                             const JobReport& report, const JobContext& context,
                             std::vector<openvdb::Vec3f>* albedo) {
    constexpr uint64_t kUnits = 1000;  // the bar counts per mille of voxelize()'s fixed units
    ProgressScope progress(report, "voxelize", kUnits);
    JobObserver* observer = report.observer();
    OctreeCache cache = voxelize(scene, opt, &st, albedo,
                                 observer ? ProgressFn([observer](uint64_t d, uint64_t total) {
                                     observer->progress(d * kUnits / std::max<uint64_t>(total, 1));
                                 })
                                          : ProgressFn(),
                                 context.interrupter);
    progress.finish();
    report.stage("voxelize", st.seconds);
    const openvdb::CoordBBox bb = cache.indexGrid().evalActiveVoxelBoundingBox();
    const openvdb::Vec3d o = cache.transform().indexToWorld(openvdb::Vec3d(0.0));
    report.detail(
        "grid: voxel size %.6g world units (%s), resolution %d, voxel (0,0,0) centred "
        "at (%.6g, %.6g, %.6g), index bbox [%d,%d,%d]..[%d,%d,%d]",
        cache.voxelSize(),
        opt.voxelSize > 0 ? VDB_OPT("voxel_size") : "from " VDB_OPT("resolution"),
        cache.info.resolution, o.x(), o.y(), o.z(), bb.min().x(), bb.min().y(), bb.min().z(),
        bb.max().x(), bb.max().y(), bb.max().z());
    report.detail(
        "voxelize: %zu triangles, %zu exact triangle-box tests, %zu voxel touches, "
        "%zu voxels, %zu clusters (%.3f per voxel), cache %s",
        st.triangles, st.candidates, st.touches, st.voxels, st.clusters,
        st.voxels ? double(st.clusters) / double(st.voxels) : 0.0,
        formatBytes(cache.memoryBytes()).c_str());
    return cache;
}

namespace {
// The refusals of a voxels file that need only its metadata @p f: a bake, half floats, another
// scene; then, when @p given names a grid, another grid (UsageError).
void checkVoxelsFile(const std::string& path, const CacheFileSummary& f, const Scene& scene,
                     const VoxelizeOptions& given) {
    if (f.photons != 0)
        throw InputError(path + ": " VDB_OPT("voxels") " takes the unlit cache of `vdb_bake "
                                "voxelize`, not a bake (" +
                         std::to_string(f.photons) + " photons traced)");
    if (f.half)
        throw InputError(path + ": " VDB_OPT("voxels") ": stored as half floats (voxelize " VDB_OPT(
                                    "half") "), which rounds the clusters' normals and areas; "
                                            "voxelize it without " VDB_OPT("half"));
    auto hex64 = [](uint64_t v) {
        char buf[24];
        std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
        return std::string(buf);
    };
    if (f.sceneHash != scene.contentHash())
        throw InputError(path + ": voxelized from another scene than " + scene.sourcePath +
                         " (scene hash " + hex64(f.sceneHash) + ", the scene's " +
                         hex64(scene.contentHash()) + ")");
    if (!given.voxelSize && !given.resolution) return;
    const GridSpec g = chooseGrid(scene.bounds(), given, scene.sourcePath);
    if (g.voxelSize == f.voxelSize && g.resolution == f.resolution) return;
    char buf[160];
    std::snprintf(buf, sizeof buf, " (voxel %.9g, resolution %d): the file's is %.9g, %d",
                  g.voxelSize, g.resolution, f.voxelSize, f.resolution);
    throw UsageError(std::string(given.voxelSize ? VDB_OPT("voxel_size") : VDB_OPT("resolution")) +
                     " contradicts " VDB_OPT("voxels") " " + path + buf);
}
}  // namespace

VoxelizeOptions voxelFileGrid(const std::string& path, const Scene& scene,
                              const VoxelizeOptions& given) {
    const CacheFileSummary f = cacheFileSummary(path);
    checkVoxelsFile(path, f, scene, given);
    VoxelizeOptions byResolution;
    byResolution.resolution = f.resolution;
    if (f.resolution >= kMinResolution && f.resolution <= kMaxResolution &&
        chooseGrid(scene.bounds(), byResolution).voxelSize == f.voxelSize)
        return byResolution;
    VoxelizeOptions bySize;
    bySize.voxelSize = f.voxelSize;
    return bySize;
}

OctreeCache loadVoxelsReported(const std::string& path, const Scene& scene,
                               const VoxelizeOptions& opt, VoxelizeStats& st,
                               const JobReport& report, std::vector<openvdb::Vec3f>* albedo) {
    const auto t = std::chrono::steady_clock::now();
    // One open of the file (its structure check walks every byte) for the check, the cache and
    // the albedo.
    CacheLoadOptions load;
    load.checkSummary = [&](const CacheFileSummary& f) { checkVoxelsFile(path, f, scene, opt); };
    load.clusterAlbedo = albedo;
    OctreeCache cache = loadCache(path, load);
    const CacheInfo& info = cache.info;
    cache.setMipLevels({});
    // As voxelize() leaves it: the scene as this job was given it.
    cache.info.sceneFile = scene.sourcePath;
    cache.info.metersPerUnit = scene.metersPerUnit;
    cache.info.version = kVersion;
    st = VoxelizeStats{};
    st.triangles = scene.triangleCount();
    st.voxels = cache.voxelCount();
    st.clusters = cache.clusterCount();
    st.seconds = secondsSince(t);
    report.stage("voxelize", st.seconds);
    report.detail(
        "voxels: read %s (%zu voxels, %zu clusters, voxel %.6g, resolution %d) instead "
        "of voxelizing",
        path.c_str(), st.voxels, st.clusters, cache.voxelSize(), info.resolution);
    return cache;
}

double buildMipsReported(OctreeCache& cache, int levels, const JobReport& report) {
    if (levels == 0) return 0.0;
    const auto t = std::chrono::steady_clock::now();
    buildMipLevels(cache, levels);
    const double seconds = secondsSince(t);
    report.stage("mip", seconds);
    return seconds;
}

double writeReported(const std::string& path, const JobReport& report,
                     const std::function<void()>& write, const OutputGroup& outputs,
                     uint64_t* fileBytes) {
    const auto t = std::chrono::steady_clock::now();
    ProgressScope activity(report, "write", 0);
    write();
    activity.finish();
    const double seconds = secondsSince(t);
    report.stage("write", seconds);
    if (const AtomicOutput* out = outputs.find(path)) {
        report.detail("wrote %s: %s", path.c_str(), formatBytes(out->bytes()).c_str());
        if (fileBytes) *fileBytes = out->bytes();
    }
    return seconds;
}

CacheWriteOptions fileOptions(const VoxelizeJobOptions& o, const JobContext& context,
                              const std::vector<openvdb::Vec3f>* albedo, OutputGroup& outputs) {
    CacheWriteOptions w;
    w.gridStyle = o.file.gridStyle.value_or(GridStyle::Blender);
    w.half = o.file.half;
    w.clusterAlbedo = albedo;
    w.commandLine = context.commandLine;
    w.interrupter = context.interrupter;
    w.group = &outputs;
    return w;
}

}  // namespace detail

void validate(const VoxelizeJobOptions& o) {
    // A negative count fails before anything is loaded; the grid decides the most.
    if (o.mipLevels.value_or(0) < 0) validateMipLevels(*o.mipLevels, kMaxResolution);
    validate(o.grid);
    detail::checkOutputExtension(o.output, VDB_OPT("output"), ".vdb",
                                 "the cache is an OpenVDB file");
    if (o.file.given() && o.output.empty())
        throw UsageError(VDB_OPT("grid_style") "/" VDB_OPT(
            "half") ": apply to the written cache, and no output (" VDB_OPT("output") ") is given");
}

namespace {

using Clock = std::chrono::steady_clock;

void checkBeforeLoading(const VoxelizeJobOptions& options) {
    validate(options);
    detail::checkOutputs(options);
}

VoxelizeJobResult voxelizeLoaded(const Scene& scene, const VoxelizeJobOptions& options,
                                 const JobContext& context, const detail::JobReport& report,
                                 Clock::time_point t0, double loadSeconds) {
    using namespace detail;
    checkOutputsAgainstScene(voxelizeOutputs(options), scene);
    checkMipLevels(options, scene);
    OctreeWork work;
    work.save = !options.output.empty();
    work.threads = jobThreads();
    const MemoryEstimate est =
        estimateBakeMemory(scene, options.grid, options.mipLevels.value_or(0), work);
    VoxelizeJobStats st;
    st.memoryLimitBytes = context.memoryLimit;
    st.memoryEstimateBytes =
        checkBudget(context.memoryLimit, est.bytes, "voxel cache " + est.describe());
    reportMemory(report, st.memoryEstimateBytes, context.memoryLimit,
                 "RSS now + voxel cache " + est.describe());
    std::vector<openvdb::Vec3f> albedo;
    VoxelizeJobResult r{voxelizeReported(scene, options.grid, st.voxelize, report, context,
                                         options.output.empty() ? nullptr : &albedo),
                        {}};
    st.seconds.mip = buildMipsReported(r.cache, options.mipLevels.value_or(0), report);
    OutputGroup outputs(context.interrupter);
    if (!options.output.empty())
        st.seconds.write = writeReported(
            options.output, report,
            [&] {
                // With each cluster's albedo: the file can stand in for the voxelization
                // (bake --voxels, merge --voxels).
                CacheWriteOptions w = fileOptions(options, context, &albedo, outputs);
                w.storeClusterAlbedo = true;
                saveCache(r.cache, options.output, w);
            },
            outputs, &st.fileBytes);
    st.scene = scene.sourcePath;
    st.output = options.output;
    st.triangles = st.voxelize.triangles;
    st.degenerateSkipped = scene.skippedDegenerate + st.voxelize.skippedDegenerate;
    st.voxelSize = r.cache.info.voxelSize;
    st.resolution = r.cache.info.resolution;
    st.mipLevels = r.cache.mipLevelCount();
    if (st.mipLevels) {
        st.mipVoxelMin = r.cache.mipLevels().front().voxelSize();
        st.mipVoxelMax = r.cache.mipLevels().back().voxelSize();
    }
    st.cacheMemoryBytes = r.cache.memoryBytes();
    st.threads = jobThreads();
    st.seconds.load = loadSeconds;
    st.seconds.voxelize = st.voxelize.seconds;
    st.seconds.total = secondsSince(t0);
    report.stage("total", st.seconds.total);
    st.peakRssBytes = peakRssBytes();
    report.detail("peak RSS %s", formatBytes(st.peakRssBytes).c_str());
    if (!options.statsPath.empty())
        writeFileAtomic(options.statsPath, statsJson(st), context.interrupter, &outputs);
    if (context.observer) context.observer->beforeCommit();  // job.h
    outputs.commit();
    r.stats = std::move(st);
    return r;
}

}  // namespace

VoxelizeJobResult voxelizeJob(const Scene& scene, const VoxelizeJobOptions& options,
                              const JobContext& context) {
    return detail::runJob(
        context, [&] { checkBeforeLoading(options); },
        [&](Clock::time_point t0, const detail::JobReport& report) {
            return voxelizeLoaded(scene, options, context, report, t0, 0.0);
        });
}

VoxelizeJobResult voxelizeJob(const std::string& scenePath, const VoxelizeJobOptions& options,
                              const JobContext& context) {
    return detail::runJob(
        context, [&] { checkBeforeLoading(options); },
        [&](Clock::time_point t0, const detail::JobReport& report) {
            const Scene scene = detail::loadJobScene(scenePath, context, report);
            return voxelizeLoaded(scene, options, context, report, t0, detail::secondsSince(t0));
        });
}

}  // namespace vdb_bake
