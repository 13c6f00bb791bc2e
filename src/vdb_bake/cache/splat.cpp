#include "vdb_bake/cache/splat.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <type_traits>

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {
constexpr double kFixedScale = 4294967296.0;  // 2^32 units per reference value
// Floor on the area used to normalise a photon's weights: a cluster that only grazes its voxel
// (area -> 0) must not turn one photon into an unbounded irradiance.
constexpr double kMinAreaFraction = 1e-3;

// Zeroed sums on a cache-line boundary (PhotonAccumulator::mAcc). Not on 2 MiB-aligned huge
// pages: tried, the kernel's clearing of fresh huge pages took 8 % of bench_photons' samples,
// where malloc otherwise reuses the sums freed by the previous pass.
int64_t* allocSums(size_t count) {
    constexpr size_t kLine = 64;
    const size_t bytes =
        (std::max<size_t>(count * sizeof(int64_t), kLine) + kLine - 1) / kLine * kLine;
    void* mem = nullptr;
    if (::posix_memalign(&mem, kLine, bytes) != 0) throw std::bad_alloc();
    std::memset(mem, 0, bytes);
    return static_cast<int64_t*>(mem);
}

}  // namespace

PhotonAccumulator::PhotonAccumulator(size_t clusters, double irradianceQuantum,
                                     double weightQuantum)
    : mClusters(clusters),
      mQE(irradianceQuantum),
      mQW(weightQuantum),
      mInvQE(1.0 / mQE),
      mInvQW(1.0 / mQW),
      mAcc(allocSums(clusters * kSlots)) {
    VDB_BAKE_CHECK(mQE > 0 && mQW > 0, "quanta must be positive");
}

PhotonAccumulator PhotonAccumulator::forCache(const OctreeCache& cache, double totalPowerWatts,
                                              bool sums) {
    double area = 0.0;  // world units^2
    for (const auto& c : cache.clusters()) area += c.area;
    const double m2 = cache.info.metersPerUnit * cache.info.metersPerUnit;
    const double s = cache.voxelSize();
    const double meanIrradiance = totalPowerWatts / std::max(area * m2, 1e-300);
    return PhotonAccumulator(sums ? cache.clusterCount() : 0,
                             std::max(meanIrradiance, 1e-300) / kFixedScale,
                             1.0 / (s * s) / kFixedScale);
}

void PhotonAccumulator::merge(const PhotonAccumulator& other) {
    VDB_BAKE_CHECK(other.mClusters == mClusters && other.mQE == mQE && other.mQW == mQW,
                   "merging accumulators of different caches");
    // In parallel: the last, serial step of a photon pass (27 MB per thread copy on the Cornell
    // box at 256), and integer adds of disjoint ranges give the same bits in any order.
    int64_t* a = mAcc.get();
    const int64_t* b = other.mAcc.get();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mClusters * kSlots, size_t(1) << 16),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i != r.end(); ++i) a[i] += b[i];
                      });
}

size_t PhotonAccumulator::addChecked(size_t offset, const int64_t* values, size_t count) {
    VDB_BAKE_CHECK(offset + count <= mClusters * kSlots, "sums beyond the accumulator");
    int64_t* a = &mAcc[offset];
    for (size_t i = 0; i < count; ++i) {
        int64_t sum;
        if (__builtin_add_overflow(a[i], values[i], &sum)) return offset + i;
        a[i] = sum;
    }
    return SIZE_MAX;
}

void PhotonAccumulator::writeTo(OctreeCache& cache, double irradianceScale) const {
    VDB_BAKE_CHECK(cache.clusterCount() == mClusters, "accumulator size");
    auto& cl = cache.clusters();
    const double qE = mQE * irradianceScale;
    for (size_t c = 0; c < mClusters; ++c) {
        const int64_t* a = &mAcc[c * kSlots];
        for (int side = 0; side < 2; ++side) {
            for (int k = 0; k < 3; ++k)
                cl[c].irradiance[side][k] = float(double(a[3 * side + k]) * qE);
            cl[c].weight[side] = float(double(a[6 + side]) * mQW);
        }
    }
}

bool PhotonAccumulator::operator==(const PhotonAccumulator& o) const {
    if (mClusters != o.mClusters || mQE != o.mQE || mQW != o.mQW) return false;
    for (size_t i = 0; i < mClusters * kSlots; ++i)
        if (mAcc[i] != o.mAcc[i]) return false;
    return true;
}

