// Explicit instantiation definitions of OpenVDB grid types declared extern in openvdb.h
// (VDB_BAKE_OPENVDB_LEAVES; the reason is there). Split over three files so that a 2-core
// build compiles them in parallel.
#define VDB_BAKE_OPENVDB_INSTANTIATING
#include "vdb_bake/util/openvdb.h"

VDB_BAKE_OPENVDB_GRID_CLASSES(template, vdb_bake::openvdb_leaf::PointData)
VDB_BAKE_OPENVDB_GRID_CLASSES(template, vdb_bake::openvdb_leaf::PointIndex)
