// Issue #17 part 3: surfaces less than a voxel apart must not share one cluster's light.
//  * Two rooms sharing a 1 mm wall, the dark one sealed, one light in the lit one: the dark
//    room's cache and its final-gather render stay black (<= 1 % of the lit side) for wall
//    positions swept across a voxel.
//  * The same with the filtered lookups (--filter trilinear and mip): a neighbour voxel or a
//    coarser MIP level must not carry the lit room's light through the wall.
//  * The Cornell lamp 0.1 mm under the ceiling: the lamp voxels read the ceiling's irradiance.
//  * A decal 0.1 mm above a floor lit by a point light keeps the floor's (analytic) irradiance.
// Scenes are built here; fixed seeds; each check states its tolerance.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/cache/octree_source.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using test::addQuad;

constexpr double kPi = 3.14159265358979323846;
constexpr float kWall = 0.001f;  // 1 mm, world units are metres

float lum(const openvdb::Vec3f& e) { return (e[0] + e[1] + e[2]) / 3.f; }

// Box [0, 2] x [0, 1] x [0, 1] split at x = a by a wall kWall thick: the dark room x < a is
// sealed, the lit room x > a holds a point light. Floor, ceiling and the z = 0, z = 1 walls are
// single quads spanning both rooms (they run under and through the wall, as a modelled floor
// plane would), so the wall separates pieces of the same triangles.
Scene twoRooms(float a) {
    Scene s;
    s.metersPerUnit = 1.0;
    s.materials.push_back(Material{"white", glm::vec3(0.5f), glm::vec3(0.f)});
    const float X = 2.f;
    addQuad(s, {0, 0, 0}, {0, 0, 1}, {X, 0, 1}, {X, 0, 0}, 0);  // floor, front +y
    addQuad(s, {0, 1, 0}, {X, 1, 0}, {X, 1, 1}, {0, 1, 1}, 0);  // ceiling, front -y
    addQuad(s, {0, 0, 0}, {X, 0, 0}, {X, 1, 0}, {0, 1, 0}, 0);  // z = 0
    addQuad(s, {0, 0, 1}, {0, 1, 1}, {X, 1, 1}, {X, 0, 1}, 0);  // z = 1
    addQuad(s, {0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}, 0);  // x = 0
    addQuad(s, {X, 0, 0}, {X, 0, 1}, {X, 1, 1}, {X, 1, 0}, 0);  // x = 2
    const float l = a - 0.5f * kWall, r = a + 0.5f * kWall;
    addQuad(s, {l, 0, 0}, {l, 0, 1}, {l, 1, 1}, {l, 1, 0}, 0);  // the wall's dark face
    addQuad(s, {r, 0, 0}, {r, 1, 0}, {r, 1, 1}, {r, 0, 1}, 0);  // its lit face
    s.pointLights.push_back({glm::vec3(1.5f, 0.6f, 0.5f), glm::vec3(100.f)});
    s.sourcePath = "two_rooms";
    return s;
}

struct Bake {
    OctreeCache cache;
    PhotonStats stats;
};

Bake bake(const Scene& s, int resolution, uint64_t photons) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    Bake b{voxelize(s, vo), {}};
    PhotonOptions po;
    po.photons = photons;
    po.seed = 5;
    bakePhotons(s, b.cache, po, &b.stats);
    return b;
}

double meanLum(const Image& im) {
    double sum = 0.0;
    for (float v : im.rgb) sum += v;
    return sum / double(im.rgb.size());
}

