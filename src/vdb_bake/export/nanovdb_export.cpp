#include "vdb_bake/export/nanovdb_export.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "vdb_bake/util/openvdb.h"
#include <nanovdb/util/GridChecksum.h>
#include <nanovdb/util/IO.h>
#include <nanovdb/util/OpenToNanoVDB.h>

#include "vdb_bake/cache/normal_cluster.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/export/nanovdb_lookup.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/metadata_keys.h"
#include "vdb_bake/vdbio/vdb_file.h"

namespace vdb_bake {

namespace {

using Handle = nanovdb::GridHandle<nanovdb::HostBuffer>;

// One array of blind data to append to a grid.
struct Blind {
    const char* name;
    nanovdb::GridType type;  // of an element; Unknown for a struct
    uint64_t count;          // elements
    std::vector<uint8_t> bytes;
};

template <typename T>
Blind blindArray(const char* name, nanovdb::GridType type, const std::vector<T>& v) {
    Blind b{name, type, v.size(), {}};
    b.bytes.resize(v.size() * sizeof(T));
    if (!v.empty()) std::memcpy(b.bytes.data(), v.data(), b.bytes.size());
    return b;
}

uint64_t align32(uint64_t n) {
    return (n + NANOVDB_DATA_ALIGNMENT - 1) / NANOVDB_DATA_ALIGNMENT * NANOVDB_DATA_ALIGNMENT;
}

// The grid of @p h with its map set to the cache's placement exactly as CacheQuery reads it
// (float origin and float 1/voxel; OpenToNanoVDB inverts the 4x4 matrix, which need not give
// the same float), @p blinds appended after its nodes, and its checksum recomputed.
template <typename T>
Handle finishGrid(Handle h, const OctreeCache& cache, std::vector<Blind> blinds) {
    nanovdb::NanoGrid<T>* grid = h.grid<T>();
    VDB_BAKE_CHECK(grid && grid->blindDataCount() == 0, "a fresh NanoVDB grid");
    const openvdb::Vec3d origin = cache.transform().indexToWorld(openvdb::Vec3d(0.0));
    auto* data = reinterpret_cast<nanovdb::GridData*>(grid);
    data->mMap.set(cache.voxelSize(), nanovdb::Vec3d(origin[0], origin[1], origin[2]), 1.0);
    // The floats CacheQuery's constructor computes (query.cpp).
    const openvdb::Vec3f originF(origin);
    const float invS = float(1.0 / cache.voxelSize());
    for (int a = 0; a < 3; ++a)
        VDB_BAKE_CHECK(data->mMap.mVecF[a] == originF[a] && data->mMap.mInvMatF[4 * a] == invS,
                       "NanoVDB map equals the query's placement");
    if (!blinds.empty()) {
        const uint64_t gridSize = grid->gridSize();
        uint64_t size = gridSize + blinds.size() * sizeof(nanovdb::GridBlindMetaData);
        std::vector<uint64_t> at;
        for (const Blind& b : blinds) {
            at.push_back(size);
            size += align32(b.bytes.size());
        }
        nanovdb::HostBuffer buffer = nanovdb::HostBuffer::create(size);
        std::memset(buffer.data(), 0, size);
        std::memcpy(buffer.data(), h.data(), gridSize);
        auto* d = reinterpret_cast<nanovdb::GridData*>(buffer.data());
        d->mGridSize = size;
        d->mBlindMetadataOffset = int64_t(gridSize);
        d->mBlindMetadataCount = uint32_t(blinds.size());
        for (size_t i = 0; i < blinds.size(); ++i) {
            auto* m = reinterpret_cast<nanovdb::GridBlindMetaData*>(
                buffer.data() + gridSize + i * sizeof(nanovdb::GridBlindMetaData));
            m->setBlindData(buffer.data() + at[i]);
            m->mElementCount = blinds[i].count;
            m->mFlags = 0;
            m->mSemantic = nanovdb::GridBlindDataSemantic::Unknown;
            m->mDataClass = nanovdb::GridBlindDataClass::Unknown;
            m->mDataType = blinds[i].type;
            std::strncpy(m->mName, blinds[i].name, nanovdb::GridBlindMetaData::MaxNameSize - 1);
            if (!blinds[i].bytes.empty())
                std::memcpy(buffer.data() + at[i], blinds[i].bytes.data(), blinds[i].bytes.size());
        }
        h = Handle(std::move(buffer));
        grid = h.grid<T>();
    }
    nanovdb::updateChecksum(*grid, nanovdb::ChecksumMode::Full);
    return h;
}

template <typename OpenGridT>
typename OpenGridT::Ptr makeGrid(const std::string& name, const OctreeCache& cache) {
    auto g = OpenGridT::create();
    g->setName(name);
    g->setTransform(cache.transform().copy());
    return g;
}

std::string layerGridName(const char* base, uint32_t k) {
    char name[64];
    nvdb::detail::layerName(name, base, k);
    return name;
}

}  // namespace

NanoVdbExportStats writeNanoVdb(const OctreeCache& cache, const std::string& path,
                                const NanoVdbExportOptions& options) {
    NanoVdbExportStats stats;
    const auto& cl = cache.clusters();
    if (options.clusterAlbedo && !options.displayGrids &&
        options.clusterAlbedo->size() != cl.size())
        throw InputError(path +
                         ": cannot export: " + std::to_string(options.clusterAlbedo->size()) +
                         " albedos for " + std::to_string(cl.size()) + " clusters");
    // Fail on an unwritable path before converting anything.
    checkWritable(path);

    std::vector<Handle> handles;
    try {
        // Cluster layers, in each voxel's list order (CacheQuery's match order).
        const uint32_t layers = uint32_t(cache.voxelCount() ? cache.maxClustersPerVoxel() : 0);
        auto count = makeGrid<openvdb::FloatGrid>(nvdb::clusterCountName(), cache);
        std::vector<openvdb::Vec3fGrid::Ptr> normal, front, back;
        for (uint32_t k = 0; k < layers; ++k) {
            normal.push_back(
                makeGrid<openvdb::Vec3fGrid>(layerGridName(nvdb::normalName(), k), cache));
            normal.back()->setVectorType(openvdb::VEC_COVARIANT_NORMALIZE);
            front.push_back(
                makeGrid<openvdb::Vec3fGrid>(layerGridName(nvdb::irradianceName(), k), cache));
            back.push_back(
                makeGrid<openvdb::Vec3fGrid>(layerGridName(nvdb::irradianceBackName(), k), cache));
        }
        // Split groups per voxel, in the voxels' iteration order.
        const ClusterPieces& pieces = cache.pieces();
        auto pieceIndex = makeGrid<openvdb::Int32Grid>(nvdb::piecesName(), cache);
        std::vector<nvdb::PieceGroupRecord> groups;
        std::vector<nanovdb::Vec4f> planes;
        std::vector<uint32_t> masks;
        auto cAcc = count->getAccessor();
        auto pAcc = pieceIndex->getAccessor();
        size_t visited = 0;
        for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
            if ((++visited & 0xffff) == 0) checkInterrupt(options.interrupter);
            const openvdb::Coord ijk = it.getCoord();
            const int32_t first = it.getValue();
            uint32_t k = 0;
            const size_t voxelGroups = groups.size();
            for (int32_t i = first; i != OctreeCache::kNoCluster; i = cl[size_t(i)].next, ++k) {
                const Cluster& c = cl[size_t(i)];
                normal[k]->tree().setValueOn(ijk, c.normal);
                front[k]->tree().setValueOn(ijk, c.irradiance[kFront]);
                back[k]->tree().setValueOn(ijk, c.irradiance[kBack]);
                const PieceGroup* g = pieces.empty() ? nullptr : pieces.groupOf(i);
                if (g && g->count > 1 && g->first == i) {
                    nvdb::PieceGroupRecord r{};
                    r.layer = k;
                    r.count = uint32_t(g->count);
                    r.planeBegin = uint32_t(planes.size());
                    r.planeCount = uint32_t(g->planeCount);
                    r.maskBegin = uint32_t(masks.size());
                    for (int j = 0; j < g->planeCount; ++j) {
                        const openvdb::Vec4f& q = pieces.planes[size_t(g->planeBegin + j)];
                        planes.emplace_back(q[0], q[1], q[2], q[3]);
                    }
                    for (int j = 0; j < g->count; ++j)
                        masks.push_back(pieces.masks[size_t(g->pieceBegin + j)]);
                    groups.push_back(r);
                }
            }
            cAcc.setValueOn(ijk, float(k));
            if (groups.size() > voxelGroups) {
                groups.back().last = 1;
                pAcc.setValueOn(ijk, int32_t(voxelGroups));
            }
        }
        if (options.interrupter) options.interrupter->check();

        // The query's constants, from their definitions (quantizeNormal's scale as it quantises).
        nvdb::LookupParams params{};
        params.version = nvdb::kNvdbFormat;
        params.layers = layers;
        params.matchCosine = kNormalMatchCosine;
        params.sideNudge = CacheQuery::kSideNudge;
        int16_t unit[3];
        quantizeNormal(openvdb::Vec3f(1.f, 0.f, 0.f), unit);
        params.normalScale = float(unit[0]);
        params.splitGroups = uint32_t(groups.size());
        handles.push_back(
            finishGrid<float>(nanovdb::openToNanoVDB(*count), cache,
                              {blindArray(nvdb::lookupBlindName(), nanovdb::GridType::Unknown,
                                          std::vector<nvdb::LookupParams>{params})}));
        // Each OpenVDB grid is dropped once converted: the peak is about the larger of the two
        // copies (OpenVDB, NanoVDB), not their sum.
        for (uint32_t k = 0; k < layers; ++k)
            for (auto* g : {&normal[k], &front[k], &back[k]}) {
                handles.push_back(
                    finishGrid<nanovdb::Vec3f>(nanovdb::openToNanoVDB(**g), cache, {}));
                g->reset();
            }
        handles.push_back(finishGrid<int32_t>(
            nanovdb::openToNanoVDB(*pieceIndex), cache,
            {blindArray(nvdb::groupsBlindName(), nanovdb::GridType::Unknown, groups),
             blindArray(nvdb::planesBlindName(), nanovdb::GridType::Vec4f, planes),
             blindArray(nvdb::masksBlindName(), nanovdb::GridType::UInt32, masks)}));

        // Display grids: makeDisplayGrids's rule, or the ones given.
        DisplayGrids made;
        const DisplayGrids* display = options.displayGrids;
        if (!display) {
            static const std::vector<openvdb::Vec3f> kNoAlbedo;
            made =
                makeDisplayGrids(cache, options.clusterAlbedo ? *options.clusterAlbedo : kNoAlbedo,
                                 options.gridStyle);
            display = &made;
        }
        VDB_BAKE_CHECK(display->density, "display grids hold density");
        for (const openvdb::GridBase* g :
             {static_cast<const openvdb::GridBase*>(display->density.get()),
              static_cast<const openvdb::GridBase*>(display->emission.get()),
              static_cast<const openvdb::GridBase*>(display->color.get())})
            if (g && g->transform() != cache.transform())
                throw InputError(path + ": cannot export: display grid '" + g->getName() +
                                 "' is not on the cache's transform");
        handles.push_back(finishGrid<float>(nanovdb::openToNanoVDB(*display->density), cache, {}));
        if (display->emission && display->color) {
            handles.push_back(
                finishGrid<nanovdb::Vec3f>(nanovdb::openToNanoVDB(*display->emission), cache, {}));
            handles.push_back(
                finishGrid<nanovdb::Vec3f>(nanovdb::openToNanoVDB(*display->color), cache, {}));
            stats.displayColor = true;
        }
        stats.layers = layers;
        stats.splitGroups = uint32_t(groups.size());
        stats.voxels = count->activeVoxelCount();
    } catch (const openvdb::Exception& e) {
        throw InputError(path + ": cannot export: " + e.what());
    } catch (const std::runtime_error& e) {
        if (dynamic_cast<const Error*>(&e)) throw;
        throw InputError(path + ": cannot export: " + e.what());
    }
    if (options.interrupter) options.interrupter->check();
    stats.grids = uint32_t(handles.size());

