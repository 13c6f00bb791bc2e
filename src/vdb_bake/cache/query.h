// Irradiance lookup in the octree texture: the query the renderer asks at every gather hit.
//
// Pipeline position: cache -> image. Descends the OpenVDB tree to the voxel containing the
// point (one accessor probe: cached nodes make coherent queries cheap), walks that voxel's
// cluster list and takes the cluster whose normal best matches the query normal with
// |cos| > 0.7; the sign picks the side (front when the query normal agrees with the cluster
// normal). With no match the answer is black. One CacheQuery per thread (it owns an accessor).
#pragma once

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
        const openvdb::Coord ijk(int(std::floor((p.x() - mOrigin.x()) * mInvS + 0.5f)),
                                 int(std::floor((p.y() - mOrigin.y()) * mInvS + 0.5f)),
                                 int(std::floor((p.z() - mOrigin.z()) * mInvS + 0.5f)));
        int32_t i;
        if (!mAcc.probeValue(ijk, i)) return openvdb::Vec3f(0.f);
        const Cluster* best = nullptr;
        float bestCos = kNormalMatchCosine;
        int side = kFront;
        for (; i != OctreeCache::kNoCluster; i = mClusters[i].next) {
            const Cluster& c = mClusters[i];
            const float cosine = c.normal.dot(n);
            if (std::abs(cosine) > bestCos) {
                bestCos = std::abs(cosine);
                best = &c;
                side = cosine > 0.f ? kFront : kBack;
            }
        }
        return best ? best->irradiance[side] : openvdb::Vec3f(0.f);
    }

private:
    const Cluster* mClusters;
    OctreeCache::IndexGrid::ConstAccessor mAcc;
    openvdb::Vec3f mOrigin;
    float mInvS;
};

}  // namespace vdb_bake
