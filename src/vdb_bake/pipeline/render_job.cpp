#include "vdb_bake/pipeline/render_job.h"

#include <cctype>
#include <cmath>
#include <filesystem>

#include "vdb_bake/vdbio/photon_map_io.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/pipeline/bake_internal.h"
#include "vdb_bake/pipeline/load_bake_job.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/render/camera.h"
#include "vdb_bake/scene/camera_rules.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/image_codec.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"

namespace vdb_bake {

double RenderJobStats::raysPerSecond() const {
    return render.seconds > 0 ? double(render.rays()) / render.seconds : 0.0;
}

double RenderJobStats::cacheQueryShare() const {
    return render.seconds > 0 && threads > 0
               ? render.cacheQuerySeconds / (render.seconds * double(threads))
               : 0.0;
}

Camera chooseCamera(const CameraSelection& a, const Scene& scene) {
    Camera cam;
    // --up turns a camera given by --eye/--target; alone it was ignored.
    if (a.up && !a.eye && !a.target)
        throw UsageError(
            VDB_OPT("up") ": applies with " VDB_OPT("eye") " and " VDB_OPT(
                "target") " (a camera given by them), not to " +
            std::string(a.name.empty() ? "the scene's camera" : VDB_OPT("camera") " " + a.name));
    if (a.eye || a.target) {
        if (!a.name.empty())
            throw UsageError(
                VDB_OPT("camera") " cannot be combined with " VDB_OPT("eye") "/" VDB_OPT("target"));
        if (!a.eye || !a.target)
            throw UsageError(VDB_OPT("eye") " and " VDB_OPT("target") " must be given together");
        cam.name = "command line";
        cam.eye = *a.eye;
        cam.target = *a.target;
        if (a.up) cam.up = *a.up;
    } else if (!a.name.empty()) {
        const Camera* c = scene.findCamera(a.name);
        if (!c) {
            std::string names;
            for (const auto& k : scene.cameras) names += (names.empty() ? "" : ", ") + k.name;
            throw UsageError(VDB_OPT("camera") ": no camera named '" + a.name + "' in " +
                             scene.sourcePath +
                             (names.empty() ? " (it has none)" : " (it has: " + names + ")"));
        }
        cam = *c;
    } else if (!scene.cameras.empty()) {
        cam = scene.cameras.front();
    } else {
        throw UsageError("no camera: " + scene.sourcePath +
                         " defines none; give " VDB_OPT("eye") " and " VDB_OPT("target"));
    }
    if (a.fovDegrees) {  // --fov is along the shorter axis, whatever the camera's was
        cam.fovDegrees = float(*a.fovDegrees);
        cam.fovAxis = FovAxis::Shorter;
    }
    return cam;
}

void validate(const RenderJobOptions& a) {
    if (a.render.width > 0 && a.render.height > 0) {
        const uint64_t image = imageBytes(a.render.width, a.render.height),
                       machine = physicalMemoryBytes();
        if (machine && image > machine)
            throw UsageError(
                VDB_OPT("width") "/" VDB_OPT("height") " " + std::to_string(a.render.width) + "x" +
                std::to_string(a.render.height) + ": the image needs " + formatBytes(image) +
                ", more than this machine's memory (" + formatBytes(machine) + ")");
    }
    for (const auto& o : a.outputs) checkImageExtension(o);
    validate(a.render);
    const bool path = a.render.mode == RenderMode::Path;
    if (path && !a.cachePath.empty())
        throw UsageError(VDB_OPT("cache") ": path mode does not read a cache");
    // Options of one mode given in another would be ignored: say so.
    const std::string mode = renderModeName(a.render.mode);
    if (a.render.gatherRays && a.render.mode != RenderMode::Gather)
        throw UsageError(VDB_OPT("gather_rays") ": applies to gather mode only, not " + mode);
    if (a.render.lightSamples && a.render.mode != RenderMode::Gather)
        throw UsageError(VDB_OPT("light_samples") ": applies to gather mode only, not " + mode +
                         (path ? " (a path samples one light per vertex)" : ""));
    if (a.render.maxDepth && !path)
        throw UsageError(VDB_OPT("path_depth") ": applies to path mode only, not " + mode);
    if (path && a.backend)
        throw UsageError(std::string(VDB_OPT("cache_backend") " ") + cacheBackendName(*a.backend) +
                         ": path mode uses no cache");
    if (a.half) {
        bool exr = false;
        for (const auto& o : a.outputs) {
            std::string ext = std::filesystem::path(o).extension().string();
            for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
            exr = exr || ext == ".exr";  // writeImage: half applies to .exr only
        }
        if (!exr)
            throw UsageError(VDB_OPT("half") ": applies to .exr outputs only, and none is given");
    }
    if (a.filter != CacheFilter::Nearest && path)
        throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(a.filter) +
                         ": path mode does not read the cache");
    if (a.filter != CacheFilter::Nearest && a.backend && isPhotonMap(*a.backend))
        throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(a.filter) +
                         ": applies to the octree backend only, not " +
                         cacheBackendName(*a.backend));
    if (a.mipBias && a.filter != CacheFilter::Mip)
        throw UsageError(VDB_OPT("mip_bias") ": applies to " VDB_OPT("filter") " mip only");
    if (a.mipBias) validateMipBias(*a.mipBias);
    if (a.mipLevels) {
        if (!a.cachePath.empty())
            throw UsageError(VDB_OPT("mip_levels") ": applies to the in-memory bake; " +
                             a.cachePath + " brings its own MIP levels");
        if (a.filter != CacheFilter::Mip)
            throw UsageError(VDB_OPT("mip_levels") ": only used with " VDB_OPT("filter") " mip");
        if (*a.mipLevels < 0) validateMipLevels(*a.mipLevels, kMaxResolution);
    }
    if (a.camera.fovDegrees && !fovProblem(*a.camera.fovDegrees).empty())
        throw UsageError(VDB_OPT("fov") ": " + fovProblem(*a.camera.fovDegrees));
    validateKnn(a.knn.value_or(kDefaultKnn));
    if (a.knn && path) throw UsageError(VDB_OPT("knn") ": path mode uses no cache");
    // Flag cameras are checked before the scene is loaded (scene cameras by PinholeCamera).
    const std::pair<const std::optional<glm::vec3>*, const char*> flagVectors[] = {
        {&a.camera.eye, VDB_OPT("eye")},
        {&a.camera.target, VDB_OPT("target")},
        {&a.camera.up, VDB_OPT("up")}};
    for (const auto& [v, flag] : flagVectors)
        if (*v && !coordinatesProblem(**v).empty())
            throw UsageError(std::string(flag) + ": " + coordinatesProblem(**v));
    if (a.bake) {
        // The in-memory bake's options do nothing with a cache or in path mode: say so.
        if (path) throw UsageError(VDB_OPT("bake") ": path mode bakes nothing");
        if (!a.cachePath.empty())
            throw UsageError(VDB_OPT("bake") ": applies to the in-memory bake; " + a.cachePath +
                             " is baked already");
        const BakeJobOptions& b = *a.bake;
        if (b.knn)
            throw UsageError(VDB_OPT("bake.knn") ": the render's " VDB_OPT("knn") " sets it");
        if (b.voxelize.mipLevels)
            throw UsageError(
                VDB_OPT("bake.mip_levels") ": the render's " VDB_OPT("mip_levels") " sets it");
        if (!b.voxelize.output.empty() || !b.shardPath.empty() || !b.dumpPath.empty() ||
            !b.statsPath.empty() || b.voxelize.file.given())
            throw UsageError(VDB_OPT("bake") ": the in-memory bake writes no file");
    }
    if (a.cachePath.empty() && !path) {
        // The bake's rules for its backend; its k is the render's, checked below against the
        // backend the render reads (a file's or the bake's).
        BakeJobOptions b = inMemoryBake(a);
        if (!isPhotonMap(b.backend)) b.knn.reset();
        validate(b);
    }
}

