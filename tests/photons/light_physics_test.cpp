// Spot, directional (sun) and environment (sky) lights against analytic irradiance: in the
// baked cache (photons) and in the renderer's light sampling (path and gather modes, whose
// estimate on a lone plane is exactly albedo / pi * E, as every bounce ray leaves the scene).
// Statistical checks use fixed seeds and state their tolerance and photon or sample counts.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "test_util.h"
#include "light_test_views.h"
#include "test_bake.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

constexpr double kPi = 3.14159265358979323846;

using test::addQuad;

// Square plane z = 0, [-L, L]^2, CCW seen from +z, albedo a.
Scene plane(float L, float albedo) {
    Scene s;
    s.materials.push_back(Material{"floor", glm::vec3(albedo), glm::vec3(0.f)});
    addQuad(s, {-L, -L, 0}, {L, -L, 0}, {L, L, 0}, {-L, L, 0}, 0);
    s.sourcePath = "plane";
    return s;
}

using test::bake;

// Cache irradiance on the plane's top side at (x, y), and the voxel centre it stands for.
glm::dvec3 cacheAt(const OctreeCache& cache, float x, float y, glm::dvec3& centre) {
    const openvdb::Vec3d c = cache.transform().indexToWorld(
        cache.transform().worldToIndexCellCentered(openvdb::Vec3d(x, y, 0.0)));
    centre = glm::dvec3(c.x(), c.y(), 0.0);
    CacheQuery q(cache);
    const openvdb::Vec3f e = q.lookup(openvdb::Vec3f(x, y, 0.f), openvdb::Vec3f(0, 0, 1));
    return {e[0], e[1], e[2]};
}

using test::downCamera;
using test::pixelMean;
using test::render;

TEST(LightPhysics, SunOnAPlaneIsEPerpCosTheta) {
    // E = E_perp cos(theta), theta = 30 degrees. Bake: 4e6 photons from a disc of radius R =
    // 4.24 (half the plane's diagonal x 1.001), of which cos(theta) * 16 / (pi R^2) = 24% hit;
    // a kernel of h = 0.2 then holds ~12000 photons (1 sigma ~0.9%). Constant E: no blur bias
    // inside the plane. Tolerance 3%. Render: exact up to float rounding in path and gather
    // modes (light sampling of a sun is deterministic, the bounce rays leave), tolerance 1e-4.
    const float Eperp = 7.f, theta = float(kPi / 6);
    Scene s = plane(3.f, 0.5f);
    s.directionalLights.push_back({"sun", glm::vec3(std::sin(theta), 0.f, -std::cos(theta)), glm::vec3(Eperp)});
    const double expected = Eperp * std::cos(theta);
    OctreeCache cache = bake(s, 96, 4000000, 0.2 - 0.5 * 6.0 / 95.0);
    for (float x : {-1.5f, 0.f, 0.7f, 1.8f})
        for (float y : {-1.2f, 0.4f}) {
            glm::dvec3 c;
            const glm::dvec3 e = cacheAt(cache, x, y, c);
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], expected, 0.03 * expected) << x << " " << y;
        }
    const Camera cam = downCamera(2.f, 60.f);
    for (RenderMode mode : {RenderMode::Path, RenderMode::Gather}) {
        const Image img = render(s, &cache, cam, mode, 24, 4);
        for (size_t i = 0; i < img.rgb.size(); ++i)
            ASSERT_NEAR(img.rgb[i], 0.5 / kPi * expected, 1e-4 * expected) << renderModeName(mode) << " " << i;
    }
    // The direct view reads the cache: its image mean against albedo / pi * E, 3%.
    const Image direct = render(s, &cache, cam, RenderMode::Direct, 24, 4);
    double mean = 0;
    for (float v : direct.rgb) mean += v;
    mean /= double(direct.rgb.size());
    EXPECT_NEAR(mean, 0.5 / kPi * expected, 0.03 * 0.5 / kPi * expected);
}

