// Writing a photon dump (`bake --dump-photons`, photons/photon_dump.h) as a PointDataGrid that
// Houdini and vdb_print read.
//
// Pipeline position: photons -> **dump file** (vdbio/point_file.h writes the points).
#pragma once

#include <cstdint>
#include <string>

#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

/// What the dump file records besides the points (file metadata).
struct PhotonDumpInfo {
    std::string sceneFile;
    uint64_t sceneHash = 0;
    double metersPerUnit = 1.0;
    uint64_t photons = 0;  ///< photons emitted by the bake
    uint64_t seed = 0;
    int maxDepth = 0;
    double radius = 0.0;   ///< footprint radius of the bake, world units
    double kernelH = 0.0;  ///< kernel radius h of the bake, world units
    std::string commandLine;
};

/// Writes the dump as PointDataGrid `photons` (attributes P, N, power scaled by the stride,
/// bounce) with the sampling recorded in metadata, atomically. Throws InputError on failure.
void savePhotonDump(const PhotonDump& dump, const PhotonDumpInfo& info, const std::string& path,
                    const Interrupter* interrupter = nullptr, OutputGroup* group = nullptr);

}  // namespace vdb_bake
