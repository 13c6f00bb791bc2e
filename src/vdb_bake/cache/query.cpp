#include "vdb_bake/cache/query.h"

#include <algorithm>

namespace vdb_bake {

CacheQuery::CacheQuery(const OctreeCache& cache)
    : mCache(cache),
      mTable(cache.queryTable()),
      mFlat(cache.leafTable().valid),
      mBlocks(cache.leafTable().blocks.data()),
      mEmpty(LeafTable::emptyLeaf()),
      mBlockMin(cache.leafTable().blockMin),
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
            int32_t i = probeTree(voxelOf(p[k], n[k]));
            if (i == OctreeCache::kNoCluster) i = probeTree(voxelOf(p[k]));  // see voxelOf(p, n)
            if (i != OctreeCache::kNoCluster) __builtin_prefetch(mTable + i);
            mBatchIndex[k] = i;
        }
        for (size_t k = 0; k < count; ++k)
            out[k] = mBatchIndex[k] == OctreeCache::kNoCluster
                         ? openvdb::Vec3f(0.f)
                         : evaluateChain(mTable + mBatchIndex[k], n[k], p[k]);
        return;
    }
    // Software pipeline over the batch: every stage issues the loads of all points before any
    // of them is used, so the misses of independent points overlap. Stages: table entry ->
    // QueryLeaf (mask word and prefixes) -> record.
    mBatchEntry.resize(count);
    mBatchOffset.resize(count);
    mBatchLeaf.resize(count);
    for (size_t k = 0; k < count; ++k) {
        mBatchEntry[k] = blockEntry(voxelOf(p[k], n[k]), mBatchOffset[k]);
        __builtin_prefetch(mBatchEntry[k]);
    }
    for (size_t k = 0; k < count; ++k) {
        const QueryLeaf* leaf = *mBatchEntry[k];
        mBatchLeaf[k] = leaf;
        __builtin_prefetch(&leaf->mask[mBatchOffset[k] >> 6]);
        __builtin_prefetch(&leaf->base);
    }
    for (size_t k = 0; k < count; ++k) {
        int32_t r = recordOf(mBatchLeaf[k], mBatchOffset[k]);
        if (r < 0) {  // the stepped voxel is inactive: the voxel holding p (see voxelOf(p, n))
            mBatchLeaf[k] = *blockEntry(voxelOf(p[k]), mBatchOffset[k]);
            r = recordOf(mBatchLeaf[k], mBatchOffset[k]);
        }
        if (r >= 0) __builtin_prefetch(mTable + r);
        mBatchIndex[k] = r;
    }
    for (size_t k = 0; k < count; ++k)
        out[k] = mBatchIndex[k] < 0 ? openvdb::Vec3f(0.f)
                                    : evaluateFlat(mBatchIndex[k], mBatchLeaf[k], n[k], p[k]);
}

const PieceGroup* CacheQuery::splitGroup(const QueryRecord* r, const int32_t** pieceRecords) const {
    const OctreeCache::PieceRecords& pr = mCache.pieceRecords();
    const int32_t i = int32_t(r - mTable);
    const auto it = std::lower_bound(pr.firstRecord.begin(), pr.firstRecord.end(), i);
    if (it == pr.firstRecord.end() || *it != i) return nullptr;
    const size_t s = size_t(it - pr.firstRecord.begin());
    *pieceRecords = pr.records.data() + pr.recordBegin[s];
    return &mCache.pieces().groups[size_t(pr.group[s])];
}

openvdb::Vec3f CacheQuery::pieceResult(const Match& m, const openvdb::Vec3f& p) const {
    const int32_t* records;
    const PieceGroup* g = splitGroup(m.best, &records);
    if (!g) return m.result();
    const int k = mCache.pieces().pieceAt(*g, p);
    const float* e = mTable[records[k]].irradiance[m.side];
    return openvdb::Vec3f(e[0], e[1], e[2]);
}

openvdb::Vec3f CacheQuery::lookupViaTree(const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
    int32_t first = probeTree(voxelOf(p, n));
    if (first == OctreeCache::kNoCluster) first = probeTree(voxelOf(p));
    const auto& clusters = mCache.clusters();
    Match m;
    std::vector<QueryRecord> copies;
    std::vector<int32_t> index;
    for (int32_t i = first; i != OctreeCache::kNoCluster; i = clusters[size_t(i)].next) {
        index.push_back(i);
        QueryRecord q{};
        quantizeNormal(clusters[size_t(i)].normal, q.normal);
        for (int k = 0; k < 3; ++k) {
            q.irradiance[0][k] = clusters[size_t(i)].irradiance[0][k];
            q.irradiance[1][k] = clusters[size_t(i)].irradiance[1][k];
        }
        copies.push_back(q);
    }
    for (const QueryRecord& q : copies) m.consider(&q, n.x(), n.y(), n.z());
    if (!m.best) return m.result();
    // A split cluster: the piece holding p, from the Cluster array.
    const int32_t c = index[size_t(m.best - copies.data())];
    const ClusterPieces& pieces = mCache.pieces();
    const PieceGroup* g = pieces.groupOf(c);
    if (g && g->count > 1) {
        const Cluster& piece = clusters[size_t(g->first + pieces.pieceAt(*g, p))];
        return piece.irradiance[m.side];
    }
    return m.result();
}

}  // namespace vdb_bake
