#include "vdb_bake/pipeline/export_job.h"

#include <algorithm>
#include <filesystem>

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/pipeline/load_bake_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/export/nanovdb_export.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {

namespace {

struct FormatName {
    ExportFormat format;
    const char* extension;
    const char* what;
    bool needsScene;
};
constexpr FormatName kFormats[] = {
    {ExportFormat::Glb, ".glb", "binary glTF: the meshes with the baked light", true},
    {ExportFormat::NanoVdb, ".nvdb",
     "NanoVDB grids of the cache and its display grids, for GPU renderers", false},
    {ExportFormat::Usda, ".usda",
     "a USD stage: the meshes with the baked light and a volume of the bake's grids", true},
};

const FormatName& formatName(ExportFormat f) {
    for (const FormatName& n : kFormats)
        if (n.format == f) return n;
    return kFormats[0];
}

std::string knownExtensions() {
    std::string s;
    for (const FormatName& n : kFormats) {
        if (!s.empty()) s += ", ";
        s += std::string(n.extension) + " (" + n.what + ")";
    }
    return s;
}

}  // namespace

namespace {

void checkFilter(std::optional<CacheFilter> filter, CacheBackend backend) {
    if (filter && *filter != CacheFilter::Nearest && *filter != CacheFilter::Trilinear)
        throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(*filter) +
                         ": an export reads the cache nearest or trilinear");
    if (filter && *filter != CacheFilter::Nearest && isPhotonMap(backend))
        throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(*filter) +
                         ": applies to the octree backend only, not " + cacheBackendName(backend));
}

// lightMeshJob's work, inside a running job.
LitMesh lightBakedMesh(const BakeJobResult& bake, const std::vector<glm::vec3>& positions,
                       const std::vector<std::array<uint32_t, 3>>& triangles,
                       MeshLightOptions options, std::optional<CacheFilter> filter,
                       MeshLightStats* stats, const JobContext& context,
                       const detail::JobReport& report) {
    const CacheFilter f =
        filter.value_or(isPhotonMap(bake.backend) ? CacheFilter::Nearest : CacheFilter::Trilinear);
    const std::unique_ptr<IrradianceSource> source = bake.source(f);
    if (bake.cache) options.minEdge = float(bake.cache->voxelSize());
    detail::ProgressScope progress(report, "light", uint64_t(options.maxTrianglesOrDefault()));
    LitMesh mesh = lightMesh(positions, triangles, *source, options, stats, context.interrupter,
                             progress.fn());
    progress.finish();
    return mesh;
}

// The USD stage of the lit mesh: per output triangle its source's material, per corner the
// source's UVs at its barycentric coordinates and the light.
void writeUsd(const Scene& scene, const LitMesh& mesh, const ExportJobOptions& o,
              ExportJobStats& st, const JobContext& context, const detail::JobReport& report,
              OutputGroup& group) {
    const UsdVolumeSource volume = usdVolumeOfBake(o.bake);
    std::vector<uint32_t> material(mesh.triangleCount());
    std::vector<glm::vec2> uv;
    for (size_t t = 0; t < mesh.triangleCount(); ++t)
        material[t] = scene.triangleMaterial[mesh.parent[t]];
    if (!scene.triangleUV.empty()) {
        uv.resize(3 * mesh.triangleCount());
        for (size_t t = 0; t < mesh.triangleCount(); ++t) {
            const auto& p = scene.triangleUV[mesh.parent[t]];
            for (int k = 0; k < 3; ++k) {
                const glm::vec3& b = mesh.barycentric[3 * t + k];
                uv[3 * t + k] = b.x * p[0] + b.y * p[1] + b.z * p[2];
            }
        }
    }
    UsdMeshArrays arrays;
    arrays.positions = mesh.positions;
    arrays.triangles = mesh.triangles;
    arrays.triangleMaterial = material;
    arrays.cornerUV = uv;
    arrays.cornerLight = mesh.light;
    UsdExportOptions options;
    options.metersPerUnit = scene.metersPerUnit;
    options.sceneFile = o.scene;
    st.usd = writeUsdStage(o.output, arrays, scene.materials, volume, options, context.interrupter,
                           &group);
    for (const std::string& note : st.usd.notes) report.warning("export: " + note);
    st.bytes = st.usd.bytes;
}

