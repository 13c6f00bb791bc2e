#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/vdb_file.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include <openvdb/io/File.h>

#include "vdb_bake/cache/mip.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

std::string layerSuffix(int k) { return k == 0 ? std::string() : "_" + std::to_string(k); }

std::string coordStr(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " + std::to_string(c.z()) + ")";
}

struct Layer {
    openvdb::Vec3fGrid::Ptr irr[2], normal;
    openvdb::FloatGrid::Ptr weight[2], area;
};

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
            std::snprintf(buf, sizeof buf, "%d %d %d %d %d %d", c.x(), c.y(), c.z(), g.first - first,
                          g.count, g.planeCount);
            out += buf;
            for (int k = 0; k < g.planeCount; ++k) {
                const openvdb::Vec4f& q = pc.planes[size_t(g.planeBegin + k)];
                std::snprintf(buf, sizeof buf, " %.9g %.9g %.9g %.9g", q[0], q[1], q[2], q[3]);
                out += buf;
            }
            for (int k = 0; k < g.count; ++k) {
                const openvdb::Vec3f& q = pc.points[size_t(g.pieceBegin + k)];
                std::snprintf(buf, sizeof buf, " %u %.9g %.9g %.9g", pc.masks[size_t(g.pieceBegin + k)],
                              q[0], q[1], q[2]);
                out += buf;
            }
            out += "\n";
        }
    }
    return out;
}

