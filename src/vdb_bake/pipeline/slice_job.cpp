#include "vdb_bake/pipeline/slice_job.h"

#include <cstdio>

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {

void validate(const SliceJobOptions& o) {
    checkSliceOutput(o.output, o.raw);
    const SliceStyle& s = o.style;
    if (s.pixelsPerVoxel != 0 && (s.pixelsPerVoxel < 1 || s.pixelsPerVoxel > 1024))
        throw UsageError(VDB_OPT("pixels_per_voxel") ": must be in [1, 1024]");
    if (s.width != 0 && (s.width < 1 || s.width > kMaxSliceImageSide))
        throw UsageError(VDB_OPT("width") ": must be in [1, " + std::to_string(kMaxSliceImageSide) +
                         "]");
    if (o.raw && (s.log || s.haveRange || !s.legend || s.pixelsPerVoxel || s.width || s.map))
        throw UsageError(VDB_OPT("raw") ": writes the values themselves; " VDB_OPT("log") ", "
                         VDB_OPT("range") ", " VDB_OPT("colormap") ", " VDB_OPT("no_legend") ", "
                         VDB_OPT("width") " and " VDB_OPT("pixels_per_voxel") " do not apply");
}

namespace {

SliceJobResult sliceLoaded(const std::string& path, const SliceJobOptions& o,
                           const JobContext& context, const detail::JobReport& report,
                           std::chrono::steady_clock::time_point t0) {
    using namespace detail;
    SliceJobResult r;
    auto t = std::chrono::steady_clock::now();
    {
        ProgressScope reading(report, "read", 0);
        r.slice = sampleSlice(path, o.request);
        reading.finish();
    }
    r.readSeconds = secondsSince(t);
    report.stage("read", r.readSeconds);
    const Slice& s = r.slice;
    report.detail(
        "slice: grid '%s' (%s), plane %s=@%d, frame %dx%d voxels from (%s=@%d, %s=@%d), "
        "voxel size %.6g x %.6g x %.6g world units",
        s.grid.c_str(), s.valueType.c_str(), axisName(s.axis), s.index, s.width, s.height,
        axisName(s.uAxis), s.uMin, axisName(s.vAxis), s.vMin, s.voxelSize[0], s.voxelSize[1],
        s.voxelSize[2]);
    t = std::chrono::steady_clock::now();
    if (o.raw) {
        writeSliceValues(s, o.output, context.interrupter);
    } else {
        r.scale = chooseScale(s, o.style);
        r.layout = layoutSlice(s, o.style);
        const Canvas canvas = renderSliceImage(s, o.style);
        char desc[512];
        std::snprintf(desc, sizeof desc,
                      "vdb_bake slice of %s: grid %s (%s), %s=%.6g (@%d), %s %.6g..%.6g, %s",
                      path.c_str(), s.grid.c_str(), sliceComponentName(s.component),
                      axisName(s.axis), s.world, s.index, r.scale.log ? "log" : "linear",
                      r.scale.lo, r.scale.hi,
                      s.channels == 3 ? "rgb" : colorMapName(o.style.mapOrDefault()));
        writeSliceImage(canvas, o.output, desc, context.interrupter);
    }
    r.writeSeconds = secondsSince(t);
    report.stage("write", r.writeSeconds);
    report.stage("total", secondsSince(t0));
    return r;
}

}  // namespace

SliceJobResult sliceJob(const std::string& path, const SliceJobOptions& o,
                        const JobContext& context) {
    using namespace detail;
    return runJob(
        context,
        [&] {
            validate(o);
            checkWritable(o.output, VDB_OPT("output"));
            checkNotOverwriting(o.output, VDB_OPT("output"), path, "the inspected file");
        },
        [&](std::chrono::steady_clock::time_point t0, const JobReport& report) {
            return sliceLoaded(path, o, context, report, t0);
        });
}

SliceSummary sliceSummary(const SliceJobResult& r, const SliceJobOptions& o,
                          const std::string& path) {
    return {r.slice, r.scale, r.layout, o.style, o.request.plane.text, o.raw, o.output, path};
}

}  // namespace vdb_bake
