#include "vdb_bake/cache/cache.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>

#include <sys/mman.h>
#include <cstdlib>
#include <cstring>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

void initOpenVdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

OctreeCache::OctreeCache(double voxelSize, const openvdb::Vec3d& origin) {
    initOpenVdb();
    mIndex = IndexGrid::create(kNoCluster);
    auto xf = openvdb::math::Transform::createLinearTransform(voxelSize);
    xf->postTranslate(origin);
    mIndex->setTransform(xf);
    mIndex->setName("cluster_index");
}

void OctreeCache::setIndexVoxels(const std::vector<openvdb::Coord>& voxels,
                                 const std::vector<size_t>& offsets, size_t clusters,
                                 bool firstCluster) {
    VDB_BAKE_CHECK(offsets.size() == voxels.size() + 1, "offsets size");
    VDB_BAKE_CHECK(offsets.back() == clusters, "offsets end");
    mIndex->clear();
    {
        auto acc = mIndex->getAccessor();
        for (size_t v = 0; v < voxels.size(); ++v) {
            VDB_BAKE_CHECK(offsets[v + 1] > offsets[v], "voxel without clusters");
            acc.setValueOn(voxels[v], static_cast<int32_t>(firstCluster ? offsets[v] : v));
        }
    }
    VDB_BAKE_CHECK(mIndex->activeVoxelCount() == voxels.size(), "duplicate voxel coordinates");
}

void OctreeCache::assign(const std::vector<openvdb::Coord>& voxels,
                         const std::vector<size_t>& offsets, const std::vector<Cluster>& clusters) {
    assign(voxels, offsets, clusters, ClusterPieces());
}

void OctreeCache::assign(const std::vector<openvdb::Coord>& voxels,
                         const std::vector<size_t>& offsets, const std::vector<Cluster>& clusters,
                         ClusterPieces pieces) {
    setIndexVoxels(voxels, offsets, clusters.size(), false);
    // Re-number clusters in the tree's iteration order so the layout is canonical.
    mQueryDirty = true;
    mMipSplitDirty = true;
    mClusters.clear();
    mClusters.reserve(clusters.size());
    // Where each voxel's first cluster moves (only needed to renumber pieces).
    std::vector<int32_t> movedFirst(pieces.empty() ? 0 : voxels.size());
    for (auto it = mIndex->tree().beginValueOn(); it; ++it) {
        const size_t v = static_cast<size_t>(it.getValue());
        const int32_t first = static_cast<int32_t>(mClusters.size());
        if (!movedFirst.empty()) movedFirst[v] = first;
        for (size_t c = offsets[v]; c < offsets[v + 1]; ++c) {
            Cluster cl = clusters[c];
            cl.next = (c + 1 < offsets[v + 1]) ? int32_t(mClusters.size() + 1) : kNoCluster;
            mClusters.push_back(cl);
        }
        it.setValue(first);
    }
    mPieces = ClusterPieces();
    if (!pieces.empty()) {
        // Renumber each group's first cluster, then store the groups in the new order.
        std::vector<std::pair<int32_t, size_t>> order;  // (new first, old group)
        for (size_t gi = 0; gi < pieces.groups.size(); ++gi) {
            const PieceGroup& g = pieces.groups[gi];
            const size_t v =
                size_t(std::upper_bound(offsets.begin(), offsets.end(), size_t(g.first)) -
                       offsets.begin()) -
                1;
            VDB_BAKE_CHECK(
                v < voxels.size() && size_t(g.first + g.count) <= offsets[v + 1] && g.count >= 1,
                "piece group outside its voxel");
            order.push_back({movedFirst[v] + int32_t(size_t(g.first) - offsets[v]), gi});
        }
        std::sort(order.begin(), order.end());
        for (const auto& [first, gi] : order) {
            const PieceGroup& g = pieces.groups[gi];
            PieceGroup n = g;
            n.first = first;
            n.planeBegin = int32_t(mPieces.planes.size());
            n.pieceBegin = int32_t(mPieces.masks.size());
            for (int k = 0; k < g.planeCount; ++k)
                mPieces.planes.push_back(pieces.planes[size_t(g.planeBegin + k)]);
            for (int k = 0; k < g.count; ++k) {
                mPieces.masks.push_back(pieces.masks[size_t(g.pieceBegin + k)]);
                mPieces.points.push_back(pieces.points[size_t(g.pieceBegin + k)]);
            }
            mPieces.groups.push_back(n);
        }
    }
    buildLeafTable();
}

