// The inspect job (`vdb_bake inspect FILE`): the report of any VDB file or photon shard
// (inspect/file_report.h: grids, clusters, metadata), as a job.
//
// Pipeline position: cache file -> **inspect** -> report. The file's path in, the report out
// (pipeline/job.h for the context); the slice job is pipeline/slice_job.h.
#pragma once

#include <string>

#include "vdb_bake/inspect/file_report.h"
#include "vdb_bake/pipeline/job.h"

namespace vdb_bake {

/// The report of the VDB file or shard at @p path; the `read` and `total` stages are reported
/// through @p context.
FileReport inspectJob(const std::string& path, const JobContext& context = {});

}  // namespace vdb_bake
