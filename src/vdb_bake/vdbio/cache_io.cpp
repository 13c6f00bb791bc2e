#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/vdb_file.h"

#include <algorithm>
#include <atomic>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <type_traits>
#include <sstream>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/cache/mip.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/metadata_keys.h"

namespace vdb_bake {

namespace {

std::string layerSuffix(int k) {
    return k == 0 ? std::string() : "_" + std::to_string(k);
}

std::string coordStr(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " +
           std::to_string(c.z()) + ")";
}

// The cache's pieces as the 'cluster_pieces' metadata text (docs/CACHE_FORMAT.md): a header
// line, then one line per group naming its first piece by voxel and layer.
constexpr const char* kPiecesHeader = "vdb_bake cluster_pieces 1";

std::string encodePieces(const OctreeCache& cache) {
    const ClusterPieces& pc = cache.pieces();
    std::string out = kPiecesHeader;
    out += "\n";
    char buf[96];
    size_t gi = 0;
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it && gi < pc.groups.size(); ++it) {
        const int32_t first = it.getValue();
        const int n = cache.clusterCountAt(it.getCoord());
        for (; gi < pc.groups.size() && pc.groups[gi].first < first + n; ++gi) {
            const PieceGroup& g = pc.groups[gi];
            const openvdb::Coord c = it.getCoord();
            std::snprintf(buf, sizeof buf, "%d %d %d %d %d %d", c.x(), c.y(), c.z(),
                          g.first - first, g.count, g.planeCount);
            out += buf;
            for (int k = 0; k < g.planeCount; ++k) {
                const openvdb::Vec4f& q = pc.planes[size_t(g.planeBegin + k)];
                std::snprintf(buf, sizeof buf, " %.9g %.9g %.9g %.9g", q[0], q[1], q[2], q[3]);
                out += buf;
            }
            for (int k = 0; k < g.count; ++k) {
                const openvdb::Vec3f& q = pc.points[size_t(g.pieceBegin + k)];
                std::snprintf(buf, sizeof buf, " %u %.9g %.9g %.9g",
                              pc.masks[size_t(g.pieceBegin + k)], q[0], q[1], q[2]);
                out += buf;
            }
            out += "\n";
        }
    }
    return out;
}

// The active voxels of one level's `cluster_count` grid in its tree order (index space), with
// their clusters: voxel v's are offsets[v] .. offsets[v + 1] - 1. The voxels of one leaf follow
// each other: a run, which readLevel copies from the layer grids' leaf at the same origin. An
// active tile (which vdb_bake never writes) stands for one voxel, at its origin, as a run of
// its own that is looked up through an accessor.
struct LevelVoxels {
    struct Run {
        openvdb::Coord origin;      ///< the leaf's origin, index space
        size_t begin = 0, end = 0;  ///< voxels [begin, end)
        bool leaf = true;           ///< false: an active tile's voxel
    };
    std::vector<openvdb::Coord> voxels;
    std::vector<size_t> offsets{0};
    std::vector<Run> runs;
    std::vector<std::pair<openvdb::Coord, size_t>> sortedLeaves;  ///< (origin, run), sorted
    /// The first voxel whose count is outside [1, layers] (voxels.size(): none) and its count,
    /// refused once the layer grids' headers are checked (refusals in the order of the checks).
    size_t outside = 0;
    int32_t outsideCount = 0;

