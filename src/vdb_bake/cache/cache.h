// The octree texture: per-voxel lists of normal clusters stored on an OpenVDB tree.
//
// Pipeline position: scene -> voxels -> photons -> **cache** -> image. The voxelizer creates the
// clusters, the photon pass (splat) fills their irradiance, the renderer queries them.
//
// Layout (the paper's `Voxel{irrad, normal, weight, next}`):
//  * `index` is an openvdb::Int32Grid whose tree (root -> 32^3 -> 16^3 -> 8^3 leaves) is the
//    octree. Each active voxel holds the index of its first Cluster in `clusters`; inactive
//    voxels hold -1. A 4-byte value keeps a leaf at 2 KiB, so a lookup touches few cache lines,
//    and the accessor's cached path makes coherent queries (neighbouring gather hits) cheap.
//  * `clusters` is one flat array, the "extra list channel": a voxel's further clusters follow
//    through `next`. Clusters of one voxel are always contiguous (next == i + 1), so walking the
//    list reads adjacent memory.
//  * Clusters are **unoriented**: a normal and its negation fall in the same cluster (thin
//    two-sided walls land in one voxel with opposite normals). Each cluster therefore keeps two
//    sides: side 0 ("front") is the half-space `normal` points into, side 1 the other, so the
//    irradiance on the two faces of a wall never mixes.
//
//  * For queries the clusters are also kept in a compact table of 32-byte QueryRecords
//    (quantised normal, a link to the voxel's other clusters, both sides' irradiance), so a
//    voxel with one cluster costs one cache line. Random gather hits miss the cache at every
//    step of a descent, so the bytes touched per query decide the speed.
//  * The descent itself does not go through OpenVDB's root std::map and internal nodes: the
//    tree's upper levels are flattened into a LeafTable, a dense array over the bounding box of
//    the leaf nodes holding, per 8^3 block, a pointer to a 96-byte QueryLeaf made from that
//    OpenVDB leaf: its value mask and popcount prefixes. A voxel's record is then found by
//    rank in its leaf — the leaves of a 256^3 Cornell bake take ~0.5 MiB, so they stay in L2
//    and a random query misses the last-level cache only at its record. Every step is an
//    address computation without data-dependent branches, so a batch of queries is software-
//    pipelined (query.cpp). Leaves and records sit on huge pages (fewer TLB misses).
//    In that layout the table holds voxels' first clusters at [0, voxels) in tree order, and
//    the further clusters after them ("overflow", per leaf). A grid too sparse and large for
//    a dense LeafTable falls back to accessor probes of the OpenVDB tree and a table in
//    cluster order.
//  * Coarser MIP levels (mip.h), when built, are OctreeCaches of their own kept in mipLevels():
//    same layout, voxels 2^l times as wide.
// The cluster order in `clusters` is canonical: voxels in OpenVDB's ValueOn iteration order,
// clusters of a voxel in creation order. Two caches with the same contents compare equal.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

namespace vdb_bake {

enum Side : int { kFront = 0, kBack = 1 };

struct Cluster {
    openvdb::Vec3f normal{0.f};  ///< unit, world space; the front side is where it points
    openvdb::Vec3f irradiance[2] = {openvdb::Vec3f(0.f), openvdb::Vec3f(0.f)};  ///< W/m^2, per side
    float weight[2] = {0.f, 0.f};  ///< accumulated splat kernel weight, per side
    float area = 0.f;   ///< area of the cluster's triangles inside the voxel, world units^2
    int32_t next = -1;  ///< index of this voxel's next cluster; -1 ends the list

    bool operator==(const Cluster& o) const {
        return normal == o.normal && area == o.area && irradiance[0] == o.irradiance[0] &&
               irradiance[1] == o.irradiance[1] && weight[0] == o.weight[0] &&
               weight[1] == o.weight[1] && next == o.next;
    }
};

/// Pieces: surfaces of one orientation inside one voxel that other geometry
/// separates — the floor on both sides of a wall thinner than a voxel, a lamp 0.1 mm under the
/// ceiling, the floor under a block — would share one normal cluster and so one irradiance. The
/// voxelizer (voxelize.h, "Pieces") splits such a cluster into pieces: clusters of their own
/// with the same normal, consecutive in the voxel's list, each with its own area and irradiance.
/// A PieceGroup holds the separator planes that tell the pieces apart and, per piece, its side
/// mask and a representative point on it. Every cluster of a voxel that holds two or more
/// clusters gets a group (a single-piece group: no planes, one point), because the splat's
/// visibility test (splat.h) aims at that point. Voxels with one unsplit cluster have none.
inline constexpr int kMaxSeparators = 8;

struct PieceGroup {
    int32_t first = 0;  ///< cluster index of the first piece; pieces are first .. first + count - 1
    int32_t count = 0;  ///< pieces (>= 1)
    int32_t planeBegin = 0;  ///< index of the first separator in ClusterPieces::planes
    int32_t planeCount = 0;  ///< separators (0 when count == 1), at most kMaxSeparators
    int32_t pieceBegin = 0;  ///< index of the first piece in ClusterPieces::masks / points

