// Physics of the photon pass against analytic answers. Statistical checks use fixed seeds; each
// states its tolerance and the photon count it relies on.
#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "test_bake.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

constexpr double kPi = 3.14159265358979323846;

using test::addQuad;

// Square plane z = 0, [-L, L]^2, black, CCW seen from +z; point light at height r.
Scene blackPlaneWithPointLight(float L, float r, float watts) {
    Scene s;
    s.materials.push_back(Material{"black", glm::vec3(0.f), glm::vec3(0.f)});
    addQuad(s, {-L, -L, 0}, {L, -L, 0}, {L, L, 0}, {-L, L, 0}, 0);
    s.pointLights.push_back({glm::vec3(0, 0, r), glm::vec3(watts)});
    s.sourcePath = "plane";
    return s;
}

// Closed box [0,1]^3 (all six faces), albedo a, point light of `watts` at its centre.
Scene closedBox(float albedo, float watts) {
    Scene s;
    s.materials.push_back(Material{"wall", glm::vec3(albedo), glm::vec3(0.f)});
    const glm::vec3 p[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                         {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (const auto& f : q) addQuad(s, p[f[0]], p[f[1]], p[f[2]], p[f[3]], 0);
    s.pointLights.push_back({glm::vec3(0.5f, 0.43f, 0.57f), glm::vec3(watts)});
    s.sourcePath = "box";
    return s;
}

using test::bake;

// Sum over clusters of (front + back irradiance) * area, W (mean over channels).
double depositedPower(const OctreeCache& c) {
    double sum = 0.0;
    const double m2 = c.info.metersPerUnit * c.info.metersPerUnit;
    for (const auto& cl : c.clusters())
        for (int side = 0; side < 2; ++side)
            sum += (cl.irradiance[side][0] + cl.irradiance[side][1] + cl.irradiance[side][2]) / 3.0 *
                   cl.area * m2;
    return sum;
}

TEST(PhotonPhysics, PointLightOverBlackPlaneMatchesInverseSquareCosine) {
    // E = Phi cos(theta) / (4 pi d^2). 1.6e7 photons, kernel h = 0.15: at the farthest test
    // point (rho = 1) a kernel holds ~16000 photons (1 sigma ~ 0.75%); the kernel's blur bias is
    // h^2/16 * laplacian(E)/E <= 0.85% (at rho = 0). Tolerance 3%.
    const float r = 1.f, watts = float(4 * kPi * 10.0);  // E = 10 W/m^2 straight below
    Scene s = blackPlaneWithPointLight(4.f, r, watts);
    s.metersPerUnit = 1.0;
    OctreeCache cache = bake(s, 128, 16000000, 0.15 - 0.5 * 8.0 / 127.0);
    CacheQuery q(cache);
    int checked = 0;
    double worst = 0.0;
    for (double rho : {0.0, 0.35, 0.7, 1.0})
        for (int k = 0; k < 6; ++k) {
            const double phi = 2 * kPi * (k + 0.5) / 6;
            const float x = float(rho * std::cos(phi)), y = float(rho * std::sin(phi));
            // The cache holds the estimate at voxel centres; compare there.
            const openvdb::Vec3d c = cache.transform().indexToWorld(
                cache.transform().worldToIndexCellCentered(openvdb::Vec3d(x, y, 0.0)));
            const double d2 = c.x() * c.x() + c.y() * c.y() + r * r;
            const double expected = watts * (r / std::sqrt(d2)) / (4 * kPi * d2);
            const openvdb::Vec3f e = q.lookup(openvdb::Vec3f(x, y, 0.f), openvdb::Vec3f(0, 0, 1));
            for (int ch = 0; ch < 3; ++ch) {
                EXPECT_NEAR(e[ch], expected, 0.03 * expected) << "rho " << rho << " phi " << phi;
                worst = std::max(worst, std::abs(e[ch] / expected - 1.0));
            }
            ++checked;
        }
    EXPECT_EQ(checked, 24);
    RecordProperty("worst_relative_error", std::to_string(worst));
    std::printf("worst relative error %.4f (tolerance 0.03)\n", worst);
}

TEST(PhotonPhysics, PlaneLitFromOneSideIsBlackFromTheOther) {
    Scene s = blackPlaneWithPointLight(2.f, 1.f, 100.f);
    OctreeCache cache = bake(s, 64, 200000, 0.0);
    CacheQuery q(cache);
    for (float x : {-1.f, -0.3f, 0.f, 0.4f, 1.2f}) {
        const openvdb::Vec3f lit = q.lookup(openvdb::Vec3f(x, 0.2f, 0.f), openvdb::Vec3f(0, 0, 1));
        const openvdb::Vec3f dark = q.lookup(openvdb::Vec3f(x, 0.2f, 0.f), openvdb::Vec3f(0, 0, -1));
        EXPECT_GT(lit[0], 0.5f) << x;
        EXPECT_EQ(dark, openvdb::Vec3f(0.f)) << x;
    }
    // A normal that matches no cluster (edge-on to the plane) reads black as well.
    EXPECT_EQ(q.lookup(openvdb::Vec3f(0, 0, 0), openvdb::Vec3f(1, 0, 0)), openvdb::Vec3f(0.f));
}

TEST(PhotonPhysics, PlaneOnAVoxelFaceReadsTheSameOnBothSidesOfTheFace) {
    // The plane z = 0 lies exactly on a voxel face (index z = 2.5: voxel 0 is centred at the
    // bounding box's minimum, z = -2.5 voxels, set by a small quad below the plane), so it is in
    // two voxels, and only the upper one has its centre on the lit side. A hit point rounds to
    // either side of the face; both must read the lit side's irradiance. Before the query
    // stepped along the normal (CacheQuery::voxelOf(p, n)) the lower voxel read black: the
    // room of clients.gltf_roundtrip, whose ceiling lies on a face at resolution 96, rendered
    // 23 % dark in final gather.
    const int res = 65;
    const float L = 2.f, voxel = 2.f * L / float(res - 1);
    Scene s = blackPlaneWithPointLight(L, 1.f, 100.f);
    const float zb = -2.5f * voxel;
    addQuad(s, {-0.1f, -0.1f, zb}, {-0.1f, 0.1f, zb}, {0.1f, 0.1f, zb}, {0.1f, -0.1f, zb}, 0);
    OctreeCache cache = bake(s, res, 400000, 0.0);
    ASSERT_NEAR(cache.voxelSize(), voxel, 1e-6 * voxel);
    CacheQuery q(cache);
    const openvdb::Vec3f up(0, 0, 1), down(0, 0, -1);
    std::vector<openvdb::Vec3f> pts, ns, out;
    for (float x : {-1.f, -0.3f, 0.05f, 0.4f, 1.2f})
        for (float z : {-1e-6f, 0.f, 1e-6f}) {
            const openvdb::Vec3f p(x, 0.2f, z);
            const openvdb::Vec3f above = q.lookup(openvdb::Vec3f(x, 0.2f, 1e-6f), up);
            const openvdb::Vec3f lit = q.lookup(p, up);
            EXPECT_GT(lit[0], 0.5f) << x << " " << z;
            EXPECT_EQ(lit, above) << x << " " << z;  // one voxel answers, wherever p rounds
            EXPECT_EQ(q.lookup(p, down), openvdb::Vec3f(0.f)) << x << " " << z;
            pts.push_back(p);
            ns.push_back(up);
        }
    out.resize(pts.size());
    q.lookupBatch(pts.data(), ns.data(), out.data(), pts.size());
    for (size_t k = 0; k < pts.size(); ++k) EXPECT_EQ(out[k], q.lookup(pts[k], ns[k])) << k;
}

TEST(PhotonPhysics, ClosedBlackBoxAbsorbsEmittedPower) {
    // Albedo 0: every photon is absorbed at its first hit, so the irradiance integrated over the
    // walls equals the emitted power. Checked two ways: from the clusters (sum E * area) and by
    // sampling the walls with cache lookups on a 200x200 grid per face. Tolerance 1%.
    const float watts = 30.f;
    Scene s = closedBox(0.f, watts);
    OctreeCache cache = bake(s, 96, 400000, 0.0);
    EXPECT_NEAR(depositedPower(cache), watts, 0.01 * watts);

    CacheQuery q(cache);
    double integral = 0.0;
    const int n = 200;
    for (int axis = 0; axis < 3; ++axis)
        for (float plane : {0.f, 1.f}) {
            openvdb::Vec3f inward(0.f);
            inward[axis] = plane == 0.f ? 1.f : -1.f;
            double face = 0.0;
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    openvdb::Vec3f p;
                    p[axis] = plane;
                    p[(axis + 1) % 3] = (i + 0.5f) / n;
                    p[(axis + 2) % 3] = (j + 0.5f) / n;
                    const openvdb::Vec3f e = q.lookup(p, inward);
                    face += (e[0] + e[1] + e[2]) / 3.0;
                }
            integral += face / (n * n);  // face area 1
        }
    EXPECT_NEAR(integral, watts, 0.01 * watts);
}

TEST(PhotonPhysics, RussianRouletteKeepsTotalDepositedPowerUnbiased) {
    // Albedo a: a photon deposits its power at each bounce, so sum(E * area) = Phi / (1 - a).
    // 4e5 photons; the per-photon hit count is geometric (relative sigma ~0.2%). Tolerance 1%.
    const float watts = 30.f, a = 0.6f;
    Scene s = closedBox(a, watts);
    OctreeCache cache = bake(s, 48, 400000, 0.0);
    EXPECT_NEAR(depositedPower(cache), watts / (1 - a), 0.01 * watts / (1 - a));
}

TEST(PhotonPhysics, AreaLightPowerIsPiRadianceArea) {
    // A closed black box in centimetres with a downward-facing emissive patch under its ceiling:
    // the deposited power equals pi * Le * A (A in m^2). Tolerance 1%.
    Scene s = closedBox(0.f, 0.f);
    s.pointLights.clear();
    s.metersPerUnit = 0.01;
    s.materials.push_back(Material{"lamp", glm::vec3(0.f), glm::vec3(5.f, 3.f, 1.f)});
    addQuad(s, {0.4f, 0.99f, 0.4f}, {0.6f, 0.99f, 0.4f}, {0.6f, 0.99f, 0.6f}, {0.4f, 0.99f, 0.6f}, 1);
    ASSERT_LT(s.geometricNormal(s.triangleCount() - 1).y, 0.0);
    const double lightArea = 0.2 * 0.2 * 1e-4;  // m^2
    const double expected = kPi * (5.0 + 3.0 + 1.0) / 3.0 * lightArea;
    OctreeCache cache = bake(s, 64, 200000, 0.0);
    EXPECT_NEAR(depositedPower(cache), expected, 0.01 * expected);
}

TEST(PhotonDeterminism, BitIdenticalAtOneAndTwoThreads) {
    Scene s = loadScene(test::cornellScenePath());
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        return std::make_unique<OctreeCache>(bake(s, 64, 150000, 0.0));
    };
    auto one = run(1), two = run(2);
    // The caches compared are lit (equal empty caches would prove nothing).
    size_t lit = 0;
    for (const auto& c : one->clusters()) lit += (c.irradiance[0][0] + c.irradiance[1][0]) > 0.f;
    EXPECT_GT(lit, one->clusterCount() / 2);
    EXPECT_TRUE(*one == *two);
    // A different seed gives a different cache, so the comparison has teeth.
    VoxelizeOptions vo;
    vo.resolution = 64;
    OctreeCache other = voxelize(s, vo);
    PhotonOptions po;
    po.photons = 150000;
    po.seed = 8;
    bakePhotons(s, other, po);
    EXPECT_FALSE(*one == other);
}