// Parses encodePieces() text into groups whose `first` indexes the clusters as readLevel lists
// them (voxel v's clusters from offsets[v]), in the file's order; throws InputError naming the
// file and the line.
ClusterPieces decodePieces(const std::string& path, const std::string& text,
                           const std::vector<openvdb::Coord>& voxels, const std::vector<size_t>& offsets) {
    std::map<openvdb::Coord, size_t> voxelIndex;
    for (size_t v = 0; v < voxels.size(); ++v) voxelIndex[voxels[v]] = v;
    ClusterPieces pc;
    std::istringstream in(text);
    std::string line;
    int lineNo = 0;
    auto bad = [&](const std::string& why) {
        throw InputError(path + ": metadata 'cluster_pieces' line " + std::to_string(lineNo) + ": " + why);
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
        if (!(ls >> c[0] >> c[1] >> c[2] >> layer >> count >> planes)) bad("expected voxel, layer, pieces, planes");
        const auto v = voxelIndex.find(c);
        if (v == voxelIndex.end()) bad("voxel " + coordStr(c) + " is not a cache voxel");
        const int n = int(offsets[v->second + 1] - offsets[v->second]);
        if (layer < 0 || count < 1 || layer + count > n)
            bad("pieces " + std::to_string(layer) + " .. " + std::to_string(layer + count - 1) +
                " outside the voxel's " + std::to_string(n) + " clusters");
        if (planes < 0 || planes > kMaxSeparators || (count == 1) != (planes == 0))
            bad(std::to_string(planes) + " separator planes for " + std::to_string(count) + " pieces");
        const int32_t first = int32_t(offsets[v->second]) + layer;
        PieceGroup g{first, count, int32_t(pc.planes.size()), planes, int32_t(pc.masks.size())};
        for (int k = 0; k < planes; ++k) {
            openvdb::Vec4f q;
            if (!(ls >> q[0] >> q[1] >> q[2] >> q[3]) || !std::isfinite(q[0]) || !std::isfinite(q[1]) ||
                !std::isfinite(q[2]) || !std::isfinite(q[3]))
                bad("separator plane " + std::to_string(k) + " is not 4 finite numbers");
            pc.planes.push_back(q);
        }
        for (int k = 0; k < count; ++k) {
            uint64_t mask;
            openvdb::Vec3f q;
            if (!(ls >> mask >> q[0] >> q[1] >> q[2]) || mask >= (uint64_t(1) << planes) ||
                !std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
                bad("piece " + std::to_string(k) + " is not a side mask below 2^" + std::to_string(planes) +
                    " and a finite point");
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
    m.insertMeta("vdb_bake_version", openvdb::StringMetadata(in.version));
    m.insertMeta("cache_format", openvdb::Int32Metadata(kCacheFormat));
    m.insertMeta("voxel_size", openvdb::DoubleMetadata(in.voxelSize));
    m.insertMeta("resolution", openvdb::Int32Metadata(in.resolution));
    m.insertMeta("scene_file", openvdb::StringMetadata(in.sceneFile));
    m.insertMeta("scene_hash", openvdb::StringMetadata(hashHex(in.sceneHash)));
    m.insertMeta("meters_per_unit", openvdb::DoubleMetadata(in.metersPerUnit));
    m.insertMeta("units", openvdb::StringMetadata(
                              "irradiance W/m^2; positions and voxel_size in world units "
                              "(meters_per_unit metres each)"));
    m.insertMeta("irradiance_units", openvdb::StringMetadata("W/m^2"));
    m.insertMeta("radiance_units", openvdb::StringMetadata("W/(sr m^2)"));
    m.insertMeta("length_units", openvdb::StringMetadata("world units"));
    m.insertMeta("cluster_layers", openvdb::Int32Metadata(layers));
    m.insertMeta("photons", openvdb::Int64Metadata(int64_t(in.photons)));
    m.insertMeta("radius", openvdb::DoubleMetadata(in.radius));
    m.insertMeta("kernel_h", openvdb::DoubleMetadata(in.radius + 0.5 * in.voxelSize));
    m.insertMeta("seed", openvdb::Int64Metadata(int64_t(in.seed)));
    m.insertMeta("max_depth", openvdb::Int32Metadata(in.maxDepth));
    m.insertMeta("kernel", openvdb::StringMetadata(
                               "w = 3/(pi h^2) (1 - d^2/h^2)^2, d in the hit's tangent plane, "
                               "h = radius + voxel_size/2; each photon's weights normalised over "
                               "the receiving clusters' area"));
    m.insertMeta("clustering", openvdb::StringMetadata(
                                   "unoriented normals, 45 deg; two sides per cluster "
                                   "(irradiance = front, along normal; irradiance_back = back)"));
    m.insertMeta("grid_style", openvdb::StringMetadata(gridStyleName(opt.gridStyle)));
    m.insertMeta("color_grid", openvdb::StringMetadata(opt.clusterAlbedo ? colorGridName(opt.gridStyle) : ""));
    m.insertMeta("emission_grid", openvdb::StringMetadata(opt.clusterAlbedo ? kEmissionGridName : ""));
    m.insertMeta("density_value", openvdb::FloatMetadata(shellDensity(in.voxelSize)));
    m.insertMeta("display_grids", openvdb::StringMetadata(
                                      "density: fog volume, density_value (world units^-1, optical "
                                      "depth 3 per voxel) on surface voxels; emission_grid: outgoing "
                                      "radiance albedo/pi * E of the brighter side, W/(sr m^2), "
                                      "linear RGB, area-averaged over the voxel's clusters; "
                                      "color_grid: diffuse albedo (the scattering colour), "
                                      "area-averaged"));
    m.insertMeta("half_float", openvdb::BoolMetadata(opt.half));
    m.insertMeta("command_line", openvdb::StringMetadata(opt.commandLine));
    for (const auto& [key, value] : opt.extraMetadata) m.insertMeta(key, openvdb::StringMetadata(value));
    return m;
}

template <typename GridT>
typename GridT::Ptr makeGrid(const std::string& name, const openvdb::math::Transform& xf,
                             const openvdb::MetaMap& meta) {
    auto g = GridT::create(typename GridT::ValueType(0));
    g->setName(name);
    g->setTransform(xf.copy());
    g->setGridClass(openvdb::GRID_UNKNOWN);
    for (auto it = meta.beginMeta(); it != meta.endMeta(); ++it) g->insertMeta(it->first, *it->second);
    return g;
}

// Largest |component| of a float or vec3 grid's active values.
float maxAbs(const openvdb::GridBase& g) {
    float m = 0.f;
    if (const auto* f = dynamic_cast<const openvdb::FloatGrid*>(&g)) {
        for (auto it = f->cbeginValueOn(); it; ++it) m = std::max(m, std::abs(*it));
    } else if (const auto* v = dynamic_cast<const openvdb::Vec3fGrid*>(&g)) {
        for (auto it = v->cbeginValueOn(); it; ++it)
            for (int k = 0; k < 3; ++k) m = std::max(m, std::abs((*it)[k]));
    }
    return m;
}

// Marks the grids stored as half, after checking every value fits.
void applyHalf(const openvdb::GridPtrVec& grids, const std::string& path) {
    for (const auto& g : grids) {
        if (g->getName().rfind("weight", 0) == 0) continue;  // see CacheWriteOptions::half
        if (!g->isType<openvdb::FloatGrid>() && !g->isType<openvdb::Vec3fGrid>()) continue;
        const float m = maxAbs(*g);
        if (!(m <= kHalfMax)) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.4g", double(m));
            throw InputError(path + ": --half: grid '" + g->getName() + "' holds " + buf +
                             ", beyond half precision's 65504; write it without --half");
        }
        g->setSaveFloatAsHalf(true);
    }
}

std::string mipSuffix(int level) { return level == 0 ? std::string() : "_mip" + std::to_string(level); }

// MIP levels (mip.h): their number, and per level its voxel size and cluster layers.
void addMipMetadata(openvdb::MetaMap& m, const OctreeCache& cache) {
    m.insertMeta("mip_levels", openvdb::Int32Metadata(cache.mipLevelCount()));
    for (int l = 1; l <= cache.mipLevelCount(); ++l) {
        const OctreeCache& level = cache.mipLevels()[size_t(l - 1)];
        m.insertMeta("mip" + std::to_string(l) + "_voxel_size", openvdb::DoubleMetadata(level.voxelSize()));
        m.insertMeta("mip" + std::to_string(l) + "_cluster_layers",
                     openvdb::Int32Metadata(level.maxClustersPerVoxel()));
    }
}

// Appends the grids of one level of the cache to @p grids: names end in @p level ("" for level
// 0, "_mipL" for MIP level L), values and transform from @p cache (that level).
void appendLevelGrids(const OctreeCache& cache, const std::string& level, const openvdb::MetaMap& meta,
                      openvdb::GridPtrVec& grids) {
    const int layers = cache.maxClustersPerVoxel();
    const auto& xf = cache.transform();

    // A float grid (cache_format 2): every pyopenvdb build reads float grids, not all read
    // int32 (docs/CACHE_FORMAT.md); counts up to 1024 are exact in float (and in half).
    auto count = makeGrid<openvdb::FloatGrid>("cluster_count" + level, xf, meta);
    std::vector<Layer> L(size_t(std::max(layers, 0)));
    grids.push_back(count);
    for (int k = 0; k < layers; ++k) {
        const std::string s = layerSuffix(k) + level;
        Layer& l = L[size_t(k)];
        l.irr[0] = makeGrid<openvdb::Vec3fGrid>("irradiance" + s, xf, meta);
        l.irr[1] = makeGrid<openvdb::Vec3fGrid>("irradiance_back" + s, xf, meta);
        l.normal = makeGrid<openvdb::Vec3fGrid>("normal" + s, xf, meta);
        l.weight[0] = makeGrid<openvdb::FloatGrid>("weight" + s, xf, meta);
        l.weight[1] = makeGrid<openvdb::FloatGrid>("weight_back" + s, xf, meta);
        l.area = makeGrid<openvdb::FloatGrid>("area" + s, xf, meta);
        l.irr[0]->setVectorType(openvdb::VEC_INVARIANT);
        l.irr[1]->setVectorType(openvdb::VEC_INVARIANT);
        l.normal->setVectorType(openvdb::VEC_COVARIANT_NORMALIZE);
        grids.insert(grids.end(), {l.irr[0], l.irr[1], l.normal, l.weight[0], l.weight[1], l.area});
    }

    {
        auto countAcc = count->getAccessor();
        using V3Acc = openvdb::Vec3fGrid::Accessor;
        using FAcc = openvdb::FloatGrid::Accessor;
        std::vector<V3Acc> irr0, irr1, nrm;
        std::vector<FAcc> w0, w1, ar;
        for (auto& l : L) {
            irr0.push_back(l.irr[0]->getAccessor());
            irr1.push_back(l.irr[1]->getAccessor());
            nrm.push_back(l.normal->getAccessor());
            w0.push_back(l.weight[0]->getAccessor());
            w1.push_back(l.weight[1]->getAccessor());
            ar.push_back(l.area->getAccessor());
        }
        const auto& cl = cache.clusters();
        for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
            const openvdb::Coord ijk = it.getCoord();
            int k = 0;
            for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cl[size_t(i)].next, ++k) {
                const Cluster& c = cl[size_t(i)];
                irr0[size_t(k)].setValueOn(ijk, c.irradiance[0]);
                irr1[size_t(k)].setValueOn(ijk, c.irradiance[1]);
                nrm[size_t(k)].setValueOn(ijk, c.normal);
                w0[size_t(k)].setValueOn(ijk, c.weight[0]);
                w1[size_t(k)].setValueOn(ijk, c.weight[1]);
                ar[size_t(k)].setValueOn(ijk, c.area);
            }
            countAcc.setValueOn(ijk, float(k));
        }
    }
}

}  // namespace

