// The photon pass's answer to the splat's visibility questions (cache/splat.h, SplatVisibility),
// from the scene's ray tracer.
//
// Pipeline position: part of the photon pass (scene -> voxels -> **photons** -> cache); cache/
// knows no scene, so the splat asks through SplatVisibility and this class traces.
//
// Built once per photon pass, before the first photon, deterministically (every result is a
// function of the cache, the scene and the kernel radius, never of thread count):
//  * covered sides: per piece (ClusterPieces), whether geometry lies within half a voxel in front
//    of each side of its point (a ray from the lifted point along that side's normal). The
//    pieces' points lie on their pieces, and a layer's outline cuts a partly covered surface
//    into a covered and an open piece (voxelize/pieces.h), so one ray per side decides.
//  * surface points of unsplit voxels near split ones: a voxel with one cluster within the
//    kernel's reach (at most 3 voxels) of a voxel split into pieces gets a point on its own
//    surface (a ray from the
//    voxel centre along the cluster's normal, both ways, inside the voxel). Without it the splat
//    aimed at the voxel centre moved into the hit's plane, which for a photon landing on the
//    Cornell lamp runs just under the lamp, not at the ceiling 0.1 mm above it: the lamp's
//    photons reached the ceiling beside it while the ceiling's could not reach the lamp.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/splat.h"
#include "vdb_bake/scene/embree_scene.h"

namespace vdb_bake {

class SceneSplatVisibility final : public SplatVisibility {
public:
    /// @param kernelH  the splat kernel radius, world units (sets the reach of surface points)
    SceneSplatVisibility(const EmbreeScene& rt, const OctreeCache& cache, double kernelH);

    bool occluded(const glm::vec3& a, const glm::vec3& b) const override;
    float epsilon() const override { return mRt.epsilon(); }
    bool covered(size_t piece, int side) const override { return (mCovered[piece] >> side) & 1u; }
    bool surfacePoint(int32_t cluster, glm::vec3& point) const override;

    /// Unsplit voxels given a surface point (for stats and tests).
    size_t surfacePointCount() const { return mPoints.size(); }

private:
    const EmbreeScene& mRt;
    std::vector<uint8_t> mCovered;                       // per piece, bit per Side
    std::vector<std::pair<int32_t, glm::vec3>> mPoints;  // sorted by cluster
};

}  // namespace vdb_bake
