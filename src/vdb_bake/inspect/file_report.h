// `vdb_bake inspect`: a report on any .vdb file, with extra figures for vdb_bake caches.
//
// Reads every grid of the file (not only vdb_bake's), so it also describes a file that is not a
// cache. Output is plain text or JSON with the same content.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace vdb_bake {

struct GridReport {
    std::string name, valueType, gridClass;
    uint64_t activeVoxels = 0;
    uint64_t memoryBytes = 0;
    int bboxMin[3] = {0, 0, 0}, bboxMax[3] = {0, 0, 0};  ///< index space, active voxels
    double voxelSize = 0.0;                              ///< world units
    /// False for a tree the VDB check does not walk (see vdb_file_check.h: another tree type,
    /// or a point grid without a matching vdb_bake checksum): its metadata and transform were
    /// read, its tree not; voxels, memory and bbox come from the grid's statistics metadata
    /// (zero when the file has none).
    bool treeRead = true;
};

struct FileReport {
    std::string path;
    std::map<std::string, std::string> metadata;  ///< file metadata, values as strings
    std::vector<GridReport> grids;
    bool isCache = false;  ///< has vdb_bake metadata and a cluster_count grid
    uint64_t voxels = 0, clusters = 0;
    std::map<int, uint64_t> clusterHistogram;  ///< clusters per voxel -> number of voxels
    uint64_t cacheMemoryBytes = 0;             ///< in-memory OctreeCache size after loading
    /// A photon shard (vdbio/shard_file.h) instead of a VDB file: its header as JSON, the file
    /// size, and that every chunk of sums was read and matched its hash.
    bool isShard = false;
    std::string shardHeader;
    uint64_t fileBytes = 0;
};

/// Throws InputError when the file cannot be read as VDB or as a photon shard (a shard's sums
/// are read whole, so a corrupt or truncated one is an error).
FileReport inspectFile(const std::string& path);
std::string formatReportText(const FileReport& r);
std::string formatReportJson(const FileReport& r);

}  // namespace vdb_bake