void saveCache(const OctreeCache& cache, const std::string& path, const CacheWriteOptions& opt) {
    openvdb::MetaMap meta = fileMetadata(cache, cache.maxClustersPerVoxel(), opt);
    addMipMetadata(meta, cache);
    openvdb::GridPtrVec grids;
    appendLevelGrids(cache, "", meta, grids);
    for (int l = 1; l <= cache.mipLevelCount(); ++l) {
        // A level's grids say which level they are and carry its own voxel size and layers.
        const OctreeCache& level = cache.mipLevels()[size_t(l - 1)];
        openvdb::MetaMap levelMeta = meta;
        levelMeta.insertMeta("voxel_size", openvdb::DoubleMetadata(level.voxelSize()));
        levelMeta.insertMeta("cluster_layers", openvdb::Int32Metadata(level.maxClustersPerVoxel()));
        levelMeta.insertMeta("mip_level", openvdb::Int32Metadata(l));
        appendLevelGrids(level, mipSuffix(l), levelMeta, grids);
    }
    {
        static const std::vector<openvdb::Vec3f> kNoAlbedo;
        DisplayGrids d = makeDisplayGrids(cache, opt.clusterAlbedo ? *opt.clusterAlbedo : kNoAlbedo,
                                          opt.gridStyle);
        for (const openvdb::GridBase::Ptr& g :
             {openvdb::GridBase::Ptr(d.density), openvdb::GridBase::Ptr(d.emission),
              openvdb::GridBase::Ptr(d.color)}) {
            if (!g) continue;
            for (auto it = meta.beginMeta(); it != meta.endMeta(); ++it) g->insertMeta(it->first, *it->second);
            grids.push_back(g);
        }
    }
    if (opt.half) applyHalf(grids, path);
    // On the file only: unlike the other keys it is not copied onto every grid (it is ~100
    // bytes per split cluster).
    if (!cache.pieces().empty()) meta.insertMeta("cluster_pieces", openvdb::StringMetadata(encodePieces(cache)));

    writeOutput(path, opt.interrupter, opt.group, [&](AtomicOutput& out) {
        out.finish(writeVdbFile(out, openvdb::GridCPtrVec(grids.begin(), grids.end()), meta));
    });
}

