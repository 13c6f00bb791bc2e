// Which irradiance cache a bake builds and a render reads (`--cache-backend`).
//
// Pipeline position: shared by the octree cache (cache/), the kd-tree baselines (baseline/) and
// the jobs (pipeline/). The octree texture is vdb_bake's method; the two kd-tree photon maps are
// the baselines it is measured against (baseline/photon_map.h).
#pragma once

#include <string>
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

enum class CacheBackend {
    Octree,     ///< the octree texture on OpenVDB trees (cache/cache.h)
    KdTreeKnn,  ///< Jensen's photon map: k nearest photons per estimate
    KdTree1nn   ///< Christensen's precomputed irradiance, one nearest neighbour per lookup
};

/// The names in files and on the command line, in `--help` order.
inline constexpr EnumName<CacheBackend> kCacheBackendNames[] = {
    {CacheBackend::Octree, "octree"},
    {CacheBackend::KdTreeKnn, "kdtree-knn"},
    {CacheBackend::KdTree1nn, "kdtree-1nn"}};

/// "octree", "kdtree-knn" or "kdtree-1nn" (the names in files and on the command line).
const char* cacheBackendName(CacheBackend b);

/// Parses a backend name; throws UsageError naming --cache-backend otherwise.
CacheBackend parseCacheBackend(const std::string& name);

/// True for the kd-tree photon-map baselines.
inline bool isPhotonMap(CacheBackend b) {
    return b != CacheBackend::Octree;
}

}  // namespace vdb_bake