BakeJobOptions inMemoryBake(const RenderJobOptions& a) {
    BakeJobOptions b = a.bake.value_or(BakeJobOptions{});
    b.photons.seed = a.render.seed;  // one seed for the bake and the render
    b.backend = a.backend.value_or(CacheBackend::Octree);
    b.knn = a.knn;
    return b;
}

namespace {

using namespace detail;

// Checks that only need the files the options name: outputs writable, the cache file's backend
// and MIP levels. Returns the backend the render uses.
std::vector<OutputFile> renderOutputs(const RenderJobOptions& a) {
    std::vector<OutputFile> out;
    for (const auto& o : a.outputs) out.push_back({o, VDB_OPT("output")});
    if (!a.statsPath.empty()) out.push_back({a.statsPath, VDB_OPT("stats")});
    return out;
}

using Clock = std::chrono::steady_clock;

CacheBackend checkBeforeLoading(const RenderJobOptions& a) {
    validate(a);
    for (const auto& o : a.outputs) checkWritable(o, VDB_OPT("output"));
    if (!a.statsPath.empty()) checkWritable(a.statsPath, VDB_OPT("stats"));
    checkDistinctOutputs(renderOutputs(a));
    for (const auto& o : renderOutputs(a))
        checkNotOverwriting(o.path, o.flag, a.cachePath, "the " VDB_OPT("cache") " input");
    CacheBackend backend = a.backend.value_or(CacheBackend::Octree);
    if (!a.cachePath.empty() && a.render.mode != RenderMode::Path) {
        // The file says which backend baked it; an explicit --cache-backend must agree.
        const CacheBackend fileBackend = cacheBackendOfFile(a.cachePath);
        if (a.backend && *a.backend != fileBackend)
            throw UsageError(std::string(VDB_OPT("cache_backend") " ") +
                             cacheBackendName(*a.backend) + ": " + a.cachePath + " is a " +
                             cacheBackendName(fileBackend) + " bake");
        backend = fileBackend;
        if (a.filter != CacheFilter::Nearest && isPhotonMap(backend))
            throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(a.filter) +
                             ": applies to the octree backend only, not " +
                             cacheBackendName(backend));
    }
    if (a.knn && !isPhotonMap(backend))
        throw UsageError(std::string(VDB_OPT("knn") ": applies to the kd-tree backends, not ") +
                         cacheBackendName(backend) +
                         (a.cachePath.empty() ? "" : " (" + a.cachePath + ")"));
    if (a.filter == CacheFilter::Mip && !a.cachePath.empty() &&
        cacheFileMipLevels(a.cachePath) == 0)
        throw UsageError(VDB_OPT("filter") " mip: " + a.cachePath +
                         " has no MIP levels (bake it with " VDB_OPT("mip_levels") " K)");
    return backend;
}

