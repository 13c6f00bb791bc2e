#include "vdb_bake/pipeline/memory_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <glm/geometric.hpp>
#include <openvdb/io/File.h>

#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/cache.h"
#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {

namespace {

std::string count(uint64_t n) {
    char buf[32];
    if (n >= 1000000) std::snprintf(buf, sizeof buf, "%.1fM", double(n) / 1e6);
    else if (n >= 1000) std::snprintf(buf, sizeof buf, "%.0fk", double(n) / 1e3);
    else std::snprintf(buf, sizeof buf, "%llu", (unsigned long long)n);
    return buf;
}

// In-memory cache built by loadCache: index tree + cluster + query record.
constexpr uint64_t kCacheBytesPerVoxel = 40;
constexpr uint64_t kCacheBytesPerCluster = sizeof(Cluster) + sizeof(QueryRecord);
// MIP levels, fitted to the Cornell box (1e6 photons): resolution 256 with 7 levels adds
// 137,663 voxels (the 1/4-per-level count predicts 138,963) with 1.03 clusters each and 145 MiB
// of peak RSS; resolution 128 with 6 levels adds 33,718 voxels and 81 MiB. Level voxels cost
// level 0's rate; each level adds ~10 MiB on its own (its huge-page tables, the trees and file
// grids of its saveCache pass, allocator arenas of the parallel merge).
constexpr double kMipClustersPerVoxel = 1.05;
constexpr double kMipBytesPerLevel = 10.0 * 1048576.0;
// Measured: the compressed Cornell cache file expands ~16x when its grids are read.
constexpr uint64_t kFileExpansion = 16;

}  // namespace

std::string MemoryEstimate::describe() const {
    return "~" + count(voxels) + " voxels, ~" + count(clusters) + " clusters: " + formatBytes(bytes);
}

MemoryEstimate estimateBakeMemory(const Scene& scene, const VoxelizeOptions& options, int mipLevels) {
    const Bounds b = scene.bounds();
    const GridSpec grid = chooseGrid(b, options, scene.sourcePath);
    const double s = grid.voxelSize;
    double crossings = 0.0;
    for (size_t t = 0; t < scene.triangleCount(); ++t) {
        const glm::dvec3 n2 = scene.geometricNormal(t);  // length = 2 * area
        crossings += 0.5 * (std::abs(n2.x) + std::abs(n2.y) + std::abs(n2.z)) / (s * s) + 1.0;
    }
    const glm::dvec3 e = b.extent();
    const double boxVoxels = (std::floor(e.x / s) + 2) * (std::floor(e.y / s) + 2) * (std::floor(e.z / s) + 2);
    MemoryEstimate m;
    const double v = std::min(crossings, boxVoxels);
    m.voxels = v > 1e18 ? uint64_t(1e18) : uint64_t(std::ceil(v));
    m.clusters = m.voxels + m.voxels / 20;  // a few voxels on edges and corners hold two or more
    // MIP levels: a surface crosses ~1/4 as many voxels per level up (~1/3 of level 0 for all
    // levels), with about as many clusters per voxel.
    double mipVoxels = 0.0;
    for (int l = 1; l <= mipLevels; ++l) mipVoxels += std::max(1.0, v / std::pow(4.0, l));
    const double mipClusters = mipVoxels * kMipClustersPerVoxel;
    const double bytes = double(m.voxels) * kPeakBytesPerVoxel + double(m.clusters) * kPeakBytesPerCluster +
                         mipVoxels * kPeakBytesPerVoxel + mipClusters * kPeakBytesPerCluster +
                         double(mipLevels) * kMipBytesPerLevel +
                         double(scene.triangleCount()) * kBytesPerTriangle;
    m.voxels += uint64_t(mipVoxels);
    m.clusters += uint64_t(mipClusters);
    m.bytes = bytes > 1e18 ? uint64_t(1e18) : uint64_t(bytes);
    return m;
}

MemoryEstimate estimateCacheLoadMemory(const std::string& path) {
    initOpenVdb();
    MemoryEstimate m;
    std::error_code ec;
    const auto fileSize = std::filesystem::file_size(path, ec);
    if (ec) return m;
    try {
        CheckedVdbFile file(path);
        const openvdb::GridPtrVecPtr grids = file.gridMetadata();
        uint64_t gridBytes = 0;
        bool complete = true;
        for (const auto& g : *grids) {
            auto mem = g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
            auto vox = g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
            if (!mem || !vox) {
                complete = false;
                continue;
            }
            gridBytes += uint64_t(std::max<int64_t>(mem->value(), 0));
            const std::string& name = g->getName();
            if (name.rfind("cluster_count", 0) == 0)  // level 0 and the MIP levels
                m.voxels += uint64_t(std::max<int64_t>(vox->value(), 0));
            if (name.rfind("normal", 0) == 0) m.clusters += uint64_t(std::max<int64_t>(vox->value(), 0));
        }
        if (!complete) gridBytes = std::max<uint64_t>(gridBytes, uint64_t(fileSize) * kFileExpansion);
        m.bytes = gridBytes + m.voxels * kCacheBytesPerVoxel + m.clusters * kCacheBytesPerCluster;
    } catch (const std::exception&) {
        m.bytes = 0;  // not a readable VDB: loadCache reports it
    }
    return m;
}

double meanPhotonHits(const Scene& scene, int maxDepth) {
    double area = 0.0, q = 0.0;
    for (size_t i = 0; i < scene.triangleCount(); ++i) {
        const double ai = 0.5 * glm::length(scene.geometricNormal(i));
        const glm::vec3& al = scene.materials[scene.triangleMaterial[i]].albedo;
        area += ai;
        q += ai * double(std::max(al.x, std::max(al.y, al.z)));
    }
    const double mean = area > 0 ? q / area : 0.0;
    return std::min(double(maxDepth), 1.0 / std::max(1.0 - mean, 1e-3));
}

double expectedPhotonHits(const Scene& scene, uint64_t photons, int maxDepth) {
    return double(photons) * meanPhotonHits(scene, maxDepth);
}

uint64_t photonMapBakeBytes(double hits) {
    return uint64_t(hits * double(sizeof(StoredPhoton) * 4 + 16));
}

uint64_t photonMapRenderBytes(double hits) {
    return uint64_t(hits * double(sizeof(StoredPhoton) * 2 + 16));
}

uint64_t photonMapLoadBytes(const std::string& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    return ec ? 0 : uint64_t(size) * 2;
}

uint64_t photonDumpBytes(uint64_t limit) { return limit * (2 * sizeof(DumpedHit) + 40 + 40); }

uint64_t imageBytes(int width, int height) {
    const uint64_t px = uint64_t(width) * uint64_t(height);
    return px * 3 * (sizeof(float) + sizeof(float) + 1);
}

}  // namespace vdb_bake
