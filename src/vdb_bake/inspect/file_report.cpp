#include "vdb_bake/inspect/json_text.h"
#include "vdb_bake/inspect/file_report.h"
#include "vdb_bake/vdbio/vdb_file.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <openvdb/io/GridDescriptor.h>

#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/vdbio/shard_file.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {
std::string humanBytes(uint64_t b) {
    char buf[64];
    if (b < 1024)
        std::snprintf(buf, sizeof buf, "%llu B", (unsigned long long)b);
    else if (b < (1ull << 20))
        std::snprintf(buf, sizeof buf, "%.1f KiB", b / 1024.0);
    else if (b < (1ull << 30))
        std::snprintf(buf, sizeof buf, "%.1f MiB", b / double(1ull << 20));
    else
        std::snprintf(buf, sizeof buf, "%.2f GiB", b / double(1ull << 30));
    return buf;
}
}  // namespace

namespace {

FileReport inspectShard(const std::string& path) {
    ShardReader reader(path);
    FileReport r;
    r.path = path;
    r.isShard = true;
    r.fileBytes = reader.fileBytes();
    r.shardHeader = headerJson(reader.header());
    PhotonAccumulator sums(size_t(reader.header().clusters), reader.header().irradianceQuantum,
                           reader.header().weightQuantum);
    reader.addTo(sums);
    r.clusters = reader.header().clusters;
    r.voxels = reader.header().voxels;
    return r;
}

std::string formatShardText(const FileReport& r) {
    std::ostringstream o;
    o << "file: " << r.path << " (vdb_bake photon shard, " << humanBytes(r.fileBytes)
      << ", sums verified)\n";
    const nlohmann::json h = nlohmann::json::parse(r.shardHeader);
    for (const auto& [k, v] : h.items()) {
        if (k == "photon_ranges") {
            o << "  photon_ranges:";
            for (const auto& x : v)
                o << " [" << x[0].get<uint64_t>() << ", " << x[1].get<uint64_t>() << ")";
            o << "\n";
        } else if (k == "merged_from") {
            o << "  merged_from: " << (v.empty() ? "-" : "") << "\n";
            for (const auto& x : v) {
                o << "    " << x["file"].get<std::string>() << ":";
                for (const auto& y : x["photon_ranges"])
                    o << " [" << y[0].get<uint64_t>() << ", " << y[1].get<uint64_t>() << ")";
                o << "\n";
            }
        } else {
            o << "  " << k << ": " << (v.is_string() ? v.get<std::string>() : v.dump()) << "\n";
        }
    }
    return o.str();
}

}  // namespace

FileReport inspectFile(const std::string& path) {
    if (isShardFile(path)) return inspectShard(path);
    CheckedVdbFile file(path);
    FileReport r;
    r.path = path;
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    // Trees the check did not walk are not read: other tree types, and point grids unless
    // vdb_bake's checksum vouches for their bytes (docs/RELIABILITY.md).
    std::set<std::string> metadataOnly;  // grid names whose trees are not read
    const auto stored = meta->getMetadata<openvdb::StringMetadata>(kPointsChecksumMeta);
    const bool pointsVouched =
        pointGridsUnvouched(path, file.entries(), stored ? stored->value() : "").empty();
    for (const VdbGridEntry& e : file.entries())
        if (e.tree == VdbTreeCheck::NotWalked || (e.tree == VdbTreeCheck::Points && !pointsVouched))
            metadataOnly.insert(openvdb::io::GridDescriptor::stripSuffix(e.name));
    openvdb::GridPtrVecPtr grids = metadataOnly.empty() ? file.grids() : file.gridMetadata();
    if (!metadataOnly.empty())
        for (auto& g : *grids)
            if (!metadataOnly.count(g->getName())) g = file.grid(g->getName());
    for (auto it = meta->beginMeta(); it != meta->endMeta(); ++it)
        r.metadata[it->first] = it->second->str();
    bool hasCount = false;
    for (const auto& g : *grids) {
        GridReport gr;
        gr.name = g->getName();
        gr.valueType = g->valueType();
        gr.gridClass = openvdb::GridBase::gridClassToString(g->getGridClass());
        openvdb::CoordBBox bb;
        if (metadataOnly.count(gr.name)) {
            gr.treeRead = false;
            auto count =
                g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
            auto mem =
                g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
            auto lo = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
            auto hi = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
            gr.activeVoxels = count ? uint64_t(std::max<int64_t>(count->value(), 0)) : 0;
            gr.memoryBytes = mem ? uint64_t(std::max<int64_t>(mem->value(), 0)) : 0;
            if (lo && hi)
                bb = openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
        } else {
            // Every grid that carries vdb_bake's checksum is held to it, the display grids
            // (density, emission, color) too, which no load of the cache reads: a flipped bit in
            // them would be reported clean while Blender shows it.
            if (const auto f = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g))
                checkValueChecksum(path, *f);
            else if (const auto v = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g))
                checkValueChecksum(path, *v);
            gr.activeVoxels = g->activeVoxelCount();
            gr.memoryBytes = g->memUsage();
            bb = g->evalActiveVoxelBoundingBox();
        }
        for (int a = 0; a < 3; ++a) {
            gr.bboxMin[a] = bb.min()[a];
            gr.bboxMax[a] = bb.max()[a];
        }
        gr.voxelSize = g->voxelSize()[0];
        if (gr.name == "cluster_count") hasCount = true;
        r.grids.push_back(gr);
    }
    if (hasCount && r.metadata.count("vdb_bake_version")) {
        OctreeCache cache = loadCache(path);  // validates the whole layout
        // The display grids are placed by the cache's transform: a flipped bit in theirs (which
        // no checksum covers) moved Blender's volume while the cache loaded.
        openvdb::GridBase::ConstPtr count;
        for (const auto& g : *grids)
            if (g->getName() == "cluster_count") count = g;
        for (const auto& g : *grids)
            for (const char* name :
                 {"density", kEmissionGridName, colorGridName(GridStyle::Blender),
                  colorGridName(GridStyle::Houdini)})
                if (count && g->getName() == name && g->transform() != count->transform())
                    throw InputError(path + ": grid '" + g->getName() +
                                     "' has a different transform from 'cluster_count'");
        r.isCache = true;
        r.voxels = cache.voxelCount();
        r.clusters = cache.clusterCount();
        r.cacheMemoryBytes = cache.memoryBytes();
        for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it)
            ++r.clusterHistogram[cache.clusterCountAt(it.getCoord())];
    }
    return r;
}