std::vector<SplatRecord> makeSplatTable(const OctreeCache& cache) {
    const auto& cl = cache.clusters();
    std::vector<SplatRecord> t(cl.size());
    for (size_t i = 0; i < cl.size(); ++i) {
        for (int k = 0; k < 3; ++k) t[i].normal[k] = cl[i].normal[k];
        t[i].signedArea =
            cl[i].next == OctreeCache::kNoCluster ? -std::abs(cl[i].area) : std::abs(cl[i].area);
        if (cl[i].next == OctreeCache::kNoCluster && cl[i].area == 0.f) t[i].signedArea = -0.f;
    }
    return t;
}

Splatter::Splatter(const OctreeCache& cache, const SplatRecord* table, double h,
                   double metersPerUnit, const SplatVisibility* visibility)
    : mTable(table),
      mPieces(&cache.pieces()),
      mVis(visibility),
      mAcc(cache.indexGrid().getConstAccessor()),
      mH(h),
      mInvS(1.0 / cache.voxelSize()),
      mS(cache.voxelSize()),
      mInvM2(1.0 / (metersPerUnit * metersPerUnit)),
      mOrigin(cache.transform().indexToWorld(openvdb::Vec3d(0.0))) {
    mTiles = cache.indexGrid().tree().hasActiveTiles();
    VDB_BAKE_CHECK(h > 0.0, "kernel radius must be positive");
}

