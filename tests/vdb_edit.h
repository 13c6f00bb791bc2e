// Editing a VDB file as a corrupting tool would: one voxel of one grid set to a value, every other
// grid and the file's metadata kept (tests of the checks a cache gets on load).
#pragma once

#include <string>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

namespace vdb_bake::test {

/// Copies the VDB file @p from to @p to with the first active voxel of the grid named @p grid (of
/// type GridT) set to @p value; returns that voxel. A missing or empty grid fails the test.
/// The grid's value checksum (vdbio/vdb_file.h) is dropped, as a tool that rewrites the grid
/// would (and as files written before checksums have none), so the load's value checks see the
/// value; with @p keepChecksum it stays, as when a bit of the file flipped.
template <typename GridT>
openvdb::Coord withFirstVoxelSet(const std::string& from, const std::string& to, const std::string& grid,
                                 const typename GridT::ValueType& value, bool keepChecksum = false) {
    openvdb::initialize();
    openvdb::io::File in(from);
    in.open(false);
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    openvdb::Coord at;
    bool found = false;
    for (auto& g : *grids)
        if (g->getName() == grid) {
            auto typed = openvdb::gridPtrCast<GridT>(g);
            EXPECT_TRUE(typed) << grid;
            if (!typed) continue;
            auto it = typed->cbeginValueOn();
            EXPECT_TRUE(bool(it)) << grid;
            if (!it) continue;
            at = it.getCoord();
            typed->tree().setValueOn(at, value);
            if (!keepChecksum) typed->removeMeta("vdb_bake_value_checksum");
            found = true;
        }
    EXPECT_TRUE(found) << from << ": no grid " << grid;
    openvdb::io::File(to).write(*grids, *meta);
    return at;
}

}  // namespace vdb_bake::test
