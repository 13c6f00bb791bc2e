// Test driver of the USD writer until the CLI has its `export` subcommand: loads SCENE
// (pipeline/scene_job.h), reads BAKE.vdb's display grids and writes the stage, as
// `vdb_bake export BAKE.vdb SCENE -o OUT.usda` will. Notes (what did not translate) go to
// stderr as warnings; an error is one line on stderr, exit 1 (InputError) or 2 (UsageError).
//
// --test-light gives the mesh a made-up baked light (corner k of triangle t: (0.1 k + 0.05, 0.5,
// t mod 4), W/(sr m^2)) in place of export/mesh_light.h's, so the clients' tests see the
// primvars vdb_bake:light and displayColor before the lead's lit meshes exist.
//
// Usage: vdb_bake_usd_export BAKE.vdb SCENE -o OUT.usda [--test-light]
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "vdb_bake/export/usd_export.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/util/error.h"

int main(int argc, char** argv) {
    using namespace vdb_bake;
    const bool testLight = argc == 6 && std::strcmp(argv[5], "--test-light") == 0;
    if ((argc != 5 && !testLight) || std::strcmp(argv[3], "-o") != 0) {
        std::fprintf(stderr, "usage: %s BAKE.vdb SCENE -o OUT.usda [--test-light]\n", argv[0]);
        return 2;
    }
    try {
        const std::string vdb = argv[1], scenePath = argv[2], out = argv[4];
        const Scene scene = loadSceneJob(scenePath);
        const UsdVolumeSource volume = usdVolumeOfBake(vdb);
        UsdExportOptions options;
        options.metersPerUnit = scene.metersPerUnit;
        options.sceneFile = scenePath;
        UsdMeshArrays mesh = usdMeshOfScene(scene);
        std::vector<glm::vec3> light;
        if (testLight) {
            for (size_t t = 0; t < scene.triangleCount(); ++t)
                for (int k = 0; k < 3; ++k)
                    light.push_back(glm::vec3(0.1f * float(k) + 0.05f, 0.5f, float(t % 4)));
            mesh.cornerLight = light;
        }
        const UsdExportStats stats = writeUsdStage(out, mesh, scene.materials, volume, options);
        for (const std::string& note : stats.notes)
            std::fprintf(stderr, "warning: %s\n", note.c_str());
        std::printf("%s: %zu points, %zu triangles, %zu materials, %zu textures, %zu fields\n",
                    out.c_str(), stats.points, stats.triangles, stats.materials, stats.textures,
                    stats.fields);
        return 0;
    } catch (const UsageError& e) {
        std::fprintf(stderr, "vdb_bake_usd_export: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_usd_export: %s\n", e.what());
        return 1;
    }
}
