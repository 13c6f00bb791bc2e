// Display grids (density / emission / color) and the cache file options that write them.
#include "vdb_bake/cache/display_grids.h"

#include <cmath>

#include <utility>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

constexpr float kPi = 3.14159265358979f;

openvdb::GridPtrVecPtr readGrids(const std::string& path, openvdb::MetaMap::Ptr* meta = nullptr) {
    openvdb::initialize();
    openvdb::io::File f(path);
    f.open();
    auto grids = f.getGrids();
    if (meta) *meta = f.getMetadata();
    f.close();
    return grids;
}

template <typename GridT>
typename GridT::Ptr findGrid(const openvdb::GridPtrVec& grids, const std::string& name) {
    for (const auto& g : grids)
        if (g->getName() == name) return openvdb::gridPtrCast<GridT>(g);
    return nullptr;
}

// Three voxels on a grid of voxel size 0.5: one cluster lit on its front, one lit on its back,
// and a voxel with two clusters of different area and albedo.
struct HandMade {
    OctreeCache cache{0.5, openvdb::Vec3d(1.0, 2.0, 3.0)};
    std::vector<openvdb::Vec3f> albedo;
    HandMade() {
        std::vector<openvdb::Coord> voxels{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
        std::vector<size_t> offsets{0, 1, 2, 4};
        std::vector<Cluster> cl(4);
        cl[0].normal = {0, 0, 1};
        cl[0].area = 0.25f;
        cl[0].irradiance[kFront] = {10, 20, 30};
        cl[0].irradiance[kBack] = {1, 1, 1};
        cl[1].normal = {0, 1, 0};
        cl[1].area = 0.25f;
        cl[1].irradiance[kFront] = {0, 0, 0};
        cl[1].irradiance[kBack] = {4, 4, 8};
        cl[2].normal = {1, 0, 0};
        cl[2].area = 0.3f;
        cl[2].irradiance[kFront] = {6, 6, 6};
        cl[3].normal = {0, 0, 1};
        cl[3].area = 0.1f;
        cl[3].irradiance[kFront] = {2, 2, 2};
        cache.assign(voxels, offsets, cl);
        // assign() keeps each voxel's clusters in order; find the albedo per cluster by normal.
        for (const Cluster& c : cache.clusters()) {
            if (c.normal == openvdb::Vec3f(0, 0, 1) && c.area == 0.25f) albedo.push_back({0.5f, 0.5f, 0.5f});
            else if (c.normal == openvdb::Vec3f(0, 1, 0)) albedo.push_back({0.8f, 0.1f, 0.1f});
            else if (c.normal == openvdb::Vec3f(1, 0, 0)) albedo.push_back({0.2f, 0.4f, 0.6f});
            else albedo.push_back({1.f, 1.f, 1.f});
        }
    }
};

TEST(DisplayGrids, ColorIsAlbedoOverPiTimesTheBrighterSideAreaAveraged) {
    HandMade h;
    DisplayGrids d = makeDisplayGrids(h.cache, h.albedo, GridStyle::Blender);
    ASSERT_TRUE(d.density && d.emission && d.color);
    auto c = d.emission->getConstAccessor();
    auto a = d.color->getConstAccessor();
    auto near = [](const openvdb::Vec3f& x, const openvdb::Vec3f& y) {
        for (int k = 0; k < 3; ++k)
            if (std::abs(x[k] - y[k]) > 1e-6f * std::max(1.f, std::abs(y[k]))) return false;
        return true;
    };
    // Front brighter: 0.5/pi * (10, 20, 30).
    EXPECT_TRUE(near(c.getValue({0, 0, 0}), openvdb::Vec3f(5, 10, 15) / kPi)) << c.getValue({0, 0, 0});
    // Back brighter: (0.8, 0.1, 0.1)/pi * (4, 4, 8).
    EXPECT_TRUE(near(c.getValue({1, 0, 0}), openvdb::Vec3f(3.2f, 0.4f, 0.8f) / kPi)) << c.getValue({1, 0, 0});
    // Two clusters, area 0.3 and 0.1: (0.3 * (1.2, 2.4, 3.6) + 0.1 * (2, 2, 2)) / 0.4 / pi.
    EXPECT_TRUE(near(c.getValue({0, 1, 0}), openvdb::Vec3f(1.4f, 2.3f, 3.2f) / kPi)) << c.getValue({0, 1, 0});
    EXPECT_TRUE(near(a.getValue({0, 1, 0}), openvdb::Vec3f(0.4f, 0.55f, 0.7f))) << a.getValue({0, 1, 0});
    // Density: optical depth kShellOpticalDepth per voxel of 0.5 world units.
    EXPECT_FLOAT_EQ(d.density->tree().getValue({0, 1, 0}), 6.f);
    EXPECT_FLOAT_EQ(d.density->tree().getValue({5, 5, 5}), 0.f);
    for (const openvdb::GridBase* g : {static_cast<openvdb::GridBase*>(d.density.get()),
                                      static_cast<openvdb::GridBase*>(d.emission.get()),
                                      static_cast<openvdb::GridBase*>(d.color.get())}) {
        EXPECT_EQ(g->activeVoxelCount(), 3u) << g->getName();
        EXPECT_EQ(g->transform(), h.cache.transform()) << g->getName();
    }
    EXPECT_EQ(d.density->getName(), "density");
    EXPECT_EQ(d.density->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(d.color->getName(), "color");
    EXPECT_EQ(d.emission->getName(), "emission");
    for (const auto& g : {d.emission, d.color}) {
        EXPECT_EQ(g->getVectorType(), openvdb::VEC_INVARIANT);
        EXPECT_EQ(g->getGridClass(), openvdb::GRID_UNKNOWN);
    }
    // Houdini style renames the albedo grid only: the radiance is `emission` in every style.
    const DisplayGrids hd = makeDisplayGrids(h.cache, h.albedo, GridStyle::Houdini);
    EXPECT_EQ(hd.color->getName(), "Cd");
    EXPECT_EQ(hd.emission->getName(), "emission");
    // Without albedo (a cache loaded from a file) only the density shell can be made.
    DisplayGrids bare = makeDisplayGrids(h.cache, {}, GridStyle::Blender);
    EXPECT_TRUE(bare.density && !bare.emission && !bare.color);
}

TEST(DisplayGrids, GridStyleNames) {
    EXPECT_EQ(parseGridStyle("blender"), GridStyle::Blender);
    EXPECT_EQ(parseGridStyle("houdini"), GridStyle::Houdini);
    try {
        parseGridStyle("maya");
        ADD_FAILURE() << "no UsageError";
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "grid_style: unknown style 'maya' (use blender or houdini)");
    }
}

// Two walls of the Cornell box's kind: a red floor quad and a white wall quad meeting at an
// edge, lit by a point light. The file's colour must be the material albedo/pi times the
// bake's own lookup (CacheQuery) on every single-cluster voxel.
TEST(DisplayGrids, FileColorMatchesTheBakeLookupTimesMaterialAlbedo) {
    Scene s;
    s.materials.push_back(Material{"red", glm::vec3(0.63f, 0.065f, 0.05f), glm::vec3(0.f)});
    s.materials.push_back(Material{"white", glm::vec3(0.725f, 0.71f, 0.68f), glm::vec3(0.f)});
    test::addQuad(s, {0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}, 0);  // floor y = 0, normal -y... any side
    test::addQuad(s, {0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}, 1);  // wall z = 0
    s.pointLights.push_back({glm::vec3(0.5f, 0.5f, 0.5f), glm::vec3(20.f)});
    s.sourcePath = "walls";
    VoxelizeOptions vo;
    vo.resolution = 17;
    std::vector<openvdb::Vec3f> albedo;
    OctreeCache cache = voxelize(s, vo, nullptr, &albedo);
    ASSERT_EQ(albedo.size(), cache.clusterCount());
    PhotonOptions po;
    po.photons = 20000;
    po.seed = 3;
    bakePhotons(s, cache, po);

    test::TempDir dir;
    CacheWriteOptions w;
    w.clusterAlbedo = &albedo;
    w.commandLine = "vdb_bake bake walls -o c.vdb";
    saveCache(cache, dir.path("c.vdb"), w);
    openvdb::MetaMap::Ptr meta;
    auto grids = readGrids(dir.path("c.vdb"), &meta);
    auto color = findGrid<openvdb::Vec3fGrid>(*grids, "emission");
    auto alb = findGrid<openvdb::Vec3fGrid>(*grids, "color");
    EXPECT_FALSE(findGrid<openvdb::Vec3fGrid>(*grids, "albedo"));  // the cache_format 1 name
    auto density = findGrid<openvdb::FloatGrid>(*grids, "density");
    ASSERT_TRUE(color && alb && density);
    EXPECT_EQ(color->activeVoxelCount(), cache.voxelCount());
    EXPECT_EQ(density->activeVoxelCount(), cache.voxelCount());
    EXPECT_EQ(color->transform(), cache.transform());
    EXPECT_EQ(meta->metaValue<std::string>("command_line"), "vdb_bake bake walls -o c.vdb");
    EXPECT_EQ(meta->metaValue<std::string>("color_grid"), "color");
    EXPECT_EQ(meta->metaValue<std::string>("emission_grid"), "emission");
    EXPECT_EQ(meta->metaValue<int32_t>("cache_format"), 2);
    EXPECT_EQ(meta->metaValue<std::string>("grid_style"), "blender");
    EXPECT_EQ(meta->metaValue<std::string>("irradiance_units"), "W/m^2");
    EXPECT_FLOAT_EQ(meta->metaValue<float>("density_value"), float(3.0 / cache.voxelSize()));
    EXPECT_FALSE(meta->metaValue<bool>("half_float"));
    // Grids carry the file metadata too (Blender shows per-grid metadata).
    EXPECT_EQ(color->metaValue<std::string>("irradiance_units"), "W/m^2");

    CacheQuery q(cache);
    const glm::vec3 red = s.materials[0].albedo, white = s.materials[1].albedo;
    int checked = 0, lit = 0;
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const Cluster& c = cache.clusters()[size_t(it.getValue())];
        if (c.next != OctreeCache::kNoCluster) continue;  // the shared edge: two clusters
        const openvdb::Coord ijk = it.getCoord();
        const openvdb::Vec3f centre(cache.transform().indexToWorld(ijk));
        // The lit side is the one facing the light, inside the corner.
        const openvdb::Vec3f toLight = openvdb::Vec3f(0.5f) - centre;
        const openvdb::Vec3f n = c.normal.dot(toLight) > 0 ? c.normal : -c.normal;
        const openvdb::Vec3f e = q.lookup(centre, n);
        const bool isFloor = std::abs(c.normal.y()) > 0.99f;
        const glm::vec3 rho = isFloor ? red : white;
        const openvdb::Vec3f got = color->tree().getValue(ijk);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(got[k], rho[k] / kPi * e[k], 1e-5f * std::max(1.f, e[k])) << ijk << " channel " << k;
            EXPECT_FLOAT_EQ(alb->tree().getValue(ijk)[k], rho[k]) << ijk;
        }
        ++checked;
        if (e[0] > 0.f) ++lit;
    }
    EXPECT_GT(checked, 400);
    EXPECT_GT(lit, checked * 9 / 10);
}

