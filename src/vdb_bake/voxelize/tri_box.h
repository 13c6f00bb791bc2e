// Exact triangle-box intersection (CGAL exact predicates).
//
// Part of the voxelizer (scene -> voxels). Kept in its own translation unit because CGAL
// headers are slow to compile; nothing else in vdb_bake includes CGAL.
//
// Boxes are closed: a triangle that only touches a box at a face, an edge or a corner
// intersects it. The answer is exact for the double-precision inputs given.
#pragma once

namespace vdb_bake {

/// @param tri  three vertices, world space
/// @param lo,hi  opposite corners of the closed box, world space (lo <= hi componentwise)
bool triangleIntersectsBox(const double tri[3][3], const double lo[3], const double hi[3]);

/// True when the three points are exactly collinear (the triangle has zero area).
bool triangleIsDegenerate(const double tri[3][3]);

}  // namespace vdb_bake
