#include "vdb_bake/pipeline/memory_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/cache.h"
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/util/malloc_model.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/segmented_buffer.h"
#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/voxelize/voxel_prediction.h"

namespace vdb_bake {

namespace {

std::string count(uint64_t n) {
    char buf[32];
    if (n >= 1000000)
        std::snprintf(buf, sizeof buf, "%.1fM", double(n) / 1e6);
    else if (n >= 1000)
        std::snprintf(buf, sizeof buf, "%.0fk", double(n) / 1e3);
    else
        std::snprintf(buf, sizeof buf, "%llu", (unsigned long long)n);
    return buf;
}

constexpr double kMiB = 1048576.0;

// Bytes malloc takes for a request of @p n (util/malloc_model.h).
double chunk(double n) {
    return mallocChunkBytes(n);
}

// File-backed pages malloc does not see: the code of the stages that first runs after the
// estimate (measured 2.3-4.5 MiB from the check to the end of the CLI's jobs), and at exit the
// finalizers of the ~150 shared libraries the CLI loads, each paging in a fault-around window
// (measured 7.4-7.7 MiB).
constexpr double kStageCodeBytes = 5.0 * kMiB;
constexpr double kExitCodeBytes = 8.0 * kMiB;

// ---- OpenVDB node sizes ------------------------------------------------------------------------

// Bytes of one leaf of tree type T: the node and its value buffer, two heap blocks.
template <typename TreeT>
double leafBytes() {
    using Leaf = typename TreeT::LeafNodeType;
    return chunk(double(sizeof(Leaf))) +
           chunk(double(Leaf::SIZE * sizeof(typename TreeT::ValueType)));
}
// The internal node above the leaves and the one above that (5-4-3 trees), one heap block each.
template <typename TreeT>
double node4Bytes() {
    return chunk(double(sizeof(typename TreeT::RootNodeType::ChildNodeType::ChildNodeType)));
}
template <typename TreeT>
double node5Bytes() {
    return chunk(double(sizeof(typename TreeT::RootNodeType::ChildNodeType)));
}

// The cache's own index tree (root -> 32^3 -> 8^3 leaves).
using IndexTree = OctreeCache::IndexGrid::TreeType;
double indexTreeBytes(double leaves, double nodes) {
    return leaves * leafBytes<IndexTree>() +
           nodes * chunk(double(sizeof(IndexTree::RootNodeType::ChildNodeType)));
}

// Blocks allocated on huge pages and zeroed (cache.h kHugePageBytes).
double hugePages(double bytes) {
    const double huge = double(kHugePageBytes);
    return std::max(1.0, std::ceil(bytes / huge)) * huge;
}

// ---- the jobs' allocations, in their order --------------------------------------------------

using Arena = MallocReplay::Arena;
using Block = MallocReplay::Block;
constexpr Arena kMain = MallocReplay::kMain, kWorkers = MallocReplay::kWorkers;
constexpr MallocReplay::Freed kHoles = MallocReplay::kHoles, kOpen = MallocReplay::kOpen,
                              kTop = MallocReplay::kTop;

// Sizes of the records the stages keep per voxel, cluster or hit, as their owners export them
// (voxelize/voxelize.h, photons/photon_tracer.h, cache/splat.h): never copied here.
constexpr double kTouchBytes = double(sizeof(VoxelTouch));
constexpr double kPendingHitBytes = double(sizeof(PendingHit));
constexpr double kPendingBufferHits = double(kPendingHits);  // hits a buffer is reserved for
constexpr double kAccumulatorBytes = double(PhotonAccumulator::kBytesPerCluster);
// nanoflann's kd-tree over n points: its index array (one KdTreeIndex each, baseline/photon_map.h)
// and its nodes (leaves of at most 10 points, ~0.3 nodes of 32 bytes per point; measured 9.5
// bytes per point).
constexpr double kKdIndexBytes = double(sizeof(KdTreeIndex)), kKdNodeBytes = 9.5;
// A PointIndexGrid and PointDataGrid (vdbio/point_file.cpp) hold the attributes and ~6 bytes
// per point of index and leaf data (measured: 42.3 bytes per point with 36 of attributes).
constexpr double kPointGridOverhead = 6.0;

// The OctreeCache assign() builds: the index tree, the cluster array (unless the cache takes
// the caller's: assignInTreeOrder), the leaf table on huge pages and its dense block table.
void allocCache(MallocReplay& r, const LevelPrediction& c, bool clusterArray = true) {
    r.alloc(kMain, indexTreeBytes(c.nodes.leaves, c.indexNodes),
            2.0 * c.nodes.leaves + c.indexNodes);
    if (clusterArray) r.alloc(kMain, chunk(c.clusters * double(sizeof(Cluster))));
    r.alloc(kMain, hugePages(c.nodes.leaves * double(sizeof(QueryLeaf))));
    r.alloc(kMain, chunk(double(sizeof(LeafTable::blocks[0])) * c.tableEntries));
}

// An array of @p n elements of @p elementBytes appended to a SegmentedBuffer (util/
// segmented_buffer.h: segments mapped on their own, touched as filled), then released into an
// exact vector, each segment freed as it is copied: the release's peak holds the array and one
// segment (counted full, or the whole array when it is smaller).
struct Segments {
    Block before, last;  // the segments copied before the last one, and the last
    double bytes = 0.0;
};
Segments fillSegments(MallocReplay& r, double n, double elementBytes) {
    constexpr double kSegment = double(SegmentedBuffer<char>::kSegmentBytes);
    Segments s;
    s.bytes = n * elementBytes;
    if (s.bytes <= 0.0) return s;
    const double segments = std::ceil(s.bytes / kSegment);
    const double last = std::min(s.bytes, kSegment);
    if (segments > 1.0)
        s.before = r.reserve(kMain, s.bytes - last, (segments - 1.0) * kSegment, segments - 1.0);
    s.last = r.reserve(kMain, last, kSegment);
    return s;
}
Block releaseSegments(MallocReplay& r, const Segments& s) {
    if (s.bytes <= 0.0) return Block();
    r.release(s.before, kOpen);
    const Block out = r.alloc(kMain, chunk(s.bytes));
    r.release(s.last, kOpen);
    return out;
}

// voxelize(): touches per chunk of kVoxelizeTriangleChunk triangles, merged and sorted (radix,
// through a second buffer); the voxel and offset arrays; per chunk of kVoxelizeVoxelChunk voxels
// its clusters (and their albedo) grown by push_back, a few chunks per thread at a time (the
// pipeline's tokens), each appended to segmented buffers and freed; the touches freed; the
// buffers released into exact arrays the cache takes (no copy); the cache's tree and tables.
void replayVoxelize(MallocReplay& r, const LevelPrediction& c, double triangles, bool albedo,
                    int threads) {
    const double V = c.voxels, C = c.clusters, T = c.touches;
    auto workerShare = [&](double chunks) { return r.workerShare(threads, chunks); };
    const double chunks = std::max(1.0, std::ceil(triangles / double(kVoxelizeTriangleChunk)));
    const double w = workerShare(chunks);
    const Block cm = r.grow(kMain, T / chunks, kTouchBytes, chunks * (1.0 - w));
    const Block cw = r.grow(kWorkers, T / chunks, kTouchBytes, chunks * w, threads - 1.0);
    const Block touches = r.alloc(kMain, chunk(T * kTouchBytes));
    r.release(cm, kHoles);
    r.release(cw, kHoles);
    r.release(r.alloc(kMain, chunk(T * kTouchBytes)), kOpen);  // the radix sort's second buffer
    const Block groupStart = r.grow(kMain, V, 8.0);
    const Block voxels = r.alloc(kMain, chunk(12.0 * V));
    const Block offsets = r.alloc(kMain, chunk(8.0 * (V + 1.0)));
    const double vChunks = std::max(1.0, std::ceil(V / double(kVoxelizeVoxelChunk)));
    const double inFlight = std::min(vChunks, double(kVoxelizePipelineTokensPerThread) * threads);
    const double wv = workerShare(vChunks);
    auto perChunk = [&](double bytes) {
        const Block m = r.grow(kMain, C / vChunks, bytes, inFlight * (1.0 - wv));
        return std::make_pair(m,
                              r.grow(kWorkers, C / vChunks, bytes, inFlight * wv, threads - 1.0));
    };
    const auto chunkClusters = perChunk(double(sizeof(Cluster)));
    std::pair<Block, Block> chunkAlbedo;
    if (albedo) chunkAlbedo = perChunk(12.0);
    // The segmented buffers fill while the chunks run (counted at their end: the chunks' blocks
    // are reused by the chunks after them, so the run holds at most inFlight of them).
    const Segments segClusters = fillSegments(r, C, double(sizeof(Cluster)));
    Segments segAlbedo;
    if (albedo) segAlbedo = fillSegments(r, C, 12.0);
    r.release(chunkClusters, kOpen);
    r.release(chunkAlbedo, kOpen);
    r.release(touches, kHoles);
    r.release(groupStart, kHoles);
    releaseSegments(r, segClusters);  // the cluster array the cache takes
    allocCache(r, c, false);
    releaseSegments(r, segAlbedo);
    for (const Block& b : {voxels, offsets}) r.release(b, kHoles);
}

// tracePhotons(): the splat table; per splat thread an accumulator and a pending-hit buffer
// (reserved for kPendingHits, touched as far as it fills); the dump's kept hits (they stay
// until the dump is written: returned). The first thread's accumulator takes the others' sums
// and is the result (no merged copy), freed after writeTo(). With @p shared one
// accumulator serves all threads and is the result (no per-thread copies).
Block replayPhotons(MallocReplay& r, double C, double hits, double photons, int threads,
                    double dumpPoints, bool shared) {
    const double t =
        std::max(1.0, std::min(double(threads), std::ceil(photons / double(kBatchSize))));
    const double acc = chunk(C * kAccumulatorBytes);
    // Each pending-hit buffer is reserved for kPendingHits and touched as far as it fills (it
    // is cleared after each flush): the hits of the batches its thread traces, up to
    // kPendingHits. Which thread traces which batch is timing (the worker share).
    const double w = r.traceShare(int(t), std::ceil(photons / double(kBatchSize)));
    const double pendingReserved = chunk(kPendingBufferHits * kPendingHitBytes);
    const double touchedMain =
        chunk(std::min(kPendingBufferHits, hits * (1.0 - w)) * kPendingHitBytes);
    const double touchedWorkers =
        t > 1.0 ? chunk(std::min(kPendingBufferHits, hits * w / (t - 1.0)) * kPendingHitBytes) *
                      (t - 1.0)
                : 0.0;
    const Block table = r.alloc(kMain, chunk(C * double(sizeof(SplatRecord))));
    const Block accMain = r.alloc(kMain, acc);
    const Block pendingMain = r.reserve(kMain, touchedMain, pendingReserved);
    const Block accWorkers =
        r.alloc(kWorkers, shared ? 0.0 : acc * (t - 1.0), shared ? 0.0 : t - 1.0);
    const Block pendingWorkers =
        r.reserve(kWorkers, touchedWorkers, pendingReserved * (t - 1.0), t - 1.0);
    Block kept;
    if (dumpPoints > 0.0) kept = r.grow(kMain, dumpPoints, double(sizeof(DumpedHit)));
    for (const Block& b : {accWorkers, pendingWorkers, accMain, pendingMain, table})
        r.release(b, kOpen);
    return kept;
}

// downsample() of @p f into @p c: the parent slots and child lists, the merged clusters per
// parent, the arrays for assign(), the level's cache (allocated among them: holes).
void replayMipLevel(MallocReplay& r, const LevelPrediction& f, const LevelPrediction& c,
                    int threads) {
    const double Vf = f.voxels, V = c.voxels, C = c.clusters;
    const Block entries = r.alloc(kMain, chunk(8.0 * Vf));
    const Block slots = r.alloc(kMain, indexTreeBytes(c.nodes.leaves, c.indexNodes),
                                2.0 * c.nodes.leaves + c.indexNodes);
    const Block parents = r.grow(kMain, V, 12.0);
    r.release(slots, kHoles);
    const Block start = r.alloc(kMain, chunk(8.0 * (V + 1.0)));
    const Block firstCluster = r.alloc(kMain, chunk(4.0 * Vf));
    r.release(r.alloc(kMain, chunk(8.0 * V)), kHoles);
    const Block merged = r.alloc(kMain, chunk(24.0 * V));
    const auto mergedItems = r.allocSplit(
        threads, V * chunk(double(sizeof(Cluster))) + (C - V) * double(sizeof(Cluster)), V);
    const Block offsets = r.alloc(kMain, chunk(8.0 * (V + 1.0)));
    const Block clusters = r.grow(kMain, C, double(sizeof(Cluster)));
    allocCache(r, c);
    for (const Block& b : {entries, parents, start, firstCluster, merged, offsets, clusters})
        r.release(b, kHoles);
    r.release(mergedItems, kHoles);
}

// saveCache() streams the grids (vdbio/cache_io.cpp, VdbGridWriter): per level its index
// leaves, then per topology (every voxel: counts and display grids; each cluster layer) a
// float and a vec3 tree of leaves without buffers, and one grid's leaf bytes at a time (mask,
// a byte, the 8-byte size and the active values per leaf; the leaf and delayed-load lists).
void replaySave(MallocReplay& r, const std::vector<LevelPrediction>& levels, bool albedo) {
    (void)albedo;  // the display grids share level 0's first topology
    using FLeaf = openvdb::FloatTree::LeafNodeType;
    using VLeaf = openvdb::Vec3fTree::LeafNodeType;
    for (const LevelPrediction& c : levels) {
        const Block leafList = r.alloc(kMain, chunk(16.0 * c.nodes.leaves));
        std::vector<NodeCounts> topologies{c.nodes};
        topologies.insert(topologies.end(), c.layers.begin(), c.layers.end());
        for (size_t k = 0; k < topologies.size(); ++k) {
            const NodeCounts& n = topologies[k];
            const double trees =
                n.leaves * (chunk(double(sizeof(FLeaf))) + chunk(double(sizeof(VLeaf)))) +
                n.n4 * (node4Bytes<openvdb::FloatTree>() + node4Bytes<openvdb::Vec3fTree>()) +
                n.n5 * (node5Bytes<openvdb::FloatTree>() + node5Bytes<openvdb::Vec3fTree>());
            const Block topo = r.alloc(kMain, trees, 2.0 * (n.leaves + n.n4 + n.n5));
            const Block lists =
                r.alloc(kMain, chunk(8.0 * n.leaves) * 2.0 + chunk(9.0 * n.leaves) * 2.0, 4.0);
            const double voxels =
                k <= 1 ? c.voxels : std::min(n.leaves * 512.0, c.clusters - c.voxels);
            const double bytes = n.leaves * 73.0 + voxels * double(sizeof(openvdb::Vec3f));
            const Block file =
                r.alloc(kMain, bytes, std::max(1.0, n.leaves / double(VdbGridWriter::kLeafChunk)));
            for (const Block& b : {file, lists, topo}) r.release(b, kOpen);
        }
        r.release(leafList, kOpen);
    }
}

// savePhotonDump(): the sorted copy of the kept hits, the attribute arrays, the point grids.
void replayDumpSave(MallocReplay& r, double points, const Block& kept) {
    std::vector<Block> b;
    b.push_back(r.alloc(kMain, chunk(points * double(sizeof(DumpedHit)))));
    for (int k = 0; k < 3; ++k) b.push_back(r.alloc(kMain, chunk(points * 12.0)));
    b.push_back(r.alloc(kMain, chunk(points * 4.0)));
    b.push_back(r.alloc(kMain, points * (40.0 + kPointGridOverhead), points / 64.0));
    for (const Block& x : b) r.release(x, kOpen);
    r.release(kept, kOpen);
}

// The query tables a render builds (cache.cpp queryTable), one per level it reads.
void replayQuery(MallocReplay& r, const std::vector<double>& clusters) {
    for (double c : clusters) r.alloc(kMain, hugePages(c * double(sizeof(QueryRecord))));
}

// The end of the process: the RSS is at most the peak so far (MallocReplay::unmapAll), then the
// libraries' finalizers page in their code.
void replayExit(MallocReplay& r) {
    r.unmapAll();
    r.addPages(kExitCodeBytes);
}

// A kd-tree photon map of @p hits hits: the hits per batch of kBatchSize photons, the merged
// array, the kd-tree, the 1-NN points and their tree (the k-NN map is dropped then), and with
// @p save the point copy, attribute arrays and point grids savePhotonMap writes.
void replayPhotonMap(MallocReplay& r, double hits, double photons, CacheBackend backend, bool save,
                     int threads) {
    const double batches = std::max(1.0, std::ceil(photons / double(kBatchSize)));
    const double point = double(sizeof(StoredPhoton));
    const double w = r.workerShare(threads, batches);
    const Block bm = r.grow(kMain, hits / batches, point, batches * (1.0 - w));
    const Block bw = r.grow(kWorkers, hits / batches, point, batches * w, threads - 1.0);
    // The merged array fills as the batch buffers are freed in photon order; glibc returns
    // those only once they form a free top above its trim threshold, which they may not before
    // the merge ends (measured: the merge's peak varies from the batches + 40 % of the array to
    // the batches + all of it): count them all.
    const Block all = r.alloc(kMain, chunk(hits * point));
    r.release(bm, kTop);
    r.release(bw, kTop);
    auto tree = [&](double n) {
        return std::make_pair(r.alloc(kMain, chunk(n * kKdIndexBytes)),
                              r.alloc(kMain, n * kKdNodeBytes, n / 256.0));
    };
    const auto knn = tree(hits);
    double points = hits;
    if (backend == CacheBackend::KdTree1nn) {
        points = std::ceil(hits / double(kPrecomputeStride));  // PrecomputedIrradianceMap
        r.alloc(kMain, chunk(points * point));
        tree(points);
        r.release(all, kOpen);
        r.release(knn.first, kOpen);
        r.release(knn.second, kOpen);
    }
    if (save) {
        std::vector<Block> b;
        b.push_back(r.alloc(kMain, chunk(points * point)));
        for (int k = 0; k < 3; ++k) b.push_back(r.alloc(kMain, chunk(points * 12.0)));
        b.push_back(r.alloc(kMain, points * (36.0 + kPointGridOverhead), points / 64.0));
        for (const Block& x : b) r.release(x, kOpen);
    }
}

// What estimateCacheLoadMemory and a bake with --voxels know of a cache file before reading
// it: per level its voxel and cluster counts, its count grid's bytes and leaves, its leaf-table
// entries and the bytes of its layer grids; and the bytes of the cluster_albedo grids. From the
// grid statistics OpenVDB stores in the file header (nothing else is read); a file without
// them counts as one grid of its size expanded. Throws for a file that cannot be read.
struct FileLevel {
    double voxels = 0.0, clusters = 0.0, countBytes = 0.0, leaves = 0.0, entries = 1.0;
    std::vector<double> grids;  // the level's layer grids, read one at a time
};
struct FileLevels {
    std::vector<FileLevel> levels;
    std::vector<double> albedoGrids;  // cluster_albedo, cluster_albedo_k
};

// Measured: the compressed Cornell cache file expands ~16x when its grids are read.
constexpr uint64_t kFileExpansion = 16;

FileLevels fileLevels(const std::string& path) {
    const auto fileSize = std::filesystem::file_size(path);
    CheckedVdbFile file(path);
    const openvdb::GridPtrVecPtr grids = file.gridMetadata();
    bool complete = true;
    FileLevels f;
    std::vector<FileLevel>& levels = f.levels;
    auto levelOf = [&](const std::string& name) {
        const size_t at = name.find("_mip");
        const size_t l =
            at == std::string::npos ? 0 : size_t(std::max(0, std::atoi(name.c_str() + at + 4)));
        if (levels.size() <= l) levels.resize(l + 1);
        return l;
    };
    for (const auto& g : *grids) {
        auto mem = g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
        auto vox = g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
        if (!mem || !vox) {
            complete = false;
            continue;
        }
        const double bytes = double(std::max<int64_t>(mem->value(), 0));
        const double voxels = double(std::max<int64_t>(vox->value(), 0));
        const std::string& name = g->getName();
        if (name.rfind("cluster_albedo", 0) == 0) {
            f.albedoGrids.push_back(bytes);
            continue;
        }
        const bool display = name.find("cluster_count") == std::string::npos &&
                             name.find("irradiance") == std::string::npos &&
                             name.find("normal") == std::string::npos &&
                             name.find("weight") == std::string::npos &&
                             name.find("area") == std::string::npos;
        if (!display && name.rfind("cluster_count", 0) != 0)
            levels[levelOf(name)].grids.push_back(bytes);
        if (name.rfind("cluster_count", 0) == 0) {  // level 0 and the MIP levels
            FileLevel& l = levels[levelOf(name)];
            l.voxels += voxels;
            l.countBytes = bytes;
            l.leaves = std::ceil(bytes / leafBytes<openvdb::Int32Tree>());
            auto lo = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
            auto hi = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
            if (lo && hi)
                for (int a = 0; a < 3; ++a)
                    l.entries *= double(((hi->value()[a] >> 3) - (lo->value()[a] >> 3)) + 1);
        }
        if (name.rfind("normal", 0) == 0) levels[levelOf(name)].clusters += voxels;
    }
    if (!complete) {
        if (levels.empty()) levels.resize(1);
        levels[0].grids.push_back(double(fileSize) * double(kFileExpansion));
    }
    return f;
}

// loadCache (vdbio/cache_io.cpp): per level its count grid, the voxel and offset arrays read
// from it, the cluster array, then one layer grid at a time (read, copied out, freed), then the
// level's cache (allocated among them: holes).
void replayLoad(MallocReplay& r, const std::vector<FileLevel>& levels) {
    for (const FileLevel& l : levels) {
        const Block countGrid = r.alloc(kMain, l.countBytes, 2.0 * l.leaves + 1.0);
        const Block voxels = r.grow(kMain, l.voxels, 12.0);
        const Block offsets = r.grow(kMain, l.voxels + 1.0, 8.0);
        r.release(countGrid, kOpen);
        const Block clusters = r.alloc(kMain, chunk(l.clusters * double(sizeof(Cluster))));
        for (double bytes : l.grids) r.release(r.alloc(kMain, bytes, bytes / 4096.0), kOpen);
        r.alloc(kMain, l.countBytes, 2.0 * l.leaves + 1.0);
        r.alloc(kMain, chunk(l.clusters * double(sizeof(Cluster))));
        r.alloc(kMain, hugePages(l.leaves * double(sizeof(QueryLeaf))));
        r.alloc(kMain, chunk(8.0 * l.entries));
        for (const Block& b : {voxels, offsets, clusters}) r.release(b, kHoles);
    }
}

// The cluster albedo read from the same file (loadCache's CacheLoadOptions::clusterAlbedo):
// the albedo array (kept), a byte per cluster of bookkeeping, one albedo grid at a time.
void replayLoadAlbedo(MallocReplay& r, const FileLevels& f) {
    const double C = f.levels.empty() ? 0.0 : f.levels[0].clusters;
    r.alloc(kMain, chunk(12.0 * C));
    const Block seen = r.alloc(kMain, chunk(C));
    for (double bytes : f.albedoGrids) r.release(r.alloc(kMain, bytes, bytes / 4096.0), kOpen);
    r.release(seen, kOpen);
}

struct OctreePlan {
    std::vector<LevelPrediction> levels;
    double triangles = 0.0;
    std::optional<FileLevels> voxels;    // --voxels: the file read instead of voxelizing
    std::vector<double> estimateArrays;  // bytes of the arrays surfaceTerms holds at once
};

void replayOctree(MallocReplay& r, const OctreePlan& p, const OctreeWork& work, bool withDump) {
    // The estimate's own arrays (surfaceTerms), made and freed before the check: a peak before it
    // that the RSS at the check does not show (they are mapped, and unmapped when freed).
    std::vector<Block> own;
    for (double bytes : p.estimateArrays) own.push_back(r.alloc(kMain, chunk(bytes)));
    for (const Block& b : own) r.release(b, kOpen);
    r.addPages(kStageCodeBytes);
    if (p.voxels) {
        replayLoad(r, p.voxels->levels);
        if (work.save || work.albedo) replayLoadAlbedo(r, *p.voxels);
    } else {
        replayVoxelize(r, p.levels[0], p.triangles, work.save || work.albedo, work.threads);
    }
    double dumpPoints = 0.0;
    Block kept;
    if (work.photons > 0) {
        // The dump keeps up to its limit, and never more than the photons can hit (max depth
        // hits each): the estimate holds it at that bound.
        if (withDump)
            dumpPoints = std::min(double(work.dumpLimit),
                                  double(work.photons) * double(std::max(work.maxDepth, 1)));
        // --target-error (photon_rounds.cpp): the sums of the rounds so far beside a round's.
        Block sums;
        if (work.rounds) sums = r.alloc(kMain, chunk(p.levels[0].clusters * kAccumulatorBytes));
        kept = replayPhotons(r, p.levels[0].clusters, work.photonHits, double(work.photons),
                             work.threads, dumpPoints, work.sharedAccumulator);
        if (work.rounds) r.release(sums, kOpen);
    }
    for (size_t l = 1; l < p.levels.size(); ++l)
        replayMipLevel(r, p.levels[l - 1], p.levels[l], work.threads);
    if (work.save) replaySave(r, p.levels, work.save);
    if (dumpPoints > 0.0) replayDumpSave(r, dumpPoints, kept);
    if (work.query) {
        std::vector<double> clusters{p.levels[0].clusters};
        if (work.queryMips)
            for (size_t l = 1; l < p.levels.size(); ++l) clusters.push_back(p.levels[l].clusters);
        replayQuery(r, clusters);
    }
    r.alloc(kMain, double(work.imageBytes));
    replayExit(r);
}

double replayOctree(const OctreePlan& p, const OctreeWork& work, bool withDump) {
    return worstOverSplits([&](MallocReplay& r) { replayOctree(r, p, work, withDump); });
}

uint64_t toBytes(double b) {
    return b > 1e18 ? uint64_t(1e18) : uint64_t(std::ceil(std::max(b, 0.0)));
}

}  // namespace

std::string MemoryEstimate::describe() const {
    return "~" + count(voxels) + " voxels, ~" + count(clusters) +
           " clusters: " + formatBytes(bytes);
}

MemoryEstimate estimateBakeMemory(const Scene& scene, const VoxelizeOptions& options, int mipLevels,
                                  const OctreeWork& work) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold), first
    const GridSpec grid = chooseGrid(scene.bounds(), options, scene.sourcePath);
    const SurfaceTerms mesh = surfaceTerms(scene, grid);
    OctreePlan plan;
    plan.triangles = mesh.triangles;
    plan.estimateArrays = surfaceTermsArrayBytes(scene);
    MemoryEstimate m;
    for (int l = 0; l <= std::max(mipLevels, 0); ++l) {
        plan.levels.push_back(predictLevel(mesh, grid.voxelSize * double(int64_t(1) << l), l));
        m.voxels += toBytes(plan.levels.back().voxels);
        m.clusters += toBytes(plan.levels.back().clusters);
        m.leaves += toBytes(plan.levels.back().nodes.leaves);
    }
    if (!work.voxels.empty()) plan.voxels = fileLevels(work.voxels);
    m.bytes = toBytes(replayOctree(plan, work, true));
    if (work.photons > 0 && work.dumpLimit > 0) {
        const uint64_t without = toBytes(replayOctree(plan, work, false));
        m.dumpBytes = m.bytes > without ? m.bytes - without : 0;
    }
    return m;
}