TEST(LightPhysics, ASunOfFiniteAngleOnAPlaneIsStillEPerpCosTheta) {
    // Blender's sun angle 20 degrees (a disc of half-angle 10 degrees, radiance E / (pi sin^2
    // 10)), tilted 30 degrees: the whole disc is above the plane's horizon, so E = E_perp cos 30
    // exactly (the integral of w over the cone is its axis times pi sin^2). Path mode: 64
    // stratified directions over the disc a pixel, whose cosine spans 0.77 .. 0.94: each pixel
    // within 1 %. Bake: as SunOnAPlaneIsEPerpCosTheta, 3 %.
    const float Eperp = 7.f, theta = float(kPi / 6);
    Scene s = plane(3.f, 0.5f);
    DirectionalLight sun{"sun", glm::vec3(std::sin(theta), 0.f, -std::cos(theta)), glm::vec3(Eperp)};
    sun.angle = float(20 * kPi / 180);
    s.directionalLights.push_back(sun);
    const double expected = Eperp * std::cos(theta);
    const Image img = render(s, nullptr, downCamera(2.f, 60.f), RenderMode::Path, 16, 64);
    for (size_t i = 0; i < img.rgb.size(); ++i)
        ASSERT_NEAR(img.rgb[i], 0.5 / kPi * expected, 0.01 * 0.5 / kPi * expected) << i;
    OctreeCache cache = bake(s, 96, 4000000, 0.2 - 0.5 * 6.0 / 95.0);
    for (float x : {-1.5f, 0.f, 1.8f}) {
        glm::dvec3 c;
        const glm::dvec3 e = cacheAt(cache, x, 0.4f, c);
        EXPECT_NEAR(e.x, expected, 0.03 * expected) << x;
    }
    // Its power through the photon disc: E pi R^2 x 2 / (1 + cos 10 degrees).
    const double R = boundingSphere(s).radius;
    EXPECT_NEAR(LightSet(s).totalPower().x, Eperp * kPi * R * R * 2 / (1 + std::cos(10 * kPi / 180)),
                1e-5 * Eperp * kPi * R * R);
}

TEST(LightPhysics, ASunOfFiniteAngleCastsItsPenumbra) {
    // A black half-plane (x < 0) 1 above the floor under a sun straight down of angle 16
    // degrees (half-angle alpha 8): at floor point x the visible part of the disc is the
    // directions w with x + w_x / w_z > 0; E(x) = L times the integral of w_z over it,
    // L = E / (pi sin^2 alpha), by quadrature here (400 x 400 cells in the cone's polar
    // coordinates). Full light beyond x = tan alpha = 0.14, dark before -0.14. Path mode, a
    // camera between them looking down, 256 spp. In the penumbra each light sample is seen or
    // not (steps of 1/256 of the full light), and the edge runs through ~16 of the pixel's 256
    // strata: one sigma ~0.8 % of the full light; tolerance 3 % of it (~4 sigma) per pixel.
    const float E = 5.f;
    const double alpha = 8 * kPi / 180;
    Scene s = plane(3.f, 0.5f);
    s.materials.push_back(Material{"black", glm::vec3(0.f)});
    test::addQuad(s, {-5, -5, 1}, {0, -5, 1}, {0, 5, 1}, {-5, 5, 1}, 1);
    DirectionalLight sun{"sun", glm::vec3(0, 0, -1), glm::vec3(E)};
    sun.angle = float(2 * alpha);
    s.directionalLights.push_back(sun);
    const double L = E / (kPi * std::sin(alpha) * std::sin(alpha));
    auto irradiance = [&](double x) {
        const int n = 400;
        double sum = 0;
        for (int i = 0; i < n; ++i) {
            const double t = alpha * (i + 0.5) / n;
            for (int j = 0; j < n; ++j) {
                const double phi = 2 * kPi * (j + 0.5) / n;
                const double wx = std::sin(t) * std::cos(phi), wz = std::cos(t);
                if (x + wx / wz > 0) sum += wz * std::sin(t);  // dw = sin t dt dphi
            }
        }
        return L * sum * (alpha / n) * (2 * kPi / n);
    };
    EXPECT_NEAR(irradiance(0.5), E, 1e-3 * E);  // the quadrature, in full light
    const int ramp = test::expectPenumbra(s, 0.5, E, 0.03, irradiance);
    EXPECT_GT(ramp, 8);  // the penumbra spans pixels
}