namespace {

template <typename GridT>
typename GridT::Ptr requireGrid(const std::string& path, const openvdb::GridPtrVec& grids,
                                const std::string& name, const char* typeName) {
    for (const auto& g : grids)
        if (g->getName() == name) {
            auto typed = openvdb::gridPtrCast<GridT>(g);
            if (!typed)
                throw InputError(path + ": grid '" + name + "' has type " + g->valueType() +
                                 ", expected " + typeName);
            return typed;
        }
    throw InputError(path + ": grid '" + name + "' is missing");
}

// The cluster counts of one level: an int32 grid in cache_format 1 (files without the key), a
// float grid of whole numbers from cache_format 2 on. Returned as the int32 grid readLevel walks.
openvdb::Int32Grid::Ptr readClusterCounts(const std::string& path, const openvdb::GridPtrVec& grids,
                                          const std::string& countName, int format) {
    if (format < 2) return requireGrid<openvdb::Int32Grid>(path, grids, countName, "int32 (cache_format 1)");
    auto f = requireGrid<openvdb::FloatGrid>(path, grids, countName, "float (cache_format 2)");
    auto count = openvdb::Int32Grid::create(0);
    count->setName(countName);
    count->setTransform(f->transform().copy());
    auto acc = count->getAccessor();
    for (auto it = f->cbeginValueOn(); it; ++it) {
        const float v = *it;
        if (!(v == std::floor(v) && std::abs(v) <= 1e6f)) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.9g", double(v));
            throw InputError(path + ": voxel " + coordStr(it.getCoord()) + " has " + countName + " " + buf +
                             ", not a whole number");
        }
        acc.setValueOn(it.getCoord(), int32_t(v));
    }
    return count;
}

