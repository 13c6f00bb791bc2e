// The surface model (materials/bsdf.h) in the bake and the render: furnaces of glass and rough
// metal, a caustic under a glass sphere against the path tracer, and the rules of what the
// photons keep.
//
// Tolerances are set from the physics or from the noise each estimate measures of itself, before
// any comparison: float rounding 1e-4 relative where the answer is exact; a Monte-Carlo mean of
// K independent renders has standard error s / sqrt(K) from their own spread, and 5 of those
// are allowed (a false failure once in ~3.5 million runs).
#include "vdb_bake/render/render.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "photons/test_bake.h"
#include "test_util.h"
#include "vdb_bake/materials/bsdf.h"

namespace vdb_bake {
namespace {

using test::addQuad;

// A UV sphere of @p nu x @p nv quads, its front faces outwards.
void addSphere(Scene& s, const glm::vec3& c, float r, uint32_t mat, int nu = 48, int nv = 24) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int i = 0; i <= nv; ++i) {
        const double th = M_PI * i / nv;
        for (int j = 0; j < nu; ++j) {
            const double ph = 2.0 * M_PI * j / nu;
            s.positions.push_back(c + r * glm::vec3(float(std::sin(th) * std::cos(ph)),
                                                    float(std::cos(th)),
                                                    float(std::sin(th) * std::sin(ph))));
        }
    }
    const auto at = [&](int i, int j) { return base + uint32_t(i * nu + (j % nu)); };
    for (int i = 0; i < nv; ++i)
        for (int j = 0; j < nu; ++j) {
            // Counter-clockwise seen from outside: (i, j) -> (i + 1, j) -> (i, j + 1) ...
            if (i > 0) {
                s.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j)});
                s.triangleMaterial.push_back(mat);
            }
            if (i < nv - 1) {
                s.triangles.push_back({at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
                s.triangleMaterial.push_back(mat);
            }
        }
}

Material glassMaterial(float ior) {
    Material m("glass", glm::vec3(1.f));
    m.transmission = 1.f;
    m.ior = ior;
    m.roughness = 0.f;
    return m;
}

Material metalMaterial(float roughness) {
    Material m("metal", glm::vec3(1.f));
    m.metallic = 1.f;
    m.roughness = roughness;
    return m;
}

OctreeCache bake(const Scene& s, int resolution, uint64_t photons, uint64_t seed = 11) {
    return test::bake(s, resolution, photons, 0.0, seed);  // the automatic radius
}

// A sphere of @p m, radius 1 at the origin, under a sky of radiance 1: the scene of a furnace.
Scene sphereUnderSky(const Material& m) {
    Scene s;
    s.materials.push_back(m);
    addSphere(s, glm::vec3(0.f), 1.f, 0);
    s.environment.radiance = glm::vec3(1.f);
    s.sourcePath = "furnace";
    return s;
}

PinholeCamera sphereCamera(int size) {
    Camera cam;
    cam.eye = glm::vec3(0.3f, 0.5f, 3.5f);
    cam.target = glm::vec3(0.f);
    cam.fovDegrees = 40.f;  // the sphere covers most of the frame
    return PinholeCamera(cam, size, size);
}

double meanRadiance(const Image& img) {
    double sum = 0.0;
    for (float v : img.rgb) sum += v;
    return sum / double(img.rgb.size());
}