TEST(LightPhysics, AMirrorShowsASunsDisc) {
    // A smooth metal (F0 0.9) under a sun straight down of angle 20 degrees, seen from above
    // through a 8-degree field of view: every mirrored ray looks into the disc (at most 4
    // degrees off its axis, the disc's edge at 10), so every pixel is F L, L = E / (pi sin^2
    // 10 degrees), in direct mode, which follows the mirror ray alone (1 %).
    const float E = 3.f;
    Material metal{"metal", glm::vec3(0.9f)};
    metal.metallic = 1.f;
    metal.roughness = 0.f;
    Scene s;
    s.materials.push_back(metal);
    addQuad(s, {-3, -3, 0}, {3, -3, 0}, {3, 3, 0}, {-3, 3, 0}, 0);
    s.sourcePath = "mirror";
    DirectionalLight sun{"sun", glm::vec3(0, 0, -1), glm::vec3(E)};
    sun.angle = float(20 * kPi / 180);
    s.directionalLights.push_back(sun);
    const double L = E / (kPi * std::pow(std::sin(10 * kPi / 180), 2));
    const OctreeCache cache = bake(s, 32, 20000, 0.0);
    const Image img = render(s, &cache, downCamera(2.f, 8.f), RenderMode::Direct, 8, 4);
    for (size_t i = 0; i < img.rgb.size(); ++i) ASSERT_NEAR(img.rgb[i], 0.9 * L, 0.01 * 0.9 * L) << i;
}

TEST(LightPhysics, SunBelowTheHorizonOfASideLeavesItDark) {
    // Light travelling up (+z) reaches only the plane's underside. 1e6 photons, 64% of them
    // on the 16 m^2 plane; a kernel of h = 0.3 holds ~11000 (1 sigma ~1%). Tolerance 4%.
    Scene s = plane(2.f, 0.f);
    s.directionalLights.push_back({"", glm::vec3(0, 0, 1), glm::vec3(3.f)});
    OctreeCache cache = bake(s, 64, 1000000, 0.3 - 0.5 * 4.0 / 63.0);
    CacheQuery q(cache);
    EXPECT_EQ(q.lookup(openvdb::Vec3f(0.3f, 0.2f, 0.f), openvdb::Vec3f(0, 0, 1)), openvdb::Vec3f(0.f));
    EXPECT_NEAR(q.lookup(openvdb::Vec3f(0.3f, 0.2f, 0.f), openvdb::Vec3f(0, 0, -1))[0], 3.f, 0.12f);
}

// Spot at height h above the origin aimed straight down; irradiance on z = 0 at radius rho.
double spotIrradiance(double I, double h, double rho, double inner, double outer) {
    const double d2 = h * h + rho * rho, c = h / std::sqrt(d2);
    return I * spotFalloff(float(c), float(std::cos(inner)), float(std::cos(outer))) * c / d2;
}

TEST(LightPhysics, SpotConeEdgeOnAPlane) {
    // E = I falloff(theta) cos(theta) / d^2: I cos^3 / h^2 inside the inner cone, 0 beyond the
    // outer, t^2 times that between (t = (cos - cos outer) / (cos inner - cos outer)).
    const double I = 10, h = 1, inner = 20 * kPi / 180, outer = 35 * kPi / 180;
    Scene s = plane(2.f, 0.5f);
    s.spotLights.push_back({"spot", glm::vec3(0, 0, float(h)), glm::vec3(0, 0, -1), glm::vec3(float(I)),
                            float(inner), float(outer)});
    // Render, path mode: light sampling is exact per point, so each pixel is albedo / pi times
    // the pixel's mean irradiance; its 64 Sobol points against the 8x8 grid differ only where
    // E bends within a pixel. Tolerance 1% of the peak.
    const Camera cam = downCamera(3.f, 40.f);
    const int size = 48;
    const Image img = render(s, nullptr, cam, RenderMode::Path, size, 64);
    const PinholeCamera pc(cam, size, size);
    const double peak = I / (h * h);
    int insideInner = 0, between = 0, outside = 0;
    for (int py = 0; py < size; ++py)
        for (int px = 0; px < size; ++px) {
            const double E = pixelMean(pc, cam.eye, px, py, 8, [&](double x, double y) {
                return spotIrradiance(I, h, std::hypot(x, y), inner, outer);
            });
            const glm::vec3 d = pc.direction(px + 0.5f, py + 0.5f);
            const double rho = std::hypot(3.0 * d.x / -d.z, 3.0 * d.y / -d.z);
            const double angle = std::atan(rho / h);
            insideInner += angle < inner - 0.02;
            between += angle > inner + 0.02 && angle < outer - 0.02;
            outside += angle > outer + 0.02;
            const float v = img.rgb[(size_t(py) * size + size_t(px)) * 3];
            ASSERT_NEAR(v, 0.5 / kPi * E, 0.01 * 0.5 / kPi * peak) << px << " " << py << " angle " << angle;
            if (angle > outer + 0.02) {
                ASSERT_EQ(v, 0.f) << px << " " << py;
            }
        }
    EXPECT_GT(insideInner, 50);
    EXPECT_GT(between, 50);
    EXPECT_GT(outside, 50);

    // Bake: 4e6 photons all leave within the outer cone (power I * 2 pi [(1 - ci) + (ci - co)/3]
    // = 1.12 I) and land within rho = 0.7 (area 1.54): a kernel of h = 0.1 holds ~25000 at the
    // centre (1 sigma 0.6%); the blur bias h^2/16 laplacian(E)/E is ~0.6% at the centre and
    // larger on the ramp, so the centre and the inner cone take 3%, the ramp's middle 6%, and
    // beyond the outer cone, farther than the kernel from its edge, no photon lands at all.
    OctreeCache cache = bake(s, 128, 4000000, 0.1 - 0.5 * 4.0 / 127.0);
    for (double rho : {0.0, 0.2, 0.5, 1.0, 1.5}) {
        glm::dvec3 c;
        const glm::dvec3 e = cacheAt(cache, float(rho), 0.f, c);
        const double expected = spotIrradiance(I, h, glm::length(c), inner, outer);
        const double angle = std::atan(glm::length(c) / h);
        std::printf("spot cache rho %.3f angle %.1f deg: %.4f, expected %.4f\n", glm::length(c),
                    angle * 180 / kPi, e.x, expected);
        if (angle > outer + 0.15) {
            EXPECT_EQ(e.x, 0.0) << rho;
        } else if (angle < inner) {
            EXPECT_NEAR(e.x, expected, 0.03 * expected) << rho;
        } else {
            EXPECT_NEAR(e.x, expected, 0.06 * expected) << rho;
        }
    }
}