OctreeCache litCornell(float scale) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 24;
    OctreeCache cache = voxelize(s, vo);
    float v = 0.f;
    for (auto& c : cache.clusters()) {
        c.irradiance[0] = openvdb::Vec3f(v, 2 * v, 3 * v) * scale;
        c.weight[0] = 1e6f;  // weights stay float: beyond half's range on purpose
        v += 0.37f;
        if (v > 20.f) v = 0.01f;
    }
    return cache;
}

TEST(DisplayGrids, HalfStoresFloatGridsAsHalfAndTheCacheStillLoads) {
    test::TempDir dir;
    OctreeCache a = litCornell(1.f);
    std::vector<openvdb::Vec3f> albedo(a.clusterCount(), openvdb::Vec3f(0.5f));
    CacheWriteOptions w;
    w.clusterAlbedo = &albedo;
    saveCache(a, dir.path("full.vdb"), w);
    w.half = true;
    saveCache(a, dir.path("half.vdb"), w);
    OctreeCache b = loadCache(dir.path("half.vdb"));
    ASSERT_EQ(b.clusterCount(), a.clusterCount());
    for (size_t i = 0; i < a.clusterCount(); ++i) {
        const Cluster &x = a.clusters()[i], &y = b.clusters()[i];
        for (int k = 0; k < 3; ++k) {
            // half: 11 significant bits, relative error <= 2^-11.
            EXPECT_NEAR(y.irradiance[0][k], x.irradiance[0][k], x.irradiance[0][k] * 4.9e-4f + 1e-7f);
            EXPECT_NEAR(y.normal[k], x.normal[k], 4.9e-4f);
        }
        EXPECT_EQ(y.weight[0], x.weight[0]);  // full float
    }
    openvdb::MetaMap::Ptr meta;
    readGrids(dir.path("half.vdb"), &meta);
    EXPECT_TRUE(meta->metaValue<bool>("half_float"));
}

