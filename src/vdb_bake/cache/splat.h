// Splatting photon hits straight into the octree texture (the paper's central idea: no photon
// map), and the fixed-point accumulator that makes it deterministic.
//
// Pipeline position: photons -> **cache**. Each hit deposits its power into every cluster whose
// voxel lies in the filter volume around the hit, with the paper's kernel
//     w = 3/(pi h^2) (1 - d^2/h^2)^2,   h = footprint radius + voxel side / 2.
// The filter volume is the disc of radius h in the hit's tangent plane: a voxel is in it when
// that plane passes through the voxel and its centre's distance d from the hit, measured in the
// plane, is below h (measuring in the plane removes the bias of voxel centres that sit off the
// surface). A cluster of such a voxel receives when its normal is within ~45 degrees of the hit
// surface's normal (|cos| > 0.7, the query's criterion), so light on a floor does not bleed
// into the wall beside it. The side that faces the incoming photon gets the power.
//
// Energy: each photon's weights are normalised by sum(w * cluster area), so a photon deposits
// exactly its power (sum of E * area over receivers == power). In flat interior regions the
// sum is ~1 and this is the paper's estimator; near edges and on small objects it removes the
// classic photon-mapping darkening where part of the kernel falls off the surface.
//
// Determinism: contributions are quantised to 64-bit fixed point. Each worker thread adds into
// its own accumulator with plain integer adds, and the thread accumulators are merged at the
// end. Integer addition is associative and commutative, so the result is bit-identical whatever
// the thread count or schedule, and accumulators of disjoint photon ranges merge exactly.
// (Shared atomics give the same bits but cost a quarter of the bake: a locked add also stops
// the loads around it from overlapping.) Memory is one accumulator per thread, 64 bytes per
// cluster each, independent of the photon count. For caches too large for a copy per thread
// (10^8 clusters: 6.4 GB each) the photon pass can use one shared accumulator instead
// (PhotonAccumulator::setShared, PhotonOptions::accumulator): the same bits, one copy.
#pragma once

#include <emmintrin.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/normal_cluster.h"

namespace vdb_bake {

class PhotonAccumulator {
public:
    /// @param irradianceQuantum  W/m^2 per fixed-point unit
    /// @param weightQuantum      kernel weight (1/world unit^2) per fixed-point unit
    PhotonAccumulator(size_t clusters, double irradianceQuantum, double weightQuantum);

    /// Quanta derived from the scene only (never from the photon count), so every bake of the
    /// same scene and options uses the same ones and any two can be merged: 2^-32 of the mean
    /// irradiance (total power / cache surface area) and 2^-32 of 1/voxel area.
    /// @p sums false: the same quanta but no sums (zero clusters; a placeholder).
    static PhotonAccumulator forCache(const OctreeCache& cache, double totalPowerWatts,
                                      bool sums = true);

    /// Not thread-safe unless setShared(true): one accumulator per thread, then merge().
    /// @param irradiance  W/m^2 per channel    @param weight  kernel weight, 1/world unit^2
    void add(uint32_t cluster, int side, const glm::dvec3& irradiance, double weight) {
        int64_t* a = &mAcc[size_t(cluster) * kSlots];
        if (mShared) {
            for (int k = 0; k < 3; ++k)
                __atomic_fetch_add(&a[3 * side + k], quantize(irradiance[k] * mInvQE),
                                   __ATOMIC_RELAXED);
            __atomic_fetch_add(&a[6 + side], quantize(weight * mInvQW), __ATOMIC_RELAXED);
            return;
        }
        for (int k = 0; k < 3; ++k) a[3 * side + k] += quantize(irradiance[k] * mInvQE);
        a[6 + side] += quantize(weight * mInvQW);
    }
    /// Shared: add() may be called from many threads at once (relaxed atomic integer adds, so
    /// the sums are the same bits as per-thread accumulators merged; slower, see the header).
    void setShared(bool shared) { mShared = shared; }
    bool shared() const { return mShared; }
    /// Adds @p other's sums (same size and quanta required).
    void merge(const PhotonAccumulator& other);
    /// Adds @p count raw fixed-point sums to values [offset, offset + count) (value i is slot
    /// i % kSlots of cluster i / kSlots), checking each add: returns the index of the first value
    /// whose sum would overflow int64 (that value and the later ones are left unchanged), or
    /// SIZE_MAX when all were added. For merging photon shards (vdbio/shard_file.h).
    size_t addChecked(size_t offset, const int64_t* values, size_t count);
    /// Writes irradiance (the sums times @p irradianceScale) and weight of every cluster (other
    /// fields untouched). The photon pass splats with a fixed power per photon and scales by the
    /// photon count here (photons/photon_tracer.h, writeIrradiance).
    void writeTo(OctreeCache& cache, double irradianceScale) const;