// Estimated bytes the render adds (cache or photon map, image), and what they are; @p rt and
// @p lights trace the pilot photons of an in-memory bake.
std::pair<uint64_t, std::string> renderMemory(const RenderJobOptions& a, CacheBackend backend,
                                              const BakeJobOptions& bake, const Scene& scene,
                                              const EmbreeScene& rt, const LightSet& lights) {
    const uint64_t image = imageBytes(a.render.width, a.render.height);
    std::string what = "image " + formatBytes(image);
    if (a.render.mode == RenderMode::Path) return {pathRenderBytes(image), what};
    const int threads = jobThreads();
    if (isPhotonMap(backend)) {
        const uint64_t bytes =
            a.cachePath.empty()
                ? photonMapRenderBytes(expectedPhotonHits(rt, lights, bake.photons),
                                       bake.photons.photons, backend, threads, image)
                : photonMapLoadBytes(a.cachePath, image);
        return {bytes, what + ", " + cacheBackendName(backend) + " photon map " +
                           formatBytes(bytes > image ? bytes - image : 0)};
    }
    const bool mips = a.filter == CacheFilter::Mip;
    MemoryEstimate est;
    if (a.cachePath.empty()) {
        OctreeWork work;
        work.photons = bake.photons.photons;
        work.photonHits = expectedPhotonHits(rt, lights, bake.photons);
        work.save = false;
        work.query = true;
        work.queryMips = mips;
        work.threads = threads;
        work.rounds = bake.photons.targetError > 0.0;
        work.imageBytes = image;
        est = estimateBakeMemory(scene, bake.voxelize.grid, bake.voxelize.mipLevels.value_or(0),
                                 work);
    } else {
        est = estimateCacheLoadMemory(a.cachePath, true, mips, image);
    }
    return {est.bytes, what + ", " + (a.cachePath.empty() ? "in-memory bake " : a.cachePath + " ") +
                           est.describe()};
}

// A render that writes images loads the image module (util/image_codec.h) before its memory
// check, not when it writes: the RSS the estimate starts from then holds OpenImageIO and the
// libraries it brings (~80 MiB resident on Debian), which the estimate does not model. A module
// that cannot be loaded fails the job here, before any work.
void loadImageSupport(const RenderJobOptions& a) {
    if (!a.outputs.empty()) imageCodec();
}

