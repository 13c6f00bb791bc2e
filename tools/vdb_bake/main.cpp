// vdb_bake command-line tool: binds flags onto the library's option structs, runs one job of
// src/vdb_bake/pipeline/ and prints its summary. No job logic lives here.
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "console_observer.h"
#include "flags.h"
#include "signals.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/export_job.h"
#include "vdb_bake/pipeline/inspect_job.h"
#include "vdb_bake/pipeline/merge_job.h"
#include "vdb_bake/pipeline/render_job.h"
#include "vdb_bake/pipeline/slice_job.h"
#include "vdb_bake/pipeline/voxelize_job.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/decimal.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/version.h"

using namespace vdb_bake;
using namespace vdb_bake::cli;

namespace {

Interrupter gInterrupt;  // fired by SIGINT/SIGTERM (signals.h); constant-initialised

// The handlers go in before main() and before the libraries' static initialisers: from
// .preinit_array, the first code of the executable the dynamic loader runs. So a signal at any
// moment of the run ends it the same way (exit 128 + signal, the message, no file); only one
// during the loader's mapping of the shared libraries, before any of our code, takes the default
// action, and nothing can have been written then.
void installEarlyInterruptHandlers(int, char**, char**) { cli::installInterruptHandlers(gInterrupt); }
__attribute__((section(".preinit_array"), used)) void (*const kEarlyHandlers)(int, char**, char**) =
    &installEarlyInterruptHandlers;

// ---- the flags shared by the subcommands ----

// A flag bound to an optional field of an option struct: set when the flag is given.
template <typename T>
CLI::Option* addOptional(CLI::App* c, const std::string& name, std::optional<T>& field,
                         const std::string& help) {
    return c->add_option_function<T>(name, [&field](const T& v) { field = v; }, help);
}

struct CommonFlags {
    JobContext context;
    bool quiet = false, verbose = false;
    std::string memoryLimit;  ///< --memory-limit text; empty = no limit
    Verbosity verbosity() const {
        return verbose ? Verbosity::Verbose : quiet ? Verbosity::Quiet : Verbosity::Normal;
    }
};

void addVerbosityFlags(CLI::App* c, CommonFlags& f) {
    auto* q = c->add_flag("--quiet", f.quiet, "Print nothing on success");
    c->add_flag("--verbose", f.verbose,
                "Also print (to stderr) resolved settings, threads, memory estimate and stage times")
        ->excludes(q);
}

void addRunFlags(CLI::App* c, CommonFlags& f) {
    c->add_option("--threads", f.context.threads, "Worker threads (0 = all cores)")
        ->capture_default_str();
    c->add_option("--memory-limit", f.memoryLimit,
                  "Refuse to start when the estimated peak memory exceeds SIZE (e.g. 512M, 4G)");
    addVerbosityFlags(c, f);
}

// The context of a run: the flags' thread count and memory limit, the console, the interrupter.
JobContext runContext(CommonFlags& f, JobObserver& observer, const std::string& commandLine) {
    JobContext c = f.context;
    c.observer = &observer;
    c.interrupter = &gInterrupt;
    c.commandLine = commandLine;
    c.memoryLimit = f.memoryLimit.empty() ? 0 : parseByteSize(f.memoryLimit, "--memory-limit");
    return c;
}

struct GridFlags {
    CLI::Option *voxelSize = nullptr, *resolution = nullptr, *mipLevels = nullptr;
    CLI::Option *gridStyle = nullptr, *half = nullptr;
};

GridFlags addGridOptions(CLI::App* c, VoxelizeJobOptions& v, const char* prefix = "") {
    GridFlags g;
    const std::string p = prefix;
    // voxel_size excludes resolution: the library's rule (voxelize/voxelize.h validate).
    g.voxelSize = c->add_option_function<double>(
                       "--voxel-size", [&v](double x) { v.grid.voxelSize = x; },
                       p + "Voxel side, world units (default: from --resolution)");
    g.resolution = c->add_option_function<int>(
                        "--resolution", [&v](int n) { v.grid.resolution = n; },
                        p + "Voxels along the longest bbox axis")
                       ->default_str(std::to_string(kDefaultResolution));
    return g;
}

void addMipOption(CLI::App* c, VoxelizeJobOptions& v, GridFlags& g) {
    g.mipLevels = c->add_option_function<int>(
                       "--mip-levels", [&v](int k) { v.mipLevels = k; },
                       "Also write K coarser MIP levels (voxels 2^1 ... 2^K wide) for render --filter mip")
                      ->default_str("0");
}

void addCacheWriteOptions(CLI::App* c, VoxelizeJobOptions& v, GridFlags& g) {
    g.gridStyle = c->add_option_function<std::string>(
                       "--grid-style", [&v](const std::string& s) { v.file.gridStyle = parseGridStyle(s); },
                       "Display colour grid name: blender (`color`) | houdini (`Cd`)")
                      ->check(choice(enumNames(kGridStyleNames), [](const std::string& s) { parseGridStyle(s); }))
                      ->default_str(gridStyleName(GridStyle::Blender));
    g.half = c->add_flag("--half", v.file.half, "Store float and vec3 grids as half (except the weights)");
}

// ---- voxelize ----

struct VoxelizeCommand {
    std::string scene;
    VoxelizeJobOptions options;
    CommonFlags flags;
};

int runVoxelize(VoxelizeCommand& cmd, const std::string& commandLine) {
    ConsoleObserver console(cmd.flags.verbosity());
    const VoxelizeJobResult r = voxelizeJob(cmd.scene, cmd.options, runContext(cmd.flags, console, commandLine));
    if (console.quiet()) return 0;
    const VoxelizeJobStats& s = r.stats;
    std::printf("voxelized %s: %zu triangles", cmd.scene.c_str(), s.triangles);
    if (s.degenerateSkipped) std::printf(" (%zu degenerate skipped)", s.degenerateSkipped);
    std::printf("\n  voxel size %.6g world units, resolution %d\n", s.voxelSize, s.resolution);
    std::printf("  %zu voxels, %zu clusters, %zu exact tests, %.3f s, peak RSS %.1f MiB\n",
                s.voxelize.voxels, s.voxelize.clusters, s.voxelize.candidates, s.voxelize.seconds,
                s.peakRssBytes / 1048576.0);
    if (s.mipLevels)
        std::printf("  %d MIP levels (voxel %.4g ... %.4g world units)\n", s.mipLevels,
                    s.mipVoxelMin, s.mipVoxelMax);
    std::printf("  wrote %s\n", cmd.options.output.c_str());
    return 0;
}

// ---- bake ----

struct BakeCommand {
    std::string scene;
    BakeJobOptions options;
    CommonFlags flags;
    GridFlags grid;
    double photons = double(PhotonOptions{}.photons);  ///< --photons as typed (1e7 notation)
    std::string shardIndex, photonRange;  ///< --shard-index I/K, --photon-range START:COUNT
};

std::vector<CLI::Option*> addPhotonOptions(CLI::App* c, BakeJobOptions& o, double& photons,
                                           const char* prefix = "") {
    const std::string p = prefix;
    return {c->add_option("--photons", photons, p + "Photons to emit (1e7 notation accepted)")->capture_default_str(),
            c->add_option("--radius", o.photons.radius,
                          p + "Photon footprint radius, world units (default: automatic, ~50 photons per kernel)")
                ->check(positive()),
            c->add_option("--max-depth", o.photons.maxDepth, p + "Cap on bounces per photon")->capture_default_str(),
            c->add_option("--target-error", o.photons.targetError,
                          p + "Trace photons in doubling rounds until the estimated relative RMS "
                              "noise of the cache is <= this, --photons at most (octree)")
                ->check(relativeError())};
}

int runBake(BakeCommand& cmd, const std::string& commandLine) {
    BakeJobOptions& o = cmd.options;
    // The command writes a file (a bake in memory is the library's and Python's).
    if (o.voxelize.output.empty() && o.shardPath.empty())
        throw UsageError("-o: required (the baked .vdb; or --shard OUT.vdbshard for one shard of "
                         "a split bake)");
    o.photons.photons = photonCount(cmd.photons);
    validate(o);
    if (!o.shardPath.empty() || !cmd.shardIndex.empty() || !cmd.photonRange.empty()) {
        const PhotonRange range = resolveShardRange(cmd.shardIndex, cmd.photonRange, o.shardPath,
                                                    o.photons.photons);
        o.photons.first = range.first;
        o.photons.last = range.last;
        validate(o);
    }
    ConsoleObserver console(cmd.flags.verbosity());
    const BakeJobResult r = bakeJob(cmd.scene, o, runContext(cmd.flags, console, commandLine));
    if (console.quiet()) return 0;
    const BakeJobStats& s = r.stats;
    if (!s.shard.empty()) {
        std::printf("  %llu photons [%llu, %llu) of %llu, %llu hits splatted, %.3g photons/s\n",
                    (unsigned long long)s.photons.emitted, (unsigned long long)s.shardFirst,
                    (unsigned long long)s.shardLast, (unsigned long long)o.photons.photons,
                    (unsigned long long)s.photons.hits, s.photonsPerSecond());
        std::printf("  time: load %.2fs, voxelize %.2fs, bvh %.2fs, trace+splat %.2fs, write %.2fs, "
                    "total %.2fs\n", s.seconds.load, s.seconds.voxelize, s.seconds.bvh,
                    s.seconds.trace, s.seconds.write, s.seconds.total);
        std::printf("  wrote %s (%.1f MiB)\n", s.shard.c_str(), s.shardBytes / 1048576.0);
        return 0;
    }
    if (isPhotonMap(s.backend)) {
        std::printf("  time: load %.2fs, bvh %.2fs, trace %.2fs, build %.2fs, precompute %.2fs, "
                    "write %.2fs, total %.2fs\n", s.seconds.load, s.seconds.bvh, s.seconds.trace,
                    s.seconds.build, s.seconds.precompute, s.seconds.write, s.seconds.total);
        std::printf("  photon map %.1f MiB, peak RSS %.1f MiB\n", s.mapMemoryBytes / 1048576.0,
                    s.peakRssBytes / 1048576.0);
        std::printf("  wrote %s\n", o.voxelize.output.c_str());
        return 0;
    }
    std::printf("  %llu photons, %llu hits splatted (%llu without receiver), %.3g photons/s\n",
                (unsigned long long)s.photons.emitted, (unsigned long long)s.photons.hits,
                (unsigned long long)s.photons.lostHits, s.photonsPerSecond());
    std::printf("  time: load %.2fs, voxelize %.2fs, bvh %.2fs, trace+splat %.2fs, write %.2fs, "
                "total %.2fs\n", s.seconds.load, s.seconds.voxelize, s.seconds.bvh, s.seconds.trace,
                s.seconds.write, s.seconds.total);
    std::printf("  cache %.1f MiB, peak RSS %.1f MiB (estimated %.1f MiB)\n",
                s.cacheMemoryBytes / 1048576.0, s.peakRssBytes / 1048576.0,
                s.memoryEstimateBytes / 1048576.0);
    std::printf("  wrote %s\n", o.voxelize.output.c_str());
    if (s.dumped)
        std::printf("  wrote %s: %llu of %llu photon hits (every %llu%s photon)%s\n",
                    s.dump.file.c_str(), (unsigned long long)s.dump.points,
                    (unsigned long long)s.dump.totalHits, (unsigned long long)s.dump.stride,
                    s.dump.stride == 1 ? "st" : "th",
                    s.dump.truncated ? "; truncated: one photon path exceeds --dump-limit" : "");
    return 0;
}

// ---- merge ----

struct MergeCommand {
    MergeJobOptions options;
    CommonFlags flags;
    GridFlags grid;
};

int runMerge(MergeCommand& cmd, const std::string& commandLine) {
    validate(cmd.options);
    ConsoleObserver console(cmd.flags.verbosity());
    const MergeJobResult r = mergeJob(cmd.options, runContext(cmd.flags, console, commandLine));
    if (console.quiet()) return 0;
    const MergeJobStats& s = r.stats;
    std::string ranges;
    for (const PhotonRange& x : s.ranges) ranges += (ranges.empty() ? "" : " ") + formatRange(x);
    std::printf("  %zu shards, %llu of %llu photons: %s\n", s.shards,
                (unsigned long long)s.photonsMerged, (unsigned long long)s.photons, ranges.c_str());
    std::printf("  time: load %.2fs, voxelize %.2fs, read+add %.2fs (%.1f MiB of shards), mip %.2fs, "
                "write %.2fs, total %.2fs\n", s.seconds.load, s.seconds.voxelize, s.seconds.read,
                s.shardBytes / 1048576.0, s.seconds.mip, s.seconds.write, s.seconds.total);
    std::printf("  peak RSS %.1f MiB (estimated %.1f MiB)\n", s.peakRssBytes / 1048576.0,
                s.memoryEstimateBytes / 1048576.0);
    std::printf("  wrote %s\n", cmd.options.output.c_str());
    return 0;
}

// ---- export ----

std::string shortNumber(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

struct ExportCommand {
    ExportJobOptions options;
    CommonFlags flags;
};

int runExport(ExportCommand& cmd, const std::string& commandLine) {
    validate(cmd.options);
    ConsoleObserver console(cmd.flags.verbosity());
    const ExportJobResult r = exportJob(cmd.options, runContext(cmd.flags, console, commandLine));
    if (console.quiet()) return 0;
    const ExportJobStats& s = r.stats;
    if (s.format == ExportFormat::NanoVdb) {
        std::printf("  NanoVDB: %u grids (%u cluster layers, %u split groups), %llu voxels\n",
                    s.nanovdb.grids, s.nanovdb.layers, s.nanovdb.splitGroups,
                    (unsigned long long)s.nanovdb.voxels);
        std::printf("  time: load %.2fs, write %.2fs, total %.2fs\n", s.loadSeconds,
                    s.writeSeconds, s.totalSeconds);
        std::printf("  wrote %s (%.1f MiB)\n", cmd.options.output.c_str(), s.bytes / 1048576.0);
        return 0;
    }
    std::printf("  light: %zu triangles -> %zu (tolerance %s, %d rounds, worst error left %.3g%s)\n",
                s.light.inputTriangles, s.light.outputTriangles,
                shortNumber(cmd.options.light.toleranceOrDefault()).c_str(), s.light.rounds,
                s.light.worstError, s.light.capped ? ", capped by --max-triangles" : "");
    if (s.format == ExportFormat::Glb && s.lightmap.objects)
        std::printf("  lightmaps: %zu objects, %zu triangles, %zu chart texels, largest %d x %d\n",
                    s.lightmap.objects, s.lightmap.triangles, s.lightmap.chartTexels,
                    s.lightmap.largestSize, s.lightmap.largestSize);
    if (s.format == ExportFormat::Glb)
        std::printf("  glTF: %zu primitives, %zu vertices, %zu textures\n", s.gltf.primitives,
                    s.gltf.vertices, s.gltf.textures);
    else
        std::printf("  USD: %zu points, %zu triangles, %zu materials, %zu textures, %zu fields\n",
                    s.usd.points, s.usd.triangles, s.usd.materials, s.usd.textures, s.usd.fields);
    std::printf("  time: load %.2fs, light %.2fs, write %.2fs, total %.2fs\n", s.loadSeconds,
                s.lightSeconds, s.writeSeconds, s.totalSeconds);
    std::printf("  wrote %s (%.1f MiB)\n", cmd.options.output.c_str(), s.bytes / 1048576.0);
    return 0;
}

// ---- render ----

struct RenderCommand {
    std::string scene;
    RenderJobOptions options;
    CommonFlags flags;
    GridFlags grid;
    BakeJobOptions bake;  ///< the in-memory bake's flags, RenderJobOptions::bake when one is given
    double photons = double(PhotonOptions{}.photons);
    std::string eye, target, up;
    std::vector<CLI::Option*> bakeFlags;  ///< the in-memory bake's flags
};

int runRender(RenderCommand& cmd, const std::string& commandLine) {
    RenderJobOptions& o = cmd.options;
    if (!cmd.eye.empty()) o.camera.eye = vec3Flag(cmd.eye, "--eye");
    if (!cmd.target.empty()) o.camera.target = vec3Flag(cmd.target, "--target");
    if (!cmd.up.empty()) o.camera.up = vec3Flag(cmd.up, "--up");
    std::string bakeFlags;
    for (const CLI::Option* f : cmd.bakeFlags)
        if (f->count()) bakeFlags += (bakeFlags.empty() ? "" : "/") + f->get_name();
    if (!bakeFlags.empty()) {
        setInMemoryBakeFlags(bakeFlags);  // how the library's "bake" option is named
        cmd.bake.photons.photons = photonCount(cmd.photons);
        o.bake = cmd.bake;
    }
    ConsoleObserver console(cmd.flags.verbosity());
    const RenderJobResult r = renderJob(cmd.scene, o, runContext(cmd.flags, console, commandLine));
    if (console.quiet()) return 0;
    const RenderJobStats& s = r.stats;
    const RenderStats& rs = s.render;
    std::printf("  rays: %llu primary, %llu shadow, %llu gather, %llu path; %.3g rays/s\n",
                (unsigned long long)rs.primaryRays, (unsigned long long)rs.shadowRays,
                (unsigned long long)rs.gatherRays, (unsigned long long)rs.pathRays, s.raysPerSecond());
    if (rs.cacheQueries && s.mode == RenderMode::Gather)
        std::printf("  cache queries: %llu, %.3fs summed over threads (%.1f%% of render time)\n",
                    (unsigned long long)rs.cacheQueries, rs.cacheQuerySeconds,
                    100.0 * s.cacheQueryShare());
    else if (rs.cacheQueries)
        std::printf("  cache queries: %llu (timed in gather mode only)\n",
                    (unsigned long long)rs.cacheQueries);
    if (rs.mipLookups)
        std::printf("  MIP lookups: %llu, mean level %.2f of %d (--mip-bias shifts it)\n",
                    (unsigned long long)rs.mipLookups, rs.mipLevelMean(), s.mipLevels);
    std::printf("  time: load %.2fs, cache %.2fs, render %.2fs, write %.2fs, total %.2fs\n",
                s.seconds.load, s.seconds.cache, s.seconds.render, s.seconds.write, s.seconds.total);
    std::printf("  peak RSS %.1f MiB (estimated %.1f MiB)\n", s.peakRssBytes / 1048576.0,
                s.memoryEstimateBytes / 1048576.0);
    for (const auto& out : o.outputs) std::printf("  wrote %s\n", out.c_str());
    return 0;
}

// ---- inspect ----

struct InspectCommand {
    std::string path;
    bool json = false;
    CommonFlags flags;
    std::string slice;
    SliceJobOptions options;
    std::string component = "auto";
    std::string range;
};

int runInspect(InspectCommand& cmd) {
    ConsoleObserver console(cmd.flags.verbosity());
    JobContext context;
    context.observer = &console;
    context.interrupter = &gInterrupt;
    if (cmd.slice.empty()) {
        if (!cmd.options.output.empty()) throw UsageError("-o: inspect writes an image only with --slice");
        const FileReport r = inspectJob(cmd.path, context);
        if (!console.quiet())
            std::fputs((cmd.json ? formatReportJson(r) : formatReportText(r)).c_str(), stdout);
        return 0;
    }
    SliceJobOptions& o = cmd.options;
    if (o.output.empty()) throw UsageError("--slice: needs -o FILE (.png or .exr)");
    o.request.plane = parseSlicePlane(cmd.slice);
    o.request.component = parseSliceComponent(cmd.component);
    if (!cmd.range.empty()) {
        const std::vector<double> r = parseDecimalList(cmd.range, 2, "--range", "MIN,MAX");
        o.style.haveRange = true;
        o.style.rangeMin = r[0];
        o.style.rangeMax = r[1];
    }
    validate(o);
    const SliceJobResult r = sliceJob(cmd.path, o, context);
    if (console.quiet()) return 0;
    const SliceSummary summary = sliceSummary(r, o, cmd.path);
    std::fputs((cmd.json ? sliceSummaryJson(summary) : sliceSummaryText(summary)).c_str(), stdout);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // Stages that cannot poll the interrupter still stop within a second (signals.h).
    cli::startInterruptWatchdog(0.8, removePendingTempFiles);
    CLI::App app{"vdb_bake: diffuse global illumination baked into sparse OpenVDB octree textures"};
    app.set_version_flag("--version", std::string("vdb_bake ") + kVersion);
    app.require_subcommand(1);
    const std::vector<std::string> backends = enumNames(kCacheBackendNames);
    const auto checkBackend = choice(backends, [](const std::string& s) { parseCacheBackend(s); });

    VoxelizeCommand vox;
    auto* cVox = app.add_subcommand("voxelize", "Voxelize a scene into an (unlit) cache .vdb");
    cVox->add_option("scene", vox.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    cVox->add_option("-o,--output", vox.options.output, "Output .vdb")->required();
    cVox->add_option("--stats", vox.options.statsPath, "Write statistics as JSON to this file");
    GridFlags voxGrid = addGridOptions(cVox, vox.options);
    addRunFlags(cVox, vox.flags);
    addMipOption(cVox, vox.options, voxGrid);
    addCacheWriteOptions(cVox, vox.options, voxGrid);

    BakeCommand bake;
    BakeJobOptions& bo = bake.options;
    auto* cBake = app.add_subcommand("bake", "Trace photons and splat them into the cache .vdb");
    cBake->add_option("scene", bake.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    cBake->add_option("-o,--output", bo.voxelize.output, "Output .vdb (required unless --shard)");
    bake.grid = addGridOptions(cBake, bo.voxelize);
    addRunFlags(cBake, bake.flags);
    addMipOption(cBake, bo.voxelize, bake.grid);
    addCacheWriteOptions(cBake, bo.voxelize, bake.grid);
    addPhotonOptions(cBake, bo, bake.photons);
    cBake->add_option("--seed", bo.photons.seed, "Random seed")->capture_default_str()->check(notNegative());
    cBake->add_option_function<std::string>(
             "--accumulator", [&bo](const std::string& s) { bo.photons.accumulator = parseAccumulatorMode(s); },
             "Octree photon sums: a copy per thread (fastest), one shared copy (the same bits, for caches too "
             "large for a copy per thread), or auto (shared when the copies would not fit a quarter of "
             "the machine's memory or --memory-limit)")
        ->check(choice(enumNames(kAccumulatorModeNames), [](const std::string& s) { parseAccumulatorMode(s); }))
        ->default_str(accumulatorModeName(AccumulatorMode::Auto));
    cBake->add_option("--stats", bo.statsPath, "Write statistics as JSON to this file");
    cBake->add_option_function<std::string>(
             "--cache-backend", [&bo](const std::string& s) { bo.backend = parseCacheBackend(s); },
             "Cache to bake: the octree or a kd-tree baseline (photons as points)")
        ->check(checkBackend)
        ->default_str(cacheBackendName(bo.backend));
    addOptional(cBake, "--knn", bo.knn, "kd-tree backends: photons per k-NN estimate")
        ->default_str(std::to_string(kDefaultKnn));
    cBake->add_option("--dump-photons", bo.dumpPath,
                      "Also write a sample of the photon hits as a PointDataGrid .vdb (P, N, power, bounce)");
    // A count as a number (1e6 notation); its range is the job's (validate).
    cBake->add_option_function<double>(
             "--dump-limit",
             [&bo](double n) {
                 // A whole number a uint64 holds is passed on; anything else becomes 0, which
                 // validate refuses with the range's one text.
                 bo.dumpLimit = n >= 0.0 && n < 1.8e19 && n == std::floor(n) ? uint64_t(n) : 0;
             },
             "Most photon hits in the dump (unbiased sample)")
        ->default_str(std::to_string(kDefaultDumpLimit));
    cBake->add_option("--shard", bo.shardPath,
                      "Write the photon sums of one shard of the bake to OUT.vdbshard instead of "
                      "a .vdb (`vdb_bake merge` joins the shards); needs --shard-index or --photon-range");
    cBake->add_option("--voxels", bo.voxels,
                      "The unlit cache of `vdb_bake voxelize` of this scene: bake into it instead of "
                      "voxelizing (the same bits; its grid unless --resolution/--voxel-size say the same)");
    cBake->add_option("--shard-index", bake.shardIndex,
                      "I/K: with --shard, trace photons [floor(I N/K), floor((I+1) N/K)) of N = --photons");
    cBake->add_option("--photon-range", bake.photonRange,
                      "START:COUNT: with --shard, trace photons [START, START+COUNT) of --photons");

    MergeCommand mrg;
    MergeJobOptions& mo = mrg.options;
    auto* cMerge = app.add_subcommand(
        "merge", "Add the exact photon sums of shards (bake --shard) into a cache .vdb, bit-identical "
                 "to one bake of all photons");
    cMerge->add_option("shards", mo.shards, "Shard files (.vdbshard) covering photons [0, N) of one bake")
        ->required();
    cMerge->add_option("-o,--output", mo.output, "Output .vdb (with --partial: a .vdbshard)")->required();
    cMerge->add_flag("--partial", mo.partial,
                     "Write the sum as a shard again (merge trees); its photon ranges may have gaps");
    cMerge->add_option("--scene", mo.scenePath,
                       "Scene to voxelize again (default: the shards' scene_file, from the current directory)");
    cMerge->add_option("--voxels", mo.voxels,
                       "The unlit cache of `vdb_bake voxelize` of the scene: merge into it instead of "
                       "voxelizing the scene again (checked against the shards' layout)");
    cMerge->add_option("--stats", mo.statsPath, "Write statistics as JSON to this file");
    addOptional(cMerge, "--mip-levels", mo.mipLevels, "Also write K coarser MIP levels (as bake --mip-levels)")
        ->default_str("0");
    {
        mrg.grid.gridStyle = cMerge->add_option_function<std::string>(
                                     "--grid-style", [&mo](const std::string& s) { mo.file.gridStyle = parseGridStyle(s); },
                                     "Display colour grid name: blender (`color`) | houdini (`Cd`)")
                                 ->check(choice(enumNames(kGridStyleNames), [](const std::string& s) { parseGridStyle(s); }))
                                 ->default_str(gridStyleName(GridStyle::Blender));
        mrg.grid.half = cMerge->add_flag("--half", mo.file.half, "Store float and vec3 grids as half (except the weights)");
    }
    addRunFlags(cMerge, mrg.flags);

    RenderCommand ren;
    RenderJobOptions& ro = ren.options;
    auto* cRender = app.add_subcommand("render", "Render an image from a cache (or bake one first)");
    cRender->add_option("scene", ren.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    cRender->add_option("-o,--output", ro.outputs, "Output image(s): .png (sRGB 8-bit), .exr (linear); repeatable")->required();
    cRender->add_option("--cache", ro.cachePath, "Cache .vdb from `bake` (default: bake in memory)");
    cRender->add_option_function<std::string>(
               "--mode", [&ro](const std::string& s) { ro.render.mode = parseRenderMode(s); },
               "Direct view of the cache, final gather, or the path-traced reference")
        ->check(choice(enumNames(kRenderModeNames), [](const std::string& s) { parseRenderMode(s); }))
        ->default_str(renderModeName(ro.render.mode));
    cRender->add_option_function<std::string>(
               "--cache-backend", [&ro](const std::string& s) { ro.backend = parseCacheBackend(s); },
               "Cache to read (default: the --cache file's, else octree)")
        ->check(checkBackend);
    addOptional(cRender, "--knn", ro.knn, "kd-tree backends: photons per k-NN estimate")
        ->default_str(std::to_string(kDefaultKnn));
    cRender->add_option("--camera", ro.camera.name, "Named camera of the scene (default: its first)");
    cRender->add_option("--eye", ren.eye, "Camera position x,y,z");
    cRender->add_option("--target", ren.target, "Point looked at x,y,z");
    cRender->add_option("--up", ren.up, "Up vector x,y,z (default 0,1,0)");
    addOptional(cRender, "--fov", ro.camera.fovDegrees, "Field of view along the shorter image axis, degrees (default: the camera's)");
    cRender->add_option("--width", ro.render.width, "Image width")->capture_default_str();
    cRender->add_option("--height", ro.render.height, "Image height")->capture_default_str();
    cRender->add_option("--spp", ro.render.spp, "Camera rays per pixel (box filter; Owen-scrambled Sobol)")->capture_default_str();
    cRender->add_option("--shade-spp", ro.render.shadeSpp,
                        "Of those, rays per pixel that are shaded (gather, light samples); the rest "
                        "see emission only, for clean light edges (0 = automatic: a quarter of --spp "
                        "rounded up; all of them in path mode)")->capture_default_str();
    addOptional(cRender, "--gather-rays", ro.render.gatherRays, "Gather mode: gather rays per primary hit")
        ->default_str(std::to_string(kDefaultGatherRays));
    addOptional(cRender, "--light-samples", ro.render.lightSamples, "Gather mode: shadow rays per primary hit")
        ->default_str(std::to_string(kDefaultLightSamples));
    addOptional(cRender, "--path-depth", ro.render.maxDepth, "Path mode: bounce cap")
        ->default_str(std::to_string(kDefaultPathDepth));
    cRender->add_flag("--half", ro.half, "Store .exr outputs as half float (needs an .exr output)");
    cRender->add_option("--stats", ro.statsPath, "Write statistics as JSON to this file");
    addRunFlags(cRender, ren.flags);
    cRender->add_option("--seed", ro.render.seed, "Random seed for the render and its in-memory bake")
        ->capture_default_str()
        ->check(notNegative());
    ren.grid = addGridOptions(cRender, ren.bake.voxelize, "In-memory bake: ");
    ren.bakeFlags = addPhotonOptions(cRender, ren.bake, ren.photons, "In-memory bake: ");
    ren.bakeFlags.push_back(ren.grid.voxelSize);
    ren.bakeFlags.push_back(ren.grid.resolution);
    cRender->add_option_function<std::string>(
               "--filter", [&ro](const std::string& s) { ro.filter = parseCacheFilter(s); },
               "Cache lookups: nearest (the voxel hit) | trilinear | mip (by ray footprint, needs MIP levels)")
        ->check(choice(enumNames(kCacheFilterNames), [](const std::string& s) { parseCacheFilter(s); }))
        ->default_str(cacheFilterName(ro.filter));
    addOptional(cRender, "--mip-bias", ro.mipBias,
                "--filter mip: levels added to the footprint's level (default 0; < 0 sharper)");
    addOptional(cRender, "--mip-levels", ro.mipLevels,
                "--filter mip, in-memory bake: MIP levels (default: as many as the grid allows)");

    InspectCommand ins;
    SliceJobOptions& so = ins.options;
    auto* cIns = app.add_subcommand("inspect", "Describe a .vdb file (grids, clusters, metadata) or a .vdbshard (its header), or draw a slice of a grid");
    cIns->add_option("file", ins.path, "A .vdb file or a .vdbshard")->required();
    cIns->add_flag("--json", ins.json, "Print JSON instead of text");
    addVerbosityFlags(cIns, ins.flags);
    auto* sl = cIns->add_option("--slice", ins.slice,
                                "Draw the grid slice x|y|z=VALUE (world units) or x|y|z=@INDEX (voxel index)");
    cIns->add_option("-o,--output", so.output, "--slice: output image, .png (8-bit sRGB RGBA) or .exr (linear float)");
    cIns->add_option("--grid", so.request.grid, "--slice: grid to show")->capture_default_str()->needs(sl);
    cIns->add_option("--component", ins.component,
                     "--slice: auto (luminance of vectors) | luminance | x|r | y|g | z|b | length | rgb (true colour)")
        ->check(choice(enumNames(kSliceComponentNames),
                       [](const std::string& s) { parseSliceComponent(s); }))
        ->capture_default_str()
        ->needs(sl);
    cIns->add_option_function<std::string>(
                               "--colormap", [&so](const std::string& s) { so.style.map = parseColorMap(s); },
                               "--slice: colour map")
                           ->check(choice(enumNames(kColorMapNames), [](const std::string& s) { parseColorMap(s); }))
                           ->default_str(colorMapName(so.style.mapOrDefault()))
                           ->needs(sl);
    cIns->add_flag("--log", so.style.log, "--slice: logarithmic scale")->needs(sl);
    cIns->add_option("--range", ins.range, "--slice: MIN,MAX mapped to the colour map ends (default: the slice's)")
        ->needs(sl);
    auto* ppv = cIns->add_option("--pixels-per-voxel", so.style.pixelsPerVoxel,
                                 "--slice: integer scale (default: longer side >= 512 px)")
                    ->check(intRange(1, 1024))->needs(sl);
    cIns->add_option("--width", so.style.width, "--slice: slice width in pixels (nearest voxel)")
        ->check(intRange(1, kMaxSliceImageSide))->needs(sl)->excludes(ppv);
    cIns->add_flag("--no-legend", [&so](int64_t) { so.style.legend = false; }, "--slice: image of the slice only")->needs(sl);
    cIns->add_flag("--raw", so.raw, "--slice: write the values (.exr, one pixel per voxel) instead of colours")
        ->needs(sl);

    ExportCommand exp;
    ExportJobOptions& eo = exp.options;
    auto* cExp = app.add_subcommand(
        "export", "Write a bake where other renderers use it: the scene's meshes with the baked light "
                  "as vertex colours (.glb), a USD stage of them with a volume of the bake (.usda), or "
                  "NanoVDB grids for GPU renderers (.nvdb)");
    cExp->add_option("bake", eo.bake, "The baked cache .vdb")->required();
    cExp->add_option("scene", eo.scene, "The scene it lights (.json, .obj, .ply, .gltf, .glb; needed for .glb and .usda)");
    cExp->add_option("-o,--output", eo.output, "Output file; its extension picks the format: .glb (glTF), .usda (USD), .nvdb (NanoVDB)")->required();
    addOptional(cExp, "--tolerance", eo.light.tolerance,
                "Largest relative error of the interpolated light at an edge midpoint or triangle "
                "centre before the edge is split")
        ->default_str(shortNumber(MeshLightOptions::kDefaultTolerance));
    addOptional(cExp, "--max-triangles", eo.light.maxTriangles, "Cap on the refined meshes' triangles")
        ->default_str(std::to_string(MeshLightOptions::kDefaultMaxTriangles));
    cExp->add_flag("--no-refine", [&eo](int64_t) { eo.light.refine = false; },
                   "Light the scene's own corners only (no subdivision)");
    cExp->add_flag("--no-lightmap", [&eo](int64_t) { eo.lightmaps = false; },
                   ".glb: vertex colours for every mesh, also those with a second UV set (TEXCOORD_1), "
                   "which otherwise get a lightmap texture");
    addOptional(cExp, "--lightmap-size", eo.lightmap.size,
                ".glb: texels per side of every lightmap (default: half a voxel per texel, at most " +
                    std::to_string(LightmapOptions::kMaxAutoSize) + ")");
    cExp->add_option_function<std::string>(
            "--filter", [&eo](const std::string& s) { eo.filter = parseCacheFilter(s); },
            "Cache lookups at the corners: trilinear (default; smooth) | nearest (the direct view's voxel)")
        ->check(choice({"nearest", "trilinear"}, [](const std::string& s) { parseCacheFilter(s); }));
    addOptional(cExp, "--knn", eo.knn, "kd-tree bakes: photons per k-NN estimate")->default_str(std::to_string(kDefaultKnn));
    cExp->add_option("--stats", eo.statsPath, "Write statistics as JSON to this file");
    cExp->add_option("--threads", exp.flags.context.threads, "Worker threads (0 = all cores)")
        ->capture_default_str();
    addVerbosityFlags(cExp, exp.flags);

    makeValuesStrict(app);
    std::string commandLine;
    for (int i = 0; i < argc; ++i)
        commandLine += (i ? " " : "") + quoteArg(i == 0 ? std::string("vdb_bake") : std::string(argv[i]));
    // "--flag=" is "--flag ''": CLI11 took it as the value missing ("--grid-style: 1 required
    // TEXT:{blender,houdini} missing"); makeValuesStrict then says "must not be empty".
    std::vector<std::string> args(argv, argv + argc);
    for (size_t i = 1; i < args.size(); ++i)
        if (args[i].size() > 3 && args[i].rfind("--", 0) == 0 && args[i].back() == '=' &&
            args[i].find('=') == args[i].size() - 1) {
            args[i].pop_back();
            args.insert(args.begin() + std::ptrdiff_t(i) + 1, std::string());
            ++i;
        }
    std::vector<char*> argp;
    for (std::string& a : args) argp.push_back(a.data());
    try {
        app.parse(int(argp.size()), argp.data());
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ValidationError& e) {
        // The flag checks above: the library's own message, as the library would give it.
        std::fprintf(stderr, "vdb_bake: error: %s\n", e.what());
        return 2;
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "vdb_bake: error: %s (see --help)\n", e.what());
        return 2;
    }

    try {
        checkInterrupt(&gInterrupt);  // a signal during parsing
        if (*cVox) return runVoxelize(vox, commandLine);
        if (*cBake) return runBake(bake, commandLine);
        if (*cMerge) return runMerge(mrg, commandLine);
        if (*cRender) return runRender(ren, commandLine);
        if (*cIns) return runInspect(ins);
        if (*cExp) return runExport(exp, commandLine);
    } catch (const Interrupted& e) {
        // Temporary files are gone (AtomicOutput destructors ran during unwinding).
        if (!cli::claimInterruptExit()) for (;;) ::pause();  // the watchdog is exiting already
        std::fprintf(stderr, "vdb_bake: %s\n", cliMessage(e).c_str());
        return e.exitCode();
    } catch (const UsageError& e) {
        std::fprintf(stderr, "vdb_bake: error: %s\n", cliMessage(e).c_str());
        return 2;
    } catch (const Error& e) {
        std::fprintf(stderr, "vdb_bake: error: %s\n", cliMessage(e).c_str());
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
