#include "vdb_bake/cache/cache.h"

#include <mutex>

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
    return size_t(mIndex->memUsage()) + mClusters.capacity() * sizeof(Cluster);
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