TEST(ThinWalls, DarkRoomStaysBlackForWallPositionsAcrossAVoxel) {
    // Resolution 128 over the 2 m long side: a voxel is 2/127 m, the wall 1 mm (0.064 voxel).
    // Voxel faces lie at (i + 0.5) s; the wall's centre is swept from a face (f = 0) across the
    // voxel in 6 steps. 300k photons; the lit floor near the wall reads ~10 W/m^2. Without
    // pieces and the splat's visibility the dark floor read ~50 % of it inside the wall's voxel
    // and 5-8 % one voxel deep; the tolerance is 1 % of the lit side.
    constexpr int kRes = 128;
    const double s = 2.0 / (kRes - 1);
    for (int step = 0; step < 6; ++step) {
        const double f = step / 6.0;
        const float a = float((63 + 0.5 + f) * s);
        SCOPED_TRACE("wall at " + std::to_string(f) + " voxel past a voxel face");
        const Scene scene = twoRooms(a);
        const Bake b = bake(scene, kRes, 300000);
        CacheQuery q(b.cache);
        // Floor strips within 3 voxels of the wall, on both sides, and the wall's two faces.
        double lit = 0.0, darkMax = 0.0, litFace = 0.0, darkFaceMax = 0.0;
        int n = 0;
        for (double d : {1e-4, 0.25 * s, 0.5 * s, 0.75 * s, 1.0 * s, 1.5 * s, 2.0 * s, 3.0 * s})
            for (float z = 0.2f; z <= 0.8f; z += 0.05f) {
                const float xl = float(a + 0.5 * kWall + d), xd = float(a - 0.5 * kWall - d);
                lit += lum(q.lookup({xl, 0.f, z}, {0, 1, 0}));
                darkMax = std::max(darkMax, double(lum(q.lookup({xd, 0.f, z}, {0, 1, 0}))));
                ++n;
            }
        int nf = 0;
        for (float y = 0.1f; y <= 0.9f; y += 0.1f)
            for (float z = 0.2f; z <= 0.8f; z += 0.1f) {
                litFace += lum(q.lookup({a + 0.5f * kWall, y, z}, {1, 0, 0}));
                darkFaceMax = std::max(darkFaceMax, double(lum(q.lookup({a - 0.5f * kWall, y, z}, {-1, 0, 0}))));
                ++nf;
            }
        lit /= n;
        litFace /= nf;
        std::printf("f %.3f: lit floor %.4g, dark floor max %.3g; lit face %.4g, dark face max %.3g; "
                    "visibility rays %llu, occluded %llu\n",
                    f, lit, darkMax, litFace, darkFaceMax,
                    (unsigned long long)b.stats.visibilityTests,
                    (unsigned long long)b.stats.occludedReceivers);
        ASSERT_GT(lit, 2.0);
        ASSERT_GT(litFace, 1.0);
        EXPECT_LE(darkMax, 0.01 * lit);
        EXPECT_LE(darkFaceMax, 0.01 * litFace);

        // The final gather (direct light by shadow rays, one bounce from the cache) of each room,
        // seen from inside it looking at the wall.
        const EmbreeScene rt(scene);
        const LightSet lights(scene);
        const OctreeSource source(b.cache);
        RenderOptions ro;
        ro.mode = RenderMode::Gather;
        ro.width = ro.height = 24;
        ro.spp = 1;
        ro.gatherRays = 32;
        ro.lightSamples = 1;
        const Camera darkCam{"dark", {0.2f, 0.5f, 0.5f}, {1.f, 0.3f, 0.5f}, {0, 1, 0}, 70.f};
        const Camera litCam{"lit", {1.8f, 0.5f, 0.5f}, {1.f, 0.3f, 0.5f}, {0, 1, 0}, 70.f};
        const double darkImg = meanLum(renderImage(rt, lights, &source, PinholeCamera(darkCam, 24, 24), ro));
        const double litImg = meanLum(renderImage(rt, lights, &source, PinholeCamera(litCam, 24, 24), ro));
        std::printf("        render: lit room %.4g, dark room %.3g\n", litImg, darkImg);
        ASSERT_GT(litImg, 0.0);
        EXPECT_LE(darkImg, 0.01 * litImg);
    }
}

