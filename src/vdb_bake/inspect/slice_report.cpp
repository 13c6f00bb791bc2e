#include "vdb_bake/inspect/slice_report.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "vdb_bake/inspect/json_text.h"

namespace vdb_bake {

std::string sliceSummaryText(const SliceSummary& a) {
    const Slice& s = a.slice;
    const char* u = axisName(s.uAxis);
    const char* v = axisName(s.vAxis);
    const char* ax = axisName(s.axis);
    const size_t empty = size_t(s.width) * size_t(s.height) - s.activeCount - s.invalidCount;
    const std::string unit = s.unit.empty() ? "" : " " + s.unit;
    char buf[1024];
    std::string o;
    std::snprintf(buf, sizeof buf,
                  "slice %s of %s: grid '%s' (%s%s%s), voxels %s=@%d (world %s = %.6g)\n",
                  a.plane.c_str(), s.file.c_str(), s.grid.c_str(), s.valueType.c_str(),
                  s.channels == 3 || s.valueType.rfind("vec3", 0) == 0 ? ", " : "",
                  s.valueType.rfind("vec3", 0) == 0 ? sliceComponentName(s.component) : "", ax,
                  s.index, ax, s.world);
    o += buf;
    std::snprintf(buf, sizeof buf,
                  "  frame: %s @%d..@%d (right), %s @%d..@%d (up), %dx%d voxels: %zu active, "
                  "%zu NaN/Inf, %zu empty\n",
                  u, s.uMin, s.uMin + s.width - 1, v, s.vMin, s.vMin + s.height - 1, s.width,
                  s.height, s.activeCount, s.invalidCount, empty);
    o += buf;
    if (a.raw) {
        std::snprintf(buf, sizeof buf,
                      "  values: min %.6g, max %.6g%s; raw values, one pixel per voxel (%dx%d)\n",
                      s.minValue, s.maxValue, unit.c_str(), s.width, s.height);
        o += buf;
    } else {
        std::snprintf(
            buf, sizeof buf, "  values: min %.6g, max %.6g%s; shown %s %.6g .. %.6g, %s\n",
            s.minValue, s.maxValue, unit.c_str(), a.scale.log ? "log" : "linear", a.scale.lo,
            a.scale.hi, s.channels == 3 ? "true colour" : colorMapName(a.style.mapOrDefault()));
        o += buf;
        std::snprintf(buf, sizeof buf, "  image: %dx%d px (slice %dx%d px%s)\n",
                      a.layout.imageWidth, a.layout.imageHeight, a.layout.sliceWidth,
                      a.layout.sliceHeight, a.style.legend ? ", legend below" : "");
        o += buf;
    }
    return o + "  wrote " + a.output + "\n";
}

std::string sliceSummaryJson(const SliceSummary& a) {
    const Slice& slice = a.slice;
    nlohmann::ordered_json j;
    j["file"] = a.file;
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
        j["scale"] = a.scale.log ? "log" : "linear";
        j["range"] = {a.scale.lo, a.scale.hi};
        j["colormap"] = slice.channels == 3 ? "rgb" : colorMapName(a.style.mapOrDefault());
        j["image_size"] = {a.layout.imageWidth, a.layout.imageHeight};
        j["slice_size"] = {a.layout.sliceWidth, a.layout.sliceHeight};
        j["legend"] = a.style.legend;
    }
    j["raw"] = a.raw;
    j["output"] = a.output;
    return dumpJsonText(j);
}

}  // namespace vdb_bake
