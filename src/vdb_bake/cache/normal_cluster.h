// The normal-cluster rules of the octree cache, in one place: when two normals share a cluster
// (voxelization and MIP merging), and when a cluster serves a surface (splat, query and the
// kd-tree baselines' photon match).
//
// Pipeline position: part of the cache's data model (cache/cache.h); used by voxelize/ to build
// clusters, by cache/mip.cpp to merge them, by cache/splat and cache/query to match them.
//
// Split rule: a normal joins the cluster whose mean normal is within 45 degrees (|cos| >=
// kClusterCosine, normals unoriented, the closest cluster if several, the later one on a tie),
// else it starts a new cluster. Match rule: a cluster serves a surface normal when |cos| >
// kNormalMatchCosine (0.7, just below cos 45 so a normal always matches its own cluster); the
// sign picks the side.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace vdb_bake {

/// Cosine of the clustering threshold (45 degrees).
inline constexpr double kClusterCosine = 0.70710678118654752440;

/// Cosine threshold shared by splat, query and the kd-tree baselines: a cluster serves a surface
/// normal when |dot(cluster normal, surface normal)| > this.
inline constexpr float kNormalMatchCosine = 0.7f;

/// A member that touches a voxel only along an edge or at a corner has zero area inside it; it
/// still votes for a direction, with a weight so small it never moves a mean of real area.
inline constexpr double kMinDirectionWeight = 1e-100;

/// The split rule: the index of the cluster, among @p count, that a normal joins, given
/// @p cosine(k) = dot(normal, unit mean normal of cluster k); -1 when none is within 45 degrees.
template <typename Cosine>
int matchCluster(size_t count, Cosine&& cosine) {
    int best = -1;
    double bestCos = kClusterCosine;
    for (size_t k = 0; k < count; ++k) {
        const double c = std::abs(double(cosine(k)));
        if (c >= bestCos) {
            bestCos = c;
            best = int(k);
        }
    }
    return best;
}

/// One unit normal with its weight (area in the voxel), as fed to clustering.
struct WeightedNormal {
    glm::dvec3 normal;
    double weight;
};

struct NormalCluster {
    glm::dvec3 normal;  ///< unit mean normal, oriented like the cluster's first member
    double weight;      ///< sum of member weights
};

/// Clusters normals in the given order (see the header comment). When @p member is given, it
/// receives for each input normal the index of the cluster it joined.
std::vector<NormalCluster> clusterNormals(const std::vector<WeightedNormal>& normals,
                                          std::vector<uint32_t>* member = nullptr);

}  // namespace vdb_bake
