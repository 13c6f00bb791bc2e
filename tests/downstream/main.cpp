// A program outside the vdb_bake tree driving the installed library's pipeline API: a bake, a
// render from it (in memory and from the file), a query, each with its stats; and errors
// through vdb_bake's typed exceptions. Usage: downstream SCENE OUT_DIR
#include <cstdio>
#include <string>

#include <vdb_bake/pipeline/bake_job.h>
#include <vdb_bake/pipeline/load_bake_job.h>
#include <vdb_bake/pipeline/render_job.h>
#include <vdb_bake/pipeline/scene_job.h>
#include <vdb_bake/pipeline/stats_json.h>
#include <vdb_bake/util/error.h>
#include <vdb_bake/version.h>

namespace vb = vdb_bake;

static int fail(const std::string& why) {
    std::fprintf(stderr, "downstream: %s\n", why.c_str());
    return 1;
}

int main(int argc, char** argv) {
    if (argc != 3) return fail("usage: downstream SCENE OUT_DIR");
    const std::string out = std::string(argv[2]) + "/";
    try {
        const vb::Scene scene = vb::loadSceneJob(argv[1]);

        // Bake: 20k photons into a 32-voxel grid, written as a .vdb.
        vb::BakeJobOptions bake;
        bake.voxelize.grid.resolution = 32;
        bake.photons.photons = 20000;
        bake.voxelize.output = out + "bake.vdb";
        const vb::BakeJobResult baked = vb::bakeJob(scene, bake);
        std::printf("downstream: vdb_bake %s bake stats %s", vb::kVersion, vb::statsJson(baked.stats).c_str());
        if (baked.stats.photons.emitted != 20000 || baked.stats.voxels == 0) return fail("bake stats are off");

        // Render: the bake in memory, then the same bake read back from its file.
        vb::RenderJobOptions render;
        render.render.width = render.render.height = 24;
        render.render.spp = 1;
        render.render.gatherRays = 8;
        const vb::RenderJobResult fromMemory = vb::renderJob(scene, baked, render);
        render.cachePath = bake.voxelize.output;
        render.outputs = {out + "render.exr"};
        const vb::RenderJobResult fromFile = vb::renderJob(scene, render);
        std::printf("downstream: render stats %s", vb::statsJson(fromFile.stats).c_str());
        double mean = 0.0;
        for (float v : fromFile.image.rgb) mean += v;
        mean /= double(fromFile.image.rgb.size());
        std::printf("downstream: image %dx%d, mean radiance %g, camera '%s'\n", fromFile.image.width,
                    fromFile.image.height, mean, fromFile.camera.name.c_str());
        if (fromFile.image.rgb != fromMemory.image.rgb) return fail("the file's render differs from the in-memory one");
        if (!(mean > 0.0)) return fail("black image");

        // Query: irradiance on the floor (normal +y) under the light, from the file.
        const vb::BakeJobResult loaded = vb::loadBakeJob(bake.voxelize.output, scene);
        const openvdb::Vec3f p(278.f, 0.f, 279.f), up(0.f, 1.f, 0.f);
        const openvdb::Vec3f e = loaded.irradiance(p, up);
        std::printf("downstream: floor irradiance (%g, %g, %g) W/m^2 (%zu voxels, %llu photons)\n", e[0],
                    e[1], e[2], loaded.stats.voxels, (unsigned long long)loaded.stats.photonsEmitted);
        if (!(e[1] > 0.f) || e != baked.irradiance(p, up)) return fail("query from the file differs or is black");
        if (loaded.irradiance(p, -up) != openvdb::Vec3f(0.f)) return fail("the floor's underside is lit");

        // Errors come as vdb_bake's typed exceptions, each naming its file or option.
        try {
            vb::bakeJob(std::string(argv[1]) + ".missing", bake);
            return fail("a missing scene did not throw");
        } catch (const vb::InputError& err) {
            std::printf("downstream: expected error: %s\n", err.what());
        }
        vb::Interrupter cancel;
        cancel.interrupt();
        vb::JobContext context;
        context.interrupter = &cancel;
        try {
            vb::bakeJob(scene, bake, context);
            return fail("a cancelled bake did not stop");
        } catch (const vb::Interrupted& err) {
            std::printf("downstream: expected cancel: %s\n", err.what());
        }
    } catch (const std::exception& e) {
        return fail(e.what());
    }
    std::printf("downstream: ok\n");
    return 0;
}