    bool operator==(const PieceGroup& o) const {
        return first == o.first && count == o.count && planeBegin == o.planeBegin &&
               planeCount == o.planeCount && pieceBegin == o.pieceBegin;
    }
};

struct ClusterPieces {
    std::vector<PieceGroup> groups;  ///< sorted by `first`
    /// Separator planes, world space: a point p is on the positive side of plane (n, w) when
    /// dot(n, p) > w, which sets bit k of its side mask for the group's k-th plane.
    std::vector<openvdb::Vec4f> planes;
    std::vector<uint32_t> masks;         ///< per piece: the side mask of the piece's region
    std::vector<openvdb::Vec3f> points;  ///< per piece: a point on the piece, world space

    bool empty() const { return groups.empty(); }
    /// The group holding cluster @p cluster, or null.
    const PieceGroup* groupOf(int32_t cluster) const {
        auto it = std::upper_bound(groups.begin(), groups.end(), cluster,
                                   [](int32_t c, const PieceGroup& g) { return c < g.first; });
        if (it == groups.begin()) return nullptr;
        --it;
        return cluster < it->first + it->count ? &*it : nullptr;
    }
    /// The side mask of world-space @p p against group @p g's separators.
    uint32_t maskOf(const PieceGroup& g, const openvdb::Vec3f& p) const {
        uint32_t m = 0;
        for (int k = 0; k < g.planeCount; ++k) {
            const openvdb::Vec4f& q = planes[size_t(g.planeBegin + k)];
            if (q[0] * p[0] + q[1] * p[1] + q[2] * p[2] > q[3]) m |= 1u << k;
        }
        return m;
    }
    /// Index (0 .. count-1) of group @p g's piece whose region holds world-space @p p: the
    /// piece with p's side mask, else the one differing from it in the fewest planes (the
    /// first on a tie).
    int pieceAt(const PieceGroup& g, const openvdb::Vec3f& p) const {
        const uint32_t m = maskOf(g, p);
        int best = 0, bestBits = 64;
        for (int i = 0; i < g.count; ++i) {
            const int bits = __builtin_popcount(masks[size_t(g.pieceBegin + i)] ^ m);
            if (bits < bestBits) {
                best = i;
                bestBits = bits;
            }
        }
        return best;
    }
    bool operator==(const ClusterPieces& o) const {
        return groups == o.groups && planes == o.planes && masks == o.masks && points == o.points;
    }
};

/// QueryRecord::link bit set on the first piece of a group of two or more pieces: the query
/// then picks the piece by position (ClusterPieces::pieceAt). The other bits are the link.
inline constexpr uint16_t kSplitBit = 0x8000;
inline constexpr uint16_t kLinkMask = 0x7fff;

/// Query-side copy of a Cluster (see the layout notes above).
struct alignas(32) QueryRecord {
    int16_t normal[3];  ///< unit normal * 32767 (quantizeNormal)
    /// Leaf-table layout, a voxel's first record: 0 when it has one cluster, else 1 + the
    /// offset of its other clusters from its leaf's overflowBase. Overflow records, and every
    /// record of the fallback (cluster-order) layout: 1 when the voxel's next cluster follows
    /// at the next index, 0 on its last. Bit 15 is kSplitBit; read the link as link & kLinkMask.
    uint16_t link;
    float irradiance[2][3];  ///< W/m^2, front and back
};
static_assert(sizeof(QueryRecord) == 32, "QueryRecord must stay one half cache line");

/// The quantised normal a QueryRecord stores.
inline void quantizeNormal(const openvdb::Vec3f& n, int16_t out[3]) {
    for (int k = 0; k < 3; ++k)
        out[k] = int16_t(std::lround(std::clamp(n[k], -1.f, 1.f) * 32767.f));
}

/// One OpenVDB index leaf, as the query reads it (see the layout notes above).
struct alignas(32) QueryLeaf {
    uint64_t mask[8];      ///< active voxels; bit (o & 63) of word (o >> 6), o = leaf offset
    int32_t base;          ///< record index of the leaf's first active voxel
    int32_t overflowBase;  ///< record index of the leaf's first overflow record
    uint16_t prefix[8];    ///< active voxels in the mask words before word w
};
static_assert(sizeof(QueryLeaf) == 96, "QueryLeaf layout");

/// The QueryLeafs of a LeafTable and the QueryRecord table are allocated on huge pages: zeroed
/// blocks on boundaries of this many bytes, their size rounded up to it (one at least).
inline constexpr size_t kHugePageBytes = size_t(2) << 20;

/// The index tree's upper levels as a dense table of QueryLeaf pointers. Index space
/// throughout. Empty blocks point to a shared QueryLeaf without active voxels, so a descent
/// inside the table's box never branches on the tree's shape.
struct LeafTable {
    openvdb::Coord blockMin{0};               ///< block coordinate (voxel >> 3) of entry (0,0,0)
    uint32_t dim[3] = {0, 0, 0};              ///< blocks per axis
    std::vector<const QueryLeaf*> blocks;     ///< x-major: (bx * dim[1] + by) * dim[2] + bz
    std::shared_ptr<const QueryLeaf> leaves;  ///< the QueryLeafs, in tree order, on huge pages
    size_t leafCount = 0;
    /// false when the table would exceed its memory budget (a very sparse, very large grid)
    /// or a leaf has more than 32766 overflow clusters; queries then probe the OpenVDB tree.
    bool valid = false;
    /// Largest table, in entries, built (8 bytes each). Tests lower it to exercise the fallback.
    static size_t maxEntries;
    /// A QueryLeaf without active voxels.
    static const QueryLeaf* emptyLeaf();
};

/// What a cache describes; stored as VDB file metadata.
struct CacheInfo {
    double voxelSize = 0.0;      ///< world units
    int resolution = 0;          ///< voxels along the longest scene-bbox axis
    std::string sceneFile;       ///< path the scene was loaded from
    uint64_t sceneHash = 0;      ///< Scene::contentHash() of that scene
    double metersPerUnit = 1.0;  ///< size of one world unit in metres
    std::string version;         ///< vdb_bake version that wrote it
    // Photon pass (zero for an unlit cache from `voxelize`).
    uint64_t photons = 0;  ///< photons emitted
    double radius = 0.0;   ///< photon footprint radius, world units
    uint64_t seed = 0;
    int maxDepth = 0;  ///< bounce cap

