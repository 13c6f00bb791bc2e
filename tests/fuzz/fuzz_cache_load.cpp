// Fuzzes loading a .vdb cache (OpenVDB's reader and vdb_bake's grid/metadata checks), and the
// memory estimate that reads only the file's grid statistics.
#include "fuzz_input.h"
#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/memory_estimate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = vdb_bake::fuzz::writeInput("cache.vdb", data, size);
    vdb_bake::estimateCacheLoadMemory(path);
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadCache(path); });
}
