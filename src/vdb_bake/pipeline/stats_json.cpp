#include "vdb_bake/pipeline/stats_json.h"

#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "vdb_bake/inspect/json_text.h"

namespace vdb_bake {

namespace {
// Every string made UTF-8 (a Latin-1 scene file name would make nlohmann's dump throw after
// the work is done): read as Latin-1 where it is not UTF-8, as `inspect --json` does.
std::string dump(const nlohmann::ordered_json& j) {
    return dumpJsonText(j);
}
}  // namespace

namespace {
// What every job's stats hold of the machine (pipeline/job.h ResourceStats), one way for all.
void resources(nlohmann::ordered_json& st, const ResourceStats& s) {
    st["threads"] = s.threads;
    st["peak_rss_bytes"] = s.peakRssBytes;
    st["memory_estimate_bytes"] = s.memoryEstimateBytes;
    st["memory_limit_bytes"] = s.memoryLimitBytes;
}
}  // namespace

std::string statsJson(const VoxelizeJobStats& s) {
    nlohmann::ordered_json st;
    st["scene"] = s.scene;
    st["output"] = s.output;
    st["triangles"] = s.triangles;
    st["degenerate_skipped"] = s.degenerateSkipped;
    st["exact_tests"] = s.voxelize.candidates;
    st["voxel_touches"] = s.voxelize.touches;
    st["voxels"] = s.voxelize.voxels;
    st["clusters"] = s.voxelize.clusters;
    st["voxel_size"] = s.voxelSize;
    st["resolution"] = s.resolution;
    st["mip_levels"] = s.mipLevels;
    resources(st, s);
    st["cache_memory_bytes"] = s.cacheMemoryBytes;
    st["file_bytes"] = s.fileBytes;
    st["seconds"] = {{"load", s.seconds.load},
                     {"voxelize", s.seconds.voxelize},
                     {"mip", s.seconds.mip},
                     {"write", s.seconds.write},
                     {"total", s.seconds.total}};
    return dump(st);
}

std::string statsJson(const BakeJobStats& s) {
    nlohmann::ordered_json st;
    st["scene"] = s.scene;
    st["output"] = s.output;
    if (isPhotonMap(s.backend)) {
        st["cache_backend"] = cacheBackendName(s.backend);
        st["photons_emitted"] = s.photonsEmitted;
        st["photons_stored"] = s.photonsStored;
        st["points_written"] = s.pointsWritten;
        st["photons_per_second"] = s.photonsPerSecond();
        st["knn"] = s.knn;
        st["max_radius"] = s.maxRadius;
        st["seed"] = s.seed;
        st["max_depth"] = s.maxDepth;
        resources(st, s);
        st["map_memory_bytes"] = s.mapMemoryBytes;
        st["seconds"] = {{"load", s.seconds.load},
                         {"bvh", s.seconds.bvh},
                         {"trace", s.seconds.trace},
                         {"build", s.seconds.build},
                         {"precompute", s.seconds.precompute},
                         {"write", s.seconds.write},
                         {"total", s.seconds.total}};
        return dump(st);
    }
    st["photons_emitted"] = s.photons.emitted;
    st["hits_splatted"] = s.photons.hits;
    st["hits_without_receiver"] = s.photons.lostHits;
    st["cluster_updates"] = s.photons.receivers;
    st["visibility_rays"] = s.photons.visibilityTests;
    st["occluded_receivers"] = s.photons.occludedReceivers;
    st["splat_threads"] = s.photons.splatThreads;
    st["accumulator"] = s.photons.sharedAccumulator ? "shared" : "per-thread";
    st["photons_per_second"] = s.photonsPerSecond();
    st["triangles"] = s.triangles;
    st["voxels"] = s.voxels;
    st["clusters"] = s.clusters;
    st["voxel_size"] = s.voxelSize;
    st["radius"] = s.radius;
    st["kernel_h"] = s.kernelH;
    st["seed"] = s.seed;
    st["max_depth"] = s.maxDepth;
    st["cache_backend"] = "octree";
    st["mip_levels"] = s.mipLevels;
    resources(st, s);
    st["cache_memory_bytes"] = s.cacheMemoryBytes;
    st["seconds"] = {{"load", s.seconds.load},  {"voxelize", s.seconds.voxelize},
                     {"bvh", s.seconds.bvh},    {"trace_splat", s.seconds.trace},
                     {"mip", s.seconds.mip},    {"write", s.seconds.write},
                     {"total", s.seconds.total}};
    if (s.targetError > 0.0) {
        nlohmann::ordered_json rounds = nlohmann::ordered_json::array();
        for (const PhotonRound& r : s.rounds)
            rounds.push_back({{"photons", r.photons},
                              {"error_estimate", r.errorEstimate < 0.0
                                                     ? nlohmann::ordered_json(nullptr)
                                                     : nlohmann::ordered_json(r.errorEstimate)},
                              {"seconds", r.seconds}});
        st["target_error"] = {{"target", s.targetError},
                              {"converged", s.converged},
                              {"photons", s.photons.emitted},
                              {"rounds", rounds}};
    }
    if (!s.shard.empty())
        st["shard"] = {{"file", s.shard},
                       {"first", s.shardFirst},
                       {"last", s.shardLast},
                       {"file_bytes", s.shardBytes}};
    if (s.dumped)
        st["photon_dump"] = {{"file", s.dump.file},
                             {"limit", s.dump.limit},
                             {"points", s.dump.points},
                             {"total_hits", s.dump.totalHits},
                             {"dropped", s.dump.totalHits - s.dump.points},
                             {"stride", s.dump.stride},
                             {"truncated", s.dump.truncated}};
    return dump(st);
}

std::string statsJson(const MergeJobStats& s) {
    nlohmann::ordered_json st;
    st["output"] = s.output;
    st["partial"] = s.partial;
    st["scene"] = s.scene;
    st["shards"] = s.shards;
    st["photons"] = s.photons;
    st["photons_merged"] = s.photonsMerged;
    nlohmann::ordered_json ranges = nlohmann::ordered_json::array();
    for (const PhotonRange& r : s.ranges) ranges.push_back({r.first, r.last});
    st["photon_ranges"] = ranges;
    st["shard_bytes"] = s.shardBytes;
    st["file_bytes"] = s.fileBytes;
    st["voxels"] = s.voxels;
    st["clusters"] = s.clusters;
    st["mip_levels"] = s.mipLevels;
    resources(st, s);
    st["seconds"] = {{"load", s.seconds.load},     {"voxelize", s.seconds.voxelize},
                     {"read_add", s.seconds.read}, {"mip", s.seconds.mip},
                     {"write", s.seconds.write},   {"total", s.seconds.total}};
    return dump(st);
}

std::string statsJson(const ExportJobStats& s) {
    nlohmann::ordered_json st;
    static const char* const kFormat[] = {"glb", "nvdb", "usda"};
    st["format"] = kFormat[int(s.format)];
    st["bake"] = s.bake;
    st["scene"] = s.scene;
    st["output"] = s.output;
    st["file_bytes"] = s.bytes;
    if (s.format != ExportFormat::NanoVdb) {
        // The shortest decimal that reads back as the float (0.05, not 0.05000000074505806).
        char tolerance[32];
        for (int digits = 6; digits <= 9; ++digits) {
            std::snprintf(tolerance, sizeof tolerance, "%.*g", digits, double(s.tolerance));
            if (std::strtof(tolerance, nullptr) == s.tolerance) break;
        }
        st["tolerance"] = std::stod(tolerance);
        st["max_triangles"] = s.maxTriangles;
        st["refine"] = s.refine;
        st["filter"] = cacheFilterName(s.filter);
        st["input_triangles"] = s.light.inputTriangles;
        st["output_triangles"] = s.light.outputTriangles;
        st["refinement_rounds"] = s.light.rounds;
        st["capped"] = s.light.capped;
        st["worst_error"] = s.light.worstError;
        st["back_side_triangles"] = s.light.backSideTriangles;
        st["lookups"] = s.light.lookups;
    }
    if (s.format == ExportFormat::Glb) {
        st["lightmap"] = s.lightmaps;
        st["lightmap_size"] = s.lightmapSize;
    }
    if (s.format == ExportFormat::Glb)
        st["gltf"] = {{"primitives", s.gltf.primitives},
                      {"vertices", s.gltf.vertices},
                      {"textures", s.gltf.textures},
                      {"light_scale", s.gltf.lightScale},
                      {"clipped_corners", s.gltf.clipped},
                      {"lightmaps",
                       {{"objects", s.lightmap.objects},
                        {"triangles", s.lightmap.triangles},
                        {"texels", s.lightmap.texels},
                        {"chart_texels", s.lightmap.chartTexels},
                        {"padding_texels", s.lightmap.paddingTexels},
                        {"overlapped_texels", s.lightmap.overlappedTexels},
                        {"largest_size", s.lightmap.largestSize},
                        {"size_capped", s.lightmap.sizeCapped},
                        {"clipped_texels", s.gltf.clippedTexels},
                        {"lookups", s.lightmap.lookups}}}};
    if (s.format == ExportFormat::Usda)
        st["usd"] = {{"points", s.usd.points},       {"triangles", s.usd.triangles},
                     {"materials", s.usd.materials}, {"subsets", s.usd.subsets},
                     {"textures", s.usd.textures},   {"fields", s.usd.fields}};
    if (s.format == ExportFormat::NanoVdb)
        st["nanovdb"] = {{"grids", s.nanovdb.grids},
                         {"layers", s.nanovdb.layers},
                         {"split_groups", s.nanovdb.splitGroups},
                         {"voxels", s.nanovdb.voxels}};
    resources(st, s);
    st["seconds"] = {{"load", s.loadSeconds},
                     {"light", s.lightSeconds},
                     {"write", s.writeSeconds},
                     {"total", s.totalSeconds}};
    return dump(st);
}

std::string statsJson(const RenderJobStats& s) {
    const RenderStats& rs = s.render;
    nlohmann::ordered_json st;
    st["scene"] = s.scene;
    st["mode"] = renderModeName(s.mode);
    st["cache_backend"] = cacheBackendName(s.backend);
    st["camera"] = s.camera;
    st["width"] = s.width;
    st["height"] = s.height;
    st["spp"] = s.spp;
    st["shade_spp"] = s.shadeSpp;
    st["gather_rays"] = s.gatherRays;
    st["filter"] = cacheFilterName(s.filter);
    st["mip_levels"] = s.mipLevels;
    st["mip_bias"] = s.mipBias;
    st["mip_level_mean"] =
        rs.mipLevelMean();  // mean level read by --filter mip lookups (0 otherwise)
    st["rays"] = {{"primary", rs.primaryRays},
                  {"shadow", rs.shadowRays},
                  {"gather", rs.gatherRays},
                  {"path", rs.pathRays},
                  {"total", rs.rays()}};
    st["rays_per_second"] = s.raysPerSecond();
    st["cache_queries"] = rs.cacheQueries;
    st["cache_query_seconds"] = rs.cacheQuerySeconds;  // summed over threads
    resources(st, s);
    st["cache_query_share"] = s.cacheQueryShare();
    st["seconds"] = {{"load", s.seconds.load},
                     {"cache", s.seconds.cache},
                     {"render", s.seconds.render},
                     {"write", s.seconds.write},
                     {"total", s.seconds.total}};
    return dump(st);
}

}  // namespace vdb_bake
