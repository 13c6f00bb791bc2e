// The NanoVDB export (export/nanovdb_export.h) and its header-only lookup
// (export/nanovdb_lookup.h): written, read back with nanovdb::io, and the lookup compared with
// CacheQuery::lookup on 1e5 gather hits per scene (points found by rays on the Embree scene,
// with their normals, plus off-surface points), on
//  * the Cornell box at resolution 32 (blocks on the floor: split floor clusters at their feet,
//    the lamp under the ceiling), and
//  * two rooms sharing a 1 mm wall (split clusters on both sides of the wall), at resolution 32
//    where the ceiling and the z = 1 wall lie exactly on voxel faces, so the kSideNudge voxel
//    choice decides their answers.
// Tolerance: none (stated before the first run). The export stores the cache's floats unchanged
// and the lookup repeats the query's float operations in its order (no FMA: the build is
// baseline x86-64), so the answers must be bit-identical; any difference is a wrong voxel,
// cluster, side or piece. Each scene is compared twice: with the baked irradiance, and with
// every cluster's two sides set to distinct values (cluster index, side), so equal values mean
// the same cluster and side. The PNanoVDB port compiled as C (pnanovdb_lookup.c, what a GLSL or
// HLSL shader does) is held to the same. Fixed seeds. (Suite `nanovdb`, lower case, so that
// `ctest -R nanovdb` runs it with clients.nanovdb_tools.)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <nanovdb/util/GridValidator.h>
#include <nanovdb/util/IO.h>

#include "export/pnanovdb_lookup.h"
#include "test_util.h"
#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/export/nanovdb_export.h"
#include "vdb_bake/export/nanovdb_lookup.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using test::addQuad;

// Two rooms [0, 2] x [0, 1] x [0, 1] split by a 1 mm wall whose lit face is at x = 1 (a voxel
// face at resolution 32: voxel 2/31, index 15.5, as are the ceiling and the z = 1 wall), a point
// light in the lit room; floor, ceiling and the z walls run through the wall, so it splits their
// clusters (thin_walls_test).
Scene twoRooms() {
    Scene s;
    s.metersPerUnit = 1.0;
    s.materials.push_back(Material{"white", glm::vec3(0.5f), glm::vec3(0.f)});
    const float X = 2.f, r = 1.f, l = 0.999f;
    addQuad(s, {0, 0, 0}, {0, 0, 1}, {X, 0, 1}, {X, 0, 0}, 0);  // floor
    addQuad(s, {0, 1, 0}, {X, 1, 0}, {X, 1, 1}, {0, 1, 1}, 0);  // ceiling
    addQuad(s, {0, 0, 0}, {X, 0, 0}, {X, 1, 0}, {0, 1, 0}, 0);  // z = 0
    addQuad(s, {0, 0, 1}, {0, 1, 1}, {X, 1, 1}, {X, 0, 1}, 0);  // z = 1
    addQuad(s, {0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}, 0);  // x = 0
    addQuad(s, {X, 0, 0}, {X, 0, 1}, {X, 1, 1}, {X, 1, 0}, 0);  // x = 2
    addQuad(s, {l, 0, 0}, {l, 0, 1}, {l, 1, 1}, {l, 1, 0}, 0);  // the wall's dark face
    addQuad(s, {r, 0, 0}, {r, 1, 0}, {r, 1, 1}, {r, 0, 1}, 0);  // its lit face
    // A shelf in the lit room 0.002 voxels below the face between voxel rows 7 and 8: seen from
    // above, the step along n lands in the empty row 8 and the lookup falls back to row 7.
    const float y = 7.498f * (2.f / 31.f);
    addQuad(s, {1.2f, y, 0.2f}, {1.2f, y, 0.8f}, {1.8f, y, 0.8f}, {1.8f, y, 0.2f}, 0);
    s.pointLights.push_back({glm::vec3(1.5f, 0.6f, 0.5f), glm::vec3(100.f)});
    s.sourcePath = "two_rooms";
    return s;
}

