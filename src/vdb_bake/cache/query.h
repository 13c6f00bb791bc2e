// Irradiance lookup in the octree texture: the query the renderer asks at every gather hit.
//
// Pipeline position: cache -> image. Descends to the voxel containing the point through the
// cache's LeafTable (the tree's upper levels flattened; an accessor probe of the OpenVDB tree
// when the cache is too sparse for the table), walks that voxel's
// cluster list and takes the cluster whose normal best matches the query normal with
// |cos| > 0.7; the sign picks the side (front when the query normal agrees with the cluster
// normal). With no match the answer is black. One CacheQuery per thread (it owns an accessor).
// Reads the cache's compact QueryRecord table (cache.h), never the full Cluster records.
#pragma once

#include <vector>

#include <openvdb/openvdb.h>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/splat.h"

namespace vdb_bake {

class CacheQuery {
public:
    explicit CacheQuery(const OctreeCache& cache);

    /// Irradiance in W/m^2 at world-space @p p on the side of the surface that unit @p n
    /// (world space) points to; black when no cluster matches.
    openvdb::Vec3f lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
        const int32_t i = mFlat ? *voxelSlot(voxelOf(p)) : probeTree(voxelOf(p));
        return i == OctreeCache::kNoCluster ? openvdb::Vec3f(0.f) : evaluate(i, n);
    }

    /// lookup() through an accessor probe of the OpenVDB tree, never the LeafTable: the
    /// reference the flattened descent is tested against.
    openvdb::Vec3f lookupViaTree(const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
        const int32_t i = probeTree(voxelOf(p));
        return i == OctreeCache::kNoCluster ? openvdb::Vec3f(0.f) : evaluate(i, n);
    }

    /// The same as lookup() for @p count points at once (world-space positions and unit
    /// normals), writing irradiance to @p out. Faster per point than single lookups: all tree
    /// descents are issued first and the cluster records prefetched, so the cache misses of
    /// independent points overlap instead of following one another.
    void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                     size_t count);

private:
    int32_t probeTree(const openvdb::Coord& c) {
        int32_t i;
        return mAcc.probeValue(c, i) ? i : OctreeCache::kNoCluster;
    }
    // Where voxel c's first-cluster index lives: in its leaf's buffer, in the shared empty
    // block, or (outside the table's box) in a kNoCluster constant.
    const int32_t* voxelSlot(const openvdb::Coord& c) const {
        const uint32_t bx = uint32_t((c.x() >> 3) - mBlockMin.x());
        const uint32_t by = uint32_t((c.y() >> 3) - mBlockMin.y());
        const uint32_t bz = uint32_t((c.z() >> 3) - mBlockMin.z());
        // Unsigned compare also rejects coordinates below the box.
        if (bx >= mDim[0] || by >= mDim[1] || bz >= mDim[2]) return &kOutside;
        const int32_t* leaf = mBlocks[(size_t(bx) * mDim[1] + by) * mDim[2] + bz];
        return leaf + (((c.x() & 7) << 6) | ((c.y() & 7) << 3) | (c.z() & 7));
    }
    static constexpr int32_t kOutside = OctreeCache::kNoCluster;
    static const int32_t* const kOutsideBlock[1];

    // voxelSlot() split in two for the batch pipeline: the table entry holding c's leaf
    // pointer, and c's offset in that leaf. Outside the box: an entry pointing at kOutside
    // with offset 0.
    const int32_t* const* blockEntry(const openvdb::Coord& c, uint32_t& offset) const {
        const uint32_t bx = uint32_t((c.x() >> 3) - mBlockMin.x());
        const uint32_t by = uint32_t((c.y() >> 3) - mBlockMin.y());
        const uint32_t bz = uint32_t((c.z() >> 3) - mBlockMin.z());
        if (bx >= mDim[0] || by >= mDim[1] || bz >= mDim[2]) {
            offset = 0;
            return kOutsideBlock;
        }
        offset = uint32_t(((c.x() & 7) << 6) | ((c.y() & 7) << 3) | (c.z() & 7));
        return mBlocks + (size_t(bx) * mDim[1] + by) * mDim[2] + bz;
    }

    // floor() without a libm call (baseline x86-64 has no SSE4.1 round instruction).
    static int fastFloor(float x) {
        const int i = int(x);
        return i - (x < float(i));
    }
    openvdb::Coord voxelOf(const openvdb::Vec3f& p) const {
        return openvdb::Coord(fastFloor((p.x() - mOrigin.x()) * mInvS + 0.5f),
                              fastFloor((p.y() - mOrigin.y()) * mInvS + 0.5f),
                              fastFloor((p.z() - mOrigin.z()) * mInvS + 0.5f));
    }

    openvdb::Vec3f evaluate(int32_t i, const openvdb::Vec3f& n) const {
        // Normals are stored * 32767; compare against the threshold scaled the same way.
        const float qx = n.x(), qy = n.y(), qz = n.z();
        const QueryRecord* best = nullptr;
        float bestCos = kNormalMatchCosine * 32767.f;
        int side = kFront;
        for (const QueryRecord* r = mTable + i;; ++r) {
            const float cosine = r->normal[0] * qx + r->normal[1] * qy + r->normal[2] * qz;
            if (std::abs(cosine) > bestCos) {
                bestCos = std::abs(cosine);
                best = r;
                side = cosine > 0.f ? kFront : kBack;
            }
            if (r->last) break;
        }
        if (!best) return openvdb::Vec3f(0.f);
        const float* e = best->irradiance[side];
        return openvdb::Vec3f(e[0], e[1], e[2]);
    }

    const QueryRecord* mTable;
    bool mFlat;
    const int32_t* const* mBlocks;
    openvdb::Coord mBlockMin;
    uint32_t mDim[3];
    std::vector<const int32_t* const*> mBatchEntry;
    std::vector<uint32_t> mBatchOffset;
    std::vector<const int32_t*> mBatchSlot;
    std::vector<int32_t> mBatchIndex;
    OctreeCache::IndexGrid::ConstAccessor mAcc;
    openvdb::Vec3f mOrigin;
    float mInvS;
};

}  // namespace vdb_bake
