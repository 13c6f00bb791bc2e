// False-colour images of grid slices, with a legend (`vdb_bake inspect --slice ... -o`).
//
// Pipeline position: turns a Slice (inspect/slice.h) into an image file; the last step of
// inspection, nothing depends on it.
//
// Layout: the slice occupies the top-left of the image, column i / row j of the slice covering
// pixels [i*sx, (i+1)*sx) x [j*sy, (j+1)*sy) with sx = sy = pixels per voxel (or the exact
// scale --width gives; each pixel then shows the voxel under its left/top edge). Below it a
// legend panel (opaque dark grey): the grid, component, unit and plane; the scale and colour
// map; a colour bar from the range minimum (left) to the maximum (right) with the minimum,
// middle and maximum values written under it. Empty (inactive) voxels are transparent
// (alpha 0, black), voxels holding NaN or Inf are magenta. Text uses the built-in bitmap font.
//
// Mapping: t = (v - lo) / (hi - lo), or (log10 v - log10 lo) / (log10 hi - log10 lo) with
// --log, clamped to [0, 1] (v <= 0 maps to 0 under --log), then the colour map. The range
// [lo, hi] defaults to the finite active values of this slice ([smallest positive, max] under
// --log, with lo raised to max * 1e-6 at most six decades down). hi <= lo (a constant slice)
// maps everything to 0. The rgb component maps each channel to t the same way and shows t as
// linear light, sRGB-encoded like `render`'s PNGs.
//
// Files: .png is 8-bit sRGB RGBA; .exr is the same picture as linear float RGBA. With
// `--raw` (.exr only) the file holds the sampled values themselves instead — one pixel per
// voxel, channels Y (or R,G,B for --component rgb) and A (1 = active voxel), no legend — with
// the plane and frame in `vdb_bake:*` attributes, for analysis in other tools.
#pragma once

#include <optional>
#include <string>

#include "vdb_bake/inspect/bitmap_font.h"
#include "vdb_bake/inspect/colormap.h"
#include "vdb_bake/inspect/slice.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

struct SliceStyle {
    std::optional<ColorMap> map;  ///< unset: viridis (a raw slice refuses one given)
    ColorMap mapOrDefault() const { return map.value_or(ColorMap::Viridis); }
    bool log = false;
    bool haveRange = false;  ///< use rangeMin/rangeMax instead of the slice's range
    double rangeMin = 0.0, rangeMax = 0.0;
    int pixelsPerVoxel =
        0;          ///< 0 = automatic: the smallest integer giving >= 512 px on the longer side
    int width = 0;  ///< slice width in pixels (excludes pixelsPerVoxel); 0 = unused
    bool legend = true;
};

/// Largest image side, pixels.
inline constexpr int kMaxSliceImageSide = 16384;

/// The value range an image maps to [0, 1].
struct SliceScale {
    double lo = 0.0, hi = 1.0;
    bool log = false;
    /// t in [0, 1] of the value @p v (see the mapping notes above).
    float normalize(double v) const;
};

/// The range used for @p slice under @p style. Throws UsageError for an invalid --range or
/// --log on a slice without positive values.
SliceScale chooseScale(const Slice& slice, const SliceStyle& style);

struct SliceLayout {
    int sliceWidth = 0, sliceHeight = 0;  ///< pixels of the slice region at the top left
    int imageWidth = 0, imageHeight = 0;
    int fontScale = 1;
    int legendTop = 0;  ///< first row of the legend panel (= imageHeight if none)
    int barLeft = 0, barRight = 0, barTop = 0,
        barBottom = 0;  ///< colour bar [left, right) x [top, bottom)
};

/// Pixel sizes for @p slice under @p style. Throws UsageError when the image would exceed
/// kMaxSliceImageSide or --width/--pixels-per-voxel are out of range.
SliceLayout layoutSlice(const Slice& slice, const SliceStyle& style);

/// The legend's text lines and value labels (min, middle, max), as drawn.
struct SliceLegendText {
    std::string caption, detail;
    std::string labels[3];
};
SliceLegendText legendText(const Slice& slice, const SliceStyle& style, const SliceScale& scale);

/// The 8-bit sRGB RGBA pixel of a voxel value (or of an rgb triple when slice.channels == 3).
void sliceColor(const Slice& slice, const SliceStyle& style, const SliceScale& scale,
                const float* value, uint8_t out[4]);

/// Draws the slice image (slice region and legend).
Canvas renderSliceImage(const Slice& slice, const SliceStyle& style);

/// Throws UsageError unless @p path ends in .png or .exr (.exr only when @p raw).
void checkSliceOutput(const std::string& path, bool raw);

/// Writes @p canvas as .png (8-bit sRGB) or .exr (linear float), atomically; @p description
/// goes into the ImageDescription attribute. Throws InputError on failure.
void writeSliceImage(const Canvas& canvas, const std::string& path, const std::string& description,
                     const Interrupter* interrupter = nullptr);

/// Writes the sampled values of @p slice to an .exr (see the notes above), atomically.
void writeSliceValues(const Slice& slice, const std::string& path,
                      const Interrupter* interrupter = nullptr);

}  // namespace vdb_bake
