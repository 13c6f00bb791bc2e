#include "vdb_bake/inspect/slice_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "vdb_bake/render/image_io.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

constexpr uint8_t kPanel[4] = {32, 32, 32, 255};
constexpr uint8_t kInk[4] = {235, 235, 235, 255};
constexpr uint8_t kEmpty[4] = {0, 0, 0, 0};
constexpr uint8_t kInvalid[4] = {255, 0, 255, 255};
constexpr int kAutoMinPixels = 512;  // automatic scale: longer slice side at least this

std::string lowerExtension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    return ext;
}

uint8_t toByte(float v) {
    return uint8_t(std::lround(std::clamp(v, 0.f, 1.f) * 255.f));
}

float srgbEncode(float v) {
    v = std::clamp(v, 0.f, 1.f);
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
}

float srgbDecode(float v) {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
}

int legendHeight(int fontScale) {
    const int pad = 6 * fontScale, line = kLineAdvance * fontScale;
    return pad + 2 * line + pad / 2 + 10 * fontScale + 3 * fontScale + line + pad;
}

}  // namespace

float SliceScale::normalize(double v) const {
    if (std::isnan(v)) return 0.f;
    double t;
    if (log) {
        if (v <= 0.0) return 0.f;
        const double a = std::log10(lo), b = std::log10(hi);
        t = b > a ? (std::log10(v) - a) / (b - a) : (v > lo ? 1.0 : 0.0);
    } else {
        t = hi > lo ? (v - lo) / (hi - lo) : (v > lo ? 1.0 : 0.0);
    }
    return float(std::clamp(t, 0.0, 1.0));
}

SliceScale chooseScale(const Slice& slice, const SliceStyle& style) {
    SliceScale s;
    s.log = style.log;
    if (style.haveRange) {
        if (!std::isfinite(style.rangeMin) || !std::isfinite(style.rangeMax) ||
            !(style.rangeMin < style.rangeMax))
            throw UsageError(VDB_OPT("range") ": expected MIN,MAX with MIN < MAX, got " +
                             number(style.rangeMin) + "," + number(style.rangeMax));
        if (style.log && !(style.rangeMin > 0.0))
            throw UsageError(VDB_OPT("range") ": MIN must be > 0 with " VDB_OPT("log") ", got " +
                             number(style.rangeMin));
        s.lo = style.rangeMin;
        s.hi = style.rangeMax;
        return s;
    }
    s.lo = slice.minValue;
    s.hi = slice.maxValue;
    if (style.log) {
        if (!(slice.maxValue > 0.0))
            throw UsageError(VDB_OPT("log") ": the slice has no values > 0 (maximum " +
                             number(slice.maxValue) + "); use a linear scale or " VDB_OPT("range"));
        s.hi = slice.maxValue;
        s.lo = std::max(slice.minPositive, s.hi * 1e-6);
    }
    return s;
}

SliceLayout layoutSlice(const Slice& slice, const SliceStyle& style) {
    SliceLayout l;
    if (style.width != 0 && style.pixelsPerVoxel != 0)
        throw UsageError(
            VDB_OPT("width") " and " VDB_OPT("pixels_per_voxel") " are mutually exclusive");
    if (style.width < 0 || style.width > kMaxSliceImageSide)
        throw UsageError(VDB_OPT("width") ": must be in [1, " + std::to_string(kMaxSliceImageSide) +
                         "]");
    if (style.pixelsPerVoxel < 0 || style.pixelsPerVoxel > 1024)
        throw UsageError(VDB_OPT("pixels_per_voxel") ": must be in [1, 1024]");
    int64_t w, h;
    if (style.width > 0) {
        w = style.width;
        h = std::max<int64_t>(1, std::llround(double(style.width) * slice.height / slice.width));
    } else {
        const int longer = std::max(slice.width, slice.height);
        const int ppv = style.pixelsPerVoxel > 0
                            ? style.pixelsPerVoxel
                            : std::max(1, (kAutoMinPixels + longer - 1) / longer);
        w = int64_t(slice.width) * ppv;
        h = int64_t(slice.height) * ppv;
    }
    if (w > kMaxSliceImageSide || h > kMaxSliceImageSide)
        throw UsageError("slice image would be " + std::to_string(w) + "x" + std::to_string(h) +
                         " pixels (at most " + std::to_string(kMaxSliceImageSide) +
                         " per side); lower " VDB_OPT("pixels_per_voxel") " or " VDB_OPT("width"));
    l.sliceWidth = int(w);
    l.sliceHeight = int(h);
    l.imageWidth = l.sliceWidth;
    l.imageHeight = l.sliceHeight;
    l.legendTop = l.imageHeight;
    if (!style.legend) return l;
    l.fontScale = l.sliceWidth >= 400 ? 2 : 1;
    const int fs = l.fontScale, pad = 6 * fs, line = kLineAdvance * fs;
    const SliceLegendText text = legendText(slice, style, chooseScale(slice, style));
    int need = std::max(textWidth(text.caption, fs), textWidth(text.detail, fs));
    need = std::max(need, textWidth(text.labels[0], fs) + textWidth(text.labels[1], fs) +
                              textWidth(text.labels[2], fs) + 4 * kGlyphAdvance * fs);
    l.imageWidth = std::max(l.sliceWidth, need + 2 * pad);
    l.imageHeight = l.sliceHeight + legendHeight(fs);
    l.barLeft = pad;
    l.barRight = l.imageWidth - pad;
    l.barTop = l.legendTop + pad + 2 * line + pad / 2;
    l.barBottom = l.barTop + 10 * fs;
    return l;
}

