#include "vdb_bake/cache/query.h"

namespace vdb_bake {

const int32_t* const CacheQuery::kOutsideBlock[1] = {&CacheQuery::kOutside};

CacheQuery::CacheQuery(const OctreeCache& cache)
    : mTable(cache.queryTable()), mFlat(cache.leafTable().valid),
      mBlocks(cache.leafTable().blocks.data()), mBlockMin(cache.leafTable().blockMin),
      mAcc(cache.indexGrid().getConstAccessor()),
      mOrigin(cache.transform().indexToWorld(openvdb::Vec3d(0.0))),
      mInvS(float(1.0 / cache.voxelSize())) {
    for (int k = 0; k < 3; ++k) mDim[k] = cache.leafTable().dim[k];
}

void CacheQuery::lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                             size_t count) {
    mBatchIndex.resize(count);
    if (!mFlat) {
        for (size_t k = 0; k < count; ++k) {
            const int32_t i = probeTree(voxelOf(p[k]));
            if (i != OctreeCache::kNoCluster) __builtin_prefetch(mTable + i);
            mBatchIndex[k] = i;
        }
    } else {
        // Software pipeline over the batch: every stage issues the loads of all points before
        // any of them is used, so the cache misses of independent points overlap (a random
        // gather hit can miss three times: table entry, leaf, cluster record).
        mBatchEntry.resize(count);
        mBatchOffset.resize(count);
        mBatchSlot.resize(count);
        for (size_t k = 0; k < count; ++k) {
            mBatchEntry[k] = blockEntry(voxelOf(p[k]), mBatchOffset[k]);
            __builtin_prefetch(mBatchEntry[k]);
        }
        for (size_t k = 0; k < count; ++k) {
            mBatchSlot[k] = *mBatchEntry[k] + mBatchOffset[k];
            __builtin_prefetch(mBatchSlot[k]);
        }
        for (size_t k = 0; k < count; ++k) {
            const int32_t i = *mBatchSlot[k];
            if (i != OctreeCache::kNoCluster) __builtin_prefetch(mTable + i);
            mBatchIndex[k] = i;
        }
    }
    for (size_t k = 0; k < count; ++k)
        out[k] = mBatchIndex[k] == OctreeCache::kNoCluster ? openvdb::Vec3f(0.f)
                                                           : evaluate(mBatchIndex[k], n[k]);
}

}  // namespace vdb_bake
