// The ranges of a material's and a light's values: the one rule that a JSON scene's material
// overrides and lights, Python's Scene.from_arrays and validateMaterial (scene/import.h) apply,
// so that the same values are accepted on every way in.
#pragma once

#include <array>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// A closed range of a material value and how messages say it. The JSON and Python readers check
/// the number as given, before it is rounded to float (1e300 is refused there as 1e300, not as the
/// inf it rounds to, and -1e-300 is refused, not taken as -0).
struct ValueRange {
    double lo, hi;
    const char* text;  ///< "in [0, 1]"
    /// False outside [lo, hi] and for NaN.
    bool admits(double x) const { return x >= lo && x <= hi; }
};
/// Per channel.
inline constexpr ValueRange kAlbedoRange{0, 1, "in [0, 1]"};
inline constexpr ValueRange kEmissionRange{0, kMaxEmission, "a radiance in [0, 1e+30] W/(sr m^2)"};
/// A light's amount, per channel (a JSON scene's lights, Scene.from_arrays'). Checked as given:
/// a point light of 1e300 W is refused as 1e300, not as the "power inf" it rounds to.
inline constexpr ValueRange kPowerRange{0, kMaxTotalPower, "a power in [0, 1e+30] W"};
inline constexpr ValueRange kIntensityRange{0, kMaxIntensity, "an intensity in [0, 1e+30] W/sr"};
inline constexpr ValueRange kIrradianceRange{0, kMaxIrradiance,
                                             "an irradiance in [0, 1e+30] W/m^2"};
inline constexpr ValueRange kRadianceRange{0, kMaxRadiance, "a radiance in [0, 1e+30] W/(sr m^2)"};
/// One of a material's surface-model parameters (scene/scene.h's Material), by the name JSON
/// scenes, Python and messages give it.
struct MaterialParameter {
    const char* key;
    float Material::*field;
    ValueRange range;
};
/// metallic, roughness, specular, ior, transmission.
inline constexpr std::array<MaterialParameter, 5> kMaterialParameters{{
    {"metallic", &Material::metallic, {0, 1, "in [0, 1]"}},
    {"roughness", &Material::roughness, {0, 1, "in [0, 1]"}},
    {"specular", &Material::specular, {0, 1, "in [0, 1]"}},
    {"ior", &Material::ior, {1, 1e6, "an index of refraction in [1, 1e6]"}},
    {"transmission", &Material::transmission, {0, 1, "in [0, 1]"}},
}};

}  // namespace vdb_bake
