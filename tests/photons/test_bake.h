// The photon tests' bake: voxelize @p s at @p resolution, then trace @p photons with kernel
// @p radius (0 = automatic) and @p seed (7 unless given), in memory.
#pragma once

#include <cstdint>

#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake::test {

inline OctreeCache bake(const Scene& s, int resolution, uint64_t photons, double radius,
                        uint64_t seed = 7) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    OctreeCache cache = voxelize(s, vo);
    PhotonOptions po;
    po.photons = photons;
    po.radius = radius;
    po.seed = seed;
    bakePhotons(s, cache, po);
    return cache;
}

}  // namespace vdb_bake::test
