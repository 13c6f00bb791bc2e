#include "vdb_bake/vdbio/photon_map_io.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/point_file.h"
#include "vdb_bake/version.h"
#include "vdb_bake/vdbio/metadata_keys.h"

namespace vdb_bake {

namespace {

namespace pts = openvdb::points;

const char* pointGridName(CacheBackend backend) {
    return backend == CacheBackend::KdTree1nn ? "irradiance_points" : "photons";
}
const char* valueAttrName(CacheBackend backend) {
    return backend == CacheBackend::KdTree1nn ? "irradiance" : "power";
}

struct OpenedFile {
    openvdb::MetaMap::Ptr meta;
    openvdb::GridPtrVecPtr grids;
};

OpenedFile openVdb(const std::string& path, bool readGrids) {
    CheckedVdbFile file(path);
    OpenedFile f;
    const std::vector<VdbGridEntry>& entries = file.entries();
    for (const VdbGridEntry& g : entries)
        if (readGrids && g.tree == VdbTreeCheck::NotWalked) {
            if (g.type.find("ptdataidx") != std::string::npos)
                throw InputError(
                    path + ": point grid '" + conciseMessage(g.name, 60) + "' holds " +
                    g.unchecked +
                    ", which vdb_bake does not read (it reads the point files it writes)");
            throw InputError(path + ": grid '" + conciseMessage(g.name, 60) + "' has type " +
                             conciseMessage(g.type, 60) +
                             ", which a vdb_bake photon map does not hold");
        }
    f.meta = file.metadataPtr();
    if (readGrids) {
        const auto stored = f.meta->getMetadata<openvdb::StringMetadata>(kPointsChecksumMeta);
        const std::string why = pointGridsUnvouched(path, entries, stored ? stored->value() : "");
        if (!why.empty()) throw InputError(path + ": " + why);
        f.grids = file.grids();
    }
    return f;
}

}  // namespace

namespace {

// The file's `cache_backend` metadata as a backend; InputError naming the file for others.
CacheBackend backendMeta(const std::string& path, const openvdb::MetaMap& meta) {
    const std::string name = requireMeta<std::string>(path, meta, metaKey::kCacheBackend);
    for (const auto& b : kCacheBackendNames)
        if (name == b.name) return b.value;
    throw InputError(path + ": metadata 'cache_backend' = '" + name + "' is not a known backend");
}

}  // namespace

CacheBackend cacheBackendOfFile(const std::string& path) {
    const OpenedFile f = openVdb(path, false);
    if (!(*f.meta)["vdb_bake_version"])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
    if (!(*f.meta)["cache_backend"]) return CacheBackend::Octree;
    return backendMeta(path, *f.meta);
}

void savePhotonMap(const PhotonMapFile& file, const std::string& path,
                   const Interrupter* interrupter, OutputGroup* group) {
    initOpenVdb();
    const PhotonMapInfo& in = file.info;
    VDB_BAKE_CHECK(isPhotonMap(in.backend), "photon map backend");
    std::vector<openvdb::Vec3f> P, N, V;
    P.reserve(file.points.size());
    N.reserve(file.points.size());
    V.reserve(file.points.size());
    for (const StoredPhoton& s : file.points) {
        P.push_back(s.position);
        N.push_back(s.normal);
        V.push_back(s.power);
    }
    const char* valueName = valueAttrName(in.backend);

    openvdb::MetaMap meta;
    meta.insertMeta(metaKey::kVersion, openvdb::StringMetadata(in.version));
    meta.insertMeta(metaKey::kCacheBackend, openvdb::StringMetadata(cacheBackendName(in.backend)));
    meta.insertMeta(metaKey::kSceneFile, openvdb::StringMetadata(in.sceneFile));
    meta.insertMeta(metaKey::kSceneHash, openvdb::StringMetadata(hashHex(in.sceneHash)));
    meta.insertMeta(metaKey::kMetersPerUnit, openvdb::DoubleMetadata(in.metersPerUnit));
    meta.insertMeta(metaKey::kPhotons, openvdb::Int64Metadata(int64_t(in.photons)));
    meta.insertMeta(metaKey::kStoredPoints, openvdb::Int64Metadata(int64_t(file.points.size())));
    meta.insertMeta(metaKey::kKnn, openvdb::Int32Metadata(in.knn));
    meta.insertMeta("max_radius", openvdb::DoubleMetadata(in.maxRadius));
    meta.insertMeta("precompute_stride", openvdb::Int32Metadata(in.precomputeStride));
    meta.insertMeta(metaKey::kSeed, openvdb::Int64Metadata(int64_t(in.seed)));
    meta.insertMeta(metaKey::kMaxDepth, openvdb::Int32Metadata(in.maxDepth));
    meta.insertMeta(
        "units", openvdb::StringMetadata(in.backend == CacheBackend::KdTree1nn
                                             ? "P: world units; irradiance: W/m^2"
                                             : "P: world units; power: W per stored photon hit"));

    PointAttributes attrs;
    attrs.vec3 = {{"N", &N}, {valueName, &V}};
    writePointFile(path, pointGridName(in.backend), P, attrs, meta, interrupter, group);
}

PhotonMapFile loadPhotonMap(const std::string& path) {
    const OpenedFile f = openVdb(path, true);
    if (!(*f.meta)["vdb_bake_version"])
        throw InputError(path + ": not a vdb_bake cache (no 'vdb_bake_version' metadata)");
    if (!(*f.meta)["cache_backend"])
        throw InputError(path +
                         ": not a photon-map bake (no 'cache_backend' metadata; an octree cache?)");
    PhotonMapFile out;
    PhotonMapInfo& info = out.info;
    info.version = requireMeta<std::string>(path, *f.meta, metaKey::kVersion);
    info.backend = backendMeta(path, *f.meta);
    if (!isPhotonMap(info.backend))
        throw InputError(path + ": metadata 'cache_backend' = '" + cacheBackendName(info.backend) +
                         "' is not a photon-map backend");
    info.sceneFile = requireMeta<std::string>(path, *f.meta, metaKey::kSceneFile);
    info.sceneHash = requireHashMeta(path, *f.meta, metaKey::kSceneHash);
    info.metersPerUnit = requireMeta<double>(path, *f.meta, metaKey::kMetersPerUnit);
    info.photons = uint64_t(requireMeta<int64_t>(path, *f.meta, metaKey::kPhotons));
    info.knn = requireMeta<int32_t>(path, *f.meta, metaKey::kKnn);
    info.maxRadius = requireMeta<double>(path, *f.meta, "max_radius");
    info.precomputeStride = requireMeta<int32_t>(path, *f.meta, "precompute_stride");
    info.seed = uint64_t(requireMeta<int64_t>(path, *f.meta, metaKey::kSeed));
    info.maxDepth = requireMeta<int32_t>(path, *f.meta, metaKey::kMaxDepth);
    const int64_t stored = requireMeta<int64_t>(path, *f.meta, metaKey::kStoredPoints);
    if (!(info.metersPerUnit > 0.0) || !(info.maxRadius > 0.0) || info.knn < 1 || stored < 0)
        throw InputError(
            path + ": metadata out of range (meters_per_unit, max_radius, knn or stored_points)");

    const std::string gridName = pointGridName(info.backend);
    pts::PointDataGrid::Ptr grid;
    for (const auto& g : *f.grids)
        if (g->getName() == gridName) {
            grid = openvdb::gridPtrCast<pts::PointDataGrid>(g);
            if (!grid)
                throw InputError(path + ": grid '" + gridName + "' has type " + g->type() +
                                 ", expected a PointDataGrid");
        }
    if (!grid) throw InputError(path + ": grid '" + gridName + "' is missing");
    const std::string valueName = valueAttrName(info.backend);
    const auto& xf = grid->transform();
    out.points.reserve(size_t(stored));
    try {
        for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
            for (const std::string& name : {std::string("P"), std::string("N"), valueName})
                if (leaf->attributeSet().find(name) == pts::AttributeSet::INVALID_POS)
                    throw InputError(path + ": grid '" + gridName + "' has no attribute '" + name +
                                     "'");
            pts::AttributeHandle<openvdb::Vec3f> hP(leaf->constAttributeArray("P"));
            pts::AttributeHandle<openvdb::Vec3f> hN(leaf->constAttributeArray("N"));
            pts::AttributeHandle<openvdb::Vec3f> hV(leaf->constAttributeArray(valueName));
            for (auto idx = leaf->beginIndexOn(); idx; ++idx) {
                const openvdb::Vec3d ijk = idx.getCoord().asVec3d() + openvdb::Vec3d(hP.get(*idx));
                StoredPhoton s;
                s.position = openvdb::Vec3f(xf.indexToWorld(ijk));
                s.normal = hN.get(*idx);
                s.power = hV.get(*idx);
                if (!std::isfinite(s.position.x()) || !std::isfinite(s.position.y()) ||
                    !std::isfinite(s.position.z()) || !std::isfinite(s.power.x()) ||
                    !std::isfinite(s.power.y()) || !std::isfinite(s.power.z()))
                    throw InputError(path + ": point with a non-finite position or value");
                out.points.push_back(s);
            }
        }
    } catch (const openvdb::Exception& e) {
        throw InputError(path + ": attribute of grid '" + gridName + "' has the wrong type (" +
                         conciseMessage(e.what()) + ")");
    }
    if (int64_t(out.points.size()) != stored)
        throw InputError(path + ": grid '" + gridName + "' holds " +
                         std::to_string(out.points.size()) +
                         " points, metadata 'stored_points' says " + std::to_string(stored));
    return out;
}

PhotonMapBake photonMapFromFile(PhotonMapFile file, int k, double metersPerUnit) {
    validateKnn(k);
    const auto t = std::chrono::steady_clock::now();
    PhotonMapBake map;
    map.backend = file.info.backend;
    map.maxRadius = file.info.maxRadius;
    map.storedPhotons = file.points.size();
    if (map.backend == CacheBackend::KdTree1nn) {
        map.nn = std::make_unique<PrecomputedIrradianceMap>(std::move(file.points));
        map.peakMapBytes = map.nn->memoryBytes();
    } else {
        map.knn = std::make_unique<KnnPhotonMap>(std::move(file.points), k, file.info.maxRadius,
                                                 metersPerUnit);
        map.peakMapBytes = map.knn->memoryBytes();
    }
    map.buildSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    return map;
}

}  // namespace vdb_bake
