// Explicit instantiation definitions of OpenVDB grid types declared extern in openvdb.h (the
// reason is there). Split over three files so that a 2-core build compiles them in parallel.
#define VDB_BAKE_OPENVDB_INSTANTIATING
#include "vdb_bake/util/openvdb.h"

VDB_BAKE_OPENVDB_POINT_DATA(template)
VDB_BAKE_OPENVDB_POINT_INDEX(template)