// The stats (with --stats, in the job's output group), the commit and the last stages.
void finishExport(const ExportJobOptions& o, ExportJobStats& st, const JobContext& context,
                  const detail::JobReport& report, std::chrono::steady_clock::time_point t0,
                  std::chrono::steady_clock::time_point tWrite, OutputGroup& group) {
    using namespace detail;
    st.threads = jobThreads();
    st.peakRssBytes = peakRssBytes();
    st.writeSeconds = secondsSince(tWrite);
    st.totalSeconds = secondsSince(t0);
    if (!o.statsPath.empty())
        writeFileAtomic(o.statsPath, statsJson(st), context.interrupter, &group);
    if (context.observer) context.observer->beforeCommit();  // job.h
    group.commit();
    report.stage("write", st.writeSeconds);
    report.stage("total", st.totalSeconds);
}

// The octree cache as NanoVDB grids (export/nanovdb_export.h), with the file's own display
// grids; checked against the scene when one is given.
void exportNanoVdb(const ExportJobOptions& o, ExportJobStats& st, const JobContext& context,
                   const detail::JobReport& report, std::chrono::steady_clock::time_point t0) {
    using namespace detail;
    BakeJobResult bake;
    if (o.scene.empty()) {
        bake = loadCacheJob(o.bake, context);  // refuses a kd-tree bake, naming the file
    } else {
        const Scene scene = loadJobScene(o.scene, context, report);
        checkOutputsAgainstScene({{o.output, VDB_OPT("output")}, {o.statsPath, VDB_OPT("stats")}},
                                 scene);
        bake = loadBakeJob(o.bake, scene, kDefaultKnn, context);
    }
    if (!bake.cache)
        throw UsageError(o.bake + ": a " + cacheBackendName(bake.backend) +
                         " photon map has no octree to export as NanoVDB (bake it with the "
                         "octree backend)");
    checkLit(bake);
    const DisplayGrids display = readDisplayGrids(o.bake);
    st.loadSeconds = secondsSince(t0);
    report.stage("load", st.loadSeconds);
    const auto tWrite = std::chrono::steady_clock::now();
    OutputGroup group(context.interrupter);
    NanoVdbExportOptions n;
    n.displayGrids = &display;
    n.interrupter = context.interrupter;
    n.group = &group;
    st.nanovdb = writeNanoVdb(*bake.cache, o.output, n);
    st.bytes = st.nanovdb.bytes;
    finishExport(o, st, context, report, t0, tWrite, group);
}

}  // namespace

ExportFormat exportFormatOf(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    for (const FormatName& n : kFormats)
        if (ext == n.extension) return n.format;
    if (ext == ".gltf")
        throw UsageError(VDB_OPT("output") " " + path +
                         ": write binary glTF (.glb), one self-contained file");
    throw UsageError(VDB_OPT("output") " " + path + ": no export format ends in '" + ext +
                     "'; known: " + knownExtensions());
}

