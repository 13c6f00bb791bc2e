#include "vdb_bake/voxelize/tri_box.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Intersections_3/Iso_cuboid_3_Triangle_3.h>

namespace vdb_bake {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
K::Point_3 point(const double p[3]) { return K::Point_3(p[0], p[1], p[2]); }
}  // namespace

bool triangleIntersectsBox(const double tri[3][3], const double lo[3], const double hi[3]) {
    const K::Triangle_3 t(point(tri[0]), point(tri[1]), point(tri[2]));
    const K::Iso_cuboid_3 box(point(lo), point(hi));
    return CGAL::do_intersect(t, box);
}

bool triangleIsDegenerate(const double tri[3][3]) {
    return CGAL::collinear(point(tri[0]), point(tri[1]), point(tri[2]));
}

}  // namespace vdb_bake