    static openvdb::Coord leafOrigin(const openvdb::Coord& c) {
        constexpr int32_t kMask = ~int32_t(openvdb::FloatTree::LeafNodeType::DIM - 1);
        return openvdb::Coord(c.x() & kMask, c.y() & kMask, c.z() & kMask);
    }
    void index() {
        sortedLeaves.clear();
        for (size_t r = 0; r < runs.size(); ++r) sortedLeaves.push_back({runs[r].origin, r});
        std::sort(sortedLeaves.begin(), sortedLeaves.end());
    }
    /// The index of voxel @p c, or voxels.size() when @p c is not one (needs index()).
    size_t find(const openvdb::Coord& c) const {
        // A tile's run has the tile's origin, which is its voxel's: a leaf origin's
        // lookup finds it too (a tile and a leaf never share a region).
        for (const openvdb::Coord& o : {leafOrigin(c), c}) {
            auto it = std::lower_bound(sortedLeaves.begin(), sortedLeaves.end(),
                                       std::make_pair(o, size_t(0)));
            for (; it != sortedLeaves.end() && it->first == o; ++it) {
                const Run& r = runs[it->second];
                // A leaf's voxels are in offset order, which is the order of this comparison.
                const auto key = [](const openvdb::Coord& v) {
                    return openvdb::FloatTree::LeafNodeType::coordToOffset(v);
                };
                const auto v =
                    std::lower_bound(voxels.begin() + std::ptrdiff_t(r.begin),
                                     voxels.begin() + std::ptrdiff_t(r.end), c,
                                     [&](const openvdb::Coord& a, const openvdb::Coord& b) {
                                         return r.leaf ? key(a) < key(b) : false;
                                     });
                if (v != voxels.begin() + std::ptrdiff_t(r.end) && *v == c)
                    return size_t(v - voxels.begin());
            }
        }
        return voxels.size();
    }
};

// Parses encodePieces() text into groups whose `first` indexes the clusters as readLevel lists
// them (voxel v's clusters from offsets[v]), in the file's order; throws InputError naming the
// file and the line.
ClusterPieces decodePieces(const std::string& path, const std::string& text,
                           const LevelVoxels& level) {
    const std::vector<size_t>& offsets = level.offsets;
    ClusterPieces pc;
    std::istringstream in(text);
    std::string line;
    int lineNo = 0;
    auto bad = [&](const std::string& why) {
        throw InputError(path + ": metadata 'cluster_pieces' line " + std::to_string(lineNo) +
                         ": " + why);
    };
    std::getline(in, line);
    ++lineNo;
    if (line != kPiecesHeader) bad("expected '" + std::string(kPiecesHeader) + "'");
    while (std::getline(in, line)) {
        ++lineNo;
        if (line.empty()) continue;
        std::istringstream ls(line);
        openvdb::Coord c;
        int layer, count, planes;
        if (!(ls >> c[0] >> c[1] >> c[2] >> layer >> count >> planes))
            bad("expected voxel, layer, pieces, planes");
        const size_t v = level.find(c);
        if (v == level.voxels.size()) bad("voxel " + coordStr(c) + " is not a cache voxel");
        const int n = int(offsets[v + 1] - offsets[v]);
        if (layer < 0 || count < 1 || layer + count > n)
            bad("pieces " + std::to_string(layer) + " .. " + std::to_string(layer + count - 1) +
                " outside the voxel's " + std::to_string(n) + " clusters");
        if (planes < 0 || planes > kMaxSeparators || (count == 1) != (planes == 0))
            bad(std::to_string(planes) + " separator planes for " + std::to_string(count) +
                " pieces");
        const int32_t first = int32_t(offsets[v]) + layer;
        PieceGroup g{first, count, int32_t(pc.planes.size()), planes, int32_t(pc.masks.size())};
        for (int k = 0; k < planes; ++k) {
            openvdb::Vec4f q;
            if (!(ls >> q[0] >> q[1] >> q[2] >> q[3]) || !std::isfinite(q[0]) ||
                !std::isfinite(q[1]) || !std::isfinite(q[2]) || !std::isfinite(q[3]))
                bad("separator plane " + std::to_string(k) + " is not 4 finite numbers");
            pc.planes.push_back(q);
        }
        for (int k = 0; k < count; ++k) {
            uint64_t mask;
            openvdb::Vec3f q;
            if (!(ls >> mask >> q[0] >> q[1] >> q[2]) || mask >= (uint64_t(1) << planes) ||
                !std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
                bad("piece " + std::to_string(k) + " is not a side mask below 2^" +
                    std::to_string(planes) + " and a finite point");
            pc.masks.push_back(uint32_t(mask));
            pc.points.push_back(q);
        }
        std::string rest;
        if (ls >> rest) bad("unexpected '" + conciseMessage(rest, 20) + "' after the pieces");
        pc.groups.push_back(g);
    }
    // Lines follow the writer's tree order, which need not be this reader's; assign() sorts.
    std::vector<std::pair<int32_t, int32_t>> spans;
    for (const PieceGroup& g : pc.groups) spans.push_back({g.first, g.count});
    std::sort(spans.begin(), spans.end());
    for (size_t k = 1; k < spans.size(); ++k)
        if (spans[k].first < spans[k - 1].first + spans[k - 1].second)
            throw InputError(path + ": metadata 'cluster_pieces': two groups share cluster " +
                             std::to_string(spans[k].first));
    return pc;
}

openvdb::MetaMap fileMetadata(const OctreeCache& cache, int layers, const CacheWriteOptions& opt) {
    openvdb::MetaMap m;
    const CacheInfo& in = cache.info;
    m.insertMeta(metaKey::kVersion, openvdb::StringMetadata(in.version));
    m.insertMeta(metaKey::kCacheFormat, openvdb::Int32Metadata(kCacheFormat));
    m.insertMeta(metaKey::kVoxelSize, openvdb::DoubleMetadata(in.voxelSize));
    m.insertMeta(metaKey::kResolution, openvdb::Int32Metadata(in.resolution));
    m.insertMeta(metaKey::kSceneFile, openvdb::StringMetadata(in.sceneFile));
    m.insertMeta(metaKey::kSceneHash, openvdb::StringMetadata(hashHex(in.sceneHash)));
    m.insertMeta(metaKey::kMetersPerUnit, openvdb::DoubleMetadata(in.metersPerUnit));
    m.insertMeta("units", openvdb::StringMetadata(
                              "irradiance W/m^2; positions and voxel_size in world units "
                              "(meters_per_unit metres each)"));
    m.insertMeta(metaKey::kIrradianceUnits, openvdb::StringMetadata("W/m^2"));
    m.insertMeta("radiance_units", openvdb::StringMetadata("W/(sr m^2)"));
    m.insertMeta("length_units", openvdb::StringMetadata("world units"));
    m.insertMeta("cluster_layers", openvdb::Int32Metadata(layers));
    m.insertMeta(metaKey::kPhotons, openvdb::Int64Metadata(int64_t(in.photons)));
    m.insertMeta(metaKey::kRadius, openvdb::DoubleMetadata(in.radius));
    m.insertMeta("kernel_h", openvdb::DoubleMetadata(in.radius + 0.5 * in.voxelSize));
    m.insertMeta(metaKey::kSeed, openvdb::Int64Metadata(int64_t(in.seed)));
    m.insertMeta(metaKey::kMaxDepth, openvdb::Int32Metadata(in.maxDepth));
    m.insertMeta("kernel", openvdb::StringMetadata(
                               "w = 3/(pi h^2) (1 - d^2/h^2)^2, d in the hit's tangent plane, "
                               "h = radius + voxel_size/2; each photon's weights normalised over "
                               "the receiving clusters' area"));
    m.insertMeta("clustering", openvdb::StringMetadata(
                                   "unoriented normals, 45 deg; two sides per cluster "
                                   "(irradiance = front, along normal; irradiance_back = back)"));
    m.insertMeta("grid_style", openvdb::StringMetadata(gridStyleName(opt.gridStyle)));
    m.insertMeta(metaKey::kColorGrid,
                 openvdb::StringMetadata(opt.clusterAlbedo ? colorGridName(opt.gridStyle) : ""));
    m.insertMeta(metaKey::kEmissionGrid,
                 openvdb::StringMetadata(opt.clusterAlbedo ? kEmissionGridName : ""));
    m.insertMeta("density_value", openvdb::FloatMetadata(shellDensity(in.voxelSize)));
    m.insertMeta(
        "display_grids",
        openvdb::StringMetadata("density: fog volume, density_value (world units^-1, optical "
                                "depth 3 per voxel) on surface voxels; emission_grid: outgoing "
                                "radiance albedo/pi * E of the brighter side, W/(sr m^2), "
                                "linear RGB, area-averaged over the voxel's clusters; "
                                "color_grid: diffuse albedo (the scattering colour), "
                                "area-averaged"));
    m.insertMeta("half_float", openvdb::BoolMetadata(opt.half));
    m.insertMeta("command_line", openvdb::StringMetadata(opt.commandLine));
    for (const auto& [key, value] : opt.extraMetadata)
        m.insertMeta(key, openvdb::StringMetadata(value));
    return m;
}

template <typename GridT>
typename GridT::Ptr makeGrid(const std::string& name, const openvdb::math::Transform& xf,
                             const openvdb::MetaMap& meta) {
    auto g = GridT::create(typename GridT::ValueType(0));
    g->setName(name);
    g->setTransform(xf.copy());
    g->setGridClass(openvdb::GRID_UNKNOWN);
    for (auto it = meta.beginMeta(); it != meta.endMeta(); ++it)
        g->insertMeta(it->first, *it->second);
    return g;
}

// The --half refusal of a grid whose largest |component| @p m is beyond half precision.
void checkHalf(const std::string& path, const std::string& grid, float m) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", double(m));
    if (m > kHalfMax)
        throw InputError(path + ": " VDB_OPT("half") ": grid '" + grid + "' holds " + buf +
                         ", beyond half precision's 65504; write it without " VDB_OPT("half"));
    if (m > 0.f && m < kHalfMinNormal)
        throw InputError(path + ": " VDB_OPT("half") ": grid '" + grid + "' holds at most " + buf +
                         ", below half precision's smallest normal number 6.1e-05 (it would be "
                         "stored with fewer digits, or as 0); write it without " VDB_OPT("half"));
}

std::string mipSuffix(int level) {
    return level == 0 ? std::string() : "_mip" + std::to_string(level);
}

// MIP levels (mip.h): their number, and per level its voxel size and cluster layers.
void addMipMetadata(openvdb::MetaMap& m, const OctreeCache& cache) {
    m.insertMeta(metaKey::kMipLevels, openvdb::Int32Metadata(cache.mipLevelCount()));
    for (int l = 1; l <= cache.mipLevelCount(); ++l) {
        const OctreeCache& level = cache.mipLevels()[size_t(l - 1)];
        m.insertMeta("mip" + std::to_string(l) + "_voxel_size",
                     openvdb::DoubleMetadata(level.voxelSize()));
        m.insertMeta("mip" + std::to_string(l) + "_cluster_layers",
                     openvdb::Int32Metadata(level.maxClustersPerVoxel()));
    }
}

// The write streams every grid from the cache (VdbGridWriter): a grid's tree holds only
// topology (leaves without buffers), its values are filled leaf by leaf from the clusters, so
// the write holds one grid's topology and file bytes, not the grids.

using IndexLeaf = openvdb::Int32Tree::LeafNodeType;

// Clusters of the voxel whose first cluster is @p first.
int clusterCount(const std::vector<Cluster>& cl, int32_t first) {
    int n = 0;
    for (int32_t i = first; i != OctreeCache::kNoCluster; i = cl[size_t(i)].next) ++n;
    return n;
}

// The index tree's leaves in tree order, each with its voxels' largest cluster count.
struct IndexLeaves {
    std::vector<const IndexLeaf*> leaves;
    std::vector<int> maxCount;
    explicit IndexLeaves(const OctreeCache& cache) {
        const auto& cl = cache.clusters();
        for (auto it = cache.indexGrid().tree().cbeginLeaf(); it; ++it) {
            int m = 0;
            for (auto on = it->cbeginValueOn(); on; ++on) m = std::max(m, clusterCount(cl, *on));
            leaves.push_back(&*it);
            maxCount.push_back(m);
        }
    }
};

// The topology of the grids active at the voxels with at least @p minCount clusters (0: every
// cache voxel), as a float and a vec3 tree whose leaves have no buffers: what setValueOn() at
// those voxels builds, without the values. leafOf[i] is the index leaf of the trees' i-th leaf
// (the index tree has other node sizes, so another leaf order).
struct Topology {
    openvdb::FloatTree::Ptr f = std::make_shared<openvdb::FloatTree>(0.f);
    openvdb::Vec3fTree::Ptr v = std::make_shared<openvdb::Vec3fTree>(openvdb::Vec3f(0.f));
    std::vector<const IndexLeaf*> leafOf;
};

Topology topology(const OctreeCache& cache, const IndexLeaves& il, int minCount) {
    const auto& cl = cache.clusters();
    Topology t;
    for (size_t j = 0; j < il.leaves.size(); ++j) {
        if (il.maxCount[j] < minCount) continue;
        const IndexLeaf& leaf = *il.leaves[j];
        IndexLeaf::NodeMaskType mask = leaf.getValueMask();
        if (minCount > 0)
            for (auto on = leaf.cbeginValueOn(); on; ++on)
                if (clusterCount(cl, *on) < minCount) mask.setOff(on.pos());
        if (mask.isOff()) continue;
        auto* f =
            new openvdb::FloatTree::LeafNodeType(openvdb::PartialCreate(), leaf.origin(), 0.f);
        auto* v = new openvdb::Vec3fTree::LeafNodeType(openvdb::PartialCreate(), leaf.origin(),
                                                       openvdb::Vec3f(0.f));
        f->setValueMask(mask);
        v->setValueMask(mask);
        t.f->addLeaf(f);
        t.v->addLeaf(v);
    }
    const auto& index = cache.indexGrid().tree();
    for (auto it = t.f->cbeginLeaf(); it; ++it)
        t.leafOf.push_back(index.probeConstLeaf(it->origin()));
    return t;
}

// Counts the grids saveCache writes for one level.
int32_t levelGridCount(int layers) {
    return 1 + 6 * std::max(layers, 0);
}

// Writes the grids of one level of the cache: names end in @p level ("" for level 0, "_mipL"
// for MIP level L), values and transform from @p cache (that level).
void writeLevelGrids(VdbGridWriter& w, const OctreeCache& cache, int layers,
                     const std::string& level, const openvdb::MetaMap& meta,
                     const std::string& path, bool half) {
    const auto& xf = cache.transform();
    const auto& cl = cache.clusters();
    const IndexLeaves il(cache);
    using FLeaf = openvdb::FloatTree::LeafNodeType;
    using VLeaf = openvdb::Vec3fTree::LeafNodeType;
    // --half (CacheWriteOptions::half): every grid but the weights, each checked as it is written.
    // Irradiance beyond float (a light too strong for the scene's size: the sums are exact, their
    // conversion to float is not) is refused as it is written, whatever the precision.
    auto check = [&](const openvdb::GridBase& g) -> VdbGridWriter::Check {
        const std::string name = g.getName();
        const bool irradiance = name.rfind("irradiance", 0) == 0;
        if (!irradiance && (!half || name.rfind("weight", 0) == 0)) return {};
        return [&path, name, irradiance, half](float m) {
            if (irradiance && !(m <= std::numeric_limits<float>::max()))
                throw InputError(path + ": cannot write: grid '" + name +
                                 "' holds irradiance beyond float's "
                                 "3.4e38 W/m^2 (lower the lights' power or enlarge the scene)");
            if (half) checkHalf(path, name, m);
        };
    };

    {
        // A float grid (cache_format 2): every pyopenvdb build reads float grids, not all read
        // int32 (docs/CACHE_FORMAT.md); counts up to 1024 are exact in float (and in half).
        const Topology t = topology(cache, il, 0);
        auto count = makeGrid<openvdb::FloatGrid>("cluster_count" + level, xf, meta);
        count->setTree(t.f);
        if (half) count->setSaveFloatAsHalf(true);
        w.write(
            *count,
            [&](size_t i, const FLeaf& leaf, float* v) {
                const IndexLeaf& idx = *t.leafOf[i];
                for (auto on = leaf.valueMask().beginOn(); on; ++on)
                    v[on.pos()] = float(clusterCount(cl, idx.getValue(on.pos())));
            },
            check(*count));
    }
    for (int k = 0; k < layers; ++k) {
        const std::string s = layerSuffix(k) + level;
        const Topology t = topology(cache, il, k + 1);
        // Cluster k of the voxel at offset @p n of index leaf @p leaf.
        auto cluster = [&, k](const IndexLeaf* leaf, openvdb::Index n) -> const Cluster& {
            int32_t c = leaf->getValue(n);
            for (int m = 0; m < k; ++m) c = cl[size_t(c)].next;
            return cl[size_t(c)];
        };
        auto vec3 = [&](const char* name, openvdb::VecType type, auto field) {
            auto g = makeGrid<openvdb::Vec3fGrid>(name + s, xf, meta);
            g->setVectorType(type);
            g->setTree(t.v);
            if (half) g->setSaveFloatAsHalf(true);
            w.write(
                *g,
                [&](size_t i, const VLeaf& leaf, openvdb::Vec3f* v) {
                    for (auto on = leaf.valueMask().beginOn(); on; ++on)
                        v[on.pos()] = field(cluster(t.leafOf[i], on.pos()));
                },
                check(*g));
        };
        auto scalar = [&](const char* name, auto field) {
            auto g = makeGrid<openvdb::FloatGrid>(name + s, xf, meta);
            g->setTree(t.f);
            if (half && std::string(name) != "weight" && std::string(name) != "weight_back")
                g->setSaveFloatAsHalf(true);
            w.write(
                *g,
                [&](size_t i, const FLeaf& leaf, float* v) {
                    for (auto on = leaf.valueMask().beginOn(); on; ++on)
                        v[on.pos()] = field(cluster(t.leafOf[i], on.pos()));
                },
                check(*g));
        };
        vec3("irradiance", openvdb::VEC_INVARIANT,
             [](const Cluster& c) { return c.irradiance[0]; });
        vec3("irradiance_back", openvdb::VEC_INVARIANT,
             [](const Cluster& c) { return c.irradiance[1]; });
        vec3("normal", openvdb::VEC_COVARIANT_NORMALIZE, [](const Cluster& c) { return c.normal; });
        scalar("weight", [](const Cluster& c) { return c.weight[0]; });
        scalar("weight_back", [](const Cluster& c) { return c.weight[1]; });
        scalar("area", [](const Cluster& c) { return c.area; });
    }
}

// Writes level 0's display grids (display_grids.h) with the file metadata @p meta.
void writeDisplayGrids(VdbGridWriter& w, const OctreeCache& cache,
                       const std::vector<openvdb::Vec3f>& albedo, GridStyle style,
                       const openvdb::MetaMap& meta, const std::string& path, bool half) {
    const bool withColor = !albedo.empty();
    VDB_BAKE_CHECK(!withColor || albedo.size() == cache.clusters().size(),
                   "one albedo per cluster");
    DisplayGrids d = displayGridHeaders(cache, style, withColor);
    const IndexLeaves il(cache);
    const Topology t = topology(cache, il, 0);
    for (const openvdb::GridBase::Ptr& g :
         {openvdb::GridBase::Ptr(d.density), openvdb::GridBase::Ptr(d.emission),
          openvdb::GridBase::Ptr(d.color)}) {
        if (!g) continue;
        for (auto it = meta.beginMeta(); it != meta.endMeta(); ++it)
            g->insertMeta(it->first, *it->second);
        if (half) g->setSaveFloatAsHalf(true);
    }
    auto check = [&](const openvdb::GridBase& g) -> VdbGridWriter::Check {
        if (!half) return {};
        const std::string name = g.getName();
        return [&path, name](float m) { checkHalf(path, name, m); };
    };
    const float density = shellDensity(cache.voxelSize());
    d.density->setTree(t.f);
    w.write(
        *d.density,
        [&](size_t, const openvdb::FloatTree::LeafNodeType& leaf, float* v) {
            for (auto on = leaf.valueMask().beginOn(); on; ++on) v[on.pos()] = density;
        },
        check(*d.density));
    if (!withColor) return;
    for (int which = 0; which < 2; ++which) {
        openvdb::Vec3fGrid& g = which == 0 ? *d.emission : *d.color;
        g.setTree(t.v);
        w.write(
            g,
            [&](size_t i, const openvdb::Vec3fTree::LeafNodeType& leaf, openvdb::Vec3f* v) {
                const IndexLeaf& idx = *t.leafOf[i];
                openvdb::Vec3f e, c;
                for (auto on = leaf.valueMask().beginOn(); on; ++on) {
                    displayVoxel(cache, albedo, idx.getValue(on.pos()), e, c);
                    v[on.pos()] = which == 0 ? e : c;
                }
            },
            check(g));
    }
}

// Level 0's `cluster_albedo` grids: cluster k of each voxel's albedo, full float.
void writeClusterAlbedo(VdbGridWriter& w, const OctreeCache& cache,
                        const std::vector<openvdb::Vec3f>& albedo, int layers,
                        const openvdb::MetaMap& meta) {
    VDB_BAKE_CHECK(albedo.size() == cache.clusters().size(), "one albedo per cluster");
    const IndexLeaves il(cache);
    const auto& cl = cache.clusters();
    for (int k = 0; k < layers; ++k) {
        const Topology t = topology(cache, il, k + 1);
        auto g = makeGrid<openvdb::Vec3fGrid>("cluster_albedo" + layerSuffix(k), cache.transform(),
                                              meta);
        g->setVectorType(openvdb::VEC_INVARIANT);
        g->setTree(t.v);
        w.write(*g, [&](size_t i, const openvdb::Vec3fTree::LeafNodeType& leaf, openvdb::Vec3f* v) {
            for (auto on = leaf.valueMask().beginOn(); on; ++on) {
                int32_t c = t.leafOf[i]->getValue(on.pos());
                for (int m = 0; m < k; ++m) c = cl[size_t(c)].next;
                v[on.pos()] = albedo[size_t(c)];
            }
        });
    }
}

}  // namespace