struct Baked {
    OctreeCache cache;
    std::vector<openvdb::Vec3f> albedo;
};

Baked bake(const Scene& s, int resolution, uint64_t photons) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    std::vector<openvdb::Vec3f> albedo;
    OctreeCache cache = voxelize(s, vo, nullptr, &albedo);
    PhotonOptions po;
    po.photons = photons;
    po.seed = 3;
    bakePhotons(s, cache, po);
    return {std::move(cache), std::move(albedo)};
}

// A .nvdb read back with nanovdb::io, bound for the lookup; and its grids back to back in one
// buffer, as a shader gets them, bound for the PNanoVDB (C) port.
struct NanoFile {
    std::vector<nanovdb::GridHandle<nanovdb::HostBuffer>> handles;
    std::vector<const nanovdb::Vec3fGrid*> layerStorage;
    nvdb::NanoCache cache{};
    std::vector<uint64_t> bytes;  // 8-byte words; each grid's size is a multiple of 32 bytes
    VdbBakePnano pnano{};

    explicit NanoFile(const std::string& path) : handles(nanovdb::io::readGrids(path)) {
        std::vector<const void*> grids;
        for (auto& h : handles) grids.push_back(h.data());
        layerStorage.resize(3 * 64);
        const int status = nvdb::bindNanoCache(grids.data(), uint32_t(grids.size()),
                                               layerStorage.data(), 64, cache);
        EXPECT_EQ(status, nvdb::kBound) << path;
        size_t size = 0;
        for (auto& h : handles) size += h.size();
        bytes.resize(size / 8);
        size_t at = 0;
        for (auto& h : handles) {
            std::memcpy(reinterpret_cast<char*>(bytes.data()) + at, h.data(), h.size());
            at += h.size();
        }
        EXPECT_EQ(vdb_bake_pnano_bind(bytes.data(), size, &pnano), 0) << path;
    }
    template <typename T>
    const nanovdb::NanoGrid<T>* grid(const std::string& name) const {
        for (auto& h : handles)
            if (auto* g = h.grid<T>(); g && name == g->gridName()) return g;
        return nullptr;
    }
};

struct Sample {
    openvdb::Vec3f p, n;
};

// @p count gather hits: rays from random points in the scene's box in uniform directions; the
// hit point on its triangle with the geometric normal facing the ray (a gather hit), or in one
// of four either side of it (back faces, and the fallback of a point just inside a voxel face). One
// in ten samples is instead a random point in the box grown by a tenth, with a random normal (off
// the surfaces: empty voxels, fallbacks).
std::vector<Sample> gatherHits(const Scene& s, size_t count, uint64_t seed) {
    EmbreeScene rt(s);
    const Bounds b = s.bounds();
    const glm::vec3 lo(b.lo), ext(b.extent());
    Rng rng(seed, 0);
    std::vector<Sample> out;
    while (out.size() < count) {
        const glm::vec3 o = lo + glm::vec3(rng.uniform(), rng.uniform(), rng.uniform()) * ext;
        const glm::vec3 d = sampleUniformSphere(rng.uniform(), rng.uniform());
        if (rng.uniform() < 0.1f) {
            const glm::vec3 q = lo - 0.1f * ext +
                                1.2f * glm::vec3(rng.uniform(), rng.uniform(), rng.uniform()) * ext;
            out.push_back({openvdb::Vec3f(q.x, q.y, q.z), openvdb::Vec3f(d.x, d.y, d.z)});
            continue;
        }
        const Hit h = rt.intersect(o, d, 0.f);
        if (!h.valid()) continue;
        const glm::vec3 p = rt.surfacePoint(h);
        glm::vec3 n = rt.normal(h.triangle);
        if (rng.uniform() < 0.75f) {
            if (glm::dot(n, d) > 0.f) n = -n;
        } else if (rng.uniform() < 0.5f) {
            n = -n;
        }
        out.push_back({openvdb::Vec3f(p.x, p.y, p.z), openvdb::Vec3f(n.x, n.y, n.z)});
    }
    return out;
}