void OctreeCache::assignInTreeOrder(const std::vector<openvdb::Coord>& voxels,
                                    const std::vector<size_t>& offsets,
                                    std::vector<Cluster>&& clusters, ClusterPieces&& pieces) {
    setIndexVoxels(voxels, offsets, clusters.size(), true);
    {
        size_t v = 0;
        for (auto it = mIndex->tree().cbeginValueOn(); it; ++it, ++v)
            VDB_BAKE_CHECK(it.getValue() == static_cast<int32_t>(offsets[v]),
                           "voxels not in the index tree's order");
    }
    mQueryDirty = true;
    mMipSplitDirty = true;
    mClusters = std::move(clusters);
    for (size_t v = 0; v < voxels.size(); ++v)
        for (size_t c = offsets[v]; c < offsets[v + 1]; ++c)
            mClusters[c].next = c + 1 < offsets[v + 1] ? int32_t(c + 1) : kNoCluster;
    // Groups in cluster order, each inside one voxel, planes and pieces laid out in group order:
    // what assign() makes of them.
    size_t planes = 0, piecesSeen = 0, v = 0;
    int32_t lastFirst = -1;
    for (const PieceGroup& g : pieces.groups) {
        VDB_BAKE_CHECK(g.first > lastFirst && g.count >= 1, "piece groups not in cluster order");
        while (v < voxels.size() && offsets[v + 1] <= size_t(g.first)) ++v;
        VDB_BAKE_CHECK(v < voxels.size() && size_t(g.first + g.count) <= offsets[v + 1],
                       "piece group outside its voxel");
        VDB_BAKE_CHECK(size_t(g.planeBegin) == planes && size_t(g.pieceBegin) == piecesSeen,
                       "piece planes not in group order");
        planes += size_t(g.planeCount);
        piecesSeen += size_t(g.count);
        lastFirst = g.first;
    }
    VDB_BAKE_CHECK(planes == pieces.planes.size() && piecesSeen == pieces.masks.size() &&
                       piecesSeen == pieces.points.size(),
                   "piece arrays");
    mPieces = std::move(pieces);
    buildLeafTable();
}

size_t LeafTable::maxEntries = size_t(1) << 24;  // 128 MiB of pointers

const QueryLeaf* LeafTable::emptyLeaf() {
    static const QueryLeaf empty{};
    return &empty;
}

namespace {

// Zero-initialised memory on 2 MiB boundaries, advised for transparent huge pages: random
// queries then miss the TLB far less often. Free with std::free.
void* allocHugePages(size_t bytes) {
    constexpr size_t kHuge = kHugePageBytes;
    bytes = std::max<size_t>(1, (bytes + kHuge - 1) / kHuge) * kHuge;
    void* mem = nullptr;
    if (::posix_memalign(&mem, kHuge, bytes) != 0) throw std::bad_alloc();
    ::madvise(mem, bytes, MADV_HUGEPAGE);
    std::memset(mem, 0, bytes);
    return mem;
}

}  // namespace

