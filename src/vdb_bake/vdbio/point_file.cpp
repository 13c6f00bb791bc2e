#include "vdb_bake/vdbio/point_file.h"

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>

#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/vdbio/vdb_file_check.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void writePointFile(const std::string& path, const std::string& gridName,
                    const std::vector<openvdb::Vec3f>& positions, const PointAttributes& attrs,
                    const openvdb::MetaMap& meta, const Interrupter* interrupter,
                    OutputGroup* group) {
    namespace pts = openvdb::points;
    openvdb::initialize();
    for (const auto& a : attrs.vec3)
        VDB_BAKE_CHECK(a.second->size() == positions.size(), "attribute size");
    for (const auto& a : attrs.int32)
        VDB_BAKE_CHECK(a.second->size() == positions.size(), "attribute size");
    const pts::PointAttributeVector<openvdb::Vec3f> wP(positions);
    // About 8 points per voxel keeps leaves full without making voxels huge; any size works
    // for reading, positions are stored as offsets inside their voxel.
    const float voxelSize = positions.empty() ? 1.f : pts::computeVoxelSize(wP, 8);
    auto xf = openvdb::math::Transform::createLinearTransform(voxelSize);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wP, *xf);
    auto grid = pts::createPointDataGrid<pts::NullCodec, pts::PointDataGrid>(*index, wP, *xf);
    for (const auto& [name, values] : attrs.vec3) {
        pts::appendAttribute<openvdb::Vec3f>(grid->tree(), name);
        pts::populateAttribute(grid->tree(), index->tree(), name,
                               pts::PointAttributeVector<openvdb::Vec3f>(*values));
    }
    for (const auto& [name, values] : attrs.int32) {
        pts::appendAttribute<int32_t>(grid->tree(), name);
        pts::populateAttribute(grid->tree(), index->tree(), name,
                               pts::PointAttributeVector<int32_t>(*values));
    }
    grid->setName(gridName);

    // A checksum of the point grid's bytes, stamped in after the write: vdb_bake reads point
    // grids only when it matches.
    openvdb::MetaMap fileMeta(meta);
    fileMeta.insertMeta(kPointsChecksumMeta, openvdb::StringMetadata(std::string(16, '0')));
    writeOutput(path, interrupter, group, [&](AtomicOutput& out) {
        const uint64_t bytes = writeVdbFile(out, openvdb::GridCPtrVec{grid}, fileMeta);
        stampPointGridsChecksum(out.tempPath(), path);
        out.finish(bytes);
    });
}

}  // namespace vdb_bake
