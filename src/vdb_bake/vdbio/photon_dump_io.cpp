#include "vdb_bake/vdbio/photon_dump_io.h"

#include <cinttypes>
#include <cstdio>

#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/point_file.h"
#include "vdb_bake/version.h"
#include "vdb_bake/vdbio/metadata_keys.h"

namespace vdb_bake {

void savePhotonDump(const PhotonDump& dump, const PhotonDumpInfo& info, const std::string& path,
                    const Interrupter* interrupter, OutputGroup* group) {
    const std::vector<DumpedHit> hits = dump.sorted();
    const uint64_t stride = dump.stride();
    const float scale = float(stride);
    std::vector<openvdb::Vec3f> P, N, power;
    std::vector<int32_t> bounce;
    P.reserve(hits.size());
    N.reserve(hits.size());
    power.reserve(hits.size());
    bounce.reserve(hits.size());
    for (const DumpedHit& h : hits) {
        P.push_back(h.position);
        N.push_back(h.normal);
        power.push_back(h.power * scale);
        bounce.push_back(h.bounce);
    }
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016" PRIx64, info.sceneHash);
    openvdb::MetaMap meta;
    meta.insertMeta(metaKey::kVersion, openvdb::StringMetadata(kVersion));
    meta.insertMeta("content", openvdb::StringMetadata("photon dump of an octree bake"));
    meta.insertMeta(metaKey::kSceneFile, openvdb::StringMetadata(info.sceneFile));
    meta.insertMeta(metaKey::kSceneHash, openvdb::StringMetadata(hash));
    meta.insertMeta(metaKey::kMetersPerUnit, openvdb::DoubleMetadata(info.metersPerUnit));
    meta.insertMeta(metaKey::kPhotons, openvdb::Int64Metadata(int64_t(info.photons)));
    meta.insertMeta(metaKey::kSeed, openvdb::Int64Metadata(int64_t(info.seed)));
    meta.insertMeta(metaKey::kMaxDepth, openvdb::Int32Metadata(info.maxDepth));
    meta.insertMeta(metaKey::kRadius, openvdb::DoubleMetadata(info.radius));
    meta.insertMeta("kernel_h", openvdb::DoubleMetadata(info.kernelH));
    meta.insertMeta("dump_limit", openvdb::Int64Metadata(int64_t(dump.limit())));
    meta.insertMeta("dump_total_hits", openvdb::Int64Metadata(int64_t(dump.totalHits())));
    meta.insertMeta("dump_points", openvdb::Int64Metadata(int64_t(hits.size())));
    meta.insertMeta("dump_dropped",
                    openvdb::Int64Metadata(int64_t(dump.totalHits() - hits.size())));
    meta.insertMeta("dump_stride", openvdb::Int64Metadata(int64_t(stride)));
    meta.insertMeta("dump_power_scale", openvdb::DoubleMetadata(double(stride)));
    meta.insertMeta("dump_truncated", openvdb::BoolMetadata(dump.truncated()));
    meta.insertMeta("dump_sampling", openvdb::StringMetadata(
                                         "whole photon paths of every dump_stride-th photon by "
                                         "index (stride: the smallest power of two whose hits fit "
                                         "dump_limit); power already multiplied by "
                                         "dump_power_scale, so sums over the points estimate sums "
                                         "over all dump_total_hits hits without bias"));
    meta.insertMeta("units", openvdb::StringMetadata(
                                 "P: world units (meters_per_unit metres each); N: unit normal on "
                                 "the side the photon arrived from; power: W; bounce: 0 = first "
                                 "hit after leaving the light"));
    meta.insertMeta("command_line", openvdb::StringMetadata(info.commandLine));
    PointAttributes attrs;
    attrs.vec3 = {{"N", &N}, {"power", &power}};
    attrs.int32 = {{"bounce", &bounce}};
    writePointFile(path, "photons", P, attrs, meta, interrupter, group);
}

}  // namespace vdb_bake
