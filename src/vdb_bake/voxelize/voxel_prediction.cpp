#include "vdb_bake/voxelize/voxel_prediction.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include <glm/geometric.hpp>

#include "vdb_bake/cache/normal_cluster.h"
#include "vdb_bake/util/morton.h"

namespace vdb_bake {

namespace {

// A mesh edge between welded vertices a < b, of triangle tri.
struct WeldedEdge {
    uint32_t a, b, tri;
};

// Cells of @p cellVoxels^3 voxels of side @p s a surface crosses (area rule, and one cell where
// each crease or open edge ends: a smooth closed mesh adds none however finely it is
// tessellated), at most the cells of the bounding box.
double surfaceCells(const SurfaceTerms& m, double s, double cellVoxels) {
    const double b = s * cellVoxels;
    double box = 1.0;
    for (int a = 0; a < 3; ++a)
        box *= std::floor(std::floor(m.extent[a] / s + 0.5) / cellVoxels) + 1.0;
    return std::min(m.areaL1 / (b * b) + std::max(m.creaseEdges, std::min(m.triangles, 1.0)), box);
}

}  // namespace

SurfaceTerms surfaceTerms(const Scene& scene, const GridSpec& grid) {
    SurfaceTerms m;
    const size_t nt = scene.triangleCount();
    m.triangles = double(nt);
    m.extent = scene.bounds().extent();
    std::vector<glm::dvec3>& unit = m.normals;
    unit.resize(nt);
    for (size_t t = 0; t < nt; ++t) {
        const glm::dvec3 n2 = scene.geometricNormal(t);  // length = 2 * area
        m.areaL1 += 0.5 * (std::abs(n2.x) + std::abs(n2.y) + std::abs(n2.z));
        const double len = glm::length(n2);
        unit[t] = len > 0.0 ? n2 / len : glm::dvec3(0.0);
    }
    // Vertices welded by position (meshes often repeat a vertex per face).
    const auto& P = scene.positions;
    std::vector<uint32_t> order(P.size());
    std::iota(order.begin(), order.end(), 0u);
    auto less = [&](uint32_t a, uint32_t b) {
        return std::tie(P[a].x, P[a].y, P[a].z) < std::tie(P[b].x, P[b].y, P[b].z);
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<uint32_t> weld(P.size());
    for (size_t i = 0; i < order.size(); ++i)
        weld[order[i]] = (i > 0 && !less(order[i - 1], order[i])) ? weld[order[i - 1]] : order[i];
    std::vector<WeldedEdge> edges;
    edges.reserve(3 * nt);
    for (size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = weld[scene.triangles[t][k]],
                           b = weld[scene.triangles[t][(k + 1) % 3]];
            if (a != b) edges.push_back({std::min(a, b), std::max(a, b), uint32_t(t)});
        }
    std::sort(edges.begin(), edges.end(), [](const WeldedEdge& x, const WeldedEdge& y) {
        return std::tie(x.a, x.b, x.tri) < std::tie(y.a, y.b, y.tri);
    });
    for (size_t i = 0; i < edges.size();) {
        size_t j = i + 1;
        while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
        const bool crease =
            j - i != 2 ||
            std::abs(glm::dot(unit[edges[i].tri], unit[edges[i + 1].tri])) < kClusterCosine;
        if (crease) {
            const glm::dvec3 d = glm::dvec3(P[edges[i].b]) - glm::dvec3(P[edges[i].a]);
            m.creaseL1 += std::abs(d.x) + std::abs(d.y) + std::abs(d.z);
            m.creaseEdges += 1.0;
        }
        i = j;
    }
    m.corners.reserve(3 * nt);
    const double inv = 1.0 / grid.voxelSize;
    for (size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 i = (glm::dvec3(scene.vertex(t, k)) - grid.origin) * inv + 0.5;
            uint64_t code = 0;
            for (int a = 0; a < 3; ++a)
                code |=
                    spreadBits3(uint64_t(std::clamp(std::floor(i[a]), 0.0, double((1 << 21) - 1))))
                    << a;
            m.corners.push_back({code, uint32_t(t)});
        }
    std::sort(m.corners.begin(), m.corners.end());
    m.corners.erase(std::unique(m.corners.begin(), m.corners.end()), m.corners.end());
    return m;
}

std::vector<double> surfaceTermsArrayBytes(const Scene& scene) {
    // The unit normals, the weld's order and map, the edges, the corners.
    const double nt = double(scene.triangleCount()), np = double(scene.positions.size());
    return {nt * double(sizeof(glm::dvec3)), np * double(sizeof(uint32_t)),
            np * double(sizeof(uint32_t)), 3.0 * nt * double(sizeof(WeldedEdge)),
            3.0 * nt * double(sizeof(SurfaceTerms::corners[0]))};
}

LevelPrediction predictLevel(const SurfaceTerms& m, double s, int level) {
    LevelPrediction c;
    c.voxels = surfaceCells(m, s, 1.0);
    const double creaseVoxels = std::min(m.creaseL1 / s + m.creaseEdges, c.voxels);
    c.clusters = c.voxels + creaseVoxels;
    // Every triangle touches a voxel at least, and both surfaces of a crease touch its voxels.
    c.touches = c.clusters + creaseVoxels + m.triangles;
    c.nodes.leaves = std::min(surfaceCells(m, s, 8.0), c.voxels);
    c.nodes.n4 = std::min(surfaceCells(m, s, 128.0), c.nodes.leaves);
    c.nodes.n5 = std::min(surfaceCells(m, s, 4096.0), c.nodes.n4);
    c.indexNodes = std::min(surfaceCells(m, s, 256.0), c.nodes.leaves);
    c.tableEntries = 1.0;
    for (int a = 0; a < 3; ++a)
        c.tableEntries *= std::floor(std::floor(m.extent[a] / s + 0.5) / 8.0) + 1.0;
    c.layers.push_back(c.nodes);
    if (creaseVoxels <= 0.0) return c;
    // Layer 1: the voxels along creases.
    NodeCounts crease;
    crease.leaves = std::min(m.creaseL1 / (8.0 * s) + m.creaseEdges, c.nodes.leaves);
    crease.n4 = std::min(m.creaseL1 / (128.0 * s) + m.creaseEdges, c.nodes.n4);
    crease.n5 = c.nodes.n5;
    c.layers.push_back(crease);
    // Layers 2 and up: the voxels around vertices where more orientations meet (corners), one
    // cluster per orientation (the clustering rule). A level-l voxel holds the level-0 voxels
    // whose Morton codes agree above bit 3l.
    const int shift = 3 * level;
    std::vector<double> corners;  // corners[k]: voxels holding more than k + 2 clusters
    std::vector<WeightedNormal> normals;
    std::vector<uint32_t> tris;
    const auto& cs = m.corners;
    for (size_t i = 0; i < cs.size();) {
        size_t j = i;
        tris.clear();
        while (j < cs.size() && (cs[j].first >> shift) == (cs[i].first >> shift))
            tris.push_back(cs[j++].second);
        std::sort(tris.begin(), tris.end());
        tris.erase(std::unique(tris.begin(), tris.end()), tris.end());
        i = j;
        if (tris.size() < 3) continue;
        normals.clear();
        for (uint32_t t : tris) normals.push_back({m.normals[t], 1.0});
        const size_t n = clusterNormals(normals).size();
        for (size_t k = 3; k <= n; ++k) {
            if (corners.size() < k - 2) corners.push_back(0.0);
            corners[k - 3] += 1.0;
        }
    }
    for (double v : corners) {
        NodeCounts corner;
        corner.leaves = std::min(v, crease.leaves);
        corner.n4 = std::min(v, crease.n4);
        corner.n5 = c.nodes.n5;
        c.layers.push_back(corner);
    }
    return c;
}

}  // namespace vdb_bake
