// Fuzzes loading a .vdb: a voxel cache (the VDB check, OpenVDB's reader and vdb_bake's grid and
// metadata checks) and the memory estimate that reads only the file's grid statistics.
//
// Not the photon-map reader: point grids are read under a checksum of their bytes, which stops
// corruption but not the fuzzer -- libFuzzer learns the compared hash and writes it into the
// file, and then reaches OpenVDB's unwalked point-grid reader (a session-5 finding, open; see
// docs/RELIABILITY.md). It goes back in once point grids are walked like volume trees.
#include "fuzz_input.h"
#include "vdb_bake/cache/cache_io.h"
#include "vdb_bake/cache/memory_estimate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = vdb_bake::fuzz::writeInput("cache.vdb", data, size);
    vdb_bake::estimateCacheLoadMemory(path);
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadCache(path); });
}