int Splatter::splat(const glm::vec3& x, const glm::vec3& ng, const glm::vec3& travel,
                    const glm::vec3& power, PhotonAccumulator& acc) {
    const double xi[3] = {(x.x - mOrigin.x()) * mInvS, (x.y - mOrigin.y()) * mInvS,
                          (x.z - mOrigin.z()) * mInvS};
    const double hIdx = mH * mInvS;  // kernel radius, index units
    const double h2 = hIdx * hIdx;
    const double reach2 = (hIdx + 1.0) * (hIdx + 1.0);
    const glm::dvec3 n(ng);
    // Half the voxel's extent along n: the hit's tangent plane passes through a voxel iff the
    // voxel centre is within this distance of it.
    const double slab = 0.5 * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
    const int R = int(std::ceil(hIdx)) + 1;
    const int c0[3] = {int(std::floor(xi[0] + 0.5)), int(std::floor(xi[1] + 0.5)),
                       int(std::floor(xi[2] + 0.5))};
    const double kernelNorm = 3.0 / (kPi * mH * mH);  // 1/world^2
    mReceivers.clear();
    mMixed.clear();
    const double minArea = kMinAreaFraction * mS * mS;
    // Walk columns along the hit normal's dominant axis d: for each (u, v) in the disc, only the
    // few voxels around the hit plane can receive (cluster planes are within 45 degrees of it).
    int axis = 0;
    if (std::abs(n.y) > std::abs(n[axis])) axis = 1;
    if (std::abs(n.z) > std::abs(n[axis])) axis = 2;
    // One walk per dominant axis, the axes compile-time constants: with run-time indices the
    // voxel's Coord was written in three 4-byte stores and read back in one 8-byte load (a
    // store-forwarding stall on every voxel, ~8 % of the splat's samples).
    auto walk = [&](auto axisConstant) {
        constexpr int d = decltype(axisConstant)::value;
        constexpr int u = (d + 1) % 3, v = (d + 2) % 3;
        const double nu = n[u] / n[d], nv = n[v] / n[d];
        // Columns that can hold a receiver: a voxel passing both tests below has |dn| <= slab
        // and d2 - dn^2 < h^2, so its column's du^2 + dv^2 <= d2 < h^2 + slab^2 (with a margin
        // far above the rounding of those sums). Walking only those columns, row by row, skips
        // about half of the (2R+1)^2 square at the Cornell defaults; the tests below are
        // unchanged, so the receivers and their order are the same.
        const double colReach2 = (h2 + slab * slab) * (1.0 + 1e-9) + 1e-9;
        const double colReach = std::sqrt(colReach2);
        openvdb::Coord ijk;
        double delta[3];
        const int iu0 = std::max(c0[u] - R, int(std::ceil(xi[u] - colReach)));
        const int iu1 = std::min(c0[u] + R, int(std::floor(xi[u] + colReach)));
        for (int iu = iu0; iu <= iu1; ++iu) {
            delta[u] = iu - xi[u];
            const double dvReach = std::sqrt(std::max(0.0, colReach2 - delta[u] * delta[u]));
            const int iv0 = std::max(c0[v] - R, int(std::ceil(xi[v] - dvReach)));
            const int iv1 = std::min(c0[v] + R, int(std::floor(xi[v] + dvReach)));
            for (int iv = iv0; iv <= iv1; ++iv) {
                delta[v] = iv - xi[v];
                if (delta[u] * delta[u] + delta[v] * delta[v] > reach2) continue;
                // The hit's tangent plane crosses this column at height `plane` (index units,
                // relative to the hit); the voxels it passes through lie within +-slab/|n_d| of
                // that height.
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
                    if (!probe(ijk, first)) continue;
                    // A voxel's clusters are contiguous; the last has its area's sign bit set, so
                    // a first record without it marks a voxel of two or more clusters.
                    const bool mixed = !std::signbit(mTable[size_t(first)].signedArea);
                    if (mixed && mVis) mMixed.push_back(ijk);
                    for (int32_t ci = first;; ++ci) {
                        const SplatRecord& c = mTable[size_t(ci)];
                        const double nx = c.normal[0], ny = c.normal[1], nz = c.normal[2];
                        const double align = nx * n.x + ny * n.y + nz * n.z;
                        if (std::abs(align) > kNormalMatchCosine) {
                            const double facing = -(nx * travel.x + ny * travel.y + nz * travel.z);
                            double wr = w;
                            // A piece (cache.h) covers part of its voxel: weigh it at its point, so
                            // the open part of a voxel astride a lit surface's edge (the ceiling
                            // beside the lamp) is weighed where it lies, not at the voxel centre.
                            const PieceGroup* g =
                                mixed && !mPieces->empty() ? mPieces->groupOf(ci) : nullptr;
                            if (g) {
                                const openvdb::Vec3f& q =
                                    mPieces->points[size_t(g->pieceBegin + ci - g->first)];
                                const double e[3] = {(q.x() - mOrigin.x()) * mInvS - xi[0],
                                                     (q.y() - mOrigin.y()) * mInvS - xi[1],
                                                     (q.z() - mOrigin.z()) * mInvS - xi[2]};
                                const double en = e[0] * n.x + e[1] * n.y + e[2] * n.z;
                                const double et2 =
                                    e[0] * e[0] + e[1] * e[1] + e[2] * e[2] - en * en;
                                if (et2 >= h2) {
                                    if (std::signbit(c.signedArea)) break;
                                    continue;
                                }
                                const double fp = 1.0 - et2 / h2;
                                wr = kernelNorm * fp * fp;
                            }
                            // Field by field into the vector: a temporary copied in whole made
                            // 16-byte loads of its 4-byte stores (a store-forwarding stall, ~8 %
                            // of the splat's samples).
                            Receiver& rc = mReceivers.emplace_back();
                            // Its sums' line, wanted once all receivers are known: fetched now,
                            // the misses of a kernel's receivers overlap (the adds waited on
                            // them one after another, the splat's largest stall).
                            __builtin_prefetch(acc.sums(size_t(ci)), 1);
                            rc.cluster = uint32_t(ci);
                            rc.side = facing >= 0.0 ? kFront : kBack;
                            rc.w = wr;
                            rc.area = std::max(double(std::abs(c.signedArea)), minArea);
                            rc.ijk = ijk;
                            rc.mixed = mixed;
                        }
                        if (std::signbit(c.signedArea)) break;
                    }
                }
            }
        }
    };
    if (axis == 0)
        walk(std::integral_constant<int, 0>{});
    else if (axis == 1)
        walk(std::integral_constant<int, 1>{});
    else
        walk(std::integral_constant<int, 2>{});
    if (!mMixed.empty() && !mReceivers.empty()) dropOccluded(xi, n, x, travel);
    double norm = 0.0;  // sum of w * area, dimensionless
    for (const Receiver& r : mReceivers) norm += r.w * r.area;
    if (mReceivers.empty() || !(norm > 0.0)) return 0;
    const glm::dvec3 scaled = glm::dvec3(power) * (mInvM2 / norm);  // W/m^2 per unit w
    for (const Receiver& r : mReceivers) acc.add(r.cluster, r.side, scaled * r.w, r.w);
    return int(mReceivers.size());
}

