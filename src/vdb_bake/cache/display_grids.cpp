#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/util/constants.h"

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

// Rec. 709 luminance: which side of a cluster is the brighter one.
float luminance(const openvdb::Vec3f& c) {
    return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2];
}
}  // namespace

GridStyle parseGridStyle(const std::string& name) {
    return parseEnum(kGridStyleNames, name, "grid_style", "style");
}

const char* gridStyleName(GridStyle style) {
    return enumName(kGridStyleNames, style);
}

const char* colorGridName(GridStyle style) {
    return style == GridStyle::Houdini ? "Cd" : "color";
}

openvdb::Vec3f clusterRadiance(const Cluster& c, const openvdb::Vec3f& albedo) {
    const openvdb::Vec3f& e = luminance(c.irradiance[kBack]) > luminance(c.irradiance[kFront])
                                  ? c.irradiance[kBack]
                                  : c.irradiance[kFront];
    return openvdb::Vec3f(albedo[0] * e[0], albedo[1] * e[1], albedo[2] * e[2]) * kInvPiF;
}

namespace {
// A piece of a split cluster that no photon reached while another piece of it was reached:
// geometry hidden by what separates them (the ceiling above the lamp, the floor under a block).
// Left out of the voxel's colour, which then shows the surfaces that can be seen.
bool hiddenPiece(const OctreeCache& cache, int32_t i) {
    const ClusterPieces& pieces = cache.pieces();
    if (pieces.empty()) return false;
    const PieceGroup* g = pieces.groupOf(i);
    if (!g || g->count < 2) return false;
    const auto& cl = cache.clusters();
    auto reached = [&](int32_t k) {
        return cl[size_t(k)].weight[0] > 0.f || cl[size_t(k)].weight[1] > 0.f;
    };
    if (reached(i)) return false;
    for (int32_t k = g->first; k < g->first + g->count; ++k)
        if (reached(k)) return true;
    return false;
}
}  // namespace

DisplayGrids displayGridHeaders(const OctreeCache& cache, GridStyle style, bool withColor) {
    DisplayGrids d;
    d.density = openvdb::FloatGrid::create(0.f);
    d.density->setName("density");
    d.density->setGridClass(openvdb::GRID_FOG_VOLUME);
    d.density->setTransform(cache.transform().copy());
    if (!withColor) return d;
    d.emission = openvdb::Vec3fGrid::create(openvdb::Vec3f(0.f));
    d.emission->setName(kEmissionGridName);
    d.color = openvdb::Vec3fGrid::create(openvdb::Vec3f(0.f));
    d.color->setName(colorGridName(style));
    for (auto& g : {d.emission, d.color}) {
        g->setGridClass(openvdb::GRID_UNKNOWN);
        // Colours are not directions: a transform of the grid must not rotate them.
        g->setVectorType(openvdb::VEC_INVARIANT);
        g->setTransform(cache.transform().copy());
    }
    return d;
}

void displayVoxel(const OctreeCache& cache, const std::vector<openvdb::Vec3f>& clusterAlbedo,
                  int32_t first, openvdb::Vec3f& emission, openvdb::Vec3f& color) {
    const auto& cl = cache.clusters();
    double area = 0.0;
    openvdb::Vec3d radiance(0.0), albedo(0.0);
    for (int32_t i = first; i != OctreeCache::kNoCluster; i = cl[size_t(i)].next) {
        const Cluster& c = cl[size_t(i)];
        if (hiddenPiece(cache, i)) continue;
        // Zero-area clusters (edge-only touches) count only when the voxel has no area.
        const double w = std::max(double(c.area), 1e-30);
        radiance += w * openvdb::Vec3d(clusterRadiance(c, clusterAlbedo[size_t(i)]));
        albedo += w * openvdb::Vec3d(clusterAlbedo[size_t(i)]);
        area += w;
    }
    emission = openvdb::Vec3f(radiance / area);
    color = openvdb::Vec3f(albedo / area);
}

DisplayGrids makeDisplayGrids(const OctreeCache& cache,
                              const std::vector<openvdb::Vec3f>& clusterAlbedo, GridStyle style) {
    const auto& cl = cache.clusters();
    const bool withColor = !clusterAlbedo.empty();
    VDB_BAKE_CHECK(!withColor || clusterAlbedo.size() == cl.size(), "one albedo per cluster");
    DisplayGrids d = displayGridHeaders(cache, style, withColor);
    const float density = shellDensity(cache.voxelSize());
    auto dAcc = d.density->getAccessor();
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const openvdb::Coord ijk = it.getCoord();
        dAcc.setValueOn(ijk, density);
        if (!withColor) continue;
        openvdb::Vec3f emission, color;
        displayVoxel(cache, clusterAlbedo, it.getValue(), emission, color);
        d.emission->tree().setValueOn(ijk, emission);
        d.color->tree().setValueOn(ijk, color);
    }
    return d;
}

}  // namespace vdb_bake
