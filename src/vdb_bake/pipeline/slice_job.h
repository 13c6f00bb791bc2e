// The inspect jobs: the file report (`vdb_bake inspect`) and the slice job (`vdb_bake inspect
// --slice`), one axis-aligned plane of a grid of any VDB file drawn as a false-colour image with
// a legend, or written as raw values (.exr).
//
// Pipeline position: cache file -> **inspect** -> image file. Options in, the slice, its scale
// and layout out, with the summary as text or JSON (pipeline/job.h for the context).
#pragma once

#include <string>

#include "vdb_bake/inspect/file_report.h"
#include "vdb_bake/inspect/slice.h"
#include "vdb_bake/inspect/slice_image.h"
#include "vdb_bake/pipeline/job.h"

namespace vdb_bake {

struct SliceJobOptions {
    SliceRequest request;
    SliceStyle style;
    bool raw = false;     ///< write the values themselves (.exr, one pixel per voxel)
    std::string output;   ///< .png or .exr
};

/// Throws UsageError naming the flag (the output's type, style options that --raw excludes).
/// @param colormapGiven  whether a colour map was chosen (--raw refuses it)
void validate(const SliceJobOptions& options, bool colormapGiven = false);

struct SliceJobResult {
    Slice slice;
    SliceScale scale;    ///< not used with raw
    SliceLayout layout;  ///< not used with raw
    double readSeconds = 0.0, writeSeconds = 0.0;
};

/// The report `vdb_bake inspect` prints of any VDB file (inspect/file_report.h), as a job: the
/// `read` stage reported through @p context.
FileReport inspectJob(const std::string& path, const JobContext& context = {});

/// Samples the slice of the VDB file at @p path and writes options.output.
SliceJobResult sliceJob(const std::string& path, const SliceJobOptions& options,
                        const JobContext& context = {});

/// The summary `inspect --slice` prints (several lines, each ending in a newline).
std::string sliceSummaryText(const SliceJobResult& r, const SliceJobOptions& options);
/// The same as JSON (`inspect --slice --json`).
std::string sliceSummaryJson(const SliceJobResult& r, const SliceJobOptions& options,
                             const std::string& path);

}  // namespace vdb_bake