SliceLegendText legendText(const Slice& slice, const SliceStyle& style, const SliceScale& scale) {
    SliceLegendText t;
    t.caption = slice.quantity + (slice.unit.empty() ? "" : " (" + slice.unit + ")") + "  " +
                axisName(slice.axis) + "=" + number(slice.world) + " (@" +
                std::to_string(slice.index) + ")";
    t.detail = std::string(scale.log ? "log" : "linear") + ", " +
               (slice.channels == 3 ? "rgb" : colorMapName(style.mapOrDefault())) +
               "; empty: transparent";
    if (slice.invalidCount) t.detail += ", NaN/Inf: magenta";
    const double mid = scale.log ? std::sqrt(scale.lo * scale.hi) : 0.5 * (scale.lo + scale.hi);
    t.labels[0] = number(scale.lo);
    t.labels[1] = number(mid);
    t.labels[2] = number(scale.hi);
    return t;
}

void sliceColor(const Slice& slice, const SliceStyle& style, const SliceScale& scale,
                const float* value, uint8_t out[4]) {
    if (slice.channels == 3) {
        for (int k = 0; k < 3; ++k) out[k] = toByte(srgbEncode(scale.normalize(value[k])));
    } else {
        const auto c = colorMapSrgb(style.mapOrDefault(), scale.normalize(value[0]));
        for (int k = 0; k < 3; ++k) out[k] = toByte(c[size_t(k)]);
    }
    out[3] = 255;
}

Canvas renderSliceImage(const Slice& slice, const SliceStyle& style) {
    const SliceLayout l = layoutSlice(slice, style);
    const SliceScale scale = chooseScale(slice, style);
    Canvas canvas(l.imageWidth, l.imageHeight, kEmpty);
    // Per pixel the voxel under its top-left corner: exact integer blocks with pixels per voxel.
    std::vector<int> column(size_t(l.sliceWidth)), row(size_t(l.sliceHeight));
    for (int x = 0; x < l.sliceWidth; ++x)
        column[size_t(x)] = int(int64_t(x) * slice.width / l.sliceWidth);
    for (int y = 0; y < l.sliceHeight; ++y)
        row[size_t(y)] = int(int64_t(y) * slice.height / l.sliceHeight);
    for (int y = 0; y < l.sliceHeight; ++y)
        for (int x = 0; x < l.sliceWidth; ++x) {
            const size_t p = slice.at(column[size_t(x)], row[size_t(y)]);
            uint8_t c[4];
            if (slice.state[p] == Slice::kEmpty)
                std::copy(kEmpty, kEmpty + 4, c);
            else if (slice.state[p] == Slice::kInvalid)
                std::copy(kInvalid, kInvalid + 4, c);
            else
                sliceColor(slice, style, scale, &slice.values[p * size_t(slice.channels)], c);
            std::copy(c, c + 4, canvas.pixel(x, y));
        }
    if (!style.legend) return canvas;

    const int fs = l.fontScale, pad = 6 * fs, line = kLineAdvance * fs;
    canvas.fillRect(0, l.legendTop, l.imageWidth, l.imageHeight, kPanel);
    const SliceLegendText text = legendText(slice, style, scale);
    drawText(canvas, pad, l.legendTop + pad, text.caption, fs, kInk);
    drawText(canvas, pad, l.legendTop + pad + line, text.detail, fs, kInk);
    // The bar samples the map at the value each column stands for, so it reads like the slice.
    const int barW = l.barRight - l.barLeft;
    for (int x = 0; x < barW; ++x) {
        const double f = barW > 1 ? double(x) / (barW - 1) : 0.0;
        const double v = scale.log ? scale.lo * std::pow(scale.hi / scale.lo, f)
                                   : scale.lo + f * (scale.hi - scale.lo);
        const float vv[3] = {float(v), float(v), float(v)};
        uint8_t c[4];
        sliceColor(slice, style, scale, vv, c);
        canvas.fillRect(l.barLeft + x, l.barTop, l.barLeft + x + 1, l.barBottom, c);
    }
    const int tickBottom = l.barBottom + 3 * fs;
    const int labelTop = tickBottom + fs;
    const int ticks[3] = {l.barLeft, l.barLeft + barW / 2, l.barRight - fs};
    for (int k = 0; k < 3; ++k)
        canvas.fillRect(ticks[k], l.barBottom, ticks[k] + fs, tickBottom, kInk);
    drawText(canvas, l.barLeft, labelTop, text.labels[0], fs, kInk);
    const int midW = textWidth(text.labels[1], fs);
    drawText(canvas, l.barLeft + barW / 2 - midW / 2, labelTop, text.labels[1], fs, kInk);
    drawText(canvas, l.barRight - textWidth(text.labels[2], fs), labelTop, text.labels[2], fs,
             kInk);
    return canvas;
}