// One level of a cache file (grid names ending in @p level: "" for level 0, "_mipL" for MIP
// level L) with @p layers cluster layers and voxel size @p voxelSize (metadata @p sizeKey).
OctreeCache readLevel(const std::string& path, const openvdb::GridPtrVec& grids, const std::string& level,
                      int layers, double voxelSize, const std::string& sizeKey, int format,
                      const std::string* piecesText = nullptr) {
    const std::string countName = "cluster_count" + level;
    auto count = readClusterCounts(path, grids, countName, format);
    const auto& xf = count->transform();
    if (!xf.isLinear() || !xf.hasUniformScale())
        throw InputError(path + ": grid '" + countName + "' does not have a uniform linear transform");
    if (std::abs(xf.voxelSize()[0] - voxelSize) > 1e-12 * voxelSize)
        throw InputError(path + ": grid " + (level.empty() ? "" : "'" + countName + "' ") +
                         "voxel size differs from metadata '" + sizeKey + "'");

    std::vector<Layer> L{size_t(layers)};
    for (int k = 0; k < layers; ++k) {
        const std::string s = layerSuffix(k) + level;
        Layer& l = L[size_t(k)];
        l.irr[0] = requireGrid<openvdb::Vec3fGrid>(path, grids, "irradiance" + s, "vec3s");
        l.irr[1] = requireGrid<openvdb::Vec3fGrid>(path, grids, "irradiance_back" + s, "vec3s");
        l.normal = requireGrid<openvdb::Vec3fGrid>(path, grids, "normal" + s, "vec3s");
        l.weight[0] = requireGrid<openvdb::FloatGrid>(path, grids, "weight" + s, "float");
        l.weight[1] = requireGrid<openvdb::FloatGrid>(path, grids, "weight_back" + s, "float");
        l.area = requireGrid<openvdb::FloatGrid>(path, grids, "area" + s, "float");
        for (const openvdb::GridBase* g : {static_cast<openvdb::GridBase*>(l.irr[0].get()),
                                          static_cast<openvdb::GridBase*>(l.irr[1].get()),
                                          static_cast<openvdb::GridBase*>(l.normal.get()),
                                          static_cast<openvdb::GridBase*>(l.weight[0].get()),
                                          static_cast<openvdb::GridBase*>(l.weight[1].get()),
                                          static_cast<openvdb::GridBase*>(l.area.get())})
            if (g->transform() != xf)
                throw InputError(path + ": grid '" + g->getName() +
                                 "' has a different transform from '" + countName + "'");
    }

    std::vector<openvdb::Coord> voxels;
    std::vector<size_t> offsets{0};
    std::vector<Cluster> clusters;
    for (auto it = count->tree().cbeginValueOn(); it; ++it) {
        const openvdb::Coord ijk = it.getCoord();
        const int n = it.getValue();
        if (n < 1 || n > layers)
            throw InputError(path + ": voxel " + coordStr(ijk) + " has " + countName + " " +
                             std::to_string(n) + " outside [1, " + std::to_string(layers) + "]");
        for (int k = 0; k < n; ++k) {
            const Layer& l = L[size_t(k)];
            Cluster c;
            bool ok = l.normal->tree().probeValue(ijk, c.normal) &&
                      l.irr[0]->tree().probeValue(ijk, c.irradiance[0]) &&
                      l.irr[1]->tree().probeValue(ijk, c.irradiance[1]) &&
                      l.weight[0]->tree().probeValue(ijk, c.weight[0]) &&
                      l.weight[1]->tree().probeValue(ijk, c.weight[1]) &&
                      l.area->tree().probeValue(ijk, c.area);
            if (!ok)
                throw InputError(path + ": voxel " + coordStr(ijk) + " lacks cluster " +
                                 std::to_string(k) + " in the layer-" + std::to_string(k) +
                                 (level.empty() ? "" : " " + level.substr(1)) + " grids");
            clusters.push_back(c);
        }
        voxels.push_back(ijk);
        offsets.push_back(clusters.size());
    }

    OctreeCache cache(voxelSize, xf.indexToWorld(openvdb::Vec3d(0.0)));
    if (piecesText) cache.assign(voxels, offsets, clusters, decodePieces(path, *piecesText, voxels, offsets));
    else cache.assign(voxels, offsets, clusters);
    return cache;
}

}  // namespace

