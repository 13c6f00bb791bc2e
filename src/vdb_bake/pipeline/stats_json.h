// The stats of every job as JSON (`--stats F.json`): one writer, so the CLI, the Python module
// and farm shards report the same keys. Keys and units: README "Commands" and docs/USER_GUIDE.md.
#pragma once

#include <string>

#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/export_job.h"
#include "vdb_bake/pipeline/merge_job.h"
#include "vdb_bake/pipeline/render_job.h"
#include "vdb_bake/pipeline/voxelize_job.h"

namespace vdb_bake {

/// Pretty-printed JSON (2-space indent, keys in a fixed order), ending in a newline.
std::string statsJson(const VoxelizeJobStats& stats);
std::string statsJson(const BakeJobStats& stats);
std::string statsJson(const RenderJobStats& stats);
std::string statsJson(const MergeJobStats& stats);
std::string statsJson(const ExportJobStats& stats);

}  // namespace vdb_bake