    bool operator==(const CacheInfo& o) const {
        return voxelSize == o.voxelSize && resolution == o.resolution && sceneFile == o.sceneFile &&
               sceneHash == o.sceneHash && metersPerUnit == o.metersPerUnit &&
               version == o.version && photons == o.photons && radius == o.radius &&
               seed == o.seed && maxDepth == o.maxDepth;
    }
};

class OctreeCache {
public:
    /// Two-level tree (root -> 32^3 internal -> 8^3 leaves, 256^3 voxels per internal node):
    /// one level fewer than the default 5-4-3 tree, so a random descent misses the cache once
    /// less. Only kept in memory; files store standard grids.
    using IndexGrid = openvdb::Grid<openvdb::tree::Tree3<int32_t, 5, 3>::Type>;
    static constexpr int32_t kNoCluster = -1;

    /// An empty cache on the grid with @p voxelSize (world units) whose voxel (0,0,0) is
    /// centred at @p origin (world space).
    OctreeCache(double voxelSize, const openvdb::Vec3d& origin);

    /// Builds the cache from voxels given in any order. @p voxels are index-space coordinates
    /// (unique); voxel v owns clusters[offsets[v] .. offsets[v+1]). `next` fields are ignored
    /// and rebuilt; the stored order is made canonical.
    void assign(const std::vector<openvdb::Coord>& voxels, const std::vector<size_t>& offsets,
                const std::vector<Cluster>& clusters);
    /// The same with the clusters' pieces (see PieceGroup), whose `first` fields index
    /// @p clusters as given; they are renumbered with the clusters. A group must lie inside one
    /// voxel's range.
    void assign(const std::vector<openvdb::Coord>& voxels, const std::vector<size_t>& offsets,
                const std::vector<Cluster>& clusters, ClusterPieces pieces);
    /// The same for voxels given in the order the index tree iterates them (the canonical order
    /// assign() makes), with each group's planes and pieces laid out in group order: the arrays
    /// are taken as they are, without a copy (the voxelizer builds them so). Throws (an internal
    /// error) when the order is not the tree's.
    void assignInTreeOrder(const std::vector<openvdb::Coord>& voxels,
                           const std::vector<size_t>& offsets, std::vector<Cluster>&& clusters,
                           ClusterPieces&& pieces);

