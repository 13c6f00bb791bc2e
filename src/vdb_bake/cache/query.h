// Irradiance lookup in the octree texture: the query the renderer asks at every gather hit.
//
// Pipeline position: cache -> image. Descends to the voxel containing the point through the
// cache's LeafTable (the tree's levels flattened, see cache.h; an accessor probe of the OpenVDB
// tree when the cache is too sparse for the table), walks that voxel's
// cluster list and takes the cluster whose normal best matches the query normal with
// |cos| > 0.7; the sign picks the side (front when the query normal agrees with the cluster
// normal). With no match the answer is black. A cluster split into pieces (cache.h: surfaces of
// one orientation in one voxel that other geometry separates) answers with the piece whose
// region — a cell of its group's separator planes — holds the query point: an exact side test,
// so a point on either side of a wall thinner than a voxel gets its own side's light. Only
// split clusters pay for it (a flag bit in the record's link). One CacheQuery per thread (it
// owns an accessor).
// Reads the cache's compact QueryRecord table (cache.h), never the full Cluster records.
#pragma once

#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/splat.h"

namespace vdb_bake {

class CacheQuery {
public:
    explicit CacheQuery(const OctreeCache& cache);

    /// Irradiance in W/m^2 at world-space @p p on the side of the surface that unit @p n
    /// (world space) points to; black when no cluster matches.
    openvdb::Vec3f lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
        const openvdb::Coord c = voxelOf(p, n);
        if (!mFlat) {
            int32_t i = probeTree(c);
            if (i == OctreeCache::kNoCluster) i = probeTree(voxelOf(p));
            return i == OctreeCache::kNoCluster ? openvdb::Vec3f(0.f)
                                                : evaluateChain(mTable + i, n, p);
        }
        uint32_t offset;
        const QueryLeaf* leaf = *blockEntry(c, offset);
        int32_t r = recordOf(leaf, offset);
        if (r < 0) {
            leaf = *blockEntry(voxelOf(p), offset);
            r = recordOf(leaf, offset);
        }
        return r < 0 ? openvdb::Vec3f(0.f) : evaluateFlat(r, leaf, n, p);
    }

