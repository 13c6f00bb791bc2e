// The kd-tree baselines on the analytic point-light case of the octree bake's test.
#include "vdb_bake/baseline/photon_map.h"

#include <cmath>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

constexpr double kPi = 3.14159265358979323846;

Scene blackPlane(float L, float r, float watts) {
    Scene s;
    s.materials.push_back(Material{"black", glm::vec3(0.f), glm::vec3(0.f)});
    const uint32_t b = 0;
    for (auto p : {glm::vec3(-L, -L, 0), glm::vec3(L, -L, 0), glm::vec3(L, L, 0), glm::vec3(-L, L, 0)})
        s.positions.push_back(p);
    s.triangles = {{b, b + 1, b + 2}, {b, b + 2, b + 3}};
    s.triangleMaterial = {0, 0};
    s.pointLights.push_back({glm::vec3(0, 0, r), glm::vec3(watts)});
    s.sourcePath = "plane";
    return s;
}

// Mean over 32 azimuths of estimate / analytic at radius rho. An estimate of k photons has
// ~1/sqrt(k) relative noise; 32 nearly independent discs bring the mean's to ~1.3% for k = 200.
template <typename F>
double ringRatio(F&& estimate, double rho, float r, float watts) {
    double sum = 0.0;
    for (int k = 0; k < 32; ++k) {
        const double phi = 2 * kPi * (k + 0.5) / 32;
        const float x = float(rho * std::cos(phi)), y = float(rho * std::sin(phi));
        const double d2 = double(x) * x + double(y) * y + double(r) * r;
        const double expected = watts * (r / std::sqrt(d2)) / (4 * kPi * d2);
        sum += estimate(openvdb::Vec3f(x, y, 0.f), openvdb::Vec3f(0, 0, 1))[1] / expected;
    }
    return sum / 32;
}

TEST(PhotonMap, KnnAndPrecomputed1nnMatchTheInverseSquareLaw) {
    // 1e6 photons (about half reach the plane), k = 200. Tolerance 5% on ring means.
    const float r = 1.f, watts = 100.f;
    Scene s = blackPlane(4.f, r, watts);
    EmbreeScene rt(s);
    LightSet lights(s);
    PhotonOptions po;
    po.photons = 1000000;
    KnnPhotonMap knn(collectPhotons(rt, lights, po), 200, 0.5, 1.0);
    EXPECT_GT(knn.photons().size(), 350000u);  // the plane subtends a bit under half the sphere
    PrecomputedIrradianceMap nn(knn);
    EXPECT_EQ(nn.size(), (knn.photons().size() + 3) / 4);
    for (double rho : {0.3, 0.7, 1.2}) {
        EXPECT_NEAR(ringRatio([&](auto p, auto n) { return knn.irradiance(p, n); }, rho, r, watts), 1.0, 0.05)
            << "knn rho " << rho;
        EXPECT_NEAR(ringRatio([&](auto p, auto n) { return nn.irradiance(p, n); }, rho, r, watts), 1.0, 0.05)
            << "1nn rho " << rho;
    }
    // The unlit side of the plane reads black in both.
    EXPECT_EQ(knn.irradiance(openvdb::Vec3f(0.2f, 0, 0), openvdb::Vec3f(0, 0, -1)), openvdb::Vec3f(0.f));
    EXPECT_EQ(nn.irradiance(openvdb::Vec3f(0.2f, 0, 0), openvdb::Vec3f(0, 0, -1)), openvdb::Vec3f(0.f));
}

TEST(PhotonMap, SamePhotonsAsTheOctreeBakeAtAnyThreadCount) {
    Scene s = loadScene(test::cornellScenePath());
    EmbreeScene rt(s);
    LightSet lights(s);
    PhotonOptions po;
    po.photons = 20000;
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        return collectPhotons(rt, lights, po);
    };
    auto a = run(1), b = run(2);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].position, b[i].position);
        EXPECT_EQ(a[i].power, b[i].power);
    }
    // As many stored photons as the octree bake splats hits.
    VoxelizeOptions vo;
    vo.resolution = 32;
    OctreeCache cache = voxelize(s, vo);
    PhotonStats st;
    tracePhotons(rt, lights, cache, po, &st);
    EXPECT_EQ(st.hits, a.size());
}

}  // namespace
}  // namespace vdb_bake