TEST(ThinWalls, FilteredLookupsKeepTheDarkRoomBlack) {
    // The scene and wall positions of DarkRoomStaysBlackForWallPositionsAcrossAVoxel, read through
    // the filtered lookups: trilinear at level 0 (render --filter trilinear) and quadrilinear over
    // 4 MIP levels (--filter mip) at footprints selecting levels 0.5 ... 3.5. Trilinear blends the
    // voxel across the wall (centres a voxel apart), the MIP levels merge the floor on both sides
    // into one coarse cluster: both carried the lit room's light into the dark one. Dark floor
    // within 16 voxels of the wall (a level-3 stencil reaches that far) and the dark face: <= 1 %
    // of the lit side. The lit side must not be darkened by the dark one: its filtered mean over
    // the strips within 3 voxels of the wall within 3 % of the nearest lookup's at the same points
    // (the filters average a smooth gradient there; the noise of the 300k-photon bake is shared).
    // The final-gather renders of both rooms through each filter: dark <= 1 % of lit, lit within
    // 5 % of the nearest-filter render. Not 3 %: with the wall on a voxel face (f = 0) its two
    // faces lie in adjacent voxels, and trilinear blends the back of the dark face (the wall's
    // inside, black) into the lit face: -3 % trilinear, -4 % mip for the lit room; -0.3 % to
    // -1.2 % at the other positions (USER_GUIDE, "What is not right yet").
    constexpr int kRes = 128;
    const double s = 2.0 / (kRes - 1);
    for (int step = 0; step < 6; ++step) {
        const double f = step / 6.0;
        const float a = float((63 + 0.5 + f) * s);
        SCOPED_TRACE("wall at " + std::to_string(f) + " voxel past a voxel face");
        const Scene scene = twoRooms(a);
        Bake b = bake(scene, kRes, 300000);
        buildMipLevels(b.cache, 4);
        CacheQuery nearest(b.cache);
        FilteredQuery fq(b.cache);
        // filter: 0 trilinear, 1..4 mip at level filter - 0.5.
        for (int filter = 0; filter < 5; ++filter) {
            const float footprint = filter ? float(s * std::exp2(filter - 0.5)) : 0.f;
            SCOPED_TRACE(filter ? "mip, footprint " + std::to_string(footprint / s) + " voxels" : "trilinear");
            auto filtered = [&](const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
                openvdb::Vec3f e;
                if (filter) e = fq.lookup(p, n, footprint);
                else fq.trilinear(0, p, n, e);
                return double(lum(e));
            };
            double lit = 0.0, litNearest = 0.0, darkMax = 0.0, litFace = 0.0, darkFaceMax = 0.0;
            for (double d : {1e-4, 0.25 * s, 0.5 * s, 0.75 * s, 1.0 * s, 1.5 * s, 2.0 * s, 3.0 * s, 4.0 * s,
                             6.0 * s, 8.0 * s, 12.0 * s, 16.0 * s})
                for (float z = 0.2f; z <= 0.8f; z += 0.05f) {
                    const float xl = float(a + 0.5 * kWall + d), xd = float(a - 0.5 * kWall - d);
                    if (d <= 3.0 * s) {
                        lit += filtered({xl, 0.f, z}, {0, 1, 0});
                        litNearest += lum(nearest.lookup({xl, 0.f, z}, {0, 1, 0}));
                    }
                    darkMax = std::max(darkMax, filtered({xd, 0.f, z}, {0, 1, 0}));
                }
            for (float y = 0.1f; y <= 0.9f; y += 0.1f)
                for (float z = 0.2f; z <= 0.8f; z += 0.1f) {
                    litFace += filtered({a + 0.5f * kWall, y, z}, {1, 0, 0});
                    darkFaceMax = std::max(darkFaceMax, filtered({a - 0.5f * kWall, y, z}, {-1, 0, 0}));
                }
            std::printf("f %.3f %s: lit floor / nearest %.4f, dark floor max / lit %.3g, dark face max / lit "
                        "face %.3g\n",
                        f, filter ? ("mip " + std::to_string(filter - 0.5)).c_str() : "trilinear",
                        lit / litNearest, darkMax / (lit / 104.0), darkFaceMax / (litFace / 63.0));
            lit /= 104.0;  // 8 distances x 13 z
            litNearest /= 104.0;
            litFace /= 63.0;
            ASSERT_GT(litNearest, 2.0);
            EXPECT_NEAR(lit / litNearest, 1.0, 0.03);
            EXPECT_LE(darkMax, 0.01 * lit);
            EXPECT_LE(darkFaceMax, 0.01 * litFace);
        }

        const EmbreeScene rt(scene);
        const LightSet lights(scene);
        RenderOptions ro;
        ro.mode = RenderMode::Gather;
        ro.width = ro.height = 24;
        ro.spp = 1;
        ro.gatherRays = 32;
        ro.lightSamples = 1;
        const Camera darkCam{"dark", {0.2f, 0.5f, 0.5f}, {1.f, 0.3f, 0.5f}, {0, 1, 0}, 70.f};
        const Camera litCam{"lit", {1.8f, 0.5f, 0.5f}, {1.f, 0.3f, 0.5f}, {0, 1, 0}, 70.f};
        const OctreeSource nearestSource(b.cache);
        const double litNearest = meanLum(renderImage(rt, lights, &nearestSource, PinholeCamera(litCam, 24, 24), ro));
        for (CacheFilter filter : {CacheFilter::Trilinear, CacheFilter::Mip}) {
            const OctreeSource source(b.cache, filter);
            const double darkImg = meanLum(renderImage(rt, lights, &source, PinholeCamera(darkCam, 24, 24), ro));
            const double litImg = meanLum(renderImage(rt, lights, &source, PinholeCamera(litCam, 24, 24), ro));
            std::printf("        render %s: lit room %.4g (nearest %.4g), dark room %.3g\n", cacheFilterName(filter),
                        litImg, litNearest, darkImg);
            ASSERT_GT(litImg, 0.0);
            EXPECT_LE(darkImg, 0.01 * litImg) << cacheFilterName(filter);
            EXPECT_NEAR(litImg / litNearest, 1.0, 0.05) << cacheFilterName(filter);
        }
    }
}