// Blender's spot edge (Cycles' spot_light_attenuation, written out here from Cycles' formula,
// not from vdb_bake's): smoothstep((cos - cos outer) / ((1 - cos outer) x blend)).
double blenderSpotIrradiance(double I, double h, double rho, double outer, double blend) {
    const double d2 = h * h + rho * rho, c = h / std::sqrt(d2);
    const double t = std::clamp((c - std::cos(outer)) / ((1 - std::cos(outer)) * blend), 0.0, 1.0);
    return I * t * t * (3 - 2 * t) * c / d2;
}

TEST(LightPhysics, BlenderSpotEdgeOnAPlane) {
    // As SpotConeEdgeOnAPlane with Blender's curve, blend 0.3 (the smoothstep band from 35
    // degrees in to ~29.3): path mode, each pixel albedo / pi times its mean irradiance, 1 % of
    // the peak; nothing beyond the outer cone.
    const double I = 10, h = 1, outer = 35 * kPi / 180, blend = 0.3;
    Scene s = plane(2.f, 0.5f);
    SpotLight spot{"spot", glm::vec3(0, 0, float(h)), glm::vec3(0, 0, -1), glm::vec3(float(I)), 0.f, float(outer)};
    spot.curve = SpotCurve::Blender;
    spot.blend = float(blend);
    s.spotLights.push_back(spot);
    const Camera cam = downCamera(3.f, 40.f);
    const int size = 48;
    const Image img = render(s, nullptr, cam, RenderMode::Path, size, 64);
    const PinholeCamera pc(cam, size, size);
    const double peak = I / (h * h);
    const double bandStart = std::acos(std::cos(outer) + (1 - std::cos(outer)) * blend);
    int flat = 0, band = 0;
    for (int py = 0; py < size; ++py)
        for (int px = 0; px < size; ++px) {
            const double E = pixelMean(pc, cam.eye, px, py, 8, [&](double x, double y) {
                return blenderSpotIrradiance(I, h, std::hypot(x, y), outer, blend);
            });
            const glm::vec3 d = pc.direction(px + 0.5f, py + 0.5f);
            const double angle = std::atan(std::hypot(3.0 * d.x / -d.z, 3.0 * d.y / -d.z) / h);
            flat += angle < bandStart - 0.01;
            band += angle > bandStart + 0.01 && angle < outer - 0.01;
            const float v = img.rgb[(size_t(py) * size + size_t(px)) * 3];
            ASSERT_NEAR(v, 0.5 / kPi * E, 0.01 * 0.5 / kPi * peak) << px << " " << py << " angle " << angle;
            if (angle > outer + 0.02) {
                ASSERT_EQ(v, 0.f) << px << " " << py;
            }
        }
    EXPECT_GT(flat, 50);
    EXPECT_GT(band, 20);
}

