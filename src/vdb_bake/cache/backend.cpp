#include "vdb_bake/cache/backend.h"

#include "vdb_bake/util/error.h"

namespace vdb_bake {

const char* cacheBackendName(CacheBackend b) {
    switch (b) {
        case CacheBackend::Octree: return "octree";
        case CacheBackend::KdTreeKnn: return "kdtree-knn";
        case CacheBackend::KdTree1nn: return "kdtree-1nn";
    }
    return "?";
}

CacheBackend parseCacheBackend(const std::string& name) {
    for (CacheBackend b : kCacheBackends)
        if (name == cacheBackendName(b)) return b;
    throw UsageError("--cache-backend: unknown backend '" + name +
                     "' (use octree, kdtree-knn or kdtree-1nn)");
}

}  // namespace vdb_bake