// The InputError saveCache(--half) of @p cache into @p path gives ("" when it writes), and
// whether it left the file.
std::pair<std::string, bool> halfSaveError(const OctreeCache& cache, const std::string& path) {
    CacheWriteOptions w;
    w.half = true;
    std::string message;
    try {
        saveCache(cache, path, w);
    } catch (const InputError& e) {
        message = e.what();
    }
    return {message, test::fileExists(path)};
}

TEST(DisplayGrids, HalfRefusesValuesBeyondItsRange) {
    test::TempDir dir;
    const auto [message, written] = halfSaveError(litCornell(1e4f), dir.path("h.vdb"));  // irradiance up to 6e5
    EXPECT_EQ(message.rfind(dir.path("h.vdb") + ": half: grid 'irradiance' holds ", 0), 0u) << message;
    EXPECT_NE(message.find(", beyond half precision's 65504; write it without half"), std::string::npos) << message;
    EXPECT_FALSE(written);
}

// And a grid whose largest value is below half's normal range (sweep 19: a 1e-9 W light baked
// with --half gave an all-zero cache, exit 0); the same cache in float is written.
TEST(DisplayGrids, HalfRefusesAGridBelowItsNormalRange) {
    test::TempDir dir;
    const OctreeCache a = litCornell(1e-8f);  // irradiance up to 6e-7
    const auto [message, written] = halfSaveError(a, dir.path("h.vdb"));
    EXPECT_EQ(message.rfind(dir.path("h.vdb") + ": half: grid 'irradiance' holds at most ", 0), 0u) << message;
    EXPECT_NE(message.find(", below half precision's smallest normal number 6.1e-05 (it would be stored with "
                           "fewer digits, or as 0); write it without half"),
              std::string::npos) << message;
    EXPECT_FALSE(written);
    saveCache(a, dir.path("f.vdb"));
    EXPECT_TRUE(test::fileExists(dir.path("f.vdb")));
}

}  // namespace
}  // namespace vdb_bake
