// The slice job (`vdb_bake inspect --slice`): one axis-aligned plane of a grid of any VDB file
// drawn as a false-colour image with a legend, or written as raw values (.exr).
//
// Pipeline position: cache file -> **inspect** -> image file. Options in, the slice, its scale
// and layout out, with the summary as text or JSON (pipeline/job.h for the context).
#pragma once

#include <string>

#include "vdb_bake/inspect/slice.h"
#include "vdb_bake/inspect/slice_image.h"
#include "vdb_bake/inspect/slice_report.h"
#include "vdb_bake/pipeline/job.h"

namespace vdb_bake {

struct SliceJobOptions {
    SliceRequest request;
    SliceStyle style;
    bool raw = false;    ///< write the values themselves (.exr, one pixel per voxel)
    std::string output;  ///< .png or .exr
};

/// Throws UsageError naming the option (the output's type, style options that raw excludes).
void validate(const SliceJobOptions& options);

struct SliceJobResult {
    Slice slice;
    SliceScale scale;    ///< not used with raw
    SliceLayout layout;  ///< not used with raw
    double readSeconds = 0.0, writeSeconds = 0.0;
};

/// Samples the slice of the VDB file at @p path and writes options.output.
SliceJobResult sliceJob(const std::string& path, const SliceJobOptions& options,
                        const JobContext& context = {});

/// The summary of @p r for inspect/slice_report.h (refers to @p r and @p options).
SliceSummary sliceSummary(const SliceJobResult& r, const SliceJobOptions& options,
                          const std::string& path);

}  // namespace vdb_bake