void saveCache(const OctreeCache& cache, const std::string& path, const CacheWriteOptions& opt) {
    const int layers = cache.maxClustersPerVoxel();
    openvdb::MetaMap meta = fileMetadata(cache, layers, opt);
    addMipMetadata(meta, cache);
    static const std::vector<openvdb::Vec3f> kNoAlbedo;
    const std::vector<openvdb::Vec3f>& albedo = opt.clusterAlbedo ? *opt.clusterAlbedo : kNoAlbedo;
    std::vector<int> levelLayers;
    for (const OctreeCache& level : cache.mipLevels())
        levelLayers.push_back(level.maxClustersPerVoxel());
    const bool storeAlbedo = opt.storeClusterAlbedo && !albedo.empty();
    int32_t grids = levelGridCount(layers) + (albedo.empty() ? 1 : 3) + (storeAlbedo ? layers : 0);
    for (int l : levelLayers) grids += levelGridCount(l);
    // On the file only: unlike the other keys it is not copied onto every grid (it is ~100
    // bytes per split cluster).
    openvdb::MetaMap fileMeta = meta;
    if (!cache.pieces().empty())
        fileMeta.insertMeta("cluster_pieces", openvdb::StringMetadata(encodePieces(cache)));

    // Grid after grid, in the order of the file (docs/CACHE_FORMAT.md): level 0, the MIP
    // levels, the display grids.
    writeOutput(path, opt.interrupter, opt.group, [&](AtomicOutput& out) {
        VdbGridWriter w(out, fileMeta, grids);
        w.addValueChecksums();  // a flipped bit in a value is refused on load (checkValueChecksum)
        writeLevelGrids(w, cache, layers, "", meta, path, opt.half);
        for (int l = 1; l <= cache.mipLevelCount(); ++l) {
            // A level's grids say which level they are and carry its own voxel size and layers.
            const OctreeCache& level = cache.mipLevels()[size_t(l - 1)];
            openvdb::MetaMap levelMeta = meta;
            levelMeta.insertMeta(metaKey::kVoxelSize, openvdb::DoubleMetadata(level.voxelSize()));
            levelMeta.insertMeta("cluster_layers",
                                 openvdb::Int32Metadata(levelLayers[size_t(l - 1)]));
            levelMeta.insertMeta("mip_level", openvdb::Int32Metadata(l));
            writeLevelGrids(w, level, levelLayers[size_t(l - 1)], mipSuffix(l), levelMeta, path,
                            opt.half);
        }
        writeDisplayGrids(w, cache, albedo, opt.gridStyle, meta, path, opt.half);
        if (storeAlbedo) writeClusterAlbedo(w, cache, albedo, layers, meta);
        out.finish(w.finish());
    });
}

