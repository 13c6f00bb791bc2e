// vdb_bake command-line tool: argument parsing only; the work is in the library.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/inspect.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/version.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

struct Common {
    int threads = 0;
    bool quiet = false;
};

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
    Common common;
};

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

double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int runVoxelize(const VoxelizeArgs& a) {
    checkWritable(a.output);
    const VoxelizeOptions opt = voxelizeOptions(a);
    auto control = limitThreads(a.common.threads);
    Scene scene = loadScene(a.scene);
    VoxelizeStats st;
    OctreeCache cache = voxelize(scene, opt, &st);
    saveCache(cache, a.output);
    if (!a.common.quiet) {
        std::printf("voxelized %s: %zu triangles", a.scene.c_str(), st.triangles);
        if (scene.skippedDegenerate + st.skippedDegenerate)
            std::printf(" (%zu degenerate skipped)", scene.skippedDegenerate + st.skippedDegenerate);
        std::printf("\n  voxel size %.6g world units, resolution %d\n", cache.info.voxelSize,
                    cache.info.resolution);
        std::printf("  %zu voxels, %zu clusters, %zu exact tests, %.3f s\n", st.voxels,
                    st.clusters, st.candidates, st.seconds);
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
};

int runBake(const BakeArgs& a) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    checkWritable(a.vox.output);
    if (!a.statsPath.empty()) checkWritable(a.statsPath);
    const VoxelizeOptions vopt = voxelizeOptions(a.vox);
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
    auto control = limitThreads(a.vox.common.threads);
    const bool quiet = a.vox.common.quiet;

    auto t = clock::now();
    Scene scene = loadScene(a.vox.scene);
    LightSet lights(scene);  // fails early on a scene without lights
    const double tLoad = secondsSince(t);

    t = clock::now();
    VoxelizeStats vst;
    OctreeCache cache = voxelize(scene, vopt, &vst);
    const double tVoxelize = secondsSince(t);

    t = clock::now();
    EmbreeScene rt(scene);
    const double tBvh = secondsSince(t);

    const double radius = popt.radius > 0 ? popt.radius : automaticRadius(cache, popt.photons);
    if (!quiet)
        std::printf("baking %s: %zu triangles, %zu voxels (voxel %.4g), %zu clusters, %llu photons, "
                    "radius %.4g%s (kernel h %.4g) world units\n",
                    a.vox.scene.c_str(), scene.triangleCount(), cache.voxelCount(),
                    cache.voxelSize(), cache.clusterCount(), (unsigned long long)popt.photons,
                    radius, popt.radius > 0 ? "" : " (automatic)", radius + 0.5 * cache.voxelSize());
    std::fflush(stdout);
    t = clock::now();
    PhotonStats pst;
    {
        Progress progress("photons", popt.photons, quiet);
        popt.radius = radius;
        PhotonAccumulator acc = tracePhotons(rt, lights, cache, popt, &pst,
                                             [&](uint64_t d, uint64_t) { progress.update(d); });
        progress.finish();
        acc.writeTo(cache);
        cache.info.photons = popt.photons;
        cache.info.radius = radius;
        cache.info.seed = popt.seed;
        cache.info.maxDepth = popt.maxDepth;
    }
    const double tTrace = secondsSince(t);

    t = clock::now();
    saveCache(cache, a.vox.output);
    const double tWrite = secondsSince(t);
    const double tTotal = secondsSince(t0);

    nlohmann::ordered_json st;
    st["scene"] = a.vox.scene;
    st["output"] = a.vox.output;
    st["photons_emitted"] = pst.emitted;
    st["hits_splatted"] = pst.hits;
    st["hits_without_receiver"] = pst.lostHits;
    st["cluster_updates"] = pst.receivers;
    st["photons_per_second"] = pst.seconds > 0 ? double(pst.emitted) / pst.seconds : 0.0;
    st["triangles"] = scene.triangleCount();
    st["voxels"] = cache.voxelCount();
    st["clusters"] = cache.clusterCount();
    st["voxel_size"] = cache.voxelSize();
    st["radius"] = radius;
    st["kernel_h"] = pst.kernelRadius;
    st["seed"] = popt.seed;
    st["max_depth"] = popt.maxDepth;
    st["threads"] = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    st["cache_memory_bytes"] = cache.memoryBytes();
    st["peak_rss_bytes"] = peakRssBytes();
    st["seconds"] = {{"load", tLoad}, {"voxelize", tVoxelize}, {"bvh", tBvh},
                     {"trace_splat", tTrace}, {"write", tWrite}, {"total", tTotal}};
    if (!a.statsPath.empty()) writeFileAtomic(a.statsPath, st.dump(2) + "\n");
    if (!quiet) {
        std::printf("  %llu photons, %llu hits splatted (%llu without receiver), %.3g photons/s\n",
                    (unsigned long long)pst.emitted, (unsigned long long)pst.hits,
                    (unsigned long long)pst.lostHits, st["photons_per_second"].get<double>());
        std::printf("  time: load %.2fs, voxelize %.2fs, bvh %.2fs, trace+splat %.2fs, write %.2fs, "
                    "total %.2fs\n", tLoad, tVoxelize, tBvh, tTrace, tWrite, tTotal);
        std::printf("  cache %.1f MiB, peak RSS %.1f MiB\n", cache.memoryBytes() / 1048576.0,
                    peakRssBytes() / 1048576.0);
        std::printf("  wrote %s\n", a.vox.output.c_str());
    }
    return 0;
}