// The box [lo, hi] with its front faces outwards.
void addBox(Scene& s, const glm::vec3& lo, const glm::vec3& hi, uint32_t mat) {
    const glm::vec3 p[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z},
                            {lo.x, hi.y, lo.z}, {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z},
                            {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                         {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (const auto& f : q) addQuad(s, p[f[0]], p[f[1]], p[f[2]], p[f[3]], mat);
}

// A smooth glass plate (4 x 0.2 x 4) under a uniform sky, seen from above: the glass loses
// nothing (Fresnel reflection and refraction share the light; the 1/eta^2 of entering is undone
// on leaving), so every pixel sees the sky's radiance 1 in every mode, each path's weight being
// 1 throughout (the glass is delta, and Russian roulette looks past the eta^2). A plate, not a
// sphere: inside a faceted sphere light near the silhouette can be trapped by total internal
// reflection for more than kGlossyDepth surfaces; in the plate's middle, where the camera looks,
// a path leaves after 2 surfaces but for Fresnel's 4 % internal reflections (8 surfaces:
// ~1e-10). Rounding only: 1e-4.
TEST(Materials, AGlassPlateUnderASkyIsTheSkyInEveryMode) {
    Scene s;
    s.materials.push_back(glassMaterial(1.5f));
    addBox(s, glm::vec3(-2.f, -0.1f, -2.f), glm::vec3(2.f, 0.1f, 2.f), 0);
    s.environment.radiance = glm::vec3(1.f);
    s.sourcePath = "furnace";
    const OctreeCache cache = bake(s, 16, 20000);
    EmbreeScene rt(s);
    LightSet lights(s);
    Camera cam;
    cam.eye = glm::vec3(0.3f, 1.5f, 1.2f);
    cam.target = glm::vec3(0.f);
    cam.fovDegrees = 30.f;
    const PinholeCamera camera(cam, 24, 24);
    for (RenderMode mode : {RenderMode::Direct, RenderMode::Gather, RenderMode::Path}) {
        RenderOptions o;
        o.mode = mode;
        o.width = o.height = 24;
        o.spp = 4;
        const Image img = renderImage(rt, lights, &cache, camera, o);
        for (size_t i = 0; i < img.rgb.size(); ++i)
            ASSERT_NEAR(img.rgb[i], 1.f, 1e-4f) << renderModeName(mode) << ", value " << i;
    }
}

// A white rough metal sphere under a uniform sky: with the multiple-scattering compensation it
// reflects all it receives (bsdf.h), so every pixel's expected radiance is 1. Path and gather
// mode estimate it by Monte Carlo (light samples of the sky, MIS with the BSDF's rays);
// tolerance: 5 standard errors of the mean over K renders of independent seeds, plus the albedo
// table's error at roughness 0.8 (at most 1.7e-3 relative at the angles bsdf_test measures,
// MaterialBsdf.GlossyAlbedoQuadratureMatchesSampleWeights; 2e-3 taken).
TEST(Materials, AWhiteRoughMetalSphereUnderASkyKeepsItsEnergy) {
    const Scene s = sphereUnderSky(metalMaterial(0.8f));
    const OctreeCache cache = bake(s, 16, 20000);
    EmbreeScene rt(s);
    LightSet lights(s);
    constexpr int K = 8;
    for (RenderMode mode : {RenderMode::Gather, RenderMode::Path}) {
        std::vector<double> means;
        for (int k = 0; k < K; ++k) {
            RenderOptions o;
            o.mode = mode;
            o.width = o.height = 24;
            o.spp = 8;
            o.seed = uint64_t(100 + k);
            means.push_back(meanRadiance(renderImage(rt, lights, &cache, sphereCamera(24), o)));
        }
        double m = 0.0, v = 0.0;
        for (double x : means) m += x / K;
        for (double x : means) v += (x - m) * (x - m) / (K - 1);
        const double sigma = std::sqrt(v / K);
        EXPECT_NEAR(m, 1.0, 5.0 * sigma + 2e-3) << renderModeName(mode) << " sigma " << sigma;
        std::printf("white metal r 0.8 under a sky, %s: mean %.5f +- %.1e\n", renderModeName(mode),
                    m, sigma);
    }
}

// A caustic: a glass sphere (radius 0.5, ior 1.5, centre 1 above a floor of albedo 0.5) focuses
// the light of an emissive square above it (2.4 wide, 2 above the sphere: a light this large
// keeps the path tracer's estimate of the caustic from a heavy tail; with a 0.6-wide one, 6
// renders of 1024 spp averaged 0.150 and 16 of 4096 spp 0.136) onto the floor. The cache, seen directly, must hold
// that light as the path tracer finds it (paths floor -> glass -> glass -> light): the mean
// radiance of the floor pixels within 0.6 of the sphere's foot, seen from the side under the
// sphere. Tolerance: 5 standard errors of each side's mean (K path renders and K bakes of
// independent seeds, each measuring its own spread) plus 3 % for the cache's kernel, which
// moves light across the region's edge (decided before looking: the kernel radius is ~0.05,
// a twelfth of the region's). The same region with the glass swapped for a black surface (no
// light through) is the shadow the cache would show without caustics; it must be far off.
TEST(Materials, ACausticUnderAGlassSphereMatchesThePathTracer) {
    const auto makeScene = [](const Material& ball) {
        Scene s;
        s.materials.push_back(Material("floor", glm::vec3(0.5f)));
        s.materials.push_back(ball);
        s.materials.push_back(Material("light", glm::vec3(0.f), glm::vec3(20.f)));
        addQuad(s, {-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, 0);  // faces +y
        addSphere(s, glm::vec3(0.f, 1.f, 0.f), 0.5f, 1);
        addQuad(s, {-1.2f, 3, -1.2f}, {1.2f, 3, -1.2f}, {1.2f, 3, 1.2f}, {-1.2f, 3, 1.2f}, 2);
        s.sourcePath = "caustic";
        return s;
    };
    const Scene glass = makeScene(glassMaterial(1.5f));
    const Scene shadow = makeScene(Material("black", glm::vec3(0.f)));
    Camera cam;
    cam.eye = glm::vec3(0.f, 0.35f, 2.2f);
    cam.target = glm::vec3(0.f, 0.f, 0.f);
    cam.fovDegrees = 50.f;
    constexpr int kSize = 32;
    const PinholeCamera camera(cam, kSize, kSize);
    // The region: pixels whose centre ray meets the floor first, within 0.6 of the foot.
    EmbreeScene rt(glass);
    std::vector<bool> region(size_t(kSize) * kSize, false);
    size_t count = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const glm::vec3 d = camera.direction(x + 0.5f, y + 0.5f);
            const Hit h = rt.intersect(cam.eye, d);
            if (!h.valid() || glass.triangleMaterial[h.triangle] != 0) continue;
            const glm::vec3 p = cam.eye + h.t * d;
            if (p.x * p.x + p.z * p.z < 0.36f) {
                region[size_t(y) * kSize + x] = true;
                ++count;
            }
        }
    ASSERT_GT(count, 40u);
    const auto regionMean = [&](const Image& img) {
        double sum = 0.0;
        for (size_t i = 0; i < region.size(); ++i)
            if (region[i]) sum += img.rgb[i * 3] + img.rgb[i * 3 + 1] + img.rgb[i * 3 + 2];
        return sum / (3.0 * double(count));
    };
    const auto meanAndError = [](const std::vector<double>& xs) {
        double m = 0.0, v = 0.0;
        for (double x : xs) m += x / double(xs.size());
        for (double x : xs) v += (x - m) * (x - m) / double(xs.size() - 1);
        return std::make_pair(m, std::sqrt(v / double(xs.size())));
    };
    constexpr int K = 6;
    LightSet lights(glass);
    std::vector<double> path, cached, gathered;
    for (int k = 0; k < K; ++k) {
        RenderOptions o;
        o.mode = RenderMode::Path;
        o.width = o.height = kSize;
        o.spp = 1024;
        o.seed = uint64_t(7 + k);
        path.push_back(regionMean(renderImage(rt, lights, static_cast<const OctreeCache*>(nullptr),
                                              camera, o)));
        const OctreeCache cache = bake(glass, 64, 400000, uint64_t(30 + k));
        RenderOptions d;
        d.mode = RenderMode::Direct;
        d.width = d.height = kSize;
        d.spp = 4;
        cached.push_back(regionMean(renderImage(rt, lights, &cache, camera, d)));
        // The gather at the floor: its light samples are shadowed by the glass, its gather
        // rays through the glass find the light (taken whole: no light sampling covers them).
        RenderOptions g;
        g.width = g.height = kSize;
        g.spp = 256;
        g.seed = uint64_t(50 + k);
        gathered.push_back(regionMean(renderImage(rt, lights, &cache, camera, g)));
    }
    const auto [pathMean, pathError] = meanAndError(path);
    const auto [cacheMean, cacheError] = meanAndError(cached);
    const auto [gatherMean, gatherError] = meanAndError(gathered);
    const double tol = 5.0 * std::hypot(pathError, cacheError) + 0.03 * pathMean;
    EXPECT_NEAR(cacheMean, pathMean, tol) << "path +-" << pathError << ", cache +-" << cacheError;
    // The gather is unbiased for this light (its gather-ray hits are the cache, 3 % as above).
    EXPECT_NEAR(gatherMean, pathMean, 5.0 * std::hypot(pathError, gatherError) + 0.03 * pathMean)
        << "path +-" << pathError << ", gather +-" << gatherError;
    // Without the light through the glass.
    EmbreeScene rtShadow(shadow);
    LightSet shadowLights(shadow);
    const OctreeCache shadowCache = bake(shadow, 64, 400000, 30);
    RenderOptions d;
    d.mode = RenderMode::Direct;
    d.width = d.height = kSize;
    d.spp = 4;
    const double shadowMean = regionMean(renderImage(rtShadow, shadowLights, &shadowCache, camera, d));
    EXPECT_GT(std::abs(cacheMean - shadowMean), 5.0 * tol) << "shadow " << shadowMean;
    std::printf("caustic region (%zu pixels): path %.4f +- %.4f, cache %.4f +- %.4f, "
                "gather %.4f +- %.4f, shadow only %.4f, tolerance %.4f\n",
                count, pathMean, pathError, cacheMean, cacheError, gatherMean, gatherError,
                shadowMean, tol);
}

// What photons keep: every surface but a pure glass keeps the irradiance it receives, so a
// metal answers the gather rays that meet it from the cache; a Lambert material scatters
// exactly as before there were other lobes.
TEST(Materials, PhotonsKeepIrradianceEverywhereButOnGlass) {
    EXPECT_FALSE(Bsdf(glassMaterial(1.5f)).keepsIrradiance());
    EXPECT_TRUE(Bsdf(metalMaterial(0.1f)).keepsIrradiance());
    EXPECT_TRUE(Bsdf(Material("lambert", glm::vec3(0.5f))).keepsIrradiance());
    Material half = glassMaterial(1.5f);
    half.transmission = 0.5f;
    EXPECT_TRUE(Bsdf(half).keepsIrradiance());
    EXPECT_TRUE(Bsdf(half).hasGlass());
}

}  // namespace
}  // namespace vdb_bake
