#include "vdb_bake/inspect/json_text.h"
#include "vdb_bake/pipeline/slice_job.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {

void validate(const SliceJobOptions& o, bool colormapGiven) {
    checkSliceOutput(o.output, o.raw);
    const SliceStyle& s = o.style;
    if (s.pixelsPerVoxel != 0 && (s.pixelsPerVoxel < 1 || s.pixelsPerVoxel > 1024))
        throw UsageError("--pixels-per-voxel: must be in [1, 1024]");
    if (s.width != 0 && (s.width < 1 || s.width > kMaxSliceImageSide))
        throw UsageError("--width: must be in [1, " + std::to_string(kMaxSliceImageSide) + "]");
    if (o.raw && (s.log || s.haveRange || !s.legend || s.pixelsPerVoxel || s.width || colormapGiven))
        throw UsageError("--raw: writes the values themselves; --log, --range, --colormap, "
                         "--no-legend, --width and --pixels-per-voxel do not apply");
}

namespace {

SliceJobResult sliceLoaded(const std::string& path, const SliceJobOptions& o,
                           const JobContext& context, const detail::JobReport& report) {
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
    report.detail("slice: grid '%s' (%s), plane %s=@%d, frame %dx%d voxels from (%s=@%d, %s=@%d), "
                  "voxel size %.6g x %.6g x %.6g world units", s.grid.c_str(), s.valueType.c_str(),
                  axisName(s.axis), s.index, s.width, s.height, axisName(s.uAxis), s.uMin,
                  axisName(s.vAxis), s.vMin, s.voxelSize[0], s.voxelSize[1], s.voxelSize[2]);
    t = std::chrono::steady_clock::now();
    if (o.raw) {
        writeSliceValues(s, o.output, context.interrupter);
    } else {
        r.scale = chooseScale(s, o.style);
        r.layout = layoutSlice(s, o.style);
        const Canvas canvas = renderSliceImage(s, o.style);
        char desc[512];
        std::snprintf(desc, sizeof desc, "vdb_bake slice of %s: grid %s (%s), %s=%.6g (@%d), %s %.6g..%.6g, %s",
                      path.c_str(), s.grid.c_str(), sliceComponentName(s.component),
                      axisName(s.axis), s.world, s.index, r.scale.log ? "log" : "linear",
                      r.scale.lo, r.scale.hi, s.channels == 3 ? "rgb" : colorMapName(o.style.map));
        writeSliceImage(canvas, o.output, desc, context.interrupter);
    }
    r.writeSeconds = secondsSince(t);
    report.stage("write", r.writeSeconds);
    return r;
}

}  // namespace

SliceJobResult sliceJob(const std::string& path, const SliceJobOptions& o, const JobContext& context) {
    using namespace detail;
    return runJob(context, [&] {
        validate(o);
        checkWritable(o.output, "-o");
        checkNotOverwriting(o.output, "-o", path, "the inspected file");
    }, [&](std::chrono::steady_clock::time_point, const JobReport& report) {
        return sliceLoaded(path, o, context, report);
    });
}

FileReport inspectJob(const std::string& path, const JobContext& context) {
    using namespace detail;
    return runJob(context, [] {}, [&](std::chrono::steady_clock::time_point t0, const JobReport& report) {
        ProgressScope reading(report, "read", 0);
        FileReport r = inspectFile(path);
        reading.finish();
        report.stage("read", secondsSince(t0));
        return r;
    });
}

std::string sliceSummaryText(const SliceJobResult& r, const SliceJobOptions& a) {
    const Slice& s = r.slice;
    const char* u = axisName(s.uAxis);
    const char* v = axisName(s.vAxis);
    const char* ax = axisName(s.axis);
    const size_t empty = size_t(s.width) * size_t(s.height) - s.activeCount - s.invalidCount;
    const std::string unit = s.unit.empty() ? "" : " " + s.unit;
    char buf[1024];
    std::string o;
    std::snprintf(buf, sizeof buf, "slice %s of %s: grid '%s' (%s%s%s), voxels %s=@%d (world %s = %.6g)\n",
                  a.request.plane.text.c_str(), s.file.c_str(), s.grid.c_str(), s.valueType.c_str(),
                  s.channels == 3 || s.valueType.rfind("vec3", 0) == 0 ? ", " : "",
                  s.valueType.rfind("vec3", 0) == 0 ? sliceComponentName(s.component) : "", ax,
                  s.index, ax, s.world);
    o += buf;
    std::snprintf(buf, sizeof buf, "  frame: %s @%d..@%d (right), %s @%d..@%d (up), %dx%d voxels: %zu active, "
                  "%zu NaN/Inf, %zu empty\n", u, s.uMin, s.uMin + s.width - 1, v, s.vMin,
                  s.vMin + s.height - 1, s.width, s.height, s.activeCount, s.invalidCount, empty);
    o += buf;
    if (a.raw) {
        std::snprintf(buf, sizeof buf, "  values: min %.6g, max %.6g%s; raw values, one pixel per voxel (%dx%d)\n",
                      s.minValue, s.maxValue, unit.c_str(), s.width, s.height);
        o += buf;
    } else {
        std::snprintf(buf, sizeof buf, "  values: min %.6g, max %.6g%s; shown %s %.6g .. %.6g, %s\n",
                      s.minValue, s.maxValue, unit.c_str(), r.scale.log ? "log" : "linear", r.scale.lo,
                      r.scale.hi, s.channels == 3 ? "true colour" : colorMapName(a.style.map));
        o += buf;
        std::snprintf(buf, sizeof buf, "  image: %dx%d px (slice %dx%d px%s)\n", r.layout.imageWidth,
                      r.layout.imageHeight, r.layout.sliceWidth, r.layout.sliceHeight,
                      a.style.legend ? ", legend below" : "");
        o += buf;
    }
    return o + "  wrote " + a.output + "\n";
}

std::string sliceSummaryJson(const SliceJobResult& r, const SliceJobOptions& a, const std::string& path) {
    const Slice& slice = r.slice;
    nlohmann::ordered_json j;
    j["file"] = path;
    j["grid"] = slice.grid;
    j["type"] = slice.valueType;
    j["component"] = sliceComponentName(slice.component);
    j["unit"] = slice.unit;
    j["axis"] = axisName(slice.axis);
    j["index"] = slice.index;
    j["world"] = slice.world;
    j["u_axis"] = axisName(slice.uAxis);
    j["v_axis"] = axisName(slice.vAxis);
    j["u_min"] = slice.uMin;
    j["v_min"] = slice.vMin;
    j["width_voxels"] = slice.width;
    j["height_voxels"] = slice.height;
    j["active_voxels"] = slice.activeCount;
    j["invalid_voxels"] = slice.invalidCount;
    j["min"] = slice.minValue;
    j["max"] = slice.maxValue;
    if (!a.raw) {
        j["scale"] = r.scale.log ? "log" : "linear";
        j["range"] = {r.scale.lo, r.scale.hi};
        j["colormap"] = slice.channels == 3 ? "rgb" : colorMapName(a.style.map);
        j["image_size"] = {r.layout.imageWidth, r.layout.imageHeight};
        j["slice_size"] = {r.layout.sliceWidth, r.layout.sliceHeight};
        j["legend"] = a.style.legend;
    }
    j["raw"] = a.raw;
    j["output"] = a.output;
    return dumpJsonText(j);
}

}  // namespace vdb_bake