void OctreeCache::buildLeafTable() {
    using LeafT = IndexGrid::TreeType::LeafNodeType;
    static_assert(LeafT::DIM == 8 && LeafT::SIZE == 512, "the leaf table assumes 8^3 leaves");
    mLeafTable = LeafTable();
    openvdb::CoordBBox bb;  // in blocks
    for (auto it = mIndex->tree().cbeginLeaf(); it; ++it) bb.expand(it->origin() >> 3);
    if (bb.empty()) return;
    const openvdb::Coord d = bb.dim();
    const size_t entries = size_t(d.x()) * size_t(d.y()) * size_t(d.z());
    if (entries > LeafTable::maxEntries) return;
    const size_t leafCount = mIndex->tree().leafCount();
    QueryLeaf* leaves = static_cast<QueryLeaf*>(allocHugePages(leafCount * sizeof(QueryLeaf)));
    mLeafTable.leaves = std::shared_ptr<const QueryLeaf>(
        leaves, [](const QueryLeaf* p) { std::free(const_cast<QueryLeaf*>(p)); });
    mLeafTable.leafCount = leafCount;
    mLeafTable.blockMin = bb.min();
    for (int k = 0; k < 3; ++k) mLeafTable.dim[k] = uint32_t(d[k]);
    mLeafTable.blocks.assign(entries, LeafTable::emptyLeaf());
    // Records: first clusters of all voxels in tree order, then each leaf's overflow.
    int32_t voxel = 0;
    int32_t overflow = int32_t(mIndex->activeVoxelCount());
    size_t l = 0;
    for (auto it = mIndex->tree().cbeginLeaf(); it; ++it, ++l) {
        QueryLeaf& q = leaves[l];
        q.base = voxel;
        q.overflowBase = overflow;
        const auto& mask = it->getValueMask();
        int count = 0;
        for (int w = 0; w < 8; ++w) {
            q.prefix[w] = uint16_t(count);
            uint64_t bits = 0;
            for (int b = 0; b < 64; ++b)
                if (mask.isOn(openvdb::Index(w * 64 + b))) bits |= uint64_t(1) << b;
            q.mask[w] = bits;
            count += __builtin_popcountll(bits);
        }
        int32_t leafOverflow = 0;
        for (auto v = it->cbeginValueOn(); v; ++v)
            for (int32_t c = mClusters[size_t(v.getValue())].next; c != kNoCluster;
                 c = mClusters[size_t(c)].next)
                ++leafOverflow;
        if (leafOverflow > 32766) {  // a link is 15 bits (bit 15: kSplitBit)
            mLeafTable = LeafTable();
            return;
        }
        voxel += count;
        overflow += leafOverflow;
        const openvdb::Coord b = (it->origin() >> 3) - bb.min();
        mLeafTable.blocks[(size_t(b.x()) * d.y() + size_t(b.y())) * d.z() + size_t(b.z())] = &q;
    }
    VDB_BAKE_CHECK(size_t(overflow) == mClusters.size(), "leaf table record count");
    mLeafTable.valid = true;
}

void OctreeCache::FreeDeleter::operator()(QueryRecord* p) const {
    std::free(p);
}