std::string formatReportText(const FileReport& r) {
    if (r.isShard) return formatShardText(r);
    std::ostringstream o;
    o << "file: " << r.path << "\n";
    o << "metadata:\n";
    for (const auto& [k, v] : r.metadata) o << "  " << k << ": " << v << "\n";
    o << "grids (" << r.grids.size() << "):\n";
    char line[256];
    std::snprintf(line, sizeof line, "  %-22s %-8s %-10s %14s %12s  %s\n", "name", "type", "class",
                  "active voxels", "memory", "index bbox");
    o << line;
    for (const auto& g : r.grids) {
        std::snprintf(line, sizeof line, "  %-22s %-8s %-10s %14llu %12s  [%d,%d,%d]..[%d,%d,%d]\n",
                      g.name.c_str(), g.valueType.c_str(), g.gridClass.c_str(),
                      (unsigned long long)g.activeVoxels, humanBytes(g.memoryBytes).c_str(),
                      g.bboxMin[0], g.bboxMin[1], g.bboxMin[2], g.bboxMax[0], g.bboxMax[1],
                      g.bboxMax[2]);
        o << line;
        if (!g.treeRead)
            o << "    (" << g.name << ": tree not read, numbers from the file's grid statistics;"
              << " see docs/RELIABILITY.md, \"What the VDB check covers\")\n";
    }
    if (r.isCache) {
        o << "vdb_bake cache:\n";
        o << "  voxels: " << r.voxels << "\n";
        std::snprintf(line, sizeof line, "  clusters: %llu (%.3f per voxel)\n",
                      (unsigned long long)r.clusters,
                      r.voxels ? double(r.clusters) / r.voxels : 0.0);
        o << line;
        o << "  clusters per voxel (histogram):\n";
        for (const auto& [n, count] : r.clusterHistogram) {
            std::snprintf(line, sizeof line, "    %2d: %12llu voxels (%5.2f%%)\n", n,
                          (unsigned long long)count, r.voxels ? 100.0 * count / r.voxels : 0.0);
            o << line;
        }
        o << "  memory (loaded cache: index tree + cluster array): "
          << humanBytes(r.cacheMemoryBytes) << "\n";
    }
    return o.str();
}

std::string formatReportJson(const FileReport& r) {
    nlohmann::ordered_json j;
    j["file"] = r.path;
    if (r.isShard) {
        j["is_photon_shard"] = true;
        j["file_bytes"] = r.fileBytes;
        j["sums_verified"] = true;
        j["shard"] = nlohmann::ordered_json::parse(r.shardHeader);
        return dumpJsonText(j);
    }
    j["metadata"] = r.metadata;
    j["grids"] = nlohmann::ordered_json::array();
    for (const auto& g : r.grids) {
        nlohmann::ordered_json gj;
        gj["name"] = g.name;
        gj["type"] = g.valueType;
        gj["class"] = g.gridClass;
        gj["active_voxels"] = g.activeVoxels;
        gj["memory_bytes"] = g.memoryBytes;
        gj["voxel_size"] = g.voxelSize;
        gj["tree_read"] = g.treeRead;
        gj["index_bbox"] = {{g.bboxMin[0], g.bboxMin[1], g.bboxMin[2]},
                            {g.bboxMax[0], g.bboxMax[1], g.bboxMax[2]}};
        j["grids"].push_back(gj);
    }
    j["is_vdb_bake_cache"] = r.isCache;
    if (r.isCache) {
        nlohmann::ordered_json c;
        c["voxels"] = r.voxels;
        c["clusters"] = r.clusters;
        nlohmann::ordered_json h = nlohmann::ordered_json::object();
        for (const auto& [n, count] : r.clusterHistogram) h[std::to_string(n)] = count;
        c["cluster_histogram"] = h;
        c["memory_bytes"] = r.cacheMemoryBytes;
        j["cache"] = c;
    }
    return dumpJsonText(j);
}

}  // namespace vdb_bake