MemoryEstimate estimateCacheLoadMemory(const std::string& path, bool query, bool queryMips,
                                       uint64_t image) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    initOpenVdb();
    MemoryEstimate m;
    std::error_code ec;
    (void)std::filesystem::file_size(path, ec);
    if (ec) return m;
    try {
        const FileLevels f = fileLevels(path);
        for (const FileLevel& l : f.levels) {
            m.voxels += toBytes(l.voxels);
            m.clusters += toBytes(l.clusters);
            m.leaves += toBytes(l.leaves);
        }
        MallocReplay r;
        r.addPages(kStageCodeBytes);
        replayLoad(r, f.levels);
        const std::vector<FileLevel>& levels = f.levels;
        if (query) {
            std::vector<double> clusters;
            for (size_t l = 0; l < levels.size() && (l == 0 || queryMips); ++l)
                clusters.push_back(levels[l].clusters);
            replayQuery(r, clusters);
        }
        r.alloc(kMain, double(image));
        replayExit(r);
        m.bytes = toBytes(r.peak());
    } catch (const std::exception&) {
        m.bytes = 0;  // not a readable VDB: loadCache reports it
    }
    return m;
}

double expectedPhotonHits(const EmbreeScene& rt, const LightSet& lights,
                          const PhotonOptions& options) {
    const uint64_t first = options.first, last = options.last ? options.last : options.photons;
    if (last <= first) return 0.0;
    const uint64_t n = std::min<uint64_t>(last - first, kPilotPhotons);
    double sum = 0.0, sum2 = 0.0;
    for (uint64_t p = first; p < first + n; ++p) {
        double hits = 0.0;
        tracePhotonPath(rt, lights, options, p,
                        [&](const glm::vec3&, const glm::vec3&, const glm::vec3&,
                            const glm::vec3&) { hits += 1.0; });
        sum += hits;
        sum2 += hits * hits;
    }
    if (n == last - first) return sum;
    const double mean = sum / double(n);
    const double var = std::max(0.0, sum2 / double(n) - mean * mean);
    return double(last - first) * (mean + 2.0 * std::sqrt(var / double(n)));
}