    /// The same as lookup() for @p count points at once (world-space positions and unit
    /// normals), writing irradiance to @p out. Faster per point than single lookups: each step
    /// of the descent is issued for all points before any is used, so the cache misses of
    /// independent points overlap instead of following one another.
    void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                     size_t count);

    /// Starts loading the record of the voxel containing world-space @p p (a descent through
    /// the leaf table, whose levels are L2-resident, and a prefetch of the record, the one
    /// likely miss), so a lookup soon after finds it in cache. No effect in the fallback layout.
    void prefetch(const openvdb::Vec3f& p) const {
        if (!mFlat) return;
        uint32_t offset;
        const QueryLeaf* leaf = *blockEntry(voxelOf(p), offset);
        const int32_t r = recordOf(leaf, offset);
        if (r >= 0) __builtin_prefetch(mTable + r);
    }

    /// prefetch() for the voxel at index-space @p c.
    void prefetchVoxel(const openvdb::Coord& c) const {
        if (!mFlat) return;
        uint32_t offset;
        const QueryLeaf* leaf = *blockEntry(c, offset);
        const int32_t r = recordOf(leaf, offset);
        if (r >= 0) __builtin_prefetch(mTable + r);
    }

    /// The irradiance of the cluster matching unit @p n (world space) in the voxel at
    /// index-space @p c, by lookup()'s rule, in @p out; false (and @p out untouched) when the
    /// voxel is inactive or no cluster matches. The building block of filtered lookups
    /// (filtered_query.h), which must tell "no surface here" from "black surface". A split
    /// cluster (cache.h, pieces) answers with its piece whose region holds world-space @p p;
    /// without @p p, with its first piece.
    __attribute__((always_inline)) bool lookupVoxel(const openvdb::Coord& c,
                                                    const openvdb::Vec3f& n, openvdb::Vec3f& out,
                                                    const openvdb::Vec3f* p = nullptr) {
        Match m;
        matchVoxel(c, n, m);
        if (!m.best) return false;
        out = p ? resultAt(m, *p) : m.result();
        return true;
    }

    /// The 2x2x2 voxels from index-space @p base (a trilinear stencil), matched by lookupVoxel()'s
    /// rule but not resolved: corner i = (dx << 2) | (dy << 1) | dz is looked up when
    /// weight[i] > 0; when its voxel has a cluster matching unit @p n, rec[i] is that record
    /// (irradiance rec[i]->irradiance[side[i]]; kSplitBit on a split cluster's first piece, see
    /// splitGroup()) and voxel[i] the voxel's id: its first record's index in the query table.
    /// Returns the mask of corners that found a cluster (bit i). Inside one 8^3 leaf — most
    /// stencils — the leaf is found once for all 8. The building block of filtered lookups.
    int matchStencil(const openvdb::Coord& base, const float weight[8], const openvdb::Vec3f& n,
                     const QueryRecord* rec[8], int side[8], int32_t voxel[8]) {
        int found = 0;
        if (mFlat && (base.x() & 7) != 7 && (base.y() & 7) != 7 && (base.z() & 7) != 7) {
            uint32_t offset;
            const QueryLeaf* leaf = *blockEntry(base, offset);
            for (int i = 0; i < 8; ++i) {
                if (!(weight[i] > 0.f)) continue;
                const uint32_t o =
                    offset + uint32_t(((i >> 2) << 6) | (((i >> 1) & 1) << 3) | (i & 1));
                const int32_t k = recordOf(leaf, o);
                if (k < 0) continue;
                Match m;
                const QueryRecord* r = mTable + k;
                m.consider(r, n.x(), n.y(), n.z());
                if (r->link & kLinkMask)
                    for (r = mTable + leaf->overflowBase + ((r->link & kLinkMask) - 1);; ++r) {
                        m.consider(r, n.x(), n.y(), n.z());
                        if (!(r->link & kLinkMask)) break;
                    }
                if (!m.best) continue;
                rec[i] = m.best;
                side[i] = m.side;
                voxel[i] = k;
                found |= 1 << i;
            }
            return found;
        }
        for (int i = 0; i < 8; ++i) {
            if (!(weight[i] > 0.f)) continue;
            Match m;
            const int32_t k = matchVoxel(base.offsetBy(i >> 2, (i >> 1) & 1, i & 1), n, m);
            if (!m.best) continue;
            rec[i] = m.best;
            side[i] = m.side;
            voxel[i] = k;
            found |= 1 << i;
        }
        return found;
    }

    /// For record @p r of this query's table carrying kSplitBit (a split cluster's first piece):
    /// its group in cache().pieces(), with @p pieceRecords set to the record index of each of the
    /// group's pieces (group->count of them); null for any other record.
    const PieceGroup* splitGroup(const QueryRecord* r, const int32_t** pieceRecords) const;
    const QueryRecord* table() const { return mTable; }
    const OctreeCache& cache() const { return mCache; }

    /// The step, in voxels, along the query normal that picks the voxel of a point on a voxel
    /// face (see voxelOf(p, n)).
    static constexpr float kSideNudge = 1.f / 256.f;

    /// lookup() answered from the OpenVDB tree and the cache's Cluster array (with the same
    /// quantised normals), never the query tables: the reference they are tested against.
    openvdb::Vec3f lookupViaTree(const openvdb::Vec3f& p, const openvdb::Vec3f& n);

