#include "vdb_bake/cache/query.h"

namespace vdb_bake {

CacheQuery::CacheQuery(const OctreeCache& cache)
    : mTable(cache.queryTable()), mAcc(cache.indexGrid().getConstAccessor()),
      mOrigin(cache.transform().indexToWorld(openvdb::Vec3d(0.0))),
      mInvS(float(1.0 / cache.voxelSize())) {}

}  // namespace vdb_bake
