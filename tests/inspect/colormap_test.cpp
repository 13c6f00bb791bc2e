#include "vdb_bake/inspect/colormap.h"

#include <cmath>

#include <gtest/gtest.h>

#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

std::array<float, 3> hex(unsigned rgb) {
    return {((rgb >> 16) & 255) / 255.f, ((rgb >> 8) & 255) / 255.f, (rgb & 255) / 255.f};
}

// matplotlib's published colours at 0, 1/4, 1/2, 3/4 and 1; the fits stay within 0.03 (the
// largest deviation, 0.025, is inferno's blue at 1/4).
TEST(ColorMap, MatchesPublishedAnchors) {
    const float t[5] = {0.f, 0.25f, 0.5f, 0.75f, 1.f};
    const unsigned viridis[5] = {0x440154, 0x3b528b, 0x21918c, 0x5ec962, 0xfde725};
    const unsigned inferno[5] = {0x000004, 0x57106e, 0xbc3754, 0xf98e09, 0xfcffa4};
    for (int i = 0; i < 5; ++i) {
        const auto v = colorMapSrgb(ColorMap::Viridis, t[i]), ev = hex(viridis[i]);
        const auto f = colorMapSrgb(ColorMap::Inferno, t[i]), ef = hex(inferno[i]);
        for (size_t k = 0; k < 3; ++k) {
            EXPECT_NEAR(v[k], ev[k], 0.03f) << "viridis t=" << t[i] << " channel " << k;
            EXPECT_NEAR(f[k], ef[k], 0.03f) << "inferno t=" << t[i] << " channel " << k;
        }
    }
    const auto g = colorMapSrgb(ColorMap::Gray, 0.25f);
    EXPECT_EQ(g[0], 0.25f);
    EXPECT_EQ(g[2], 0.25f);
}

// The reason to use these maps: luminance grows monotonically, so brighter means more.
TEST(ColorMap, LuminanceIsMonotone) {
    for (ColorMap m : {ColorMap::Viridis, ColorMap::Inferno, ColorMap::Gray}) {
        double prev = -1.0;
        for (int i = 0; i <= 256; ++i) {
            const auto c = colorMapSrgb(m, float(i) / 256.f);
            double y = 0.0;
            const double w[3] = {0.2126, 0.7152, 0.0722};
            for (size_t k = 0; k < 3; ++k) {
                const double s = c[k];
                y += w[k] * (s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
            }
            EXPECT_GT(y, prev) << colorMapName(m) << " at " << i;
            prev = y;
        }
    }
}

TEST(ColorMap, ClampsAndParses) {
    EXPECT_EQ(colorMapSrgb(ColorMap::Viridis, -3.f), colorMapSrgb(ColorMap::Viridis, 0.f));
    EXPECT_EQ(colorMapSrgb(ColorMap::Viridis, 7.f), colorMapSrgb(ColorMap::Viridis, 1.f));
    EXPECT_EQ(colorMapSrgb(ColorMap::Inferno, NAN), colorMapSrgb(ColorMap::Inferno, 0.f));
    EXPECT_EQ(parseColorMap("inferno"), ColorMap::Inferno);
    EXPECT_EQ(parseColorMap("grey"), ColorMap::Gray);
    try {
        parseColorMap("jet");
        FAIL();
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "colormap: unknown map 'jet' (use viridis, inferno or gray)");
    }
}

}  // namespace
}  // namespace vdb_bake