TEST(PhotonDeterminism, DisjointRangesMergeExactlyIntoOneBake) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 48;
    OctreeCache cache = voxelize(s, vo);
    LightSet lights(s);
    EmbreeScene rt(s);
    PhotonOptions po;
    po.photons = 100000;
    PhotonAccumulator full = tracePhotons(rt, lights, cache, po);
    for (uint64_t split : {uint64_t(50000), uint64_t(12345)}) {  // batch-aligned or not
        po.first = 0;
        po.last = split;
        PhotonAccumulator a = tracePhotons(rt, lights, cache, po);
        po.first = split;
        po.last = 0;
        PhotonAccumulator b = tracePhotons(rt, lights, cache, po);
        EXPECT_FALSE(a == full);
        a.merge(b);
        EXPECT_TRUE(a == full) << "split at " << split;
    }
}

// One shared accumulator (atomic adds, for caches too large for a copy per thread) sums to the
// same bits as per-thread copies merged, at one and two threads; the stats say which was used.
TEST(PhotonDeterminism, SharedAccumulatorGivesTheBitsOfPerThreadCopies) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 48;
    OctreeCache cache = voxelize(s, vo);
    ASSERT_FALSE(cache.pieces().empty());  // visibility rays and pieces take part
    LightSet lights(s);
    EmbreeScene rt(s);
    PhotonOptions po;
    po.photons = 60000;
    po.accumulator = AccumulatorMode::PerThread;
    PhotonStats st;
    const PhotonAccumulator perThread = tracePhotons(rt, lights, cache, po, &st);
    EXPECT_FALSE(st.sharedAccumulator);
    size_t lit = 0;
    for (size_t c = 0; c < perThread.clusters(); ++c) lit += perThread.sums(c)[0] > 0;
    EXPECT_GT(lit, perThread.clusters() / 2);
    po.accumulator = AccumulatorMode::Shared;
    for (int threads : {1, 2}) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        const PhotonAccumulator shared = tracePhotons(rt, lights, cache, po, &st);
        EXPECT_TRUE(st.sharedAccumulator);
        EXPECT_FALSE(shared.shared());  // handed back as a plain accumulator
        EXPECT_TRUE(shared == perThread) << threads << " threads";
    }
    // Automatic: per-thread copies unless they would take a quarter of the machine's memory.
    EXPECT_FALSE(useSharedAccumulator(AccumulatorMode::Auto, 1000, 2));
    EXPECT_FALSE(useSharedAccumulator(AccumulatorMode::Auto, uint64_t(1) << 40, 1));
    EXPECT_TRUE(useSharedAccumulator(AccumulatorMode::Auto, uint64_t(1) << 40, 2));
    EXPECT_TRUE(useSharedAccumulator(AccumulatorMode::Shared, 1, 1));
    EXPECT_FALSE(useSharedAccumulator(AccumulatorMode::PerThread, uint64_t(1) << 40, 8));
    EXPECT_EQ(parseAccumulatorMode("per-thread"), AccumulatorMode::PerThread);
    try {
        parseAccumulatorMode("atomic");
        FAIL() << "no error";
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "accumulator: unknown mode 'atomic' (use auto, per-thread or shared)");
    }
}

