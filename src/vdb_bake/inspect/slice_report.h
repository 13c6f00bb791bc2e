// The summary of a drawn slice (`vdb_bake inspect --slice`): what was sampled, the scale it was
// shown with and the image it went into, as text lines or JSON.
//
// Pipeline position: after a slice is sampled (inspect/slice.h) and drawn (inspect/slice_image.h);
// presentation only, the slice job (pipeline/slice_job.h) makes the values.
#pragma once

#include <string>

#include "vdb_bake/inspect/slice.h"
#include "vdb_bake/inspect/slice_image.h"

namespace vdb_bake {

/// What `inspect --slice` drew (the fields refer to the slice job's result and options).
struct SliceSummary {
    const Slice& slice;
    const SliceScale& scale;    ///< not used with raw
    const SliceLayout& layout;  ///< not used with raw
    const SliceStyle& style;
    std::string plane;         ///< as asked for: "y=0.5", "z=@40"
    bool raw = false;          ///< the values themselves were written (.exr)
    std::string output, file;  ///< the image written, the VDB file sliced
};

/// The summary `inspect --slice` prints (several lines, each ending in a newline).
std::string sliceSummaryText(const SliceSummary& summary);
/// The same as JSON (`inspect --slice --json`).
std::string sliceSummaryJson(const SliceSummary& summary);

}  // namespace vdb_bake