struct Comparison {
    size_t pnanoMismatches = 0;  // the PNanoVDB (C) port against the query
    size_t mismatches = 0, lit = 0, split = 0, fellBack = 0, matched = 0, onFace = 0;
    float maxDiff = 0.f;
    std::string firstMismatches;  // the first five, described
};

Comparison compare(const OctreeCache& cache, const nvdb::NanoCache& nano,
                   const std::vector<Sample>& samples, const VdbBakePnano* pnano = nullptr) {
    CacheQuery q(cache);
    Comparison c;
    const float invS = float(1.0 / cache.voxelSize());
    const openvdb::Vec3f origin(cache.transform().indexToWorld(openvdb::Vec3d(0.0)));
    for (const Sample& s : samples) {
        const openvdb::Vec3f e = q.lookup(s.p, s.n);
        nvdb::LookupTrace t;
        const nanovdb::Vec3f g =
            nvdb::lookupIrradiance(nano, nanovdb::Vec3f(s.p[0], s.p[1], s.p[2]),
                                   nanovdb::Vec3f(s.n[0], s.n[1], s.n[2]), &t);
        for (int k = 0; k < 3; ++k) c.maxDiff = std::max(c.maxDiff, std::abs(g[k] - e[k]));
        if (!(g[0] == e[0] && g[1] == e[1] && g[2] == e[2])) {
            if (++c.mismatches <= 5) {
                std::ostringstream m;
                m << "p " << s.p << " n " << s.n << ": query " << e << ", nvdb (" << g[0] << ", "
                  << g[1] << ", " << g[2] << ") voxel " << t.voxel[0] << " " << t.voxel[1] << " "
                  << t.voxel[2] << " layer " << t.layer << "\n";
                c.firstMismatches += m.str();
            }
        }
        if (pnano) {
            float out[3];
            vdb_bake_pnano_lookup(pnano, s.p.asPointer(), s.n.asPointer(), out);
            c.pnanoMismatches += !(out[0] == e[0] && out[1] == e[1] && out[2] == e[2]);
        }
        c.lit += e[0] > 0.f || e[1] > 0.f || e[2] > 0.f;
        c.split += t.split;
        c.fellBack += t.fellBack && t.layer >= 0;
        c.matched += t.layer >= 0;
        // Points within the nudge of a voxel face: there the step along n picks the voxel.
        for (int a = 0; a < 3; ++a) {
            const float x = (s.p[a] - origin[a]) * invS + 0.5f;
            if (t.layer >= 0 && std::abs(x - std::round(x)) < CacheQuery::kSideNudge) {
                ++c.onFace;
                break;
            }
        }
    }
    return c;
}

// Every cluster's sides set to distinct values: (index + 1, side, 0).
void tagClusters(OctreeCache& cache) {
    auto& cl = cache.clusters();
    for (size_t i = 0; i < cl.size(); ++i) {
        cl[i].irradiance[kFront] = openvdb::Vec3f(float(i + 1), 0.f, 0.f);
        cl[i].irradiance[kBack] = openvdb::Vec3f(float(i + 1), 1.f, 0.f);
    }
}

