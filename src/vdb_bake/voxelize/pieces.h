// Splitting a voxel's normal clusters into pieces: surfaces of one orientation inside one voxel
// that other geometry separates.
//
// Pipeline position: part of voxelization (scene -> **voxels**), after the normal clustering of
// a voxel's triangles; the result is stored as the cache's PieceGroups (cache/cache.h).
//
// The paper clusters by normal only, so the floor on both sides of a wall thinner than a voxel,
// a lamp 0.1 mm under the ceiling, or the floor under a block standing on it, share one cluster
// and one irradiance. A cluster C of the voxel is cut by separator planes (world space):
//  * Standing geometry: the plane of a triangle T of another cluster of the voxel, when T's
//    part inside the voxel reaches the plane of one of C's triangles (within 1e-4 voxel: the
//    wall stands on the floor, light cannot pass under it) and the plane leaves more than
//    kMinPieceArea of C's area inside the voxel on each side.
//  * Layers: the mid-plane between two parallel triangles of C (normals within 1e-9 of
//    parallel, either orientation) whose planes lie more than 1e-4 voxel apart: the lamp and
//    the ceiling, or the two faces of a wall thinner than a voxel.
//  * Outlines: for such a pair, the plane through an edge of either triangle, perpendicular to
//    them, when it leaves more than kMinPieceArea of C's area on each side (so only an edge that
//    ends a layer inside the voxel; an edge shared with a coplanar member, a quad's diagonal,
//    is skipped): the ceiling beside the lamp is then a piece apart from the ceiling the lamp
//    covers (the photon pass finds which pieces are covered, cache/splat.h).
// At most kMaxSeparators planes per cluster, the first found in triangle order. C's area inside
// the voxel (the triangles clipped to the closed voxel box) is then cut by the planes; each cell
// of their arrangement holding more than kMinPieceArea is a piece with its side mask (bit k:
// positive side of plane k), area, albedo (area-weighted) and a representative point: the
// centroid of its largest convex part (a clipped triangle cut by the planes), which lies on the
// piece. Smaller leftovers join the piece whose mask differs least. A cluster with one piece
// is not split. Triangles are visited in the given order, so the result is deterministic.
//
// Deliberately not handled: separators other than planes of the voxel's own triangles (a
// curved wall is cut by its triangles' planes, each extended across the voxel), and more than
// kMaxSeparators planes in one voxel.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace vdb_bake {

/// Largest fraction of a voxel's face area a cell may hold and still not be a piece.
inline constexpr double kMinPieceArea = 1e-4;

struct PieceTriangle {
    glm::dvec3 v[3];    ///< world space
    glm::dvec3 normal;  ///< unit geometric normal
    uint32_t cluster;   ///< index of the voxel cluster it joined
    glm::dvec3 albedo{0.0};
};

struct VoxelPiece {
    uint32_t mask = 0;       ///< side mask against the cluster's separators
    double area = 0.0;       ///< world units^2, inside the voxel
    glm::dvec3 point{0.0};   ///< world space, on the piece
    glm::dvec3 albedo{0.0};  ///< area-weighted
};

struct ClusterSplit {
    std::vector<glm::dvec4> planes;  ///< separators (n, w): positive side dot(n, p) > w
    std::vector<VoxelPiece> pieces;  ///< one when the cluster is not split
};

/// Pieces of each of @p clusterCount clusters of the voxel with closed box [@p lo, @p hi]
/// (world space) from its triangles @p tris (see the header comment).
std::vector<ClusterSplit> splitVoxelClusters(const std::vector<PieceTriangle>& tris,
                                             size_t clusterCount, const double lo[3],
                                             const double hi[3]);

/// False only when splitVoxelClusters() is sure to leave each of the @p clusterCount clusters
/// as one piece: a single cluster (no standing geometry of another cluster) and no two of its
/// triangles on parallel planes more than the layer tolerance apart (no layer, no outline).
/// A cheap test on the triangles' planes, without clipping; its caller may skip the split.
bool maySplit(const std::vector<PieceTriangle>& tris, size_t clusterCount, const double lo[3],
              const double hi[3]);

}  // namespace vdb_bake