uint64_t photonMapBakeBytes(double hits, uint64_t photons, CacheBackend backend, bool save,
                            int threads) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    return toBytes(worstOverSplits([&](MallocReplay& r) {
        r.addPages(kStageCodeBytes);
        replayPhotonMap(r, hits, double(photons), backend, save, threads);
        replayExit(r);
    }));
}

uint64_t photonMapRenderBytes(double hits, uint64_t photons, CacheBackend backend, int threads,
                              uint64_t image) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    return toBytes(worstOverSplits([&](MallocReplay& r) {
        r.addPages(kStageCodeBytes);
        replayPhotonMap(r, hits, double(photons), backend, false, threads);
        r.alloc(kMain, double(image));
        replayExit(r);
    }));
}

uint64_t queryTableBytes(const OctreeCache& cache, bool mips) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    std::vector<double> clusters;
    if (!cache.hasQueryTable()) clusters.push_back(double(cache.clusterCount()));
    if (mips)
        for (const OctreeCache& level : cache.mipLevels())
            if (!level.hasQueryTable()) clusters.push_back(double(level.clusterCount()));
    MallocReplay r;
    replayQuery(r, clusters);
    return toBytes(r.peak());
}

uint64_t bakedRenderBytes(const OctreeCache* cache, bool mips, uint64_t image) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    MallocReplay r;
    r.addPages(kStageCodeBytes);
    if (cache) r.alloc(kMain, double(queryTableBytes(*cache, mips)));
    r.alloc(kMain, double(image));
    replayExit(r);
    return toBytes(r.peak());
}

