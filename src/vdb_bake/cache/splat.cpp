#include "vdb_bake/cache/splat.h"

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kFixedScale = 4294967296.0;  // 2^32 units per reference value
// Floor on the area used to normalise a photon's weights: a cluster that only grazes its voxel
// (area -> 0) must not turn one photon into an unbounded irradiance.
constexpr double kMinAreaFraction = 1e-3;

int64_t quantize(double v, double q) {
    const double u = std::nearbyint(v / q);
    constexpr double kMax = 9.0e18;
    return int64_t(std::min(u, kMax));
}
}  // namespace

PhotonAccumulator::PhotonAccumulator(size_t clusters, double irradianceQuantum, double weightQuantum)
    : mClusters(clusters), mQE(irradianceQuantum), mQW(weightQuantum),
      mAcc(new std::atomic<int64_t>[clusters * kSlots]) {
    VDB_BAKE_CHECK(mQE > 0 && mQW > 0, "quanta must be positive");
    for (size_t i = 0; i < clusters * kSlots; ++i) mAcc[i].store(0, std::memory_order_relaxed);
}

PhotonAccumulator PhotonAccumulator::forCache(const OctreeCache& cache, double totalPowerWatts) {
    double area = 0.0;  // world units^2
    for (const auto& c : cache.clusters()) area += c.area;
    const double m2 = cache.info.metersPerUnit * cache.info.metersPerUnit;
    const double s = cache.voxelSize();
    const double meanIrradiance = totalPowerWatts / std::max(area * m2, 1e-300);
    return PhotonAccumulator(cache.clusterCount(), std::max(meanIrradiance, 1e-300) / kFixedScale,
                             1.0 / (s * s) / kFixedScale);
}

void PhotonAccumulator::add(uint32_t cluster, int side, const glm::dvec3& irradiance, double weight) {
    std::atomic<int64_t>* a = &mAcc[size_t(cluster) * kSlots];
    for (int k = 0; k < 3; ++k)
        a[3 * side + k].fetch_add(quantize(irradiance[k], mQE), std::memory_order_relaxed);
    a[6 + side].fetch_add(quantize(weight, mQW), std::memory_order_relaxed);
}

void PhotonAccumulator::merge(const PhotonAccumulator& other) {
    VDB_BAKE_CHECK(other.mClusters == mClusters && other.mQE == mQE && other.mQW == mQW,
                   "merging accumulators of different caches");
    for (size_t i = 0; i < mClusters * kSlots; ++i)
        mAcc[i].fetch_add(other.mAcc[i].load(std::memory_order_relaxed), std::memory_order_relaxed);
}

void PhotonAccumulator::writeTo(OctreeCache& cache) const {
    VDB_BAKE_CHECK(cache.clusterCount() == mClusters, "accumulator size");
    auto& cl = cache.clusters();
    for (size_t c = 0; c < mClusters; ++c) {
        const std::atomic<int64_t>* a = &mAcc[c * kSlots];
        for (int side = 0; side < 2; ++side) {
            for (int k = 0; k < 3; ++k)
                cl[c].irradiance[side][k] = float(double(a[3 * side + k].load()) * mQE);
            cl[c].weight[side] = float(double(a[6 + side].load()) * mQW);
        }
    }
}

bool PhotonAccumulator::operator==(const PhotonAccumulator& o) const {
    if (mClusters != o.mClusters || mQE != o.mQE || mQW != o.mQW) return false;
    for (size_t i = 0; i < mClusters * kSlots; ++i)
        if (mAcc[i].load() != o.mAcc[i].load()) return false;
    return true;
}

Splatter::Splatter(const OctreeCache& cache, double h, double metersPerUnit)
    : mCache(cache), mAcc(cache.indexGrid().getConstAccessor()), mH(h),
      mInvS(1.0 / cache.voxelSize()), mS(cache.voxelSize()),
      mInvM2(1.0 / (metersPerUnit * metersPerUnit)),
      mOrigin(cache.transform().indexToWorld(openvdb::Vec3d(0.0))) {
    VDB_BAKE_CHECK(h > 0.0, "kernel radius must be positive");
}