// Renders with @p bake (null only in path mode) and writes the outputs; fills the render part of
// @p st.
Image renderWith(const Scene& scene, const EmbreeScene& rt, const LightSet& lights,
                 const PinholeCamera& camera, const Camera& cam, const BakeJobResult* bake,
                 const RenderJobOptions& a, const JobContext& context, const JobReport& report,
                 RenderJobStats& st, OutputGroup& outputs) {
    std::unique_ptr<IrradianceSource> source;
    if (bake) source = bake->source(a.filter, float(a.mipBias.value_or(0.0)));
    const int mipLevels = bake && bake->cache ? bake->cache->mipLevelCount() : 0;
    std::string line = std::string("rendering ") + scene.sourcePath + ": " +
                       renderModeName(a.render.mode) + ", camera '" + cam.name + "', " +
                       std::to_string(a.render.width) + "x" + std::to_string(a.render.height) +
                       ", " + std::to_string(a.render.spp) + " spp";
    if (shadedSamples(a.render) < a.render.spp)
        line += " (" + std::to_string(shadedSamples(a.render)) + " shaded)";
    if (a.render.mode == RenderMode::Gather)
        line += ", " + std::to_string(a.render.gatherRaysOrDefault()) + " gather rays";
    if (a.filter != CacheFilter::Nearest)
        line += std::string(", ") + cacheFilterName(a.filter) + " filter";
    if (a.filter == CacheFilter::Mip) {
        char buf[64];
        std::snprintf(buf, sizeof buf, " (%d levels, bias %g)", mipLevels, a.mipBias.value_or(0.0));
        line += buf;
    }
    report.notice("%s", line.c_str());
    auto t = std::chrono::steady_clock::now();
    Image img;
    {
        ProgressScope progress(report, "render", uint64_t(a.render.height));
        img = renderImage(rt, lights, source.get(), camera, a.render, &st.render, progress.fn(),
                          context.interrupter);
        progress.finish();
    }
    st.seconds.render = secondsSince(t);
    report.stage("render", st.seconds.render);
    const RenderStats& rs = st.render;
    report.detail(
        "rays: %llu primary, %llu shadow, %llu gather, %llu path; %.3g rays/s; %llu cache queries",
        (unsigned long long)rs.primaryRays, (unsigned long long)rs.shadowRays,
        (unsigned long long)rs.gatherRays, (unsigned long long)rs.pathRays,
        rs.seconds > 0 ? double(rs.rays()) / rs.seconds : 0.0, (unsigned long long)rs.cacheQueries);
    t = std::chrono::steady_clock::now();
    for (const auto& o : a.outputs) writeImage(img, o, a.half, context.interrupter, &outputs);
    st.seconds.write = secondsSince(t);
    report.stage("write", st.seconds.write);
    st.scene = scene.sourcePath;
    st.mode = a.render.mode;
    st.camera = cam.name;
    st.width = a.render.width;
    st.height = a.render.height;
    st.spp = a.render.spp;
    st.shadeSpp = shadedSamples(a.render);
    st.gatherRays = a.render.gatherRaysOrDefault();
    st.filter = a.filter;
    st.mipLevels = mipLevels;
    st.mipBias = a.mipBias.value_or(0.0);
    st.threads = jobThreads();
    st.outputs = a.outputs;
    return img;
}

void reportCamera(const JobReport& report, const Camera& cam) {
    report.detail(
        "camera '%s': eye (%.6g, %.6g, %.6g), target (%.6g, %.6g, %.6g), up (%.6g, %.6g, "
        "%.6g), fov %.4g degrees%s",
        cam.name.c_str(), cam.eye.x, cam.eye.y, cam.eye.z, cam.target.x, cam.target.y, cam.target.z,
        cam.up.x, cam.up.y, cam.up.z, cam.fovDegrees,
        cam.fovAxis == FovAxis::Vertical ? " (vertical, glTF yfov)" : "");
}