void Splatter::dropOccluded(const double xi[3], const glm::dvec3& n, const glm::vec3& x,
                            const glm::vec3& travel) {
    // Half a voxel's diagonal, index units: a segment passing farther from a voxel's centre
    // misses the voxel.
    constexpr double kNear2 = 0.75 + 1e-6;
    const float eps = mVis->epsilon();
    const glm::vec3 arrive = glm::dot(glm::vec3(n), travel) < 0.f ? glm::vec3(n) : -glm::vec3(n);
    const glm::vec3 from = x + eps * arrive;
    // The mixed voxels' centres relative to the hit (index space), one array per axis, and each
    // receiver tested against all of them without an early exit: the same arithmetic for each
    // pair as a loop that stops at the first near one, so the same answer, but no branch to
    // mispredict per pair and loops the compiler vectorizes (on the spheres of bench_photons,
    // curved surfaces make most voxels mixed, and this loop took 13 % of the photon pass).
    // Per thread (Splatter's members are in the header the whole library includes).
    thread_local std::vector<double> qs;
    const size_t nm = mMixed.size();
    qs.resize(3 * nm);
    double* const qx = qs.data();
    double* const qy = qx + nm;
    double* const qz = qy + nm;
    for (size_t j = 0; j < nm; ++j) {
        qx[j] = mMixed[j].x() - xi[0];
        qy[j] = mMixed[j].y() - xi[1];
        qz[j] = mMixed[j].z() - xi[2];
    }
    size_t kept = 0;
    for (size_t i = 0; i < mReceivers.size(); ++i) {
        const Receiver& r = mReceivers[i];
        const double c[3] = {double(r.ijk.x()), double(r.ijk.y()), double(r.ijk.z())};
        bool test = r.mixed;
        if (!test) {
            // Does the segment hit -> receiver centre (index space) pass near a mixed voxel?
            const double s[3] = {c[0] - xi[0], c[1] - xi[1], c[2] - xi[2]};
            const double ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
            int near = 0;
            if (ss > 0.0) {
                for (size_t j = 0; j < nm; ++j) {
                    // std::clamp(t, 0, 1) without its branches (GCC kept them, and they
                    // mispredicted): maxsd(0, t) is (0 > t ? 0 : t) and minsd(1, t) is
                    // (1 < t ? 1 : t), exactly std::clamp's answers.
                    const __m128d t0 =
                        _mm_set_sd((qx[j] * s[0] + qy[j] * s[1] + qz[j] * s[2]) / ss);
                    const double t = _mm_cvtsd_f64(
                        _mm_min_sd(_mm_set_sd(1.0), _mm_max_sd(_mm_setzero_pd(), t0)));
                    const double e0 = qx[j] - t * s[0], e1 = qy[j] - t * s[1],
                                 e2 = qz[j] - t * s[2];
                    near |= int(e0 * e0 + e1 * e1 + e2 * e2 <= kNear2);
                }
            } else {
                for (size_t j = 0; j < nm; ++j)  // t = 0: the hit's own distance
                    near |= int(qx[j] * qx[j] + qy[j] * qy[j] + qz[j] * qz[j] <= kNear2);
            }
            test = near != 0;
        }
        if (test) {
            glm::vec3 target;
            const PieceGroup* g = r.mixed ? mPieces->groupOf(int32_t(r.cluster)) : nullptr;
            if (g) {
                const size_t piece = size_t(g->pieceBegin + int32_t(r.cluster) - g->first);
                if (mVis->covered(piece, r.side)) {
                    ++mOccluded;
                    continue;
                }
                const openvdb::Vec3f& q = mPieces->points[piece];
                target = glm::vec3(q.x(), q.y(), q.z());
            } else if (!r.mixed && mVis->surfacePoint(int32_t(r.cluster), target)) {
                // A point on the receiver's own surface (near pieces: the ceiling beside the
                // lamp lies 0.1 mm above the lamp's plane).
            } else {
                // The voxel centre moved along n into the hit's tangent plane.
                const glm::dvec3 w(mOrigin.x() + c[0] * mS, mOrigin.y() + c[1] * mS,
                                   mOrigin.z() + c[2] * mS);
                const glm::dvec3 xd(x);
                target = glm::vec3(w - glm::dot(w - xd, n) * n);
            }
            const float* cn = mTable[r.cluster].normal;
            const glm::vec3 side = (r.side == kFront ? 1.f : -1.f) * glm::vec3(cn[0], cn[1], cn[2]);
            ++mTests;
            if (mVis->occluded(from, target + eps * side)) {
                ++mOccluded;
                continue;
            }
        }
        mReceivers[kept++] = r;
    }
    mReceivers.resize(kept);
}

}  // namespace vdb_bake
