#include "vdb_bake/cache/mip.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <tbb/parallel_for.h>

#include "vdb_bake/util/error.h"
#include "vdb_bake/cache/normal_cluster.h"

namespace vdb_bake {

int maxMipLevels(int resolution) {
    int k = 0;
    while (k < 30 && (int64_t(1) << (k + 1)) < int64_t(resolution)) ++k;
    return k;
}

void validateMipLevels(int levels, int resolution) {
    if (levels < 0)
        throw UsageError(VDB_OPT("mip_levels") ": must be >= 0, got " + std::to_string(levels));
    const int most = maxMipLevels(resolution);
    if (levels > most)
        throw UsageError(VDB_OPT("mip_levels") ": at most " + std::to_string(most) +
                         " for a grid of resolution " + std::to_string(resolution) +
                         " (a level-L voxel is 2^L voxels wide and the "
                         "coarsest level must keep 2 across the scene), got " +
                         std::to_string(levels));
}

openvdb::Vec3d mipOrigin(const OctreeCache& cache, int level) {
    const double s = cache.voxelSize();
    const double shift = s * (double(int64_t(1) << level) - 1.0) * 0.5;
    return cache.transform().indexToWorld(openvdb::Vec3d(0.0)) + openvdb::Vec3d(shift);
}

namespace {

// floor(v / 2) for negative coordinates too.
int floorHalf(int v) {
    return v >= 0 ? v / 2 : -((1 - v) / 2);
}

struct Member {
    const Cluster* c;
};

struct Merged {
    openvdb::Vec3d normalSum{0.0};
    double area = 0.0;
    openvdb::Vec3d energy[2] = {openvdb::Vec3d(0.0), openvdb::Vec3d(0.0)};  // sum area * E
    double weight[2] = {0.0, 0.0};                                          // sum area * w
    // Unweighted sums, used only when every member has zero area.
    openvdb::Vec3d plainE[2] = {openvdb::Vec3d(0.0), openvdb::Vec3d(0.0)};
    double plainW[2] = {0.0, 0.0};
    int members = 0;
};

// Merges the clusters of one coarse voxel's children (see mip.h) into @p out.
void mergeMembers(std::vector<Member>& members, std::vector<Merged>& work,
                  std::vector<Cluster>& out) {
    std::stable_sort(members.begin(), members.end(),
                     [](const Member& a, const Member& b) { return a.c->area > b.c->area; });
    work.clear();
    for (const Member& m : members) {
        const openvdb::Vec3d n(m.c->normal);
        int best = matchCluster(work.size(),
                                [&](size_t k) { return n.dot(work[k].normalSum.unitSafe()); });
        if (best < 0) {
            work.emplace_back();
            best = int(work.size() - 1);
        }
        Merged& g = work[size_t(best)];
        const bool flip = g.members > 0 && n.dot(g.normalSum) < 0.0;
        const double a = double(m.c->area);
        g.normalSum += (flip ? -1.0 : 1.0) * std::max(a, kMinDirectionWeight) * n;
        g.area += a;
        for (int side = 0; side < 2; ++side) {
            const int from = flip ? 1 - side : side;
            const openvdb::Vec3d e(m.c->irradiance[from]);
            g.energy[side] += a * e;
            g.weight[side] += a * double(m.c->weight[from]);
            g.plainE[side] += e;
            g.plainW[side] += double(m.c->weight[from]);
        }
        ++g.members;
    }
    for (const Merged& g : work) {
        Cluster c;
        const openvdb::Vec3d n = g.normalSum.unitSafe();
        c.normal = openvdb::Vec3f(float(n.x()), float(n.y()), float(n.z()));
        c.area = float(g.area);
        for (int side = 0; side < 2; ++side) {
            const openvdb::Vec3d e =
                g.area > 0.0 ? g.energy[side] / g.area : g.plainE[side] / double(g.members);
            c.irradiance[side] = openvdb::Vec3f(float(e.x()), float(e.y()), float(e.z()));
            c.weight[side] =
                float(g.area > 0.0 ? g.weight[side] / g.area : g.plainW[side] / g.members);
        }
        out.push_back(c);
    }
}

}  // namespace

OctreeCache downsample(const OctreeCache& finer) {
    const std::vector<Cluster>& cl = finer.clusters();
    // Coarse voxels in the order their first child is met; each fine voxel's first cluster.
    std::vector<openvdb::Coord> parents;
    std::vector<std::pair<int32_t, int32_t>> entries;  // (parent slot, first cluster)
    entries.reserve(finer.voxelCount());
    {
        OctreeCache::IndexGrid::Ptr slots = OctreeCache::IndexGrid::create(-1);
        auto acc = slots->getAccessor();
        for (auto it = finer.indexGrid().tree().cbeginValueOn(); it; ++it) {
            const openvdb::Coord c = it.getCoord();
            const openvdb::Coord p(floorHalf(c.x()), floorHalf(c.y()), floorHalf(c.z()));
            int32_t slot;
            if (!acc.probeValue(p, slot)) {
                slot = int32_t(parents.size());
                acc.setValueOn(p, slot);
                parents.push_back(p);
            }
            entries.emplace_back(slot, it.getValue());
        }
    }
    // Children grouped by parent, in fine iteration order (counting sort, stable).
    std::vector<size_t> start(parents.size() + 1, 0);
    for (const auto& e : entries) ++start[size_t(e.first) + 1];
    for (size_t i = 0; i < parents.size(); ++i) start[i + 1] += start[i];
    std::vector<int32_t> firstCluster(entries.size());
    {
        std::vector<size_t> fill(start.begin(), start.end() - 1);
        for (const auto& e : entries) firstCluster[fill[size_t(e.first)]++] = e.second;
    }

    std::vector<std::vector<Cluster>> merged(parents.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, parents.size(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                          std::vector<Member> members;
                          std::vector<Merged> work;
                          for (size_t p = r.begin(); p != r.end(); ++p) {
                              members.clear();
                              for (size_t k = start[p]; k < start[p + 1]; ++k)
                                  for (int32_t i = firstCluster[k]; i != OctreeCache::kNoCluster;
                                       i = cl[size_t(i)].next)
                                      members.push_back({&cl[size_t(i)]});
                              mergeMembers(members, work, merged[p]);
                          }
                      });

    std::vector<size_t> offsets{0};
    std::vector<Cluster> clusters;
    offsets.reserve(parents.size() + 1);
    for (const auto& m : merged) {
        clusters.insert(clusters.end(), m.begin(), m.end());
        offsets.push_back(clusters.size());
    }
    const double s = finer.voxelSize();
    OctreeCache coarse(
        2.0 * s, finer.transform().indexToWorld(openvdb::Vec3d(0.0)) + openvdb::Vec3d(0.5 * s));
    coarse.assign(parents, offsets, clusters);
    coarse.info = finer.info;
    coarse.info.voxelSize = 2.0 * finer.info.voxelSize;
    coarse.info.resolution = finer.info.resolution > 0 ? (finer.info.resolution - 1) / 2 + 1 : 0;
    return coarse;
}

void buildMipLevels(OctreeCache& cache, int levels) {
    int resolution = cache.info.resolution;
    if (resolution <= 0) {  // a cache assembled by hand: the extent of its voxels
        const openvdb::CoordBBox bb = cache.indexGrid().evalActiveVoxelBoundingBox();
        const openvdb::Coord d = bb.dim();
        resolution = bb.empty() ? 1 : std::max(d.x(), std::max(d.y(), d.z()));
    }
    validateMipLevels(levels, resolution);
    std::vector<OctreeCache> mips;
    mips.reserve(size_t(levels));
    for (int l = 1; l <= levels; ++l) mips.push_back(downsample(l == 1 ? cache : mips.back()));
    cache.setMipLevels(std::move(mips));
}

}  // namespace vdb_bake