    size_t clusters() const { return mClusters; }
    double irradianceQuantum() const { return mQE; }
    double weightQuantum() const { return mQW; }
    bool operator==(const PhotonAccumulator& o) const;
    size_t memoryBytes() const { return mClusters * kBytesPerCluster; }

    static constexpr int kSlots = 8;  ///< irradiance front rgb, back rgb, weight front, back
    /// The sums' bytes per cluster (one cache line; see mAcc).
    static constexpr size_t kBytesPerCluster = kSlots * sizeof(int64_t);
    /// The fixed-point sums of @p cluster, kSlots of them (read-only: convergence estimates).
    const int64_t* sums(size_t cluster) const { return &mAcc[cluster * kSlots]; }

private:
    // Round to nearest (ties to even: the default SSE rounding mode, what std::nearbyint does)
    // with one cvtsd2si instead of a libm call; saturates instead of overflowing.
    static int64_t quantize(double units) {
        constexpr double kMax = 9.0e18;
        return _mm_cvtsd_si64(_mm_set_sd(std::min(units, kMax)));
    }
    struct FreeSums {
        void operator()(int64_t* p) const { std::free(p); }
    };
    size_t mClusters;
    double mQE, mQW, mInvQE, mInvQW;
    // On 64-byte boundaries, so a cluster's kSlots sums are one cache line: malloc's 16-byte
    // alignment put every cluster across two lines, and each add touched both.
    std::unique_ptr<int64_t[], FreeSums> mAcc;
    bool mShared = false;
};

/// Splat-side copy of a Cluster: only what the receiver test reads, 16 bytes (a third of a
/// Cluster), so the clusters of a kernel's voxels stay in few cache lines.
struct SplatRecord {
    float normal[3];  ///< unit, world space
    /// The cluster's area in its voxel (world units^2), negated (sign bit set, also for 0) on
    /// the voxel's last cluster.
    float signedArea;
};
/// The SplatRecords of @p cache, same indices as its clusters.
std::vector<SplatRecord> makeSplatTable(const OctreeCache& cache);

/// The occlusion test a splat asks before depositing across geometry (see Splatter). The
/// photon pass implements it with the scene's ray tracer; cache/ knows no scene.
class SplatVisibility {
public:
    virtual ~SplatVisibility() = default;
    /// True when geometry blocks the segment between world-space points @p a and @p b.
    virtual bool occluded(const glm::vec3& a, const glm::vec3& b) const = 0;
    /// Distance (world units) the segment's ends are lifted off their surfaces.
    virtual float epsilon() const = 0;
    /// True when side @p side (kFront: the way the cluster's normal points) of piece
    /// @p piece (an index into ClusterPieces::masks / points) is covered by other geometry
    /// close in front of it, so no light reaches it from that side: the ceiling above a lamp
    /// hanging just under it, the floor under a decal, the inside faces of a thin wall.
    virtual bool covered(size_t piece, int side) const {
        (void)piece;
        (void)side;
        return false;
    }
    /// A point on the surface of @p cluster, a voxel's only cluster, when one is known (near
    /// voxels split into pieces); false: the splat aims at the voxel centre moved into the
    /// hit's plane.
    virtual bool surfacePoint(int32_t cluster, glm::vec3& point) const {
        (void)cluster;
        (void)point;
        return false;
    }
};

/// Visibility. Without it the kernel deposits into every matching cluster within h,
/// also through a wall thinner than the kernel: the dark side of a wall got light from the lit
/// floor one voxel away, and pieces of one voxel (cache.h) separated by the wall got the same
/// share. With a SplatVisibility, a receiver is kept only when the segment from the hit to a
/// point on the receiver (both lifted by epsilon() to the side the photon arrived on) is free.
/// Only receivers that other geometry could hide are tested: those in a voxel holding two or
/// more clusters (a wall, an edge, a split cluster; aimed at the cluster's site point,
/// ClusterPieces::points), and those whose segment from the hit passes within half a voxel
/// diagonal of such a voxel (aimed at the voxel centre moved into the hit's tangent plane).
/// A kernel without such voxels — an open floor — traces nothing and gives the same bits as
/// without visibility; so does any kernel where no segment is blocked. A piece whose receiving
/// side is covered (SplatVisibility::covered) is dropped without a ray: through the 0.1 mm gap
/// between the Cornell lamp and the ceiling a lifted segment reaches the ceiling above the lamp,
/// which took a share of every photon landing near the lamp and darkened a rim around it. The
/// weights are normalised over the receivers kept, so a photon still deposits exactly its power
/// (near the edge of a lit surface the kernel is renormalised over its lit part).
class Splatter {
public:
    /// @param h  kernel radius, world units (footprint radius + voxel side / 2)
    /// @param table  makeSplatTable(cache), shared by all splatters of a bake
    /// @param visibility  occlusion test (optional, see above); must outlive the splatter
    Splatter(const OctreeCache& cache, const SplatRecord* table, double h, double metersPerUnit,
             const SplatVisibility* visibility = nullptr);