namespace {

// The grids of a cache file read one at a time: their headers (metadata and
// transform) up front, a grid's tree only when its values are copied out, then dropped.
struct GridSource {
    CheckedVdbFile& file;
    openvdb::GridPtrVecPtr headers;
    explicit GridSource(CheckedVdbFile& f) : file(f), headers(f.gridMetadata()) {
        // OpenVDB reads the first of two grids of one name (readGrid): the other would be
        // silently ignored, so a file holding two is not a cache vdb_bake wrote.
        std::set<std::string> names;
        for (const auto& g : *headers)
            if (!names.insert(g->getName()).second)
                throw InputError(file.path() + ": two grids are named '" +
                                 conciseMessage(g->getName(), 60) +
                                 "' (a cache holds each grid once)");
    }

    // Grid @p name of type GridT: its header, or with @p tree the grid with its tree.
    template <typename GridT>
    typename GridT::Ptr require(const std::string& name, const char* typeName, bool tree) const {
        for (const auto& g : *headers)
            if (g->getName() == name) {
                if (!openvdb::gridPtrCast<GridT>(g))
                    throw InputError(file.path() + ": grid '" + name + "' has type " +
                                     g->valueType() + ", expected " + typeName);
                if (!tree) return openvdb::gridPtrCast<GridT>(g);
                auto typed = openvdb::gridPtrCast<GridT>(file.grid(name));
                VDB_BAKE_CHECK(typed, "grid type as in its header");
                // Caches written since the checksums carry one per grid (vdb_file.h); files
                // written before pass unchecked.
                if constexpr (std::is_same_v<GridT, openvdb::FloatGrid> ||
                              std::is_same_v<GridT, openvdb::Vec3fGrid>)
                    checkValueChecksum(file.path(), *typed);
                return typed;
            }
        throw InputError(file.path() + ": grid '" + name + "' is missing");
    }
};

// The values a cache's layer grids may hold (docs/CACHE_FORMAT.md, "What a load refuses"):
// irradiance, weights and areas finite and >= 0, normals of unit length. A written normal is a
// float (or with --half a half) rounding of a unit vector, within 1e-3 of length 1: 1e-2 is the
// tolerance.
bool nonNegative(float v) {
    return v >= 0.f && v <= std::numeric_limits<float>::max();
}
bool nonNegative3(const openvdb::Vec3f& v) {
    return nonNegative(v[0]) && nonNegative(v[1]) && nonNegative(v[2]);
}
bool unitNormal(const openvdb::Vec3f& n) {
    const float l2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    return l2 >= 0.98f && l2 <= 1.02f;  // NaN fails both
}

std::string valueText(float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", double(v));
    return buf;
}
std::string valueText(const openvdb::Vec3f& v) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.9g, %.9g, %.9g)", double(v[0]), double(v[1]), double(v[2]));
    return buf;
}

