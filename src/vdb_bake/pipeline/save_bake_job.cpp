#include "vdb_bake/pipeline/save_bake_job.h"

#include "vdb_bake/util/error.h"

namespace vdb_bake {

void saveBakeJob(const BakeJobResult& bake, const std::string& path, const CacheWriteOptions& file,
                 const JobContext& context) {
    validate(context);
    if (isPhotonMap(bake.backend))
        throw UsageError(std::string("save: a ") + cacheBackendName(bake.backend) +
                         " bake is written by the bake itself (its output), not saved afterwards");
    VDB_BAKE_CHECK(bake.cache != nullptr, "octree bake without a cache");
    if (path.empty()) throw UsageError("save: no output path");
    CacheWriteOptions w = file;
    w.clusterAlbedo = bake.clusterAlbedo.empty() ? nullptr : &bake.clusterAlbedo;
    w.commandLine = context.commandLine;
    w.interrupter = context.interrupter;
    w.group = nullptr;  // saveCache commits the file itself
    saveCache(*bake.cache, path, w);
}

}  // namespace vdb_bake
