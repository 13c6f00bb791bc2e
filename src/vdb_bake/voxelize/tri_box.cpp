#include "vdb_bake/voxelize/tri_box.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Intersections_3/Iso_cuboid_3_Triangle_3.h>

#include <cmath>

namespace vdb_bake {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
K::Point_3 point(const double p[3]) {
    return K::Point_3(p[0], p[1], p[2]);
}
// Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust Geometric
// Predicates" (1997): epsilon is half an ulp of 1 (2^-53); a computed determinant whose magnitude
// exceeds errbound * permanent has the sign of the exact one.
constexpr double kEpsilon = 1.1102230246251565e-16;  // 2^-53
constexpr double kCcwErrBoundA = (3.0 + 16.0 * kEpsilon) * kEpsilon;
constexpr double kO3dErrBoundA = (7.0 + 56.0 * kEpsilon) * kEpsilon;
// Below this the products may have underflowed, where the bounds do not hold.
constexpr double kMinPermanent = 1e-280;

// +1 / -1 when the sign of orient2d(a, b, c) (points in the (u, v) plane) is certain, else 0.
int orient2dSign(double au, double av, double bu, double bv, double cu, double cv) {
    const double left = (au - cu) * (bv - cv);
    const double right = (av - cv) * (bu - cu);
    const double det = left - right;
    const double permanent = std::abs(left) + std::abs(right);
    if (!(permanent >= kMinPermanent) || !std::isfinite(permanent)) return 0;
    const double bound = kCcwErrBoundA * permanent;
    return det > bound ? 1 : (-det > bound ? -1 : 0);
}

// +1 / -1 when the sign of orient3d(a, b, c, p) is certain, else 0.
int orient3dSign(const double a[3], const double b[3], const double c[3], const double p[3]) {
    const double adx = a[0] - p[0], bdx = b[0] - p[0], cdx = c[0] - p[0];
    const double ady = a[1] - p[1], bdy = b[1] - p[1], cdy = c[1] - p[1];
    const double adz = a[2] - p[2], bdz = b[2] - p[2], cdz = c[2] - p[2];
    const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    const double cdxady = cdx * ady, adxcdy = adx * cdy;
    const double adxbdy = adx * bdy, bdxady = bdx * ady;
    const double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    const double permanent = (std::abs(bdxcdy) + std::abs(cdxbdy)) * std::abs(adz) +
                             (std::abs(cdxady) + std::abs(adxcdy)) * std::abs(bdz) +
                             (std::abs(adxbdy) + std::abs(bdxady)) * std::abs(cdz);
    if (!(permanent >= kMinPermanent) || !std::isfinite(permanent)) return 0;
    const double bound = kO3dErrBoundA * permanent;
    return det > bound ? 1 : (-det > bound ? -1 : 0);
}

}  // namespace

bool triangleCrossesBoxCertified(const double tri[3][3], const double lo[3], const double hi[3],
                                 const double q[3], int d) {
    const int u = (d + 1) % 3, v = (d + 2) % 3;
    // q's (u, v) inside the box's (exact comparisons; NaN fails them).
    if (!(q[u] >= lo[u] && q[u] <= hi[u] && q[v] >= lo[v] && q[v] <= hi[v])) return false;
    // q's (u, v) strictly inside the triangle's projection: the three edge orientations certain
    // and alike (their exact sum is the projected triangle's, so it is not degenerate).
    const int s0 = orient2dSign(tri[0][u], tri[0][v], tri[1][u], tri[1][v], q[u], q[v]);
    if (s0 == 0) return false;
    if (orient2dSign(tri[1][u], tri[1][v], tri[2][u], tri[2][v], q[u], q[v]) != s0) return false;
    if (orient2dSign(tri[2][u], tri[2][v], tri[0][u], tri[0][v], q[u], q[v]) != s0) return false;
    // The box's segment through q along d: its ends strictly on opposite sides of the plane.
    double bottom[3], top[3];
    bottom[u] = top[u] = q[u];
    bottom[v] = top[v] = q[v];
    bottom[d] = lo[d];
    top[d] = hi[d];
    const int sb = orient3dSign(tri[0], tri[1], tri[2], bottom);
    if (sb == 0) return false;
    return orient3dSign(tri[0], tri[1], tri[2], top) == -sb;
}

bool triangleIntersectsBox(const double tri[3][3], const double lo[3], const double hi[3]) {
    const K::Triangle_3 t(point(tri[0]), point(tri[1]), point(tri[2]));
    const K::Iso_cuboid_3 box(point(lo), point(hi));
    return CGAL::do_intersect(t, box);
}

bool triangleIsDegenerate(const double tri[3][3]) {
    return CGAL::collinear(point(tri[0]), point(tri[1]), point(tri[2]));
}

}  // namespace vdb_bake