std::string metaText(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

// The voxels of one level from its cluster counts, @p countName: an int32 grid in cache_format 1
// (files without the key), a float grid of whole numbers from cache_format 2 on (@p whole). The
// first voxel in the grid's order whose count is not a whole number is refused; the first whose
// count is outside [1, @p layers] is noted (LevelVoxels::outside).
template <typename TreeT>
LevelVoxels levelVoxels(const std::string& path, const TreeT& tree, const std::string& countName,
                        int layers, bool whole) {
    LevelVoxels lv;
    // A tile stands for one voxel here (and may stand for 2^60 in activeVoxelCount()).
    lv.voxels.reserve(size_t(tree.activeLeafVoxelCount() + tree.activeTileCount()));
    lv.offsets.reserve(lv.voxels.capacity() + 1);
    lv.runs.reserve(tree.leafCount());
    size_t notWhole = SIZE_MAX, outside = SIZE_MAX;
    auto countAt = [&](size_t v, const typename TreeT::ValueType& value) {
        int32_t n;
        if constexpr (std::is_floating_point_v<typename TreeT::ValueType>) {
            if (whole && !(value == std::floor(value) && std::abs(value) <= 1e6f)) {
                if (notWhole == SIZE_MAX) notWhole = v;
                return int32_t(1);
            }
            n = int32_t(value);
        } else {
            n = int32_t(value);
        }
        if ((n < 1 || n > layers) && outside == SIZE_MAX) outside = v;
        return n;
    };
    for (auto it = tree.cbeginValueOn(); it; ++it) {
        const openvdb::Coord ijk = it.getCoord();
        const size_t v = lv.voxels.size();
        const bool leaf = it.isVoxelValue();
        const openvdb::Coord origin = leaf ? LevelVoxels::leafOrigin(ijk) : ijk;
        if (!leaf || lv.runs.empty() || !lv.runs.back().leaf || lv.runs.back().origin != origin)
            lv.runs.push_back({origin, v, v, leaf});
        ++lv.runs.back().end;
        const int32_t n = countAt(v, *it);
        lv.voxels.push_back(ijk);
        lv.offsets.push_back(lv.offsets.back() + size_t(std::max(n, 0)));
    }
    auto valueAt = [&](size_t v) { return tree.getValue(lv.voxels[v]); };
    if (notWhole != SIZE_MAX)
        throw InputError(path + ": voxel " + coordStr(lv.voxels[notWhole]) + " has " + countName +
                         " " + valueText(float(valueAt(notWhole))) + ", not a whole number");
    lv.outside = outside == SIZE_MAX ? lv.voxels.size() : outside;
    if (outside != SIZE_MAX) lv.outsideCount = int32_t(valueAt(outside));
    return lv;
}

// The voxels with more than k clusters (indices into LevelVoxels::voxels, rising), in spans of
// one run each: what layer k's grids are read at.
struct LayerVoxels {
    struct Span {
        size_t run, begin, end;  ///< LevelVoxels::runs[run]; voxels[begin, end)
    };
    std::vector<size_t> voxels;
    std::vector<Span> spans;

    /// Layer 0: every voxel.
    explicit LayerVoxels(const LevelVoxels& lv) {
        voxels.resize(lv.voxels.size());
        for (size_t v = 0; v < voxels.size(); ++v) voxels[v] = v;
        for (size_t r = 0; r < lv.runs.size(); ++r)
            spans.push_back({r, lv.runs[r].begin, lv.runs[r].end});
    }
    /// From layer k - 1's: those with more than @p k clusters.
    void keep(const LevelVoxels& lv, int k) {
        size_t n = 0;
        std::vector<Span> kept;
        for (const Span& sp : spans) {
            const size_t begin = n;
            for (size_t i = sp.begin; i < sp.end; ++i)
                if (lv.offsets[voxels[i]] + size_t(k) < lv.offsets[voxels[i] + 1])
                    voxels[n++] = voxels[i];
            if (n > begin) kept.push_back({sp.run, begin, n});
        }
        voxels.resize(n);
        spans = std::move(kept);
    }
};

// Copies layer @p k of grid @p grid into @p clusters (field @p field of cluster k of the voxels
// @p in), checking each value as it is copied: @p valid says whether it is one vdb_bake writes.
// Leaf by leaf in parallel; of several bad voxels the first in the count grid's order is
// reported, as a copy voxel after voxel reports it, whatever the threads.
template <typename GridT, typename Field, typename Valid>
void copyLayer(const std::string& path, const GridT& grid, const LevelVoxels& lv,
               const LayerVoxels& in, int k, const std::string& level,
               std::vector<Cluster>& clusters, Field field, Valid valid, const char* expected) {
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using ValueT = typename GridT::ValueType;
    static_assert(LeafT::DIM == openvdb::FloatTree::LeafNodeType::DIM, "one leaf, one run");
    const auto& tree = grid.constTree();
    const size_t kNone = lv.voxels.size();
    std::atomic<size_t> firstBad{kNone};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, in.spans.size(), 16),
                      [&](const tbb::blocked_range<size_t>& r) {
                          auto acc = grid.getConstAccessor();  // for voxels in no leaf
                          for (size_t i = r.begin(); i != r.end(); ++i) {
                              const LayerVoxels::Span& sp = in.spans[i];
                              const LevelVoxels::Run& run = lv.runs[sp.run];
                              if (in.voxels[sp.begin] >= firstBad.load(std::memory_order_relaxed))
                                  return;
                              const LeafT* leaf =
                                  run.leaf ? tree.probeConstLeaf(run.origin) : nullptr;
                              for (size_t j = sp.begin; j < sp.end; ++j) {
                                  const size_t v = in.voxels[j];
                                  ValueT& value = field(clusters[lv.offsets[v] + size_t(k)]);
                                  bool on;
                                  if (leaf) {
                                      const openvdb::Index n = LeafT::coordToOffset(lv.voxels[v]);
                                      on = leaf->isValueOn(n);
                                      value = leaf->getValue(n);
                                  } else {
                                      on = acc.probeValue(lv.voxels[v], value);
                                  }
                                  if (on && valid(value)) continue;
                                  size_t seen = firstBad.load();
                                  while (v < seen && !firstBad.compare_exchange_weak(seen, v)) {
                                  }
                                  break;
                              }
                          }
                      });
    const size_t v = firstBad.load();
    if (v == kNone) return;
    ValueT value;
    if (!grid.getConstAccessor().probeValue(lv.voxels[v], value))
        throw InputError(path + ": voxel " + coordStr(lv.voxels[v]) + " lacks cluster " +
                         std::to_string(k) + " in the layer-" + std::to_string(k) +
                         (level.empty() ? "" : " " + level.substr(1)) + " grids");
    throw InputError(path + ": grid '" + grid.getName() + "' holds " + valueText(value) +
                     " at voxel " + coordStr(lv.voxels[v]) + " (" + expected + ")");
}