    writeOutput(path, options.interrupter, options.group, [&](AtomicOutput& out) {
        std::ofstream os(out.tempPath(), std::ios::binary | std::ios::trunc);
        if (!os) throw InputError(path + ": cannot write: cannot open the temporary file");
        try {
            nanovdb::io::writeGrids<nanovdb::HostBuffer, std::vector>(os, handles);
        } catch (const std::exception& e) {
            throw InputError(path + ": cannot write: " + e.what());
        }
        const std::streamoff end = os.tellp();
        os.close();
        if (!os || end <= 0) throw InputError(path + ": cannot write: the stream failed");
        stats.bytes = uint64_t(end);
        out.finish(stats.bytes);
    });
    return stats;
}

DisplayGrids readDisplayGrids(const std::string& vdbPath) {
    CheckedVdbFile file(vdbPath);
    DisplayGrids d;
    auto typed = [&](const std::string& name, auto* type) {
        using G = std::remove_pointer_t<decltype(type)>;
        auto g = openvdb::GridBase::grid<G>(file.grid(name));
        if (!g)
            throw InputError(vdbPath + ": grid '" + name + "' is not a " + G::gridType() + " grid");
        return g;
    };
    d.density = typed("density", static_cast<openvdb::FloatGrid*>(nullptr));
    const openvdb::MetaMap& meta = file.metadata();
    if (meta[metaKey::kEmissionGrid] && meta[metaKey::kColorGrid]) {
        d.emission = typed(requireMeta<std::string>(vdbPath, meta, metaKey::kEmissionGrid),
                           static_cast<openvdb::Vec3fGrid*>(nullptr));
        d.color = typed(requireMeta<std::string>(vdbPath, meta, metaKey::kColorGrid),
                        static_cast<openvdb::Vec3fGrid*>(nullptr));
    }
    return d;
}

}  // namespace vdb_bake
