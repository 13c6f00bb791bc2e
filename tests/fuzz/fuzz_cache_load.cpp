// Fuzzes loading a .vdb: a voxel cache (the VDB check, OpenVDB's reader and vdb_bake's grid and
// metadata checks), the memory estimate that reads only the file's grid statistics, and a
// kd-tree photon map (PointDataGrid: the point walk of the VDB check, then OpenVDB's reader).
//
// The photon-map reader also wants a checksum of the point grid's bytes, which libFuzzer learns
// and forges (session 5); the point walk, not the checksum, is what keeps OpenVDB's point reader
// safe, so forged inputs are fine here.
#include "fuzz_input.h"
#include "vdb_bake/vdbio/photon_map_io.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/pipeline/memory_estimate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = vdb_bake::fuzz::writeInput("cache.vdb", data, size);
    vdb_bake::estimateCacheLoadMemory(path);
    vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadPhotonMap(path); });
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadCache(path); });
}