// One level of a cache file (grid names ending in @p level: "" for level 0, "_mipL" for MIP
// level L) with @p layers cluster layers and voxel size @p voxelSize (metadata @p sizeKey).
OctreeCache readLevel(const std::string& path, const GridSource& grids, const std::string& level,
                      int layers, double voxelSize, const std::string& sizeKey, int format,
                      const std::string* piecesText = nullptr) {
    const std::string countName = "cluster_count" + level;
    LevelVoxels lv;
    openvdb::math::Transform xf;
    if (format < 2) {
        const auto count =
            grids.require<openvdb::Int32Grid>(countName, "int32 (cache_format 1)", true);
        xf = count->transform();
        lv = levelVoxels(path, count->constTree(), countName, layers, false);
    } else {
        const auto count =
            grids.require<openvdb::FloatGrid>(countName, "float (cache_format 2)", true);
        xf = count->transform();
        lv = levelVoxels(path, count->constTree(), countName, layers, true);
    }
    if (!xf.isLinear() || !xf.hasUniformScale())
        throw InputError(path + ": grid '" + countName +
                         "' does not have a uniform linear transform");
    if (std::abs(xf.voxelSize()[0] - voxelSize) > 1e-12 * voxelSize)
        throw InputError(path + ": grid " + (level.empty() ? "" : "'" + countName + "' ") +
                         "voxel size differs from metadata '" + sizeKey + "'");

    // Every layer grid's type and transform, from the headers, before any values.
    static const char* const kVec3[] = {"irradiance", "irradiance_back", "normal"};
    static const char* const kFloat[] = {"weight", "weight_back", "area"};
    for (int k = 0; k < layers; ++k) {
        const std::string s = layerSuffix(k) + level;
        std::vector<openvdb::GridBase::Ptr> g;
        for (const char* n : kVec3)
            g.push_back(grids.require<openvdb::Vec3fGrid>(n + s, "vec3s", false));
        for (const char* n : kFloat)
            g.push_back(grids.require<openvdb::FloatGrid>(n + s, "float", false));
        for (const auto& h : g)
            if (h->transform() != xf)
                throw InputError(path + ": grid '" + h->getName() +
                                 "' has a different transform from '" + countName + "'");
    }

    if (lv.outside < lv.voxels.size())
        throw InputError(path + ": voxel " + coordStr(lv.voxels[lv.outside]) + " has " + countName +
                         " " + std::to_string(lv.outsideCount) + " outside [1, " +
                         std::to_string(layers) + "]");

    // Layer by layer, grid by grid (each read, checked and freed before the next): voxel v's
    // cluster k is clusters[offsets[v] + k].
    std::vector<Cluster> clusters(lv.offsets.back());
    LayerVoxels in(lv);
    for (int k = 0; k < layers; ++k) {
        const std::string s = layerSuffix(k) + level;
        if (k > 0) in.keep(lv, k);
        auto vec3 = [&](const char* n) {
            return grids.require<openvdb::Vec3fGrid>(n + s, "vec3s", true);
        };
        auto scalar = [&](const char* n) {
            return grids.require<openvdb::FloatGrid>(n + s, "float", true);
        };
        auto copy = [&](const auto& grid, auto field, auto valid, const char* expected) {
            copyLayer(path, *grid, lv, in, k, level, clusters, field, valid, expected);
        };
        constexpr const char* kAmount = "expected a finite number >= 0";
        constexpr const char* kAmounts = "expected finite numbers >= 0";
        copy(
            vec3("normal"), [](Cluster& c) -> openvdb::Vec3f& { return c.normal; }, unitNormal,
            "expected a unit normal");
        copy(
            vec3("irradiance"), [](Cluster& c) -> openvdb::Vec3f& { return c.irradiance[0]; },
            nonNegative3, kAmounts);
        copy(
            vec3("irradiance_back"), [](Cluster& c) -> openvdb::Vec3f& { return c.irradiance[1]; },
            nonNegative3, kAmounts);
        copy(
            scalar("weight"), [](Cluster& c) -> float& { return c.weight[0]; }, nonNegative,
            kAmount);
        copy(
            scalar("weight_back"), [](Cluster& c) -> float& { return c.weight[1]; }, nonNegative,
            kAmount);
        copy(
            scalar("area"), [](Cluster& c) -> float& { return c.area; }, nonNegative, kAmount);
    }

    OctreeCache cache(voxelSize, xf.indexToWorld(openvdb::Vec3d(0.0)));
    if (piecesText) {
        lv.index();
        cache.assign(lv.voxels, lv.offsets, clusters, decodePieces(path, *piecesText, lv));
    } else {
        cache.assign(lv.voxels, lv.offsets, clusters);
    }
    return cache;
}