// Writes the stats file and commits every output together (util/atomic_file.h).
void finish(RenderJobResult& r, const RenderJobOptions& a, const JobContext& context,
            const JobReport& report, std::chrono::steady_clock::time_point t0,
            OutputGroup& outputs) {
    r.stats.seconds.total = secondsSince(t0);
    report.stage("total", r.stats.seconds.total);
    r.stats.peakRssBytes = peakRssBytes();
    report.detail("peak RSS %s (estimated %s)", formatBytes(r.stats.peakRssBytes).c_str(),
                  formatBytes(r.stats.memoryEstimateBytes).c_str());
    if (!a.statsPath.empty())
        writeFileAtomic(a.statsPath, statsJson(r.stats), context.interrupter, &outputs);
    if (context.observer) context.observer->beforeCommit();  // job.h
    outputs.commit();
}

RenderJobResult renderLoaded(const Scene& scene, const RenderJobOptions& options,
                             CacheBackend backend, const JobContext& context,
                             const JobReport& report, Clock::time_point t0) {
    const RenderJobOptions& a = options;
    const bool path = a.render.mode == RenderMode::Path;
    BakeJobOptions bakeOptions = inMemoryBake(a);
    bakeOptions.backend = backend;
    if (a.filter == CacheFilter::Mip && a.cachePath.empty()) {
        // In-memory bake: the levels asked for, else as many as the grid allows.
        const int resolution =
            chooseGrid(scene.bounds(), bakeOptions.voxelize.grid, scene.sourcePath).resolution;
        if (a.mipLevels) validateMipLevels(*a.mipLevels, resolution);
        bakeOptions.voxelize.mipLevels = a.mipLevels.value_or(maxMipLevels(resolution));
    }
    checkOutputsAgainstScene(renderOutputs(a), scene);
    RenderJobResult r;
    r.camera = chooseCamera(a.camera, scene);
    const PinholeCamera camera(r.camera, a.render.width, a.render.height);
    const LightSet lights(scene);
    RenderJobStats& st = r.stats;
    st.backend = backend;
    st.cacheFile = path ? "" : a.cachePath;
    st.memoryLimitBytes = context.memoryLimit;
    // The BVH before the memory estimate: an in-memory bake's pilot photons trace through it.
    const auto tBvh = std::chrono::steady_clock::now();
    const EmbreeScene rt(scene);
    report.stage("bvh", secondsSince(tBvh));
    const auto [stageBytes, what] = renderMemory(a, backend, bakeOptions, scene, rt, lights);
    loadImageSupport(a);
    st.memoryEstimateBytes = checkBudget(context.memoryLimit, stageBytes, what);
    reportMemory(report, st.memoryEstimateBytes, context.memoryLimit, "RSS now + " + what);
    st.seconds.load = secondsSince(t0);
    reportCamera(report, r.camera);
    report.detail(
        "render: mode %s, %dx%d, %d spp (%d shaded), %d gather rays, %d light samples, "
        "path depth %d, seed %llu, cache %s (%s)",
        renderModeName(a.render.mode), a.render.width, a.render.height, a.render.spp,
        shadedSamples(a.render), a.render.gatherRaysOrDefault(), a.render.lightSamplesOrDefault(),
        a.render.maxDepthOrDefault(), (unsigned long long)a.render.seed,
        path                  ? "none (path mode)"
        : a.cachePath.empty() ? "baked in memory"
                              : a.cachePath.c_str(),
        cacheBackendName(backend));
    BakeJobResult bake;
    if (!path) {
        const auto t = std::chrono::steady_clock::now();
        if (!a.cachePath.empty()) {
            bake = loadBake(a.cachePath, backend, &scene, bakeOptions.knnOrDefault(), report);
            checkLit(bake);
            st.cachePoints = bake.map.storedPhotons;
        } else {
            bake.backend = backend;
            if (isPhotonMap(backend))
                bake.map = bakeMap(scene, rt, lights, bakeOptions, context, report, bake.stats);
            else
                bake.cache = std::make_unique<OctreeCache>(
                    bakeOctree(scene, rt, lights, bakeOptions, context, report, bake.stats));
        }
        st.seconds.cache = secondsSince(t);
        report.stage("cache", st.seconds.cache);
        if (!a.cachePath.empty() && isPhotonMap(backend))
            report.notice("loaded %s: %s over %zu points, kd-tree built in %.2fs",
                          a.cachePath.c_str(), cacheBackendName(backend), bake.map.storedPhotons,
                          st.seconds.cache);
    }
    OutputGroup outputs(context.interrupter);
    r.image = renderWith(scene, rt, lights, camera, r.camera, path ? nullptr : &bake, a, context,
                         report, st, outputs);
    finish(r, a, context, report, t0, outputs);
    return r;
}

}  // namespace