void checkSliceOutput(const std::string& path, bool raw) {
    const std::string ext = lowerExtension(path);
    if (raw && ext != ".exr")
        throw UsageError(path + ": " VDB_OPT("raw") " writes values as float, use an .exr output");
    if (ext != ".png" && ext != ".exr")
        throw UsageError(path + ": slice images are .png or .exr, not '" + ext + "'");
}

void writeSliceImage(const Canvas& canvas, const std::string& path, const std::string& description,
                     const Interrupter* interrupter) {
    checkSliceOutput(path, false);
    if (lowerExtension(path) == ".png") {
        ImageEncoding enc{canvas.width, canvas.height, 4, PixelType::UInt8, {}, -1, {}};
        enc.attributes = {{"oiio:ColorSpace", "sRGB"}, {"ImageDescription", description}};
        writeEncodedImage(path, enc, PixelType::UInt8, canvas.rgba.data(), interrupter);
        return;
    }
    ImageEncoding enc{canvas.width, canvas.height, 4, PixelType::Float, {}, -1, {}};
    enc.attributes = {{"ImageDescription", description}, {"compression", "zip"}};
    std::vector<float> px(canvas.rgba.size());
    for (size_t i = 0; i < px.size(); i += 4) {
        for (size_t k = 0; k < 3; ++k) px[i + k] = srgbDecode(canvas.rgba[i + k] / 255.f);
        px[i + 3] = canvas.rgba[i + 3] / 255.f;
    }
    writeEncodedImage(path, enc, PixelType::Float, px.data(), interrupter);
}

void writeSliceValues(const Slice& slice, const std::string& path, const Interrupter* interrupter) {
    checkSliceOutput(path, true);
    const int nc = slice.channels + 1;
    ImageEncoding enc{slice.width, slice.height, nc, PixelType::Float, {}, nc - 1, {}};
    enc.channelNames = slice.channels == 3 ? std::vector<std::string>{"R", "G", "B", "A"}
                                           : std::vector<std::string>{"Y", "A"};
    // Pixel (i, j) is index-space voxel (u_min + i, v_max - j) on the plane.
    enc.attributes = {{"compression", "zip"},
                      {"vdb_bake:file", slice.file},
                      {"vdb_bake:grid", slice.grid},
                      {"vdb_bake:component", sliceComponentName(slice.component)},
                      {"vdb_bake:axis", axisName(slice.axis)},
                      {"vdb_bake:index", slice.index},
                      {"vdb_bake:world", std::vector<float>{float(slice.world)}},
                      {"vdb_bake:u_axis", axisName(slice.uAxis)},
                      {"vdb_bake:v_axis", axisName(slice.vAxis)},
                      {"vdb_bake:u_min", slice.uMin},
                      {"vdb_bake:v_max", slice.vMin + slice.height - 1},
                      {"vdb_bake:voxel_size",
                       std::vector<float>{float(slice.voxelSize[0]), float(slice.voxelSize[1]),
                                          float(slice.voxelSize[2])}}};
    std::vector<float> px(size_t(slice.width) * size_t(slice.height) * size_t(nc), 0.f);
    for (size_t p = 0; p < slice.state.size(); ++p) {
        if (slice.state[p] == Slice::kEmpty) continue;
        for (int k = 0; k < slice.channels; ++k)
            px[p * size_t(nc) + size_t(k)] = slice.values[p * size_t(slice.channels) + size_t(k)];
        px[p * size_t(nc) + size_t(nc - 1)] = 1.f;
    }
    writeEncodedImage(path, enc, PixelType::Float, px.data(), interrupter);
}

}  // namespace vdb_bake