void expectSameAnswers(OctreeCache& cache, const std::vector<openvdb::Vec3f>& albedo,
                       const Scene& s, const std::string& name, size_t minSplit,
                       size_t minFallback) {
    test::TempDir dir;
    const std::vector<Sample> samples = gatherHits(s, 100000, 17);
    for (const bool tagged : {false, true}) {
        SCOPED_TRACE(name + (tagged ? ", tagged clusters" : ", baked irradiance"));
        if (tagged) tagClusters(cache);
        const std::string path = dir.path(name + (tagged ? "_tagged" : "") + ".nvdb");
        NanoVdbExportOptions o;
        o.clusterAlbedo = &albedo;
        const NanoVdbExportStats st = writeNanoVdb(cache, path, o);
        EXPECT_EQ(st.voxels, cache.voxelCount());
        EXPECT_EQ(st.layers, uint32_t(cache.maxClustersPerVoxel()));
        NanoFile f(path);
        EXPECT_EQ(f.cache.params.layers, st.layers);
        const Comparison c = compare(cache, f.cache, samples, &f.pnano);
        std::printf(
            "[nanovdb] %s%s: %zu samples, %zu mismatches (PNanoVDB C port: %zu), max "
            "|diff| %g W/m^2; %zu matched a cluster, %zu lit, %zu split, %zu fallbacks, "
            "%zu within the nudge of a face\n",
            name.c_str(), tagged ? " (tagged)" : "", samples.size(), c.mismatches,
            c.pnanoMismatches, double(c.maxDiff), c.matched, c.lit, c.split, c.fellBack, c.onFace);
        EXPECT_EQ(c.mismatches, 0u) << c.firstMismatches;
        EXPECT_EQ(c.pnanoMismatches, 0u);
        EXPECT_EQ(c.maxDiff, 0.f);
        // The comparison covers what it is meant to: lit surfaces, split clusters, face hits.
        EXPECT_GT(c.matched, samples.size() / 2);
        EXPECT_GT(c.lit, samples.size() / 4);
        EXPECT_GE(c.split, minSplit);
        EXPECT_GE(c.fellBack, minFallback);
        EXPECT_GT(c.onFace, 100u);
    }
}

TEST(nanovdb, LookupEqualsCacheQueryOnTheCornellBox) {
    const Scene s = loadScene(test::cornellScenePath());
    Baked b = bake(s, 32, 20000);
    ASSERT_FALSE(b.cache.pieces().empty());
    expectSameAnswers(b.cache, b.albedo, s, "cornell", 1000, 0);
}

TEST(nanovdb, LookupEqualsCacheQueryAcrossAThinWall) {
    const Scene s = twoRooms();
    Baked b = bake(s, 32, 20000);
    ASSERT_FALSE(b.cache.pieces().empty());
    expectSameAnswers(b.cache, b.albedo, s, "two_rooms", 5000, 100);
}

// The grids a shader reads are the cache's and makeDisplayGrids's values, on the cache's
// placement, and every grid passes NanoVDB's own validator (checksums included).
TEST(nanovdb, GridsHoldTheCacheAndDisplayValues) {
    const Scene s = twoRooms();
    Baked b = bake(s, 32, 5000);
    test::TempDir dir;
    const std::string path = dir.path("rooms.nvdb");
    NanoVdbExportOptions o;
    o.clusterAlbedo = &b.albedo;
    o.gridStyle = GridStyle::Houdini;
    const NanoVdbExportStats st = writeNanoVdb(b.cache, path, o);
    EXPECT_TRUE(st.displayColor);
    EXPECT_EQ(st.bytes, std::filesystem::file_size(path));
    NanoFile f(path);
    EXPECT_EQ(st.grids, f.handles.size());
    EXPECT_EQ(f.handles.size(), size_t(1 + 3 * st.layers + 1 + 3));
    for (auto& h : f.handles) {
        const auto* meta = h.gridMetaData();
        bool ok = false;
        if (auto* g = h.grid<float>()) ok = nanovdb::isValid(*g, true, true);
        if (auto* g = h.grid<nanovdb::Vec3f>()) ok = nanovdb::isValid(*g, true, true);
        if (auto* g = h.grid<int32_t>()) ok = nanovdb::isValid(*g, true, true);
        EXPECT_TRUE(ok) << meta->shortGridName();
        const nanovdb::Map& m = meta->map();
        EXPECT_EQ(m.mInvMatF[0], float(1.0 / b.cache.voxelSize())) << meta->shortGridName();
    }
    const DisplayGrids d = makeDisplayGrids(b.cache, b.albedo, GridStyle::Houdini);
    const auto* density = f.grid<float>("density");
    const auto* emission = f.grid<nanovdb::Vec3f>("emission");
    const auto* color = f.grid<nanovdb::Vec3f>("Cd");
    const auto* count = f.grid<float>("cluster_count");
    ASSERT_TRUE(density && emission && color && count);
    EXPECT_EQ(density->gridClass(), nanovdb::GridClass::FogVolume);
    EXPECT_EQ(density->activeVoxelCount(), b.cache.voxelCount());
    const auto& cl = b.cache.clusters();
    size_t checked = 0;
    for (auto it = b.cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        const nanovdb::Coord n(c.x(), c.y(), c.z());
        const openvdb::Vec3f e = d.emission->tree().getValue(c), a = d.color->tree().getValue(c);
        ASSERT_EQ(density->tree().getValue(n), d.density->tree().getValue(c));
        ASSERT_EQ(emission->tree().getValue(n), nanovdb::Vec3f(e[0], e[1], e[2]));
        ASSERT_EQ(color->tree().getValue(n), nanovdb::Vec3f(a[0], a[1], a[2]));
        int k = 0;
        for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cl[size_t(i)].next, ++k) {
            const openvdb::Vec3f& nn = cl[size_t(i)].normal;
            ASSERT_EQ(f.cache.layers[3 * k]->tree().getValue(n),
                      nanovdb::Vec3f(nn[0], nn[1], nn[2]));
        }
        ASSERT_EQ(count->tree().getValue(n), float(k));
        ++checked;
    }
    EXPECT_EQ(checked, b.cache.voxelCount());
}

