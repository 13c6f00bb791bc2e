// Saving a bake kept in memory (bake_job.h) as a .vdb cache after the fact: what the Python
// module's Cache.save does with a bake made without an output file.
//
// Pipeline position: bake in memory -> **cache file** (vdbio/cache_io.h, saveCache). The file
// is the one `bake -o` writes for the same options, with the display grids' albedo when the
// bake kept it (BakeJobOptions::keepAlbedo; a bake read back by loadBakeJob has none, so its
// file has no `color`/`albedo` grids and its `emission` grid is left out too).
#pragma once

#include <string>

#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/vdbio/cache_io.h"

namespace vdb_bake {

/// Writes the octree bake @p bake to @p path atomically (no file on error or interrupt: the
/// write is not committed once context.interrupter fired). @p file gives the grid style and
/// half floats; the job fills in the albedo, the command line and the interrupter. Throws
/// UsageError for a kd-tree bake (its file is written by the bake itself: BakeJobOptions'
/// voxelize.output) and InputError when the file cannot be written. Refused (UsageError) as
/// `bake -o` is: a @p path not ending in .vdb, one of the files of @p scene (the scene the bake
/// lights; null: not checked), and, for a bake without albedo, the file it was read from.
void saveBakeJob(const BakeJobResult& bake, const std::string& path,
                 const CacheWriteOptions& file = {}, const JobContext& context = {},
                 const Scene* scene = nullptr);

}  // namespace vdb_bake
