#include "vdb_bake/cache/query.h"

namespace vdb_bake {

CacheQuery::CacheQuery(const OctreeCache& cache)
    : mTable(cache.queryTable()), mAcc(cache.indexGrid().getConstAccessor()),
      mOrigin(cache.transform().indexToWorld(openvdb::Vec3d(0.0))),
      mInvS(float(1.0 / cache.voxelSize())) {}

void CacheQuery::lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                             size_t count) {
    mBatchIndex.resize(count);
    for (size_t k = 0; k < count; ++k) {
        int32_t i;
        if (!mAcc.probeValue(voxelOf(p[k]), i)) i = OctreeCache::kNoCluster;
        else __builtin_prefetch(mTable + i);
        mBatchIndex[k] = i;
    }
    for (size_t k = 0; k < count; ++k)
        out[k] = mBatchIndex[k] == OctreeCache::kNoCluster ? openvdb::Vec3f(0.f)
                                                           : evaluate(mBatchIndex[k], n[k]);
}

}  // namespace vdb_bake
