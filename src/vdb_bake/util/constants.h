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

}  // namespace vdb_bake