private:
    int32_t probeTree(const openvdb::Coord& c) {
        int32_t i;
        return mAcc.probeValue(c, i) ? i : OctreeCache::kNoCluster;
    }
    // The table entry holding voxel c's QueryLeaf pointer, and c's offset in that leaf (outside
    // the table's box: an entry pointing at the empty leaf).
    const QueryLeaf* const* blockEntry(const openvdb::Coord& c, uint32_t& offset) const {
        const uint32_t bx = uint32_t((c.x() >> 3) - mBlockMin.x());
        const uint32_t by = uint32_t((c.y() >> 3) - mBlockMin.y());
        const uint32_t bz = uint32_t((c.z() >> 3) - mBlockMin.z());
        offset = uint32_t(((c.x() & 7) << 6) | ((c.y() & 7) << 3) | (c.z() & 7));
        // Unsigned compare also rejects coordinates below the box.
        if (bx >= mDim[0] || by >= mDim[1] || bz >= mDim[2]) return &mEmpty;
        return mBlocks + (size_t(bx) * mDim[1] + by) * mDim[2] + bz;
    }
    // Record index of the voxel at @p offset in @p leaf; -1 when it is inactive.
    static int32_t recordOf(const QueryLeaf* leaf, uint32_t offset) {
        const uint64_t word = leaf->mask[offset >> 6];
        const uint64_t bit = uint64_t(1) << (offset & 63);
        if (!(word & bit)) return -1;
        return leaf->base + leaf->prefix[offset >> 6] + __builtin_popcountll(word & (bit - 1));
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
    // The voxel holding @p p after a step of kSideNudge voxels along the query normal @p n: a
    // surface lying on a voxel face (an axis-aligned wall at a half-integer index coordinate) is
    // in both voxels, but only the one on the viewer's side has its centre there, and the splat
    // reaches a receiver through its centre: the voxel across the face holds that surface's
    // light from the other side only (black for a one-sided room's ceiling). Without the step,
    // float rounding of the hit point picked either voxel, pixel by pixel. Callers fall back to
    // voxelOf(p) when this voxel is inactive (a surface just inside the face).
    openvdb::Coord voxelOf(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const {
        return openvdb::Coord(fastFloor((p.x() - mOrigin.x()) * mInvS + 0.5f + kSideNudge * n.x()),
                              fastFloor((p.y() - mOrigin.y()) * mInvS + 0.5f + kSideNudge * n.y()),
                              fastFloor((p.z() - mOrigin.z()) * mInvS + 0.5f + kSideNudge * n.z()));
    }

    // The best-matching record so far (see the header comment for the rule).
    struct Match {
        const QueryRecord* best = nullptr;
        float cos = kNormalMatchCosine * 32767.f;  // normals are stored * 32767
        int side = kFront;
        void consider(const QueryRecord* r, float qx, float qy, float qz) {
            const float cosine = r->normal[0] * qx + r->normal[1] * qy + r->normal[2] * qz;
            if (std::abs(cosine) > cos) {
                cos = std::abs(cosine);
                best = r;
                side = cosine > 0.f ? kFront : kBack;
            }
        }
        openvdb::Vec3f result() const {
            if (!best) return openvdb::Vec3f(0.f);
            const float* e = best->irradiance[side];
            return openvdb::Vec3f(e[0], e[1], e[2]);
        }
    };
    // The voxel at @p c matched into @p m (left empty when inactive); returns its first record.
    int32_t matchVoxel(const openvdb::Coord& c, const openvdb::Vec3f& n, Match& m) {
        const QueryRecord* r;
        if (!mFlat) {
            const int32_t i = probeTree(c);
            if (i == OctreeCache::kNoCluster) return i;
            for (r = mTable + i;; ++r) {
                m.consider(r, n.x(), n.y(), n.z());
                if (!(r->link & kLinkMask)) break;
            }
            return i;
        }
        uint32_t offset;
        const QueryLeaf* leaf = *blockEntry(c, offset);
        const int32_t k = recordOf(leaf, offset);
        if (k < 0) return k;
        r = mTable + k;
        m.consider(r, n.x(), n.y(), n.z());
        if (r->link & kLinkMask)
            for (r = mTable + leaf->overflowBase + ((r->link & kLinkMask) - 1);; ++r) {
                m.consider(r, n.x(), n.y(), n.z());
                if (!(r->link & kLinkMask)) break;
            }
        return k;
    }
    // The matched record's irradiance; a split cluster's first piece (kSplitBit, rare) is
    // resolved to the piece holding world-space @p p.
    openvdb::Vec3f resultAt(const Match& m, const openvdb::Vec3f& p) const {
        if (m.best && __builtin_expect(m.best->link & kSplitBit, 0)) return pieceResult(m, p);
        return m.result();
    }
    openvdb::Vec3f pieceResult(const Match& m, const openvdb::Vec3f& p) const;
    // Records from @p r on while `link` says another follows.
    openvdb::Vec3f evaluateChain(const QueryRecord* r, const openvdb::Vec3f& n,
                                 const openvdb::Vec3f& p) const {
        Match m;
        for (;; ++r) {
            m.consider(r, n.x(), n.y(), n.z());
            if (!(r->link & kLinkMask)) break;
        }
        return resultAt(m, p);
    }
    // A voxel's first record @p r (leaf-table layout) and its overflow records.
    openvdb::Vec3f evaluateFlat(int32_t r, const QueryLeaf* leaf, const openvdb::Vec3f& n,
                                const openvdb::Vec3f& p) const {
        const QueryRecord* first = mTable + r;
        if (!(first->link & kLinkMask)) {
            Match m;
            m.consider(first, n.x(), n.y(), n.z());
            return resultAt(m, p);
        }
        Match m;
        m.consider(first, n.x(), n.y(), n.z());
        for (const QueryRecord* o = mTable + leaf->overflowBase + ((first->link & kLinkMask) - 1);;
             ++o) {
            m.consider(o, n.x(), n.y(), n.z());
            if (!(o->link & kLinkMask)) break;
        }
        return resultAt(m, p);
    }

    const OctreeCache& mCache;
    const QueryRecord* mTable;
    bool mFlat;
    const QueryLeaf* const* mBlocks;
    const QueryLeaf* mEmpty;
    openvdb::Coord mBlockMin;
    uint32_t mDim[3];
    std::vector<const QueryLeaf* const*> mBatchEntry;
    std::vector<uint32_t> mBatchOffset;
    std::vector<const QueryLeaf*> mBatchLeaf;
    std::vector<int32_t> mBatchIndex;
    OctreeCache::IndexGrid::ConstAccessor mAcc;
    openvdb::Vec3f mOrigin;
    float mInvS;
};

}  // namespace vdb_bake
