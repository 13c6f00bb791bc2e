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

void OctreeCache::assign(const std::vector<openvdb::Coord>& voxels,
                         const std::vector<size_t>& offsets,
                         const std::vector<Cluster>& clusters) {
    VDB_BAKE_CHECK(offsets.size() == voxels.size() + 1, "offsets size");
    VDB_BAKE_CHECK(offsets.back() == clusters.size(), "offsets end");
    mIndex->clear();
    {
        auto acc = mIndex->getAccessor();
        for (size_t v = 0; v < voxels.size(); ++v) {
            VDB_BAKE_CHECK(offsets[v + 1] > offsets[v], "voxel without clusters");
            acc.setValueOn(voxels[v], static_cast<int32_t>(v));
        }
    }
    VDB_BAKE_CHECK(mIndex->activeVoxelCount() == voxels.size(), "duplicate voxel coordinates");
    // Re-number clusters in the tree's iteration order so the layout is canonical.
    mQueryDirty = true;
    mClusters.clear();
    mClusters.reserve(clusters.size());
    for (auto it = mIndex->tree().beginValueOn(); it; ++it) {
        const size_t v = static_cast<size_t>(it.getValue());
        const int32_t first = static_cast<int32_t>(mClusters.size());
        for (size_t c = offsets[v]; c < offsets[v + 1]; ++c) {
            Cluster cl = clusters[c];
            cl.next = (c + 1 < offsets[v + 1]) ? int32_t(mClusters.size() + 1) : kNoCluster;
            mClusters.push_back(cl);
        }
        it.setValue(first);
    }
    buildLeafTable();
}

size_t LeafTable::maxEntries = size_t(1) << 24;  // 128 MiB of pointers

const int32_t* LeafTable::emptyBlock() {
    alignas(64) static const std::array<int32_t, 512> empty = [] {
        std::array<int32_t, 512> a;
        a.fill(OctreeCache::kNoCluster);
        return a;
    }();
    return empty.data();
}

namespace {

// Zero-initialised memory on 2 MiB boundaries, advised for transparent huge pages: random
// queries then miss the TLB far less often. Free with std::free.
void* allocHugePages(size_t bytes) {
    constexpr size_t kHuge = size_t(2) << 20;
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
    static_assert(LeafT::DIM == 8, "the leaf table assumes 8^3 leaves");
    mLeafTable = LeafTable();
    openvdb::CoordBBox bb;  // in blocks
    for (auto it = mIndex->tree().cbeginLeaf(); it; ++it) bb.expand(it->origin() >> 3);
    if (bb.empty()) return;
    const openvdb::Coord d = bb.dim();
    const size_t entries = size_t(d.x()) * size_t(d.y()) * size_t(d.z());
    if (entries > LeafTable::maxEntries) return;
    mLeafTable.blockMin = bb.min();
    for (int k = 0; k < 3; ++k) mLeafTable.dim[k] = uint32_t(d[k]);
    mLeafTable.blocks.assign(entries, LeafTable::emptyBlock());
    const size_t leaves = mIndex->tree().leafCount();
    int32_t* arena = static_cast<int32_t*>(allocHugePages(leaves * LeafT::SIZE * sizeof(int32_t)));
    mLeafTable.arena = std::shared_ptr<const int32_t>(arena, [](const int32_t* p) {
        std::free(const_cast<int32_t*>(p));
    });
    size_t l = 0;
    for (auto it = mIndex->tree().cbeginLeaf(); it; ++it, ++l) {
        // Inactive voxels of a leaf hold the background (kNoCluster): assign() only ever sets
        // active values, so a leaf's buffer can be copied without its value mask.
        int32_t* copy = arena + l * LeafT::SIZE;
        std::memcpy(copy, it->buffer().data(), LeafT::SIZE * sizeof(int32_t));
        const openvdb::Coord b = (it->origin() >> 3) - bb.min();
        mLeafTable.blocks[(size_t(b.x()) * d.y() + size_t(b.y())) * d.z() + size_t(b.z())] = copy;
    }
    mLeafTable.valid = true;
}

void OctreeCache::FreeDeleter::operator()(QueryRecord* p) const { std::free(p); }

const QueryRecord* OctreeCache::queryTable() const {
    std::lock_guard<std::mutex> lock(*mQueryMutex);
    if (mQueryDirty) {
        // On huge pages (the table of a 256^3 bake is ~14 MiB).
        mQueryTable.reset(static_cast<QueryRecord*>(
            allocHugePages(mClusters.size() * sizeof(QueryRecord))));
        mQueryTableSize = mClusters.size();
        for (size_t i = 0; i < mClusters.size(); ++i) {
            const Cluster& c = mClusters[i];
            QueryRecord& r = mQueryTable[i];
            for (int k = 0; k < 3; ++k) {
                r.normal[k] = int16_t(std::lround(std::clamp(c.normal[k], -1.f, 1.f) * 32767.f));
                r.irradiance[0][k] = c.irradiance[0][k];
                r.irradiance[1][k] = c.irradiance[1][k];
            }
            r.last = c.next == kNoCluster ? 1 : 0;
        }
        mQueryDirty = false;
    }
    return mQueryTable.get();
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
    return size_t(mIndex->memUsage()) + mClusters.capacity() * sizeof(Cluster) +
           mQueryTableSize * sizeof(QueryRecord) +
           mLeafTable.blocks.capacity() * sizeof(const int32_t*) +
           (mLeafTable.valid ? mIndex->tree().leafCount() * 512 * sizeof(int32_t) : 0);
}

bool operator==(const OctreeCache& a, const OctreeCache& b) {
    if (!(a.info == b.info)) return false;
    if (a.transform() != b.transform()) return false;
    if (a.clusters() != b.clusters()) return false;
    if (a.voxelCount() != b.voxelCount()) return false;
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
