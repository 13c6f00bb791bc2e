// Writing points as one OpenVDB PointDataGrid in a .vdb file: the form Houdini reads as a point
// cloud and vdb_print lists. Shared by the kd-tree photon-map bakes (vdbio/photon_map_io)
// and the photon dump (photons/photon_dump).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

/// The attributes of a point file besides `P`; each array holds one value per point.
struct PointAttributes {
    std::vector<std::pair<std::string, const std::vector<openvdb::Vec3f>*>> vec3;
    std::vector<std::pair<std::string, const std::vector<int32_t>*>> int32;
};

/// Writes the points at world-space @p positions as PointDataGrid @p gridName with the
/// attributes @p attrs (stored uncompressed: NullCodec) and file metadata @p meta, atomically
/// (util/atomic_file). Points are grouped in voxels of ~8 points; inside a leaf their order is
/// the input order. Throws InputError naming @p path on failure.
void writePointFile(const std::string& path, const std::string& gridName,
                    const std::vector<openvdb::Vec3f>& positions, const PointAttributes& attrs,
                    const openvdb::MetaMap& meta, const Interrupter* interrupter = nullptr,
                    OutputGroup* group = nullptr);

}  // namespace vdb_bake