// loadClusterAlbedo's work on an open file: layer by layer, index leaf by index leaf in parallel;
// of several bad voxels of a layer the first in the index grid's order is reported.
std::vector<openvdb::Vec3f> clusterAlbedo(const std::string& path, const GridSource& grids,
                                          const OctreeCache& cache) {
    using IndexTree = OctreeCache::IndexGrid::TreeType;
    static_assert(std::is_same_v<IndexTree::LeafNodeType, IndexLeaf>, "the index's leaves");
    using AlbedoLeaf = openvdb::Vec3fTree::LeafNodeType;
    static_assert(IndexLeaf::DIM == AlbedoLeaf::DIM, "index and albedo leaves cover one region");
    const auto& cl = cache.clusters();
    std::vector<openvdb::Vec3f> albedo(cl.size(), openvdb::Vec3f(0.f));
    std::vector<uint8_t> seen(cl.size(), 0);
    const int layers = cache.maxClustersPerVoxel();
    const IndexTree& index = cache.indexGrid().tree();
    // assign() sets the index voxel by voxel: every active value is in a leaf.
    VDB_BAKE_CHECK(index.activeTileCount() == 0, "a loaded cache's index has no tiles");
    std::vector<const IndexLeaf*> leaves;
    leaves.reserve(index.leafCount());
    for (auto it = index.cbeginLeaf(); it; ++it) leaves.push_back(&*it);
    // The leaves that hold a voxel with more than k clusters, for layer k (from k - 1's).
    std::vector<int> depth(leaves.size(), 0);
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t i) {
        for (auto on = leaves[i]->cbeginValueOn(); on; ++on) {
            int n = 0;
            for (int32_t c = *on; c >= 0; c = cl[size_t(c)].next) ++n;
            depth[i] = std::max(depth[i], n);
        }
    });
    std::vector<size_t> inLayer(leaves.size());
    for (size_t i = 0; i < leaves.size(); ++i) inLayer[i] = i;
    const auto valid = [](const openvdb::Vec3f& a) {
        return a[0] >= 0.f && a[0] <= 1.f && a[1] >= 0.f && a[1] <= 1.f && a[2] >= 0.f &&
               a[2] <= 1.f;
    };
    for (int k = 0; k < layers; ++k) {
        const std::string name = "cluster_albedo" + layerSuffix(k);
        bool present = false;
        for (const auto& g : *grids.headers) present |= g->getName() == name;
        if (!present)
            throw InputError(path + ": no per-cluster albedo (grid '" + name +
                             "'): not an unlit cache written by `vdb_bake voxelize`");
        const auto grid = grids.require<openvdb::Vec3fGrid>(name, "vec3s", true);
        if (grid->transform() != cache.transform())
            throw InputError(path + ": grid '" + name + "' has another transform than the cache's");
        const auto& tree = grid->constTree();
        inLayer.erase(
            std::remove_if(inLayer.begin(), inLayer.end(), [&](size_t i) { return depth[i] <= k; }),
            inLayer.end());
        // The first bad voxel as leaf * SIZE + offset: the index grid's order.
        const uint64_t kNone = std::numeric_limits<uint64_t>::max();
        std::atomic<uint64_t> firstBad{kNone};
        tbb::parallel_for(
            tbb::blocked_range<size_t>(0, inLayer.size(), 16),
            [&](const tbb::blocked_range<size_t>& r) {
                auto acc = grid->getConstAccessor();  // where the albedo grid has no leaf
                for (size_t j = r.begin(); j != r.end(); ++j) {
                    const size_t i = inLayer[j];
                    if (uint64_t(i) * IndexLeaf::SIZE >= firstBad.load(std::memory_order_relaxed))
                        return;
                    const IndexLeaf& idx = *leaves[i];
                    const AlbedoLeaf* leaf = tree.probeConstLeaf(idx.origin());
                    for (auto on = idx.cbeginValueOn(); on; ++on) {
                        int32_t c = *on;
                        for (int m = 0; m < k && c >= 0; ++m) c = cl[size_t(c)].next;
                        if (c < 0) continue;
                        openvdb::Vec3f a;
                        const bool active =
                            leaf ? leaf->isValueOn(on.pos()) : acc.probeValue(on.getCoord(), a);
                        if (leaf) a = leaf->getValue(on.pos());
                        if (active && valid(a)) {
                            albedo[size_t(c)] = a;
                            seen[size_t(c)] = 1;
                            continue;
                        }
                        const uint64_t at = uint64_t(i) * IndexLeaf::SIZE + on.pos();
                        uint64_t was = firstBad.load();
                        while (at < was && !firstBad.compare_exchange_weak(was, at)) {
                        }
                        break;
                    }
                }
            });
        const uint64_t bad = firstBad.load();
        if (bad == kNone) continue;
        const openvdb::Coord ijk = leaves[size_t(bad / IndexLeaf::SIZE)]->offsetToGlobalCoord(
            openvdb::Index(bad % IndexLeaf::SIZE));
        openvdb::Vec3f a;
        if (!grid->getConstAccessor().probeValue(ijk, a))
            throw InputError(path + ": voxel " + coordStr(ijk) + " lacks cluster " +
                             std::to_string(k) + " in grid '" + name + "'");
        throw InputError(path + ": grid '" + name + "' holds " + valueText(a) + " at voxel " +
                         coordStr(ijk) + " (expected an albedo in [0, 1])");
    }
    VDB_BAKE_CHECK(std::all_of(seen.begin(), seen.end(), [](uint8_t s) { return s != 0; }),
                   "every cluster of a loaded cache is in a layer");
    return albedo;
}