void validate(const ExportJobOptions& o) {
    if (o.bake.empty()) throw UsageError("bake: a baked .vdb file is needed");
    if (o.output.empty()) throw UsageError(VDB_OPT("output") ": an output file is needed");
    const ExportFormat format = exportFormatOf(o.output);
    if (formatName(format).needsScene && o.scene.empty())
        throw UsageError(std::string("scene: ") + formatName(format).extension +
                         " exports the scene's meshes: give the scene the bake lights");
    checkFilter(o.filter, CacheBackend::Octree);
    validate(o.light);
    if (o.knn && *o.knn < 1) throw UsageError(VDB_OPT("knn") ": must be >= 1");
    validate(o.lightmap);
    if (o.lightmap.size && !o.lightmaps)
        throw UsageError(VDB_OPT("lightmap_size") ": contradicts " VDB_OPT("no_lightmap"));
    if (format != ExportFormat::Glb && (o.lightmap.size || !o.lightmaps))
        throw UsageError(
            std::string(o.lightmap.size ? VDB_OPT("lightmap_size") : VDB_OPT("no_lightmap")) +
            ": applies to the glTF export (.glb), not " + formatName(format).extension);
    if (!formatName(format).needsScene) {
        // The NanoVDB grids are the cache itself: nothing is looked up or refined.
        const char* given = o.light.tolerance      ? VDB_OPT("tolerance")
                            : o.light.maxTriangles ? VDB_OPT("max_triangles")
                            : !o.light.refine      ? VDB_OPT("no_refine")
                            : o.filter             ? VDB_OPT("filter")
                            : o.knn                ? VDB_OPT("knn")
                                                   : nullptr;
        if (given)
            throw UsageError(std::string(given) +
                             ": applies to the mesh exports (.glb, .usda), "
                             "not " +
                             formatName(format).extension);
    }
    checkNotOverwriting(o.output, VDB_OPT("output"), o.bake, "the bake");
    if (!o.statsPath.empty()) {
        checkNotOverwriting(o.statsPath, VDB_OPT("stats"), o.bake, "the bake");
        detail::checkDistinctOutputs(
            {{o.output, VDB_OPT("output")}, {o.statsPath, VDB_OPT("stats")}});
    }
}

LitMesh lightMeshJob(const BakeJobResult& bake, const std::vector<glm::vec3>& positions,
                     const std::vector<std::array<uint32_t, 3>>& triangles,
                     const MeshLightOptions& options, std::optional<CacheFilter> filter,
                     MeshLightStats* stats, const JobContext& context) {
    using namespace detail;
    return runJob(
        context,
        [&] {
            validate(options);
            checkFilter(filter, bake.backend);
            checkLit(bake);
        },
        [&](std::chrono::steady_clock::time_point t0, const JobReport& report) {
            LitMesh mesh =
                lightBakedMesh(bake, positions, triangles, options, filter, stats, context, report);
            report.stage("total", secondsSince(t0));
            return mesh;
        });
}

