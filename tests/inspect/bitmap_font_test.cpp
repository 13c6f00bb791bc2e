#include "vdb_bake/inspect/bitmap_font.h"

#include <bitset>
#include <set>

#include <gtest/gtest.h>

namespace vdb_bake {
namespace {

std::vector<uint8_t> rowsOf(char c) {
    const uint8_t* r = glyphRows(c);
    return std::vector<uint8_t>(r, r + kGlyphHeight);
}

TEST(BitmapFont, EveryPrintableGlyphIsDistinctAndInked) {
    std::set<std::vector<uint8_t>> seen;
    for (char c = 33; c < 127; ++c) {
        const auto rows = rowsOf(c);
        int ink = 0;
        for (uint8_t r : rows) {
            EXPECT_EQ(r >> kGlyphWidth, 0) << c;  // only 5 columns
            ink += int(std::bitset<8>(r).count());
        }
        EXPECT_GT(ink, 1) << c;
        EXPECT_TRUE(seen.insert(rows).second) << "glyph '" << c << "' duplicates another";
    }
    for (uint8_t r : rowsOf(' ')) EXPECT_EQ(r, 0);
    EXPECT_EQ(rowsOf('\t'), rowsOf('?'));  // anything else draws as '?'
    EXPECT_EQ(rowsOf(char(200)), rowsOf('?'));
}

TEST(BitmapFont, DrawsExactlyTheGlyphPixelsScaled) {
    const uint8_t bg[4] = {0, 0, 0, 0}, ink[4] = {9, 8, 7, 255};
    Canvas c(40, 20, bg);
    drawText(c, 1, 2, "1.", 2, ink);
    EXPECT_EQ(textWidth("1.", 2), (2 * kGlyphAdvance - 1) * 2);
    EXPECT_EQ(textWidth("", 3), 0);
    // '1' occupies columns 1 + [0, 10), '.' starts at 1 + 12.
    const uint8_t* one = glyphRows('1');
    const uint8_t* dot = glyphRows('.');
    int inked = 0;
    for (int y = 0; y < c.height; ++y)
        for (int x = 0; x < c.width; ++x) {
            bool expect = false;
            const int gy = (y - 2) / 2;
            if (y >= 2 && gy < kGlyphHeight) {
                if (x >= 1 && x < 11) expect = one[gy] & (1u << (4 - (x - 1) / 2));
                if (x >= 13 && x < 23) expect = dot[gy] & (1u << (4 - (x - 13) / 2));
            }
            EXPECT_EQ(c.pixel(x, y)[3] == 255, expect) << x << "," << y;
            inked += c.pixel(x, y)[3] == 255;
        }
    EXPECT_GT(inked, 0);
    // Clipped at the canvas edges without writing outside.
    drawText(c, 35, 15, "WW", 3, ink);
    drawText(c, -10, -10, "W", 3, ink);
}

}  // namespace
}  // namespace vdb_bake