const QueryRecord* OctreeCache::queryTable() const {
    std::lock_guard<std::mutex> lock(*mQueryMutex);
    if (mQueryDirty) {
        // On huge pages (the table of a 256^3 bake is ~14 MiB).
        mQueryTable.reset(
            static_cast<QueryRecord*>(allocHugePages(mClusters.size() * sizeof(QueryRecord))));
        mQueryTableSize = mClusters.size();
        auto fill = [&](QueryRecord& r, const Cluster& c, uint16_t link) {
            quantizeNormal(c.normal, r.normal);
            for (int k = 0; k < 3; ++k) {
                r.irradiance[0][k] = c.irradiance[0][k];
                r.irradiance[1][k] = c.irradiance[1][k];
            }
            r.link = link;
        };
        if (mLeafTable.valid) {
            size_t l = 0, voxel = 0;
            for (auto it = mIndex->tree().cbeginLeaf(); it; ++it, ++l) {
                const QueryLeaf& q = mLeafTable.leaves.get()[l];
                size_t overflow = size_t(q.overflowBase);
                for (auto v = it->cbeginValueOn(); v; ++v, ++voxel) {
                    const Cluster& first = mClusters[size_t(v.getValue())];
                    fill(mQueryTable[voxel], first,
                         first.next == kNoCluster
                             ? 0
                             : uint16_t(overflow - size_t(q.overflowBase) + 1));
                    for (int32_t c = first.next; c != kNoCluster; c = mClusters[size_t(c)].next)
                        fill(mQueryTable[overflow++], mClusters[size_t(c)],
                             mClusters[size_t(c)].next == kNoCluster ? 0 : 1);
                }
            }
        } else {
            for (size_t i = 0; i < mClusters.size(); ++i)
                fill(mQueryTable[i], mClusters[i], mClusters[i].next == kNoCluster ? 0 : 1);
        }
        // Split groups: flag the first piece's record and note every piece's record.
        mPieceRecords = PieceRecords();
        if (!mPieces.empty()) {
            // Record index of each cluster (identity in the cluster-order layout).
            std::vector<int32_t> recordOf;
            if (mLeafTable.valid) {
                recordOf.assign(mClusters.size(), -1);
                size_t l = 0, voxel = 0;
                for (auto it = mIndex->tree().cbeginLeaf(); it; ++it, ++l) {
                    size_t overflow = size_t(mLeafTable.leaves.get()[l].overflowBase);
                    for (auto v = it->cbeginValueOn(); v; ++v, ++voxel) {
                        const int32_t first = v.getValue();
                        recordOf[size_t(first)] = int32_t(voxel);
                        for (int32_t c = mClusters[size_t(first)].next; c != kNoCluster;
                             c = mClusters[size_t(c)].next)
                            recordOf[size_t(c)] = int32_t(overflow++);
                    }
                }
            }
            auto rec = [&](int32_t c) { return recordOf.empty() ? c : recordOf[size_t(c)]; };
            std::vector<std::pair<int32_t, int32_t>> split;  // (first record, group)
            for (size_t gi = 0; gi < mPieces.groups.size(); ++gi)
                if (mPieces.groups[gi].count > 1)
                    split.push_back({rec(mPieces.groups[gi].first), int32_t(gi)});
            std::sort(split.begin(), split.end());
            for (const auto& [r, gi] : split) {
                const PieceGroup& g = mPieces.groups[size_t(gi)];
                mQueryTable[size_t(r)].link |= kSplitBit;
                mPieceRecords.firstRecord.push_back(r);
                mPieceRecords.group.push_back(gi);
                mPieceRecords.recordBegin.push_back(int32_t(mPieceRecords.records.size()));
                for (int k = 0; k < g.count; ++k) mPieceRecords.records.push_back(rec(g.first + k));
            }
        }
        mQueryDirty = false;
    }
    return mQueryTable.get();
}

bool OctreeCache::hasQueryTable() const {
    std::lock_guard<std::mutex> lock(*mQueryMutex);
    return !mQueryDirty;
}

const std::vector<std::vector<uint64_t>>& OctreeCache::mipSplitBits() const {
    std::lock_guard<std::mutex> lock(*mQueryMutex);
    if (!mMipSplitDirty) return mMipSplitBits;
    mMipSplitBits.assign(mMips.size(), {});
    std::vector<char> split(mClusters.size(), 0);
    bool any = false;
    for (const PieceGroup& g : mPieces.groups)
        if (g.count > 1) {
            any = true;
            for (int k = 0; k < g.count; ++k) split[size_t(g.first + k)] = 1;
        }
    if (any) {
        // Level-0 voxels holding a split cluster, then their ancestors level by level.
        std::vector<openvdb::Coord> voxels;
        for (auto it = mIndex->tree().cbeginValueOn(); it; ++it)
            for (int32_t c = it.getValue(); c != kNoCluster; c = mClusters[size_t(c)].next)
                if (split[size_t(c)]) {
                    voxels.push_back(it.getCoord());
                    break;
                }
        auto floorHalf = [](int v) { return v >= 0 ? v / 2 : -((1 - v) / 2); };  // as mip.cpp
        for (size_t l = 0; l < mMips.size(); ++l) {
            for (openvdb::Coord& v : voxels)
                v = openvdb::Coord(floorHalf(v.x()), floorHalf(v.y()), floorHalf(v.z()));
            std::sort(voxels.begin(), voxels.end());
            voxels.erase(std::unique(voxels.begin(), voxels.end()), voxels.end());
            const OctreeCache& m = mMips[l];
            std::vector<uint64_t>& bits = mMipSplitBits[l];
            bits.assign((m.mClusters.size() + 63) / 64, 0);
            // A voxel's id: its rank in tree order in the leaf-table layout (buildLeafTable),
            // its first cluster in the cluster-order layout.
            int32_t rank = 0;
            for (auto leaf = m.mIndex->tree().cbeginLeaf(); leaf; ++leaf)
                for (auto v = leaf->cbeginValueOn(); v; ++v, ++rank)
                    if (std::binary_search(voxels.begin(), voxels.end(), v.getCoord())) {
                        const int32_t id = m.mLeafTable.valid ? rank : v.getValue();
                        bits[size_t(id) >> 6] |= uint64_t(1) << (id & 63);
                    }
        }
    }
    mMipSplitDirty = false;
    return mMipSplitBits;
}