    const openvdb::math::Transform& transform() const { return mIndex->transform(); }
    double voxelSize() const { return mIndex->voxelSize()[0]; }
    const IndexGrid& indexGrid() const { return *mIndex; }
    IndexGrid::Ptr indexGridPtr() const { return mIndex; }
    const std::vector<Cluster>& clusters() const { return mClusters; }
    /// Mutable access; the query table is rebuilt on the next queryTable() call.
    std::vector<Cluster>& clusters() {
        mQueryDirty = true;
        mMipSplitDirty = true;
        return mClusters;
    }
    /// Compact per-cluster table for queries, in the leaf-table layout when leafTable().valid,
    /// else in cluster order (same indices as clusters()). Thread-safe; rebuilt lazily after
    /// the clusters changed.
    const QueryRecord* queryTable() const;
    /// True when queryTable() has its table already (built and the clusters not changed since).
    bool hasQueryTable() const;
    /// Flattened upper levels of the index tree, rebuilt by assign(). Its pointers stay valid
    /// while the cache lives (moves included); the index tree must not be modified directly.
    const LeafTable& leafTable() const { return mLeafTable; }
    /// The pieces of split clusters and the sites of clusters in multi-cluster voxels (empty for
    /// a cache without them, e.g. MIP levels and caches written before pieces existed).
    const ClusterPieces& pieces() const { return mPieces; }
    /// Per group of two or more pieces, in groups order: the query-table record index of each
    /// piece (valid after queryTable()). Used by CacheQuery to resolve a split cluster.
    struct PieceRecords {
        std::vector<int32_t> firstRecord;  ///< sorted: record of each split group's first piece
        std::vector<int32_t> group;        ///< its index in pieces().groups
        std::vector<int32_t> records;      ///< per piece of the split groups, their records
        std::vector<int32_t> recordBegin;  ///< per split group, index into records
    };
    const PieceRecords& pieceRecords() const { return mPieceRecords; }

    size_t voxelCount() const { return mIndex->activeVoxelCount(); }
    size_t clusterCount() const { return mClusters.size(); }
    /// Number of clusters in the voxel at index-space @p ijk (0 when inactive).
    int clusterCountAt(const openvdb::Coord& ijk) const;
    /// Largest number of clusters any voxel holds.
    int maxClustersPerVoxel() const;
    /// Bytes used by the tree, the cluster array and the query table, MIP levels included.
    size_t memoryBytes() const;

    /// Coarser MIP levels (mip.h): mipLevels()[l - 1] is level l, voxels 2^l times as wide as
    /// this cache's. Empty unless built by buildMipLevels or loaded with the cache; not updated
    /// when the clusters change (build them again).
    const std::vector<OctreeCache>& mipLevels() const { return mMips; }
    std::vector<OctreeCache>& mipLevels() {
        mMipSplitDirty = true;
        return mMips;
    }
    int mipLevelCount() const { return int(mMips.size()); }
    void setMipLevels(std::vector<OctreeCache> levels) {
        mMips = std::move(levels);
        mMipSplitDirty = true;
    }
    /// Where the MIP levels merge pieces (filtered_query.h): entry l - 1 is level l's bit set,
    /// bit k (word k / 64) set when that level's voxel whose first query record is k (its id in
    /// the query table, CacheQuery::matchStencil) covers a voxel of this cache holding a split
    /// cluster. Empty sets when this cache has no split clusters. Built on first use
    /// (thread-safe); rebuilt after the levels or the clusters changed.
    const std::vector<std::vector<uint64_t>>& mipSplitBits() const;

    CacheInfo info;

private:
    /// The index tree of assign() and assignInTreeOrder(): voxel v set to v, or with
    /// @p firstCluster to its first cluster offsets[v]; checks the arrays (@p clusters of them).
    void setIndexVoxels(const std::vector<openvdb::Coord>& voxels,
                        const std::vector<size_t>& offsets, size_t clusters, bool firstCluster);
    void buildLeafTable();

    IndexGrid::Ptr mIndex;
    std::vector<Cluster> mClusters;
    ClusterPieces mPieces;
    mutable PieceRecords mPieceRecords;
    LeafTable mLeafTable;
    struct FreeDeleter {
        void operator()(QueryRecord* p) const;
    };
    mutable std::unique_ptr<QueryRecord[], FreeDeleter> mQueryTable;
    mutable size_t mQueryTableSize = 0;
    mutable bool mQueryDirty = true;
    mutable std::vector<std::vector<uint64_t>> mMipSplitBits;
    mutable bool mMipSplitDirty = true;
    mutable std::unique_ptr<std::mutex> mQueryMutex = std::make_unique<std::mutex>();
    std::vector<OctreeCache> mMips;
};

/// Same transform, same active voxels, same cluster lists and same info, and the same MIP
/// levels.
bool operator==(const OctreeCache& a, const OctreeCache& b);
inline bool operator!=(const OctreeCache& a, const OctreeCache& b) {
    return !(a == b);
}

/// Calls openvdb::initialize() once.
void initOpenVdb();

}  // namespace vdb_bake
