// False-colour maps for inspection images: a value in [0, 1] to an sRGB colour.
//
// Pipeline position: a helper of the inspection images (inspect/slice_image.h).
// viridis and inferno are matplotlib's perceptually uniform maps (luminance rises
// monotonically, readable in grey and by colour-blind viewers), evaluated as degree-6
// polynomial fits: within 0.03 per channel of matplotlib's colours at t = 0, 1/4, 1/2, 3/4, 1
// (tests/inspect/colormap_test.cpp; the largest, 0.025, is inferno's blue at 1/4). Close
// enough for a legend, not a replacement for the tables. gray is a plain sRGB ramp.
#pragma once

#include <array>
#include <string>
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

enum class ColorMap { Viridis, Inferno, Gray };
/// "grey" is read too, not listed.
inline constexpr EnumName<ColorMap> kColorMapNames[] = {{ColorMap::Viridis, "viridis"},
                                                        {ColorMap::Inferno, "inferno"},
                                                        {ColorMap::Gray, "gray"},
                                                        {ColorMap::Gray, "grey", false}};

/// "viridis" | "inferno" | "gray"; throws UsageError naming --colormap otherwise.
ColorMap parseColorMap(const std::string& name);
const char* colorMapName(ColorMap map);

/// sRGB-encoded colour in [0, 1]^3 of @p t (clamped to [0, 1]; NaN maps to 0).
std::array<float, 3> colorMapSrgb(ColorMap map, float t);

}  // namespace vdb_bake