TEST(ThinWalls, SplitClustersSurviveTheCacheFile) {
    const Scene scene = twoRooms(float((63 + 0.5 + 0.5) * 2.0 / 127));
    const Bake b = bake(scene, 128, 20000);
    ASSERT_FALSE(b.cache.pieces().empty());
    const std::string path =
        (std::filesystem::temp_directory_path() / "vdb_bake_thin_walls_pieces.vdb").string();
    saveCache(b.cache, path);
    const OctreeCache back = loadCache(path);
    std::filesystem::remove(path);
    EXPECT_TRUE(back.pieces() == b.cache.pieces());
    EXPECT_TRUE(back == b.cache);
    // The Cornell box (lamp, block feet): the file's grid order is not the in-memory tree's.
    const Scene cornell = loadScene(test::cornellScenePath());
    const Bake c = bake(cornell, 96, 20000);
    ASSERT_FALSE(c.cache.pieces().empty());
    saveCache(c.cache, path);
    const OctreeCache cback = loadCache(path);
    std::filesystem::remove(path);
    EXPECT_TRUE(cback.pieces() == c.cache.pieces());
    EXPECT_TRUE(cback == c.cache);
}

TEST(ThinWalls, ABadPiecesLineIsAnErrorNamingTheFileAndLine) {
    const Scene scene = twoRooms(float((63 + 0.5 + 0.5) * 2.0 / 127));
    VoxelizeOptions vo;
    vo.resolution = 64;
    const OctreeCache cache = voxelize(scene, vo);
    ASSERT_FALSE(cache.pieces().empty());
    const std::string path =
        (std::filesystem::temp_directory_path() / "vdb_bake_thin_walls_bad_pieces.vdb").string();
    saveCache(cache, path);
    // Rewrite the file with a second line naming a voxel that is not in the cache.
    openvdb::GridPtrVecPtr grids;
    openvdb::MetaMap::Ptr meta;
    {
        openvdb::io::File f(path);
        f.open();
        grids = f.getGrids();
        meta = f.getMetadata();
    }
    std::string text = meta->metaValue<std::string>("cluster_pieces");
    const size_t eol = text.find('\n');
    text.insert(eol + 1, "100000 0 0 0 1 0 0 0 0 0\n");
    meta->insertMeta("cluster_pieces", openvdb::StringMetadata(text));
    {
        openvdb::io::File f(path);
        f.write(*grids, *meta);
    }
    try {
        loadCache(path);
        ADD_FAILURE() << "loaded a file with a bad pieces line";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), path + ": metadata 'cluster_pieces' line 2: voxel (100000, 0, 0) "
                                               "is not a cache voxel");
    }
    std::filesystem::remove(path);
}