    /// Splats one photon hit.
    /// @param x         hit point, world space
    /// @param ng        unit geometric normal of the hit triangle (either orientation)
    /// @param travel    the photon's direction of travel
    /// @param power     photon power per channel, W
    /// @return number of clusters that received power (0: the photon's power was lost)
    int splat(const glm::vec3& x, const glm::vec3& ng, const glm::vec3& travel,
              const glm::vec3& power, PhotonAccumulator& acc);

    double h() const { return mH; }
    /// Occlusion tests run so far, and receivers they removed.
    uint64_t visibilityTests() const { return mTests; }
    uint64_t occludedReceivers() const { return mOccluded; }

private:
    struct Receiver {
        uint32_t cluster;
        int side;
        double w;
        double area;         // max(cluster area, floor), world units^2
        openvdb::Coord ijk;  // its voxel, index space
        bool mixed;          // the voxel holds two or more clusters
    };
    void dropOccluded(const double xi[3], const glm::dvec3& n, const glm::vec3& x,
                      const glm::vec3& travel);
    using IndexLeaf = OctreeCache::IndexGrid::TreeType::LeafNodeType;
    /// The accessor's probeValue, through a small direct-mapped cache of leaves (also of
    /// absent ones): a kernel's columns cross leaf boundaries every few voxels, and the
    /// accessor, which remembers one leaf, walked down from the internal node each time.
    bool probe(const openvdb::Coord& ijk, int32_t& first) {
        if (mTiles) return mAcc.probeValue(ijk, first);
        const openvdb::Coord o(ijk.x() & ~7, ijk.y() & ~7, ijk.z() & ~7);
        const uint32_t key = (uint32_t(o.x() >> 3) * 73856093u) ^
                             (uint32_t(o.y() >> 3) * 19349663u) ^
                             (uint32_t(o.z() >> 3) * 83492791u);
        LeafSlot& s = mLeaves[key & (kLeafSlots - 1)];
        if (s.origin != o) {
            s.origin = o;
            s.leaf = mAcc.probeConstLeaf(o);
            s.values = s.leaf ? s.leaf->buffer().data() : nullptr;
        }
        if (!s.leaf) return false;
        const openvdb::Index off = IndexLeaf::coordToOffset(ijk);
        if (!s.leaf->isValueOn(off)) return false;
        first = s.values[off];
        return true;
    }
    struct LeafSlot {
        openvdb::Coord origin{1, 1, 1};  // never a leaf's origin: empty slot
        const IndexLeaf* leaf = nullptr;
        const int32_t* values = nullptr;
    };
    static constexpr uint32_t kLeafSlots = 64;
    LeafSlot mLeaves[kLeafSlots];
    bool mTiles;  // the index tree has active tiles: probe through the accessor alone
    const SplatRecord* mTable;
    const ClusterPieces* mPieces;
    const SplatVisibility* mVis;
    std::vector<openvdb::Coord> mMixed;
    uint64_t mTests = 0, mOccluded = 0;
    OctreeCache::IndexGrid::ConstAccessor mAcc;
    double mH, mInvS, mS, mInvM2;
    openvdb::Vec3d mOrigin;
    std::vector<Receiver> mReceivers;
};

}  // namespace vdb_bake
