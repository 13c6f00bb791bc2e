// Fuzzes loading a .vdb: a voxel cache (the VDB check, OpenVDB's reader and vdb_bake's grid and
// metadata checks), the memory estimate that reads only the file's grid statistics, and a
// kd-tree photon map (point grids, read only when vdb_bake's checksum vouches for them).
#include "fuzz_input.h"
#include "vdb_bake/baseline/photon_map_io.h"
#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/memory_estimate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = vdb_bake::fuzz::writeInput("cache.vdb", data, size);
    vdb_bake::estimateCacheLoadMemory(path);
    vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadCache(path); });
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadPhotonMap(path); });
}
