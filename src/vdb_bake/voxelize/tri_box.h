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

/// A fast sufficient test: true only when it proves that the closed triangle meets the closed
/// box, false when it cannot (then ask triangleIntersectsBox). The proof: the segment of the box
/// along axis @p d (0..2) through the point @p q (whose other two coordinates must lie in the
/// box; its d coordinate is ignored) crosses the triangle's plane strictly inside the box, at a
/// point strictly inside the triangle. The orientation signs that say so are certified by
/// Shewchuk's static error bounds for orient2d/orient3d (IEEE doubles, round to nearest, no
/// fused multiply-add: tri_box.cpp is built with -ffp-contract=off); an uncertain sign, an
/// underflow or a non-finite value gives false. So where it says true, triangleIntersectsBox
/// says true too, and the two can be chained without changing any answer.
/// @param tri  three vertices, world space
/// @param lo,hi  the box, world space
/// @param q  world space; pick it inside the triangle's part in the box (e.g. the mean of that
///           clipped polygon's vertices) for the test to succeed
bool triangleCrossesBoxCertified(const double tri[3][3], const double lo[3], const double hi[3],
                                 const double q[3], int d);

/// True when the three points are exactly collinear (the triangle has zero area).
bool triangleIsDegenerate(const double tri[3][3]);

}  // namespace vdb_bake
