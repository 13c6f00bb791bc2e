// vdb_bake command-line tool: argument parsing only; the work is in the library.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/inspect.h"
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

int runVoxelize(const VoxelizeArgs& a) {
    checkWritable(a.output);
    VoxelizeOptions opt;
    if (a.voxelSize != 0.0 && a.resolution != 0)
        throw UsageError("--voxel-size and --resolution are mutually exclusive");
    if (a.voxelSize != 0.0) {
        if (!(a.voxelSize > 0.0)) throw UsageError("--voxel-size: must be > 0");
        opt.voxelSize = a.voxelSize;
    }
    if (a.resolution != 0) opt.resolution = a.resolution;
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

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"vdb_bake: diffuse global illumination baked into sparse OpenVDB octree textures"};
    app.set_version_flag("--version", std::string("vdb_bake ") + kVersion);
    app.require_subcommand(1);

    VoxelizeArgs vox;
    auto* cVox = app.add_subcommand("voxelize", "Voxelize a scene into an (unlit) cache .vdb");
    cVox->add_option("scene", vox.scene, "Scene file (.json, .obj, .ply, .gltf, .glb)")->required();
    cVox->add_option("-o,--output", vox.output, "Output .vdb")->required();
    auto* optVs = cVox->add_option("--voxel-size", vox.voxelSize, "Voxel side, world units");
    cVox->add_option("--resolution", vox.resolution,
                     "Voxels along the longest bbox axis (default 256)")
        ->excludes(optVs);
    cVox->add_option("--threads", vox.common.threads, "Worker threads (0 = all cores)");
    cVox->add_flag("--quiet", vox.common.quiet, "Print nothing on success");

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