// Progress counts a photon once its hits are splatted (most of the pass), so the last report
// is the total and comes after the last splat; reporting changes nothing in the result.
TEST(PhotonProgress, ReachesTheTotalOnlyWhenEverythingIsSplatted) {
    Scene s = loadScene(test::cornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 32;
    OctreeCache cache = voxelize(s, vo);
    LightSet lights(s);
    EmbreeScene rt(s);
    PhotonOptions po;
    po.photons = 40000;  // all hits fit one splat buffer: splatting happens only at the end
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    std::vector<uint64_t> reports;
    PhotonStats st;
    PhotonAccumulator withProgress = tracePhotons(rt, lights, cache, po, &st, [&](uint64_t d, uint64_t total) {
        EXPECT_EQ(total, po.photons);
        reports.push_back(d);
    });
    ASSERT_FALSE(reports.empty());
    EXPECT_TRUE(std::is_sorted(reports.begin(), reports.end()));
    EXPECT_EQ(reports.back(), po.photons);
    // Once every photon is traced (nothing splatted yet) the bar shows the trace share only.
    const size_t batches = (po.photons + 1023) / 1024;
    ASSERT_GT(reports.size(), batches);
    EXPECT_LE(reports[batches - 1], po.photons / 4);
    EXPECT_TRUE(withProgress == tracePhotons(rt, lights, cache, po));
}

TEST(PhotonOptionsTest, BadValuesAreUsageErrors) {
    auto message = [](PhotonOptions o) {
        try {
            validate(o);
        } catch (const UsageError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    PhotonOptions o;
    o.photons = 0;
    EXPECT_EQ(message(o), "photons: must be >= 1");
    o = PhotonOptions();
    o.radius = -1.0;
    EXPECT_EQ(message(o), "radius: must be a positive number of world units (0 = automatic)");
    o = PhotonOptions();
    o.maxDepth = 0;
    EXPECT_EQ(message(o), "max_depth: must be >= 1");
}

TEST(PhotonOptionsTest, SceneWithoutLightsIsAnInputError) {
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    s.sourcePath = "dark.obj";
    try {
        LightSet lights(s);
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "dark.obj: scene has no lights (no emissive material and no point, spot, area, directional or environment light with power > 0)");
    }
}

TEST(PhotonOptionsTest, AutomaticRadiusFollowsTheDocumentedRule) {
    Scene s = closedBox(0.5f, 1.f);
    VoxelizeOptions vo;
    vo.resolution = 65;  // voxel 1/64
    OctreeCache cache = voxelize(s, vo);
    const double h = std::sqrt(kPhotonsPerKernel * 6.0 / (kPi * 1e5));
    EXPECT_NEAR(automaticRadius(cache, 100000), h - 0.5 / 64.0, 1e-6);
    // Few photons: large radius; very many: clamped to half a voxel.
    EXPECT_NEAR(automaticRadius(cache, uint64_t(1) << 40), 0.5 / 64.0, 1e-12);
}

}  // namespace
}  // namespace vdb_bake
