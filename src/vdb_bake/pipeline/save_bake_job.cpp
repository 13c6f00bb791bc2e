#include "vdb_bake/pipeline/save_bake_job.h"

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void saveBakeJob(const BakeJobResult& bake, const std::string& path, const CacheWriteOptions& file,
                 const JobContext& context, const Scene* scene) {
    validate(context);
    if (isPhotonMap(bake.backend))
        throw UsageError(std::string("save: a ") + cacheBackendName(bake.backend) +
                         " bake is written by the bake itself (its output), not saved afterwards");
    VDB_BAKE_CHECK(bake.cache != nullptr, "octree bake without a cache");
    if (path.empty()) throw UsageError("save: no output path");
    // The checks of `bake -o`: no input destroyed (first: the more telling message for
    // save('cornell_box.obj')), and a cache named so its readers know it.
    if (scene) detail::checkOutputsAgainstScene({{path, "save"}}, *scene);
    detail::checkOutputExtension(path, "save", ".vdb",
                                 "a cache file: Blender, Houdini and `vdb_bake render " VDB_OPT(
                                     "cache") "` read it by its extension");
    // Without the albedo the file gets no display grids: written over the file the bake came
    // from, it would lose that file's `color` and `emission` grids.
    if (bake.clusterAlbedo.empty())
        checkNotOverwriting(path, "save", bake.stats.output,
                            "the file this bake was read from (a bake read back has no albedo, so "
                            "saving it there would drop the file's color and emission grids)");
    CacheWriteOptions w = file;
    w.clusterAlbedo = bake.clusterAlbedo.empty() ? nullptr : &bake.clusterAlbedo;
    w.commandLine = context.commandLine;
    w.interrupter = context.interrupter;
    w.group = nullptr;  // saveCache commits the file itself
    saveCache(*bake.cache, path, w);
}

}  // namespace vdb_bake
