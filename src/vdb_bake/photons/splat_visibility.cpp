#include "vdb_bake/photons/splat_visibility.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

namespace vdb_bake {

SceneSplatVisibility::SceneSplatVisibility(const EmbreeScene& rt, const OctreeCache& cache,
                                           double kernelH)
    : mRt(rt) {
    const ClusterPieces& pc = cache.pieces();
    const auto& cl = cache.clusters();
    const float s = float(cache.voxelSize());

    // Covered sides of every piece.
    mCovered.assign(pc.points.size(), 0);
    const float reach = 0.5f * s;
    tbb::parallel_for(size_t(0), pc.groups.size(), [&](size_t gi) {
        const PieceGroup& g = pc.groups[gi];
        for (int32_t j = 0; j < g.count; ++j) {
            const size_t piece = size_t(g.pieceBegin + j);
            const openvdb::Vec3f& q = pc.points[piece];
            const openvdb::Vec3f& n = cl[size_t(g.first + j)].normal;
            const glm::vec3 p(q.x(), q.y(), q.z()), nn(n.x(), n.y(), n.z());
            uint8_t bits = 0;
            for (int side : {kFront, kBack}) {
                const glm::vec3 d = side == kFront ? nn : -nn;
                if (rt.occluded(p + rt.epsilon() * d, d, 0.f, reach)) bits |= uint8_t(1u << side);
            }
            mCovered[piece] = bits;
        }
    });
    if (pc.empty()) return;

    // Unsplit voxels within the kernel's reach (index units, as the splat walks) of split ones,
    // at most kMaxReach voxels: the neighbourhood is (2R+1)^3 probes per split voxel, and with
    // the wide kernel of few photons at a fine grid (40 voxels) that took longer than the bake.
    constexpr int kMaxReach = 3;
    const int R = std::min(int(std::ceil(kernelH / cache.voxelSize())) + 1, kMaxReach);
    const OctreeCache::IndexGrid& index = cache.indexGrid();
    std::vector<openvdb::Coord> split;
    for (auto it = index.cbeginValueOn(); it; ++it) {
        for (int32_t c = *it;; c = cl[size_t(c)].next) {
            const PieceGroup* g = pc.groupOf(c);
            if (g && g->count >= 2) {
                split.push_back(it.getCoord());
                break;
            }
            if (cl[size_t(c)].next == OctreeCache::kNoCluster) break;
        }
    }
    std::vector<std::pair<int32_t, openvdb::Coord>> near;
    auto acc = index.getConstAccessor();
    for (const openvdb::Coord& c : split)
        for (int dx = -R; dx <= R; ++dx)
            for (int dy = -R; dy <= R; ++dy)
                for (int dz = -R; dz <= R; ++dz) {
                    const openvdb::Coord q = c.offsetBy(dx, dy, dz);
                    int32_t first;
                    if (!acc.probeValue(q, first)) continue;
                    if (cl[size_t(first)].next != OctreeCache::kNoCluster) continue;  // mixed
                    near.push_back({first, q});
                }
    std::sort(near.begin(), near.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    near.erase(std::unique(near.begin(), near.end(),
                           [](const auto& a, const auto& b) { return a.first == b.first; }),
               near.end());
    std::vector<uint8_t> found(near.size(), 0);
    std::vector<glm::vec3> points(near.size());
    tbb::parallel_for(size_t(0), near.size(), [&](size_t i) {
        const openvdb::Vec3d w = cache.transform().indexToWorld(near[i].second);
        const openvdb::Vec3f& n = cl[size_t(near[i].first)].normal;
        const glm::vec3 centre(float(w.x()), float(w.y()), float(w.z())), nn(n.x(), n.y(), n.z());
        // Inside the voxel along the normal: |t n_k| <= s/2 on every axis.
        const float m = std::max({std::abs(nn.x), std::abs(nn.y), std::abs(nn.z)});
        const float tmax = 0.5f * s / m;
        const Hit up = rt.intersect(centre, nn, 0.f, tmax);
        const Hit down = rt.intersect(centre, -nn, 0.f, tmax);
        if (!up.valid() && !down.valid()) return;
        points[i] = up.valid() && (!down.valid() || up.t <= down.t) ? centre + up.t * nn
                                                                    : centre - down.t * nn;
        found[i] = 1;
    });
    for (size_t i = 0; i < near.size(); ++i)
        if (found[i]) mPoints.push_back({near[i].first, points[i]});
}

bool SceneSplatVisibility::occluded(const glm::vec3& a, const glm::vec3& b) const {
    const glm::vec3 d = b - a;
    const float dist = glm::length(d);
    // The same shortening as the renderer's shadow rays: the far end may lie on a surface.
    const float tfar = dist * (1.f - 1e-4f) - mRt.epsilon();
    if (!(tfar > 0.f)) return false;
    return mRt.occluded(a, d / dist, 0.f, tfar);
}

bool SceneSplatVisibility::surfacePoint(int32_t cluster, glm::vec3& point) const {
    auto it = std::lower_bound(mPoints.begin(), mPoints.end(), cluster,
                               [](const auto& e, int32_t c) { return e.first < c; });
    if (it == mPoints.end() || it->first != cluster) return false;
    point = it->second;
    return true;
}

}  // namespace vdb_bake