void addGridOptions(CLI::App* c, VoxelizeArgs& v) {
    c->add_option("scene", v.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    c->add_option("-o,--output", v.output, "Output .vdb")->required();
    auto* optVs = c->add_option("--voxel-size", v.voxelSize, "Voxel side, world units");
    c->add_option("--resolution", v.resolution, "Voxels along the longest bbox axis (default 256)")
        ->excludes(optVs);
    c->add_option("--threads", v.common.threads, "Worker threads (0 = all cores)");
    c->add_flag("--quiet", v.common.quiet, "Print nothing on success");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"vdb_bake: diffuse global illumination baked into sparse OpenVDB octree textures"};
    app.set_version_flag("--version", std::string("vdb_bake ") + kVersion);
    app.require_subcommand(1);

    VoxelizeArgs vox;
    auto* cVox = app.add_subcommand("voxelize", "Voxelize a scene into an (unlit) cache .vdb");
    addGridOptions(cVox, vox);

    BakeArgs bake;
    auto* cBake = app.add_subcommand("bake", "Trace photons and splat them into the cache .vdb");
    addGridOptions(cBake, bake.vox);
    cBake->add_option("--photons", bake.photons, "Photons to emit (default 1e6)");
    cBake->add_option("--radius", bake.radius,
                      "Photon footprint radius, world units (default: automatic, ~50 photons per kernel)");
    cBake->add_option("--max-depth", bake.maxDepth, "Cap on bounces per photon (default 100)");
    cBake->add_option("--seed", bake.seed, "Random seed (default 1)");
    cBake->add_option("--stats", bake.statsPath, "Write statistics as JSON to this file");

    std::string inspectPath;
    bool inspectJson = false;
    auto* cIns = app.add_subcommand("inspect", "Describe a .vdb file: grids, clusters, metadata");
    cIns->add_option("file", inspectPath, "A .vdb file")->required();
    cIns->add_flag("--json", inspectJson, "Print JSON instead of text");

    try {
        app.parse(argc, argv);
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

    try {
        if (*cVox) return runVoxelize(vox);
        if (*cBake) return runBake(bake);
        if (*cIns) {
            FileReport r = inspectFile(inspectPath);
            std::fputs((inspectJson ? formatReportJson(r) : formatReportText(r)).c_str(), stdout);
            return 0;
        }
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
        std::fprintf(stderr, "vdb_bake: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