// A cache loaded from its .vdb (loadCache: no albedo) exports the display grids of the file
// (readDisplayGrids), and a --half cache exports the half-rounded values the query reads.
TEST(nanovdb, ExportsALoadedCacheWithTheFilesDisplayGrids) {
    const Scene s = twoRooms();
    Baked b = bake(s, 24, 5000);
    test::TempDir dir;
    for (const bool half : {false, true}) {
        SCOPED_TRACE(half ? "half" : "float");
        const std::string vdb = dir.path(half ? "h.vdb" : "f.vdb");
        CacheWriteOptions w;
        w.clusterAlbedo = &b.albedo;
        w.half = half;
        saveCache(b.cache, vdb, w);
        const OctreeCache loaded = loadCache(vdb);
        const DisplayGrids d = readDisplayGrids(vdb);
        ASSERT_TRUE(d.density && d.emission && d.color);
        const std::string path = dir.path(half ? "h.nvdb" : "f.nvdb");
        NanoVdbExportOptions o;
        o.displayGrids = &d;
        EXPECT_TRUE(writeNanoVdb(loaded, path, o).displayColor);
        NanoFile f(path);
        const Comparison c = compare(loaded, f.cache, gatherHits(s, 20000, 5));
        EXPECT_EQ(c.mismatches, 0u) << c.firstMismatches;
        const auto* emission = f.grid<nanovdb::Vec3f>("emission");
        ASSERT_TRUE(emission);
        for (auto it = d.emission->cbeginValueOn(); it; ++it) {
            const openvdb::Vec3f e = *it;
            const openvdb::Coord k = it.getCoord();
            ASSERT_EQ(emission->tree().getValue(nanovdb::Coord(k.x(), k.y(), k.z())),
                      nanovdb::Vec3f(e[0], e[1], e[2]));
        }
    }
}

