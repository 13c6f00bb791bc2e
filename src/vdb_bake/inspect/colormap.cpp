#include "vdb_bake/inspect/colormap.h"

#include <algorithm>
#include <cmath>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

// Degree-6 least-squares polynomial fits of matplotlib's viridis and inferno (sRGB), per
// channel, coefficients of t^0 .. t^6. The tables themselves are 256 entries each; the fits
// are smooth and need no interpolation (error: see colormap.h).
constexpr double kViridis[7][3] = {
    {0.2777273272234177, 0.005407344544966578, 0.3340998053353061},
    {0.1050930431085774, 1.404613529898575, 1.384590162594685},
    {-0.3308618287255563, 0.214847559468213, 0.09509516302823659},
    {-4.634230498983486, -5.799100973351585, -19.33244095627987},
    {6.228269936347081, 14.17993336680509, 56.69055260068105},
    {4.776384997670288, -13.74514537774601, -65.35303263337234},
    {-5.435455855934631, 4.645852612178535, 26.3124352495832},
};
constexpr double kInferno[7][3] = {
    {0.0002189403691192265, 0.001651004631001012, -0.01948089843709184},
    {0.1065134194856116, 0.5639564367884091, 3.932712388889277},
    {11.60249308247187, -3.972853965665698, -15.9423941062914},
    {-41.70399613139459, 17.43639888205313, 44.35414519872813},
    {77.162935699427, -33.40235894210092, -81.80730925738993},
    {-71.31942824499214, 32.62606426397723, 73.20951985803202},
    {25.13112622477341, -12.24266895238567, -23.07032500287172},
};

std::array<float, 3> polynomial(const double (&c)[7][3], double t) {
    std::array<float, 3> out{};
    for (int ch = 0; ch < 3; ++ch) {
        double v = c[6][ch];
        for (int k = 5; k >= 0; --k) v = v * t + c[k][ch];
        out[size_t(ch)] = float(std::clamp(v, 0.0, 1.0));
    }
    return out;
}

}  // namespace

ColorMap parseColorMap(const std::string& name) {
    return parseEnum(kColorMapNames, name, "colormap", "map");
}

const char* colorMapName(ColorMap map) {
    return enumName(kColorMapNames, map);
}

std::array<float, 3> colorMapSrgb(ColorMap map, float t) {
    const double x = std::isnan(t) ? 0.0 : std::clamp(double(t), 0.0, 1.0);
    switch (map) {
        case ColorMap::Viridis:
            return polynomial(kViridis, x);
        case ColorMap::Inferno:
            return polynomial(kInferno, x);
        case ColorMap::Gray:
            break;
    }
    return {float(x), float(x), float(x)};
}

}  // namespace vdb_bake