// View factor from a differential area to a parallel rectangle a x b at height c with one
// corner straight above it: (1 / 2 pi) [A / sqrt(1 + A^2) atan(B / sqrt(1 + A^2)) + B / sqrt(1
// + B^2) atan(A / sqrt(1 + B^2))], A = a / c, B = b / c (Howell's catalogue, C-11).
double cornerViewFactor(double a, double b, double c) {
    const double A = a / c, B = b / c;
    return (A / std::sqrt(1 + A * A) * std::atan(B / std::sqrt(1 + A * A)) +
            B / std::sqrt(1 + B * B) * std::atan(A / std::sqrt(1 + B * B))) /
           (2 * kPi);
}

TEST(LightPhysics, EnvironmentOnAnOpenPlaneIsPiL) {
    // A lone plane under a uniform sky of radiance L: E = pi L on both sides. Bake: 4e6 photons
    // from discs of radius R = 2.83 around the sphere of directions: a share 16 |cos| / (pi R^2)
    // hits, ~16% per side; a kernel of h = 0.3 holds ~11000 (1 sigma ~1%). Tolerance 3%.
    const float L = 0.5f;
    Scene s = plane(2.f, 0.f);
    s.environment.radiance = glm::vec3(L);
    OctreeCache cache = bake(s, 64, 4000000, 0.3 - 0.5 * 4.0 / 63.0);
    CacheQuery q(cache);
    for (float x : {-1.f, 0.f, 0.9f})
        for (int side : {1, -1}) {
            const openvdb::Vec3f e = q.lookup(openvdb::Vec3f(x, 0.3f, 0.f), openvdb::Vec3f(0, 0, float(side)));
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], kPi * L, 0.03 * kPi * L) << x << " side " << side;
        }
    // A camera ray that leaves the scene sees the sky: looking up from above the plane.
    Camera up = downCamera(1.f, 30.f);
    up.target = glm::vec3(0, 0, 2);
    for (RenderMode mode : {RenderMode::Path, RenderMode::Gather, RenderMode::Direct}) {
        const Image img = render(s, &cache, up, mode, 8, 2);
        for (float v : img.rgb) ASSERT_EQ(v, L) << renderModeName(mode);
    }
}

TEST(LightPhysics, EnvironmentUnderABlackRoofIsPiLTimesTheOpenSky) {
    // Floor z = 0 (albedo 0.5) under a black square roof [-1, 1]^2 at height c = 1: the floor
    // point (x, y) sees the sky except the roof, E = pi L (1 - F), F the sum of the four corner
    // view factors of the roof split at (x, y). Path and gather modes sample the sky by cosine
    // directions with shadow rays (each a Bernoulli of p = 1 - F ~0.45): 32x32 pixels at 64
    // shaded samples give the image mean to ~0.1%; tolerance 1%.
    const float L = 2.f, c = 1.f;
    Scene s = plane(3.f, 0.5f);
    s.materials.push_back(Material{"roof", glm::vec3(0.f), glm::vec3(0.f)});
    addQuad(s, {-1, -1, c}, {-1, 1, c}, {1, 1, c}, {1, -1, c}, 1);
    s.environment.radiance = glm::vec3(L);
    const Camera cam = downCamera(0.5f, 50.f);  // sees |x|, |y| < 0.23, all under the roof
    const int size = 32;
    const PinholeCamera pc(cam, size, size);
    double expected = 0;
    for (int py = 0; py < size; ++py)
        for (int px = 0; px < size; ++px)
            expected += pixelMean(pc, cam.eye, px, py, 8, [&](double x, double y) {
                const double F = cornerViewFactor(1 - x, 1 - y, c) + cornerViewFactor(1 + x, 1 - y, c) +
                                 cornerViewFactor(1 - x, 1 + y, c) + cornerViewFactor(1 + x, 1 + y, c);
                return 0.5 / kPi * kPi * L * (1 - F);
            });
    expected /= size * size;
    std::printf("roof: expected floor radiance %.5f (open sky %.5f)\n", expected, 0.5 * L);
    VoxelizeOptions vo;
    vo.resolution = 32;
    OctreeCache cache = voxelize(s, vo);  // gather mode reads it; its rays that hit the roof find 0
    for (RenderMode mode : {RenderMode::Path, RenderMode::Gather}) {
        const Image img = render(s, &cache, cam, mode, size, 64);
        double mean = 0;
        for (size_t i = 0; i < img.rgb.size(); i += 3) mean += img.rgb[i];
        mean /= size * size;
        std::printf("roof %s: %.5f\n", renderModeName(mode), mean);
        EXPECT_NEAR(mean, expected, 0.01 * expected) << renderModeName(mode);
    }
}

}  // namespace
}  // namespace vdb_bake