// A cache without split clusters (one plane: empty `cluster_pieces`, no blind-data elements)
// and an empty cache (nothing voxelized: every grid empty) export, validate and look up.
TEST(nanovdb, ExportsCachesWithoutPiecesAndWithoutVoxels) {
    const Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    VoxelizeOptions vo;
    vo.resolution = 16;
    const OctreeCache plane = voxelize(s, vo);
    ASSERT_GT(plane.voxelCount(), 0u);
    ASSERT_TRUE(plane.pieces().empty());
    const OctreeCache empty(0.5, openvdb::Vec3d(1.0, 2.0, 3.0));
    test::TempDir dir;
    for (const OctreeCache* c : {&plane, &empty}) {
        SCOPED_TRACE(c == &plane ? "plane" : "empty");
        const std::string path = dir.path("c.nvdb");
        const NanoVdbExportStats st = writeNanoVdb(*c, path);
        EXPECT_EQ(st.splitGroups, 0u);
        EXPECT_FALSE(st.displayColor);
        NanoFile f(path);
        for (auto& h : f.handles) {
            bool ok = false;
            if (auto* g = h.grid<float>()) ok = nanovdb::isValid(*g, true, true);
            if (auto* g = h.grid<nanovdb::Vec3f>()) ok = nanovdb::isValid(*g, true, true);
            if (auto* g = h.grid<int32_t>()) ok = nanovdb::isValid(*g, true, true);
            EXPECT_TRUE(ok) << h.gridMetaData()->shortGridName();
        }
        const Comparison r = compare(*c, f.cache, gatherHits(s, 5000, 3), &f.pnano);
        EXPECT_EQ(r.mismatches, 0u) << r.firstMismatches;
        EXPECT_EQ(r.pnanoMismatches, 0u);
        EXPECT_EQ(r.matched > 0, c == &plane);
    }
}

TEST(nanovdb, RefusesWhatItCannotWriteNamingTheFile) {
    const Scene s = twoRooms();
    VoxelizeOptions vo;
    vo.resolution = 16;
    std::vector<openvdb::Vec3f> albedo;
    const OctreeCache cache = voxelize(s, vo, nullptr, &albedo);
    test::TempDir dir;
    auto message = [&](const std::string& path, const NanoVdbExportOptions& o) -> std::string {
        try {
            writeNanoVdb(cache, path, o);
        } catch (const Error& e) {
            return e.what();
        }
        return "(no error)";
    };
    // A missing directory: refused before any work, naming the file.
    const std::string missing = dir.path("no/such/dir/out.nvdb");
    EXPECT_NE(message(missing, {}).find(missing), std::string::npos) << message(missing, {});
    // A directory as the output.
    EXPECT_NE(message(dir.path(""), {}).find("is a directory"), std::string::npos)
        << message(dir.path(""), {});
    // An albedo list of another cache.
    std::vector<openvdb::Vec3f> wrong(albedo.size() + 1);
    NanoVdbExportOptions o;
    o.clusterAlbedo = &wrong;
    const std::string out = dir.path("out.nvdb");
    const std::string m = message(out, o);
    EXPECT_NE(m.find(out), std::string::npos) << m;
    EXPECT_NE(m.find("albedos for"), std::string::npos) << m;
    // Interrupted: no file, no temporary file left.
    Interrupter stop;
    stop.interrupt();
    NanoVdbExportOptions oi;
    oi.interrupter = &stop;
    EXPECT_THROW(writeNanoVdb(cache, out, oi), Interrupted);
    EXPECT_TRUE(std::filesystem::is_empty(dir.path("")));
    // A cache file that is not there, for readDisplayGrids.
    try {
        readDisplayGrids(dir.path("none.vdb"));
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("none.vdb"), std::string::npos) << e.what();
    }
}

// The tests fail when the lookup drifts from the query: the comparison's own check that a
// wrong answer shows (the same samples, the lookup's constants altered as a bad exporter would).
TEST(nanovdb, AWrongNudgeOrCosineIsCaught) {
    const Scene s = twoRooms();
    Baked b = bake(s, 32, 20000);
    test::TempDir dir;
    const std::string path = dir.path("r.nvdb");
    writeNanoVdb(b.cache, path);
    NanoFile f(path);
    const std::vector<Sample> samples = gatherHits(s, 20000, 9);
    nvdb::NanoCache noNudge = f.cache;
    noNudge.params.sideNudge = 0.f;
    EXPECT_EQ(compare(b.cache, f.cache, samples).mismatches, 0u);
    EXPECT_GT(compare(b.cache, noNudge, samples).mismatches, 10u);
    nvdb::NanoCache wide = f.cache;
    wide.params.matchCosine = 0.5f;
    EXPECT_GT(compare(b.cache, wide, samples).mismatches, 0u);
}

}  // namespace
}  // namespace vdb_bake