RenderJobResult renderJob(const Scene& scene, const RenderJobOptions& options,
                          const JobContext& context) {
    CacheBackend backend = CacheBackend::Octree;
    return runJob(
        context, [&] { backend = checkBeforeLoading(options); },
        [&](Clock::time_point t0, const JobReport& report) {
            return renderLoaded(scene, options, backend, context, report, t0);
        });
}

RenderJobResult renderJob(const std::string& scenePath, const RenderJobOptions& options,
                          const JobContext& context) {
    CacheBackend backend = CacheBackend::Octree;
    return runJob(
        context, [&] { backend = checkBeforeLoading(options); },
        [&](Clock::time_point t0, const JobReport& report) {
            const Scene scene = loadJobScene(scenePath, context, report);
            return renderLoaded(scene, options, backend, context, report, t0);
        });
}

RenderJobResult renderJob(const Scene& scene, const BakeJobResult& bake,
                          const RenderJobOptions& options, const JobContext& context) {
    auto checks = [&] {
        validate(options);
        if (options.knn) throw UsageError(VDB_OPT("knn") ": the bake is given already");
        if (options.bake) throw UsageError(VDB_OPT("bake") ": the bake is given already");
        // The bake must light this scene (a cache read without its scene is checked here).
        if (bake.sceneHash)
            checkBakeMatchesScene(
                bake.stats.output.empty() ? std::string("the bake") : bake.stats.output,
                bake.sceneHash, scene);
        if (options.render.mode == RenderMode::Path)
            throw UsageError(VDB_OPT("cache") ": path mode does not read a cache");
        checkLit(bake);
        for (const auto& o : options.outputs) checkWritable(o, VDB_OPT("output"));
        if (!options.statsPath.empty()) checkWritable(options.statsPath, VDB_OPT("stats"));
        checkDistinctOutputs(renderOutputs(options));
        checkOutputsAgainstScene(renderOutputs(options), scene);
        if (options.filter != CacheFilter::Nearest && isPhotonMap(bake.backend))
            throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(options.filter) +
                             ": applies to the octree backend only, not " +
                             cacheBackendName(bake.backend));
        if (options.filter == CacheFilter::Mip && bake.cache && bake.cache->mipLevelCount() == 0)
            throw UsageError(
                VDB_OPT("filter") " mip: the bake has no MIP levels (bake it with " VDB_OPT(
                    "mip_levels") " K)");
    };
    return runJob(context, checks, [&](Clock::time_point t0, const JobReport& report) {
        RenderJobResult r;
        r.camera = chooseCamera(options.camera, scene);
        const PinholeCamera camera(r.camera, options.render.width, options.render.height);
        const LightSet lights(scene);
        r.stats.backend = bake.backend;
        r.stats.memoryLimitBytes = context.memoryLimit;
        const uint64_t image = imageBytes(options.render.width, options.render.height);
        const uint64_t bvh = scene.triangleCount() * kBytesPerTriangle;
        // The query tables the render builds for the cache in memory (a cache file's are in
        // estimateCacheLoadMemory).
        const bool mips = options.filter == CacheFilter::Mip;
        const OctreeCache* cache =
            options.render.mode == RenderMode::Path ? nullptr : bake.cache.get();
        const uint64_t tables = cache ? queryTableBytes(*cache, mips) : 0;
        loadImageSupport(options);
        r.stats.memoryEstimateBytes =
            checkBudget(context.memoryLimit, bvh + bakedRenderBytes(cache, mips, image),
                        "image " + formatBytes(image) + ", BVH " + formatBytes(bvh) +
                            ", query tables " + formatBytes(tables));
        const auto tBvh = std::chrono::steady_clock::now();
        const EmbreeScene rt(scene);
        report.stage("bvh", secondsSince(tBvh));
        r.stats.seconds.load = secondsSince(t0);
        reportCamera(report, r.camera);
        const bool path = options.render.mode == RenderMode::Path;
        OutputGroup outputs(context.interrupter);
        r.image = renderWith(scene, rt, lights, camera, r.camera, path ? nullptr : &bake, options,
                             context, report, r.stats, outputs);
        finish(r, options, context, report, t0, outputs);
        return r;
    });
}

}  // namespace vdb_bake