uint64_t pathRenderBytes(uint64_t image) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    MallocReplay r;
    r.addPages(kStageCodeBytes);
    r.alloc(kMain, double(image));
    replayExit(r);
    return toBytes(r.peak());
}

uint64_t photonMapLoadBytes(const std::string& path, uint64_t image) {
    pinMallocThresholds();  // the rule the replay models (kPinnedMmapThreshold)
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) return 0;
    double gridBytes = double(size) * 2.0, points = double(size) / 40.0;
    try {
        CheckedVdbFile file(path);
        const openvdb::GridPtrVecPtr grids = file.gridMetadata();
        double bytes = 0.0;
        bool complete = true;
        for (const auto& g : *grids) {
            auto mem =
                g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
            if (!mem)
                complete = false;
            else
                bytes += double(std::max<int64_t>(mem->value(), 0));
        }
        if (complete) gridBytes = bytes;
        if (auto stored = file.metadataPtr()->getMetadata<openvdb::Int64Metadata>("stored_points"))
            points = double(std::max<int64_t>(stored->value(), 0));
    } catch (const std::exception&) {
        return 0;  // not a readable VDB: the load reports it
    }
    // loadPhotonMap: the file's point grid, the points read from it; then their kd-tree.
    MallocReplay r;
    r.addPages(kStageCodeBytes);
    const Block file = r.alloc(kMain, gridBytes, gridBytes / 4096.0);
    r.alloc(kMain, chunk(points * double(sizeof(StoredPhoton))));
    r.release(file, kOpen);
    r.alloc(kMain, chunk(points * kKdIndexBytes));
    r.alloc(kMain, points * kKdNodeBytes, points / 256.0);
    r.alloc(kMain, double(image));
    replayExit(r);
    return toBytes(r.peak());
}

uint64_t imageBytes(int width, int height) {
    const uint64_t px = uint64_t(width) * uint64_t(height);
    return px * 3 * (sizeof(float) + sizeof(float) + 1);
}

// ---- textures (scene/texture.h), checked before any is decoded --------------------------------

uint64_t textureDecodeBytes(const std::vector<TextureHeader>& headers) {
    // OIIO's ImageInput::read_image reads scanlines in chunks of ~64 MiB (at least one row) and,
    // when it drops channels or converts the type, through a second buffer of that size; an
    // interlaced PNG is decoded whole by the reader first. Only the largest image's buffers are
    // held at once (the images are decoded one after the other).
    constexpr uint64_t kReadChunk = uint64_t(1) << 26;
    uint64_t kept = 0, transient = 0;
    for (const TextureHeader& h : headers) {
        kept += h.keptBytes();
        const uint64_t file = h.fileRowBytes() * uint64_t(h.height);
        const uint64_t chunk =
            std::min(file, std::max(kReadChunk, h.fileRowBytes()) + h.fileRowBytes());
        transient = std::max(transient, 2 * chunk + (h.readsWhole ? file : 0));
    }
    return kept + transient;
}

}  // namespace vdb_bake