OctreeCache loadCache(const std::string& path) {
    CheckedVdbFile file(path);
    for (const VdbGridEntry& g : file.entries())
        if (g.tree != VdbTreeCheck::Walked && g.tree != VdbTreeCheck::Instance)
            throw InputError(path + ": grid '" + conciseMessage(g.name, 60) + "' has type " + conciseMessage(g.type, 60) +
                             ", which a vdb_bake cache does not hold");
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    const openvdb::GridPtrVecPtr grids = file.grids();
    if (!(*meta)["vdb_bake_version"])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");

    CacheInfo info;
    info.version = requireMeta<std::string>(path, *meta, "vdb_bake_version");
    info.voxelSize = requireMeta<double>(path, *meta, "voxel_size");
    info.resolution = requireMeta<int32_t>(path, *meta, "resolution");
    info.sceneFile = requireMeta<std::string>(path, *meta, "scene_file");
    info.metersPerUnit = requireMeta<double>(path, *meta, "meters_per_unit");
    info.sceneHash = requireHashMeta(path, *meta, "scene_hash");
    const int layers = requireMeta<int32_t>(path, *meta, "cluster_layers");
    info.photons = uint64_t(requireMeta<int64_t>(path, *meta, "photons"));
    info.radius = requireMeta<double>(path, *meta, "radius");
    info.seed = uint64_t(requireMeta<int64_t>(path, *meta, "seed"));
    info.maxDepth = requireMeta<int32_t>(path, *meta, "max_depth");
    if (layers < 0 || layers > 1024)
        throw InputError(path + ": metadata 'cluster_layers' = " + std::to_string(layers) +
                         " is out of range");
    if (!(info.voxelSize > 0.0)) throw InputError(path + ": metadata 'voxel_size' must be > 0");
    // Files written before 'cache_format' existed are format 1 (int32 cluster counts).
    const int format = (*meta)["cache_format"] ? requireMeta<int32_t>(path, *meta, "cache_format") : 1;
    if (format < 1 || format > kCacheFormat)
        throw InputError(path + ": metadata 'cache_format' = " + std::to_string(format) + " (this vdb_bake reads 1 to " +
                         std::to_string(kCacheFormat) + ")");

    // Pieces (files written before them have no 'cluster_pieces': none).
    std::string piecesText;
    const bool hasPieces = bool((*meta)["cluster_pieces"]);
    if (hasPieces) piecesText = requireMeta<std::string>(path, *meta, "cluster_pieces");
    OctreeCache cache = readLevel(path, *grids, "", layers, info.voxelSize, "voxel_size", format,
                                  hasPieces ? &piecesText : nullptr);
    cache.info = info;

    // MIP levels (files written before them have no 'mip_levels': none).
    const int mips = (*meta)["mip_levels"] ? requireMeta<int32_t>(path, *meta, "mip_levels") : 0;
    if (mips < 0 || mips > 30)
        throw InputError(path + ": metadata 'mip_levels' = " + std::to_string(mips) + " is out of range");
    std::vector<OctreeCache> levels;
    levels.reserve(size_t(mips));
    for (int l = 1; l <= mips; ++l) {
        const std::string key = "mip" + std::to_string(l);
        const double size = requireMeta<double>(path, *meta, key + "_voxel_size");
        const double expected = info.voxelSize * double(int64_t(1) << l);
        if (!(std::abs(size - expected) <= 1e-12 * expected))
            throw InputError(path + ": metadata '" + key + "_voxel_size' is not 2^" + std::to_string(l) +
                             " x 'voxel_size'");
        const int levelLayers = requireMeta<int32_t>(path, *meta, key + "_cluster_layers");
        if (levelLayers < 0 || levelLayers > 1024)
            throw InputError(path + ": metadata '" + key + "_cluster_layers' = " +
                             std::to_string(levelLayers) + " is out of range");
        OctreeCache m = readLevel(path, *grids, "_" + key, levelLayers, expected, key + "_voxel_size", format);
        const openvdb::Vec3d origin = m.transform().indexToWorld(openvdb::Vec3d(0.0));
        if (!((origin - mipOrigin(cache, l)).length() <= 1e-9 * expected))
            throw InputError(path + ": grid 'cluster_count_" + key +
                             "' is not aligned with level 0 (its voxels must cover 2^" + std::to_string(l) +
                             " level-0 voxels each)");
        m.info = info;
        m.info.voxelSize = expected;
        for (int k = 1; k <= l; ++k) m.info.resolution = m.info.resolution > 0 ? (m.info.resolution - 1) / 2 + 1 : 0;
        levels.push_back(std::move(m));
    }
    cache.setMipLevels(std::move(levels));
    return cache;
}

int cacheFileMipLevels(const std::string& path) {
    const CheckedVdbFile file(path);
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    if (!(*meta)["vdb_bake_version"])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
    return (*meta)["mip_levels"] ? requireMeta<int32_t>(path, *meta, "mip_levels") : 0;
}

}  // namespace vdb_bake
