// Exact voxelization of a scene's triangles and per-voxel normal clustering.
//
// Pipeline position: scene -> **voxels** -> photons -> cache -> image. Produces the
// OctreeCache's topology and cluster normals; irradiance stays zero until the photon pass.
//
// Grid placement: voxel (0,0,0) is centred on the scene bbox minimum (OpenVDB's cell-centred
// convention: index-space voxel i spans [i-0.5, i+0.5]). With `--resolution N` the voxel size is
// extent/(N-1), so N voxel centres run from bbox min to bbox max along the longest axis and the
// outer walls of a box-shaped scene lie on voxel centres, not on voxel faces.
//
// Tie rule: voxels are closed boxes. A triangle that touches a voxel only at a face, an edge or
// a corner belongs to it (the exact CGAL predicate decides). So a triangle lying exactly in a
// voxel face plane lands in the voxels on both sides of that face.
//
// Clustering (cache/normal_cluster.h): the triangles touching a voxel are visited in triangle
// order; each unit normal, weighted by the triangle's area inside the voxel, joins the cluster
// whose mean normal is within 45 degrees, or starts a new one. The result is identical at any
// thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>
#include "vdb_bake/util/openvdb.h"

#include <optional>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/normal_cluster.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/progress_fn.h"

namespace vdb_bake {

/// Voxels along the longest bounding-box axis when neither a voxel size nor a resolution is given.
inline constexpr int kDefaultResolution = 256;

/// The voxel grid as asked for: a voxel size or a resolution, at most one of them (unset both:
/// kDefaultResolution).
struct VoxelizeOptions {
    std::optional<double> voxelSize;  ///< world units
    std::optional<int> resolution;    ///< voxels along the longest bbox axis
    int resolutionOrDefault() const { return resolution.value_or(kDefaultResolution); }
};

/// Placement of the voxel grid in world space.
struct GridSpec {
    double voxelSize = 1.0;  ///< world units
    glm::dvec3 origin{0.0};  ///< world-space centre of index-space voxel (0,0,0)
    int resolution = 0;      ///< voxels along the longest bbox axis

    /// World-space closed box of index-space voxel @p ijk.
    void voxelBox(const openvdb::Coord& ijk, double lo[3], double hi[3]) const;
};

/// Limits on the grid so that index coordinates and memory stay sane.
constexpr int kMinResolution = 2;
constexpr int kMaxResolution = 32768;

/// Throws UsageError naming the option for a voxel size and a resolution both given, a
/// non-positive/non-finite voxel size or a resolution out of [kMinResolution, kMaxResolution].
void validate(const VoxelizeOptions& options);

/// Throws like validate(), and when the voxel size gives more than kMaxResolution voxels.
/// Errors name @p scene (the scene file) when given.
GridSpec chooseGrid(const Bounds& bounds, const VoxelizeOptions& options,
                    const std::string& scene = "");

struct VoxelizeStats {
    size_t triangles = 0;          ///< triangles voxelized
    size_t skippedDegenerate = 0;  ///< exactly collinear triangles skipped here
    size_t candidates = 0;         ///< exact triangle-box tests run
    size_t touches = 0;            ///< (voxel, triangle) pairs found
    size_t voxels = 0;
    size_t clusters = 0;
    double seconds = 0.0;
};

/// One (voxel, triangle) pair of voxelize()'s triangle pass, which holds all of them at once
/// (the memory estimate counts them: pipeline/memory_estimate.cpp, voxel_prediction.h).
struct VoxelTouch {
    uint64_t key;  ///< the voxel's key: its index-space coordinate, 21 bits per axis
    uint32_t tri;  ///< the triangle's index
    float area;    ///< the triangle's area inside the voxel, world units^2
};

/// voxelize() works in fixed chunks, so its result does not depend on the thread count: the
/// triangle pass kVoxelizeTriangleChunk triangles at a time (each chunk's touches in a vector of
/// its own), the clustering pass kVoxelizeVoxelChunk voxels at a time (each chunk's clusters in
/// arrays of its own, appended in voxel order).
inline constexpr size_t kVoxelizeTriangleChunk = 1024;
inline constexpr size_t kVoxelizeVoxelChunk = 4096;
/// The clustering pass runs its chunks in a pipeline with this many chunks per thread in flight;
/// its last stage appends them in voxel order and frees them.
inline constexpr int kVoxelizePipelineTokensPerThread = 4;

/// Index-space voxels the triangle (world-space vertices) touches, sorted by coordinate.
std::vector<openvdb::Coord> voxelsTouchedByTriangle(const glm::dvec3 tri[3], const GridSpec& grid);

/// Area of the triangle (world space) inside the closed box, world units^2.
double clippedTriangleArea(const glm::dvec3 tri[3], const double lo[3], const double hi[3]);

/// Voxelizes every triangle of @p scene and clusters normals per voxel. Uses the TBB arena of
/// the caller (a job runs it in a tbb::task_arena of its thread count); the result does not depend
/// on it. When @p clusterAlbedo is given it receives, per cluster in the cache's cluster order, the
/// diffuse albedo of the cluster's triangles averaged by their area inside the voxel (the
/// display grids' `color` and `albedo`, cache/display_grids.h; the cache itself stores none).
/// @p progress (any thread) gets done/total in fixed units: the triangle pass counts touched
/// voxels against the surface-area estimate, the clustering pass counts voxels. @p interrupter
/// (optional) stops it within one voxel's work.
OctreeCache voxelize(const Scene& scene, const VoxelizeOptions& options,
                     VoxelizeStats* stats = nullptr,
                     std::vector<openvdb::Vec3f>* clusterAlbedo = nullptr,
                     const ProgressFn& progress = {}, const Interrupter* interrupter = nullptr);

}  // namespace vdb_bake