int OctreeCache::clusterCountAt(const openvdb::Coord& ijk) const {
    int32_t i = mIndex->tree().getValue(ijk);
    int n = 0;
    for (; i != kNoCluster; i = mClusters[size_t(i)].next) ++n;
    return n;
}

int OctreeCache::maxClustersPerVoxel() const {
    int best = 0;
    for (auto it = mIndex->tree().cbeginValueOn(); it; ++it) {
        int n = 0;
        for (int32_t i = it.getValue(); i != kNoCluster; i = mClusters[size_t(i)].next) ++n;
        best = std::max(best, n);
    }
    return best;
}

size_t OctreeCache::memoryBytes() const {
    size_t mips = 0;
    for (const OctreeCache& m : mMips) mips += m.memoryBytes();
    for (const auto& bits : mMipSplitBits) mips += bits.capacity() * sizeof(uint64_t);
    const size_t pieces =
        mPieces.groups.capacity() * sizeof(PieceGroup) +
        mPieces.planes.capacity() * sizeof(openvdb::Vec4f) +
        mPieces.masks.capacity() * sizeof(uint32_t) +
        mPieces.points.capacity() * sizeof(openvdb::Vec3f) +
        (mPieceRecords.firstRecord.capacity() + mPieceRecords.group.capacity() +
         mPieceRecords.records.capacity() + mPieceRecords.recordBegin.capacity()) *
            sizeof(int32_t);
    return mips + pieces + size_t(mIndex->memUsage()) + mClusters.capacity() * sizeof(Cluster) +
           mQueryTableSize * sizeof(QueryRecord) +
           mLeafTable.blocks.capacity() * sizeof(const QueryLeaf*) +
           mLeafTable.leafCount * sizeof(QueryLeaf);
}

bool operator==(const OctreeCache& a, const OctreeCache& b) {
    if (!(a.info == b.info)) return false;
    if (a.transform() != b.transform()) return false;
    if (a.clusters() != b.clusters()) return false;
    if (!(a.pieces() == b.pieces())) return false;
    if (a.voxelCount() != b.voxelCount()) return false;
    if (a.mipLevelCount() != b.mipLevelCount()) return false;
    for (int l = 0; l < a.mipLevelCount(); ++l)
        if (!(a.mipLevels()[size_t(l)] == b.mipLevels()[size_t(l)])) return false;
    // Same active topology and values, checked both ways.
    auto check = [](const OctreeCache& x, const OctreeCache& y) {
        auto acc = y.indexGrid().getConstAccessor();
        for (auto it = x.indexGrid().tree().cbeginValueOn(); it; ++it) {
            int32_t v;
            if (!acc.probeValue(it.getCoord(), v) || v != it.getValue()) return false;
        }
        return true;
    };
    return check(a, b) && check(b, a);
}

}  // namespace vdb_bake