ExportJobResult exportJob(const ExportJobOptions& o, const JobContext& context) {
    using namespace detail;
    return runJob(
        context,
        [&] {
            validate(o);
            if (context.memoryLimit)
                throw UsageError(VDB_OPT(
                    "memory_limit") ": the export has no memory estimate "
                                    "to check a limit against");
            checkWritable(o.output, VDB_OPT("output"));
            if (!o.statsPath.empty()) checkWritable(o.statsPath, VDB_OPT("stats"));
        },
        [&](std::chrono::steady_clock::time_point t0, const JobReport& report) {
            ExportJobResult r;
            ExportJobStats& st = r.stats;
            st.format = exportFormatOf(o.output);
            st.bake = o.bake;
            st.scene = o.scene;
            st.output = o.output;
            st.tolerance = o.light.toleranceOrDefault();
            st.maxTriangles = o.light.maxTrianglesOrDefault();
            st.refine = o.light.refine;
            st.lightmaps = o.lightmaps;
            st.lightmapSize = o.lightmap.size.value_or(0);
            if (st.format == ExportFormat::NanoVdb) {
                exportNanoVdb(o, st, context, report, t0);
                return r;
            }
            const Scene scene = loadJobScene(o.scene, context, report);
            checkOutputsAgainstScene(
                {{o.output, VDB_OPT("output")}, {o.statsPath, VDB_OPT("stats")}}, scene);
            const BakeJobResult bake =
                loadBakeJob(o.bake, scene, o.knn.value_or(kDefaultKnn), context);
            checkLit(bake);
            checkFilter(o.filter, bake.backend);
            if (o.knn && !isPhotonMap(bake.backend))
                throw UsageError(VDB_OPT("knn") ": applies to the kd-tree backends, not " +
                                 std::string(cacheBackendName(bake.backend)) + " (" + o.bake + ")");
            st.loadSeconds = secondsSince(t0);
            report.stage("load", st.loadSeconds);

            const auto tLight = std::chrono::steady_clock::now();
            st.filter = o.filter.value_or(isPhotonMap(bake.backend) ? CacheFilter::Nearest
                                                                    : CacheFilter::Trilinear);
            // .glb: the lightmapped objects' triangles are drawn into lightmaps, the others
            // refined and vertex-coloured (their parents renumbered to scene triangles).
            const bool lightmaps = st.format == ExportFormat::Glb && o.lightmaps &&
                                   !scene.triangleLightmapObject.empty();
            std::vector<uint32_t> coloured;
            std::vector<std::array<uint32_t, 3>> colouredTriangles;
            if (lightmaps)
                for (size_t t = 0; t < scene.triangles.size(); ++t)
                    if (!isLightmapped(scene, t)) {
                        coloured.push_back(uint32_t(t));
                        colouredTriangles.push_back(scene.triangles[t]);
                    }
            LitMesh mesh = lightBakedMesh(bake, scene.positions,
                                          lightmaps ? colouredTriangles : scene.triangles, o.light,
                                          o.filter, &st.light, context, report);
            if (lightmaps)
                for (uint32_t& p : mesh.parent) p = coloured[p];
            std::vector<Lightmap> maps;
            if (lightmaps) {
                const std::unique_ptr<IrradianceSource> source = bake.source(st.filter);
                const glm::dvec3 extent = scene.bounds().extent();
                const float voxel = bake.cache
                                        ? float(bake.cache->voxelSize())
                                        : float(std::max(extent.x, std::max(extent.y, extent.z)) /
                                                kDefaultResolution);
                maps = bakeLightmaps(scene, *source, voxel, o.lightmap, &st.lightmap,
                                     context.interrupter);
                report.detail(
                    "lightmap: %zu objects, %zu triangles, %zu chart texels, largest "
                    "%d texels per side, %zu lookups",
                    st.lightmap.objects, st.lightmap.triangles, st.lightmap.chartTexels,
                    st.lightmap.largestSize, st.lightmap.lookups);
                if (st.lightmap.sizeCapped)
                    report.warning("export: " + std::to_string(st.lightmap.sizeCapped) +
                                   " lightmap(s) stopped at " +
                                   std::to_string(LightmapOptions::kMaxAutoSize) +
                                   " texels per side, coarser than half a voxel (set " VDB_OPT(
                                       "lightmap_size") ")");
            }
            st.lightSeconds = secondsSince(tLight);
            report.stage("light", st.lightSeconds);
            report.detail(
                "light: %zu triangles refined to %zu in %d rounds, %zu lookups, worst "
                "error left %.3g%s",
                st.light.inputTriangles, st.light.outputTriangles, st.light.rounds,
                st.light.lookups, st.light.worstError,
                st.light.capped ? " (stopped at " VDB_OPT("max_triangles") ")" : "");
            if (st.light.capped)
                report.warning("export: refinement stopped at " VDB_OPT("max_triangles") " " +
                               std::to_string(o.light.maxTrianglesOrDefault()) +
                               " with edges left above " VDB_OPT("tolerance"));

            const auto tWrite = std::chrono::steady_clock::now();
            OutputGroup group(context.interrupter);
            if (st.format == ExportFormat::Glb) {
                writeGlb(scene, mesh, maps, o.output, &st.gltf, context.interrupter, &group);
                for (const std::string& w : st.gltf.warnings) report.warning("export: " + w);
                st.bytes = st.gltf.bytes;
            } else {
                writeUsd(scene, mesh, o, st, context, report, group);
            }
            finishExport(o, st, context, report, t0, tWrite, group);
            return r;
        });
}

}  // namespace vdb_bake
