// The names of the file metadata vdb_bake writes and reads (docs/CACHE_FORMAT.md): one constant
// per key, used by the writers, the readers and the Python module's Cache.info, so that a key
// is spelled once.
//
// Pipeline position: vdbio (every file read or written).
#pragma once

namespace vdb_bake::metaKey {

inline constexpr const char* kVersion = "vdb_bake_version";
inline constexpr const char* kCacheFormat = "cache_format";
inline constexpr const char* kCacheBackend = "cache_backend";
inline constexpr const char* kVoxelSize = "voxel_size";
inline constexpr const char* kResolution = "resolution";
inline constexpr const char* kSceneFile = "scene_file";
inline constexpr const char* kSceneHash = "scene_hash";
inline constexpr const char* kMetersPerUnit = "meters_per_unit";
inline constexpr const char* kPhotons = "photons";
inline constexpr const char* kRadius = "radius";
inline constexpr const char* kSeed = "seed";
inline constexpr const char* kMaxDepth = "max_depth";
inline constexpr const char* kMipLevels = "mip_levels";
inline constexpr const char* kKnn = "knn";
inline constexpr const char* kStoredPoints = "stored_points";
inline constexpr const char* kIrradianceUnits = "irradiance_units";
/// The display grids' names (cache_format 2): the albedo grid (`color` or `Cd`) and the radiance
/// grid (`emission`).
inline constexpr const char* kColorGrid = "color_grid";
inline constexpr const char* kEmissionGrid = "emission_grid";

}  // namespace vdb_bake::metaKey
