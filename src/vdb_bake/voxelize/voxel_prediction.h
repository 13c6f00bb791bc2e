// The voxel, cluster and node counts of a scene's cache predicted from its surface, without
// voxelizing it: the counts the peak-memory estimates scale with (pipeline/memory_estimate.h).
//
// Pipeline position: beside voxelize() (same grid, chooseGrid; same clustering rule,
// cache/normal_cluster.h); used by pipeline/memory_estimate.cpp before any large allocation.
//
// The rules, for voxels of side s (world units):
//  * voxels: a plane of area A with unit normal n crosses about A |n|_1 / s^2 voxels, plus one
//    where each crease or open edge ends (a smooth closed mesh adds none however finely it is
//    tessellated), at most the voxels of the bounding box.
//  * clusters: creases are mesh edges (vertices welded by position) that are open or bend by
//    more than the clustering angle (45 degrees); the voxels along them hold two clusters (an
//    edge e crosses |e|_1 / s of them). The third and further cluster layers are the voxels
//    around vertices where that many orientations meet (clusterNormals of the triangles there).
//  * OpenVDB nodes: the same area rule at the side of an 8^3 leaf and of the 128^3, 256^3 and
//    4096^3 internal nodes.
// Planes lying exactly on voxel faces or through voxel edges touch more voxels than predicted
// (voxelize.h's closed-box tie rule, up to 2x for a wall on a face plane); the Cornell walls lie
// on voxel centres and are not affected.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {

/// The mesh quantities the predictions need, computed once per scene and grid (surfaceTerms).
struct SurfaceTerms {
    double areaL1 = 0.0;  ///< sum over triangles of A |n|_1, world units^2
    double triangles = 0.0;
    glm::dvec3 extent{0.0};  ///< the scene's bounding box, world units
    /// Creases: mesh edges that are open (one triangle) or shared by triangles whose normals
    /// are more than 45 degrees apart (the clustering rule); their |e|_1 (world units) and number.
    double creaseL1 = 0.0, creaseEdges = 0.0;
    /// Per triangle corner: Morton code of the level-0 voxel holding the vertex, and triangle.
    std::vector<std::pair<uint64_t, uint32_t>> corners;
    std::vector<glm::dvec3> normals;  ///< unit normal per triangle
};

/// The terms of @p scene on @p grid (its voxel size is level 0's).
SurfaceTerms surfaceTerms(const Scene& scene, const GridSpec& grid);

/// Bytes of the arrays surfaceTerms(@p scene, ...) holds at once, in the order it allocates
/// them (the estimate replays them: a peak of its own before the job starts).
std::vector<double> surfaceTermsArrayBytes(const Scene& scene);

/// Nodes of an OpenVDB 5-4-3 grid (8^3 leaves, 128^3 and 4096^3 internal nodes).
struct NodeCounts {
    double leaves = 0.0, n4 = 0.0, n5 = 0.0;
};

/// Predicted counts of one level of the cache.
struct LevelPrediction {
    double voxels = 0.0, clusters = 0.0;
    double touches = 0.0;       ///< (voxel, triangle) pairs voxelize() finds (VoxelTouch)
    NodeCounts nodes;           ///< of a grid over all voxels (default 5-4-3 tree)
    double indexNodes = 0.0;    ///< 256^3 internal nodes of the cache's index tree
    double tableEntries = 0.0;  ///< leaf table (cache.h LeafTable): the blocks of the leaves' bbox
    std::vector<NodeCounts> layers;  ///< the grids of cluster layer k (layers[0] = nodes)
};

/// The counts of level @p level (voxels of side @p voxelSize world units, 2^level times level
/// 0's) from @p terms.
LevelPrediction predictLevel(const SurfaceTerms& terms, double voxelSize, int level);

}  // namespace vdb_bake