TEST(ThinWalls, CornellLampVoxelsReadTheCeilingAroundThem) {
    // The lamp (y = 548.7, x 213..343, z 227..332 mm) hangs 0.1 mm under the ceiling. Before
    // pieces its voxels read 0.54x the ceiling around. Resolution 128 (4.4 mm voxels), 2M
    // photons: ~100 lamp voxels along the edges and as many ceiling voxels just outside, each
    // kernel holding ~50 photons (noise of the means ~1 %); the light from below changes by
    // ~2 % over the 3-4 voxels between a pair. Tolerance 5 %.
    const Scene scene = loadScene(test::cornellScenePath());
    const Bake b = bake(scene, 128, 2000000);
    CacheQuery q(b.cache);
    const double s = b.cache.voxelSize();
    // Pairs across each of the lamp's 4 edges, along the edge (corners left out): the lamp's
    // bottom 1-3 voxels inside, the ceiling 2-4 voxels outside (the voxel astride the edge is
    // left out on both sides). Pairing removes the ceiling's gradient to first order (the
    // ceiling reads 0.29-0.40 W/m^2 from x = 150 to 400 mm).
    const double lo[2] = {213.0, 227.0}, hi[2] = {343.0, 332.0};
    double lamp = 0.0, ring = 0.0;
    int n = 0;
    for (int axis = 0; axis < 2; ++axis)
        for (int side = 0; side < 2; ++side) {
            const int other = 1 - axis;
            for (double t = lo[other] + 4 * s; t <= hi[other] - 4 * s; t += 0.5 * s)
                for (double d : {1.0, 1.5, 2.0, 2.5, 3.0}) {
                    const double edge = side ? hi[axis] : lo[axis], dir = side ? 1.0 : -1.0;
                    double in[2], out[2];
                    in[axis] = edge - dir * d * s;
                    out[axis] = edge + dir * (d + 1.0) * s;
                    in[other] = out[other] = t;
                    lamp += lum(q.lookup({float(in[0]), 548.7f, float(in[1])}, {0, -1, 0}));
                    ring += lum(q.lookup({float(out[0]), 548.8f, float(out[1])}, {0, -1, 0}));
                    ++n;
                }
        }
    lamp /= n;
    ring /= n;
    std::printf("lamp %.4g W/m^2, ceiling around %.4g (%d pairs), ratio %.4f\n", lamp, ring, n,
                lamp / ring);
    // The rim: the ceiling just outside the lamp (0.1-0.5 voxel from its edge, in the voxel
    // astride the edge or the next) against the mean of the ceiling 2.5 voxels farther out and
    // the lamp 2.5 voxels farther in (the lamp reads the ceiling's light, above): symmetric
    // about the rim point, so the ceiling's gradient (~4 % over 2.5 voxels here) cancels to
    // first order. The rim read ~0.8x while the ceiling hidden above the lamp (reached through
    // the 0.1 mm gap) took a share of the photons landing beside it, and more than now while
    // photons landing on the lamp reached the unsplit ceiling voxels beside it
    // (photons/splat_visibility.h). It reads 1.05-1.08 for seeds 5-8; a 2-D model of the splat
    // at a lit edge predicts at most +4 % in the voxel astride it, so part of the excess is not
    // explained (USER_GUIDE, "What is not right yet"): the tolerance is 10 %, not 5 %.
    double rim = 0.0, around = 0.0;
    int m = 0;
    for (int axis = 0; axis < 2; ++axis)
        for (int side = 0; side < 2; ++side) {
            const int other = 1 - axis;
            for (double t = lo[other] + 4 * s; t <= hi[other] - 4 * s; t += 0.5 * s)
                for (double d : {0.1, 0.2, 0.3, 0.4, 0.5}) {
                    const double edge = side ? hi[axis] : lo[axis], dir = side ? 1.0 : -1.0;
                    double at[2], out[2], in[2];
                    at[axis] = edge + dir * d * s;
                    out[axis] = edge + dir * (d + 2.5) * s;
                    in[axis] = edge - dir * (2.5 - d) * s;
                    at[other] = out[other] = in[other] = t;
                    rim += lum(q.lookup({float(at[0]), 548.8f, float(at[1])}, {0, -1, 0}));
                    around += 0.5 * (lum(q.lookup({float(out[0]), 548.8f, float(out[1])}, {0, -1, 0})) +
                                     lum(q.lookup({float(in[0]), 548.7f, float(in[1])}, {0, -1, 0})));
                    ++m;
                }
        }
    std::printf("rim %.4g W/m^2, 2.5 voxels either side %.4g (%d points), ratio %.4f\n", rim / m,
                around / m, m, rim / around);
    // Profile across the lamp (x, z = 280): lamp bottom inside, ceiling outside.
    for (double x = 150.0; x <= 406.0; x += 2 * s) {
        const bool in = x > 213.0 && x < 343.0;
        double e = 0.0;
        for (double z = 240.0; z <= 320.0; z += s)
            e += lum(q.lookup({float(x), in ? 548.7f : 548.8f, float(z)}, {0, -1, 0}));
        std::printf("  x %6.1f %s %.4g\n", x, in ? "lamp   " : "ceiling", e / std::floor(80.0 / s + 1));
    }
    ASSERT_GT(ring, 0.0);
    EXPECT_NEAR(lamp / ring, 1.0, 0.05);
    ASSERT_GT(around, 0.0);
    EXPECT_NEAR(rim / around, 1.0, 0.10);
}