CacheFileSummary summaryOf(const std::string& path, const openvdb::MetaMap& meta) {
    if (!meta[metaKey::kVersion])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
    CacheFileSummary s;
    s.voxelSize = requireMeta<double>(path, meta, metaKey::kVoxelSize);
    s.resolution = requireMeta<int32_t>(path, meta, metaKey::kResolution);
    s.sceneHash = requireHashMeta(path, meta, metaKey::kSceneHash);
    s.photons = uint64_t(requireMeta<int64_t>(path, meta, metaKey::kPhotons));
    s.half = meta["half_float"] && requireMeta<bool>(path, meta, "half_float");
    return s;
}

}  // namespace

OctreeCache loadCache(const std::string& path, const CacheLoadOptions& options) {
    CheckedVdbFile file(path);
    if (options.checkSummary) options.checkSummary(summaryOf(path, file.metadata()));
    for (const VdbGridEntry& g : file.entries())
        if (g.tree != VdbTreeCheck::Walked && g.tree != VdbTreeCheck::Instance)
            throw InputError(path + ": grid '" + conciseMessage(g.name, 60) + "' has type " +
                             conciseMessage(g.type, 60) + ", which a vdb_bake cache does not hold");
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    const GridSource grids(file);
    if (!(*meta)[metaKey::kVersion])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");

    CacheInfo info;
    info.version = requireMeta<std::string>(path, *meta, metaKey::kVersion);
    info.voxelSize = requireMeta<double>(path, *meta, metaKey::kVoxelSize);
    info.resolution = requireMeta<int32_t>(path, *meta, metaKey::kResolution);
    info.sceneFile = requireMeta<std::string>(path, *meta, metaKey::kSceneFile);
    info.metersPerUnit = requireMeta<double>(path, *meta, metaKey::kMetersPerUnit);
    info.sceneHash = requireHashMeta(path, *meta, metaKey::kSceneHash);
    const int layers = requireMeta<int32_t>(path, *meta, "cluster_layers");
    info.photons = uint64_t(requireMeta<int64_t>(path, *meta, metaKey::kPhotons));
    info.radius = requireMeta<double>(path, *meta, metaKey::kRadius);
    info.seed = uint64_t(requireMeta<int64_t>(path, *meta, metaKey::kSeed));
    info.maxDepth = requireMeta<int32_t>(path, *meta, metaKey::kMaxDepth);
    if (layers < 0 || layers > 1024)
        throw InputError(path + ": metadata 'cluster_layers' = " + std::to_string(layers) +
                         " is out of range");
    if (!(info.voxelSize > 0.0 && std::isfinite(info.voxelSize)))
        throw InputError(path + ": metadata 'voxel_size' = " + metaText(info.voxelSize) +
                         " (must be finite and > 0)");
    if (!(info.metersPerUnit > 0.0 && std::isfinite(info.metersPerUnit)))
        throw InputError(path + ": metadata 'meters_per_unit' = " + metaText(info.metersPerUnit) +
                         " (must be finite and > 0)");
    if (!(info.radius >= 0.0 && std::isfinite(info.radius)))
        throw InputError(path + ": metadata 'radius' = " + metaText(info.radius) +
                         " (must be finite and >= 0)");
    // Files written before 'cache_format' existed are format 1 (int32 cluster counts).
    const int format = (*meta)[metaKey::kCacheFormat]
                           ? requireMeta<int32_t>(path, *meta, metaKey::kCacheFormat)
                           : 1;
    if (format < 1 || format > kCacheFormat)
        throw InputError(path + ": metadata 'cache_format' = " + std::to_string(format) +
                         " (this vdb_bake reads 1 to " + std::to_string(kCacheFormat) + ")");

    // Pieces (files written before them have no 'cluster_pieces': none).
    std::string piecesText;
    const bool hasPieces = bool((*meta)["cluster_pieces"]);
    if (hasPieces) piecesText = requireMeta<std::string>(path, *meta, "cluster_pieces");
    OctreeCache cache = readLevel(path, grids, "", layers, info.voxelSize, "voxel_size", format,
                                  hasPieces ? &piecesText : nullptr);
    cache.info = info;

    // MIP levels (files written before them have no 'mip_levels': none).
    const int mips =
        (*meta)[metaKey::kMipLevels] ? requireMeta<int32_t>(path, *meta, metaKey::kMipLevels) : 0;
    if (mips < 0 || mips > 30)
        throw InputError(path + ": metadata 'mip_levels' = " + std::to_string(mips) +
                         " is out of range");
    std::vector<OctreeCache> levels;
    levels.reserve(size_t(mips));
    for (int l = 1; l <= mips; ++l) {
        const std::string key = "mip" + std::to_string(l);
        const double size = requireMeta<double>(path, *meta, key + "_voxel_size");
        const double expected = info.voxelSize * double(int64_t(1) << l);
        if (!(std::abs(size - expected) <= 1e-12 * expected))
            throw InputError(path + ": metadata '" + key + "_voxel_size' is not 2^" +
                             std::to_string(l) + " x 'voxel_size'");
        const int levelLayers = requireMeta<int32_t>(path, *meta, key + "_cluster_layers");
        if (levelLayers < 0 || levelLayers > 1024)
            throw InputError(path + ": metadata '" + key + "_cluster_layers' = " +
                             std::to_string(levelLayers) + " is out of range");
        OctreeCache m =
            readLevel(path, grids, "_" + key, levelLayers, expected, key + "_voxel_size", format);
        const openvdb::Vec3d origin = m.transform().indexToWorld(openvdb::Vec3d(0.0));
        if (!((origin - mipOrigin(cache, l)).length() <= 1e-9 * expected))
            throw InputError(path + ": grid 'cluster_count_" + key +
                             "' is not aligned with level 0 (its voxels must cover 2^" +
                             std::to_string(l) + " level-0 voxels each)");
        m.info = info;
        m.info.voxelSize = expected;
        for (int k = 1; k <= l; ++k)
            m.info.resolution = m.info.resolution > 0 ? (m.info.resolution - 1) / 2 + 1 : 0;
        levels.push_back(std::move(m));
    }
    cache.setMipLevels(std::move(levels));
    if (options.clusterAlbedo) *options.clusterAlbedo = clusterAlbedo(path, grids, cache);
    return cache;
}

OctreeCache loadCache(const std::string& path) {
    return loadCache(path, CacheLoadOptions{});
}

std::vector<openvdb::Vec3f> loadClusterAlbedo(const std::string& path, const OctreeCache& cache) {
    CheckedVdbFile file(path);
    const GridSource grids(file);
    return clusterAlbedo(path, grids, cache);
}

CacheFileSummary cacheFileSummary(const std::string& path) {
    const CheckedVdbFile file(path);
    return summaryOf(path, file.metadata());
}

int cacheFileMipLevels(const std::string& path) {
    const CheckedVdbFile file(path);
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    if (!(*meta)[metaKey::kVersion])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
    return (*meta)[metaKey::kMipLevels] ? requireMeta<int32_t>(path, *meta, metaKey::kMipLevels)
                                        : 0;
}

}  // namespace vdb_bake