int Splatter::splat(const glm::vec3& x, const glm::vec3& ng, const glm::vec3& travel,
                    const glm::vec3& power, PhotonAccumulator& acc) {
    const double xi[3] = {(x.x - mOrigin.x()) * mInvS, (x.y - mOrigin.y()) * mInvS,
                          (x.z - mOrigin.z()) * mInvS};
    const double hIdx = mH * mInvS;                 // kernel radius, index units
    const double h2 = hIdx * hIdx;
    const double reach2 = (hIdx + 1.0) * (hIdx + 1.0);
    const glm::dvec3 n(ng);
    // Half the voxel's extent along n: the hit's tangent plane passes through a voxel iff the
    // voxel centre is within this distance of it.
    const double slab = 0.5 * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
    const int R = int(std::ceil(hIdx)) + 1;
    const int c0[3] = {int(std::floor(xi[0] + 0.5)), int(std::floor(xi[1] + 0.5)),
                       int(std::floor(xi[2] + 0.5))};
    const auto& clusters = mCache.clusters();
    const double kernelNorm = 3.0 / (kPi * mH * mH);  // 1/world^2
    mReceivers.clear();
    double norm = 0.0;  // sum of w * area, dimensionless
    const double minArea = kMinAreaFraction * mS * mS;
    // Walk columns along the hit normal's dominant axis d: for each (u, v) in the disc, only the
    // few voxels around the hit plane can receive (cluster planes are within 45 degrees of it).
    int d = 0;
    if (std::abs(n.y) > std::abs(n[d])) d = 1;
    if (std::abs(n.z) > std::abs(n[d])) d = 2;
    const int u = (d + 1) % 3, v = (d + 2) % 3;
    const double nu = n[u] / n[d], nv = n[v] / n[d];
    openvdb::Coord ijk;
    double delta[3];
    for (int iu = c0[u] - R; iu <= c0[u] + R; ++iu) {
        delta[u] = iu - xi[u];
        for (int iv = c0[v] - R; iv <= c0[v] + R; ++iv) {
            delta[v] = iv - xi[v];
            if (delta[u] * delta[u] + delta[v] * delta[v] > reach2) continue;
            // The hit's tangent plane crosses this column at height `plane` (index units, relative
            // to the hit); the voxels it passes through lie within +-slab/|n_d| of that height.
            const double plane = -(nu * delta[u] + nv * delta[v]);
            const double span = slab / std::abs(n[d]);
            const int k0 = int(std::ceil(xi[d] + plane - span));
            const int k1 = int(std::floor(xi[d] + plane + span));
            for (int id = k0; id <= k1; ++id) {
                delta[d] = id - xi[d];
                const double dx = delta[0], dy = delta[1], dz = delta[2];
                const double d2 = dx * dx + dy * dy + dz * dz;
                const double dn = dx * n.x + dy * n.y + dz * n.z;  // offset from the hit plane
                if (std::abs(dn) > slab) continue;
                const double dt2 = d2 - dn * dn;  // distance in the hit plane, index units^2
                if (dt2 >= h2) continue;
                const double f = 1.0 - dt2 / h2;
                const double w = kernelNorm * f * f;
                ijk[u] = iu;
                ijk[v] = iv;
                ijk[d] = id;
                int32_t first;
                if (!mAcc.probeValue(ijk, first)) continue;
                for (int32_t ci = first; ci != OctreeCache::kNoCluster; ci = clusters[size_t(ci)].next) {
                    const Cluster& c = clusters[size_t(ci)];
                    const double nx = c.normal.x(), ny = c.normal.y(), nz = c.normal.z();
                    const double align = nx * n.x + ny * n.y + nz * n.z;
                    if (std::abs(align) <= kNormalMatchCosine) continue;
                    const double facing = -(nx * travel.x + ny * travel.y + nz * travel.z);
                    mReceivers.push_back({uint32_t(ci), facing >= 0.0 ? kFront : kBack, w});
                    norm += w * std::max(double(c.area), minArea);
                }
            }
        }
    }
    if (mReceivers.empty() || !(norm > 0.0)) return 0;
    const glm::dvec3 scaled = glm::dvec3(power) * (mInvM2 / norm);  // W/m^2 per unit w
    for (const Receiver& r : mReceivers) acc.add(r.cluster, r.side, scaled * r.w, r.w);
    return int(mReceivers.size());
}

}  // namespace vdb_bake