TEST(ThinWalls, DecalAboveALitFloorKeepsTheFloorsIrradiance) {
    // Black floor [-1, 1]^2 (y = 0, front +y), a black decal [-0.2, 0.2]^2 0.1 mm above it, a
    // point light 1 m above the centre: E = Phi cos(theta) / (4 pi d^2) on the decal, as on the
    // floor without it. Resolution 64 (31 mm voxels), 2M photons (~14k land on the decal);
    // compared over the decal's voxels at their centres. Before pieces the decal's voxels read
    // about half. Tolerance 5 % on the mean, and the floor beside the decal must agree too.
    Scene s;
    s.metersPerUnit = 1.0;
    s.materials.push_back(Material{"black", glm::vec3(0.f), glm::vec3(0.f)});
    addQuad(s, {-1, 0, -1}, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, 0);
    const float h = 1e-4f, D = 0.2f;
    addQuad(s, {-D, h, -D}, {-D, h, D}, {D, h, D}, {D, h, -D}, 0);
    const float watts = float(4 * kPi * 10.0);  // E = 10 W/m^2 straight below
    s.pointLights.push_back({glm::vec3(0, 1, 0), glm::vec3(watts)});
    s.sourcePath = "decal";
    const Bake b = bake(s, 64, 2000000);
    CacheQuery q(b.cache);
    auto expected = [&](double x, double z) {
        const double d2 = x * x + z * z + 1.0;
        return watts / std::sqrt(d2) / (4 * kPi * d2);
    };
    const auto& xf = b.cache.transform();
    double decal = 0.0, decalExp = 0.0, floor = 0.0, floorExp = 0.0;
    for (auto it = b.cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const openvdb::Vec3d c = xf.indexToWorld(it.getCoord());
        if (std::abs(c.y()) > 0.5 * b.cache.voxelSize()) continue;
        const double m = std::max(std::abs(c.x()), std::abs(c.z()));
        if (m < D) {
            decal += lum(q.lookup({float(c.x()), h, float(c.z())}, {0, 1, 0}));
            decalExp += expected(c.x(), c.z());
        } else if (m > D + 0.1 && m < D + 0.3) {
            floor += lum(q.lookup({float(c.x()), 0.f, float(c.z())}, {0, 1, 0}));
            floorExp += expected(c.x(), c.z());
        }
    }
    std::printf("decal / analytic %.4f, floor around / analytic %.4f\n", decal / decalExp, floor / floorExp);
    EXPECT_NEAR(decal / decalExp, 1.0, 0.05);
    EXPECT_NEAR(floor / floorExp, 1.0, 0.05);
}

TEST(ThinWalls, AnOpenFloorTracesNoVisibilityRaysAndSplitsNothing) {
    // The cost claim of splat.h: a kernel without multi-cluster voxels traces nothing.
    Scene s;
    s.metersPerUnit = 1.0;
    s.materials.push_back(Material{"grey", glm::vec3(0.f), glm::vec3(0.f)});
    addQuad(s, {-1, 0, -1}, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, 0);
    s.pointLights.push_back({glm::vec3(0, 1, 0), glm::vec3(100.f)});
    s.sourcePath = "floor";
    const Bake b = bake(s, 64, 50000);
    EXPECT_TRUE(b.cache.pieces().empty());
    EXPECT_EQ(b.stats.visibilityTests, 0u);
    EXPECT_GT(b.stats.hits, 0u);
}

}  // namespace
}  // namespace vdb_bake
