// A tiny built-in bitmap font for labels in inspection images (slice legends).
//
// Pipeline position: a helper of the inspection images (inspect/slice_image.h); no file I/O, no
// dependency. OpenImageIO's ImageBufAlgo::render_text needs FreeType and a font file on the
// machine, which a render-farm node or a container often lacks; a 5x7 pixel font drawn here
// works everywhere and gives the same pixels on every machine.
//
// Glyphs cover printable ASCII (32..126) in a 5x7 cell; text advances 6 pixels per character
// and lines are 9 pixels apart, both times the integer scale. Other bytes draw as '?'.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vdb_bake {

inline constexpr int kGlyphWidth = 5, kGlyphHeight = 7;
inline constexpr int kGlyphAdvance = 6, kLineAdvance = 9;  ///< pixels at scale 1

/// Rows of the glyph for @p c, top row first; bit 4 is the leftmost column.
const uint8_t* glyphRows(char c);

/// An 8-bit RGBA image, row-major, top row first (sRGB-encoded colour, straight alpha).
struct Canvas {
    int width = 0, height = 0;
    std::vector<uint8_t> rgba;

    Canvas() = default;
    Canvas(int w, int h, const uint8_t fill[4]);
    uint8_t* pixel(int x, int y) {
        return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
    }
    const uint8_t* pixel(int x, int y) const {
        return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
    }
    /// Fills the rectangle [x0, x1) x [y0, y1), clipped to the canvas.
    void fillRect(int x0, int y0, int x1, int y1, const uint8_t color[4]);
};

/// Width in pixels of @p text drawn at @p scale (no trailing gap).
int textWidth(const std::string& text, int scale);

/// Draws @p text with its top-left corner at (@p x, @p y), clipped to the canvas. Only glyph
/// pixels are written.
void drawText(Canvas& canvas, int x, int y, const std::string& text, int scale,
              const uint8_t color[4]);

}  // namespace vdb_bake
