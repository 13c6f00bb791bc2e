#include "vdb_bake/cache/backend.h"

#include "vdb_bake/util/error.h"

namespace vdb_bake {

const char* cacheBackendName(CacheBackend b) {
    return enumName(kCacheBackendNames, b);
}

CacheBackend parseCacheBackend(const std::string& name) {
    return parseEnum(kCacheBackendNames, name, "cache_backend", "backend");
}

}  // namespace vdb_bake
