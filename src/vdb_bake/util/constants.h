// Mathematical and numeric constants, defined once for the whole library.
#pragma once

namespace vdb_bake {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kFourPi = 4.0 * kPi;  // exact: a power-of-two multiple
/// 1/pi in float, for the diffuse BRDF albedo/pi on the render's float path.
inline constexpr float kInvPiF = 0.318309886183790671538f;
/// Largest finite half float (IEEE binary16): a cache grid or an .exr written with --half must
/// stay within it (vdbio/cache_io.cpp, render/image_io.cpp).
inline constexpr float kHalfMax = 65504.f;
/// Smallest normal half float, 2^-14: a grid or image whose largest value is below it (and not
/// zero) would be stored as subnormals with fewer digits, or as zero below 6e-8 (an all-black
/// --half cache of a dim scene), and is refused as kHalfMax's excess is.
inline constexpr float kHalfMinNormal = 6.103515625e-05f;

}  // namespace vdb_bake
