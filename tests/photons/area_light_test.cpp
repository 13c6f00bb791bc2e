// Blender's area lights (scene.h's AreaLight: a rectangle or an ellipse emitting from one side,
// radiance power / (pi area)), and its point and spot lights with a radius, against analytic
// irradiance: the renderer's light sampling (path mode, whose estimate on a lone plane is
// exactly albedo / pi * E: every bounce ray leaves), the baked cache (photons), their
// reflection in a mirror, and what they are not (seen by the camera, an occluder). Statistical checks use fixed seeds and state their tolerance.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "light_test_views.h"
#include "test_bake.h"
#include "test_util.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/lights.h"

namespace vdb_bake {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Square plane z = 0, [-L, L]^2, CCW seen from +z, of @p m.
Scene plane(float L, const Material& m) {
    Scene s;
    s.materials.push_back(m);
    test::addQuad(s, {-L, -L, 0}, {L, -L, 0}, {L, L, 0}, {-L, L, 0}, 0);
    s.sourcePath = "plane";
    return s;
}
Scene plane(float L, float albedo) { return plane(L, Material{"floor", glm::vec3(albedo)}); }

// A light of @p shape, sizes @p sx x @p sy, centred at @p c, lighting -z, its local X along +x.
AreaLight light(AreaShape shape, glm::vec3 c, float sx, float sy, float power) {
    AreaLight l;
    l.name = "panel";
    l.position = c;
    l.direction = glm::vec3(0, 0, -1);
    l.xAxis = glm::vec3(1, 0, 0);
    l.sizeX = sx;
    l.sizeY = sy;
    l.shape = shape;
    l.power = glm::vec3(power);
    return l;
}

// View factor from a differential area to a parallel rectangle [0, X] x [0, Y] at height c
// with its corner (0, 0) straight above it, signed by the signs of X and Y (Howell's catalogue,
// C-11: (1 / 2 pi) [A / sqrt(1 + A^2) atan(B / sqrt(1 + A^2)) + B / sqrt(1 + B^2) atan(A /
// sqrt(1 + B^2))], A = |X| / c, B = |Y| / c).
double cornerFactor(double X, double Y, double c) {
    const double A = std::abs(X) / c, B = std::abs(Y) / c;
    const double f = (A / std::sqrt(1 + A * A) * std::atan(B / std::sqrt(1 + A * A)) +
                      B / std::sqrt(1 + B * B) * std::atan(A / std::sqrt(1 + B * B))) /
                     (2 * kPi);
    return (X < 0) == (Y < 0) ? f : -f;
}

// Irradiance at (x, y, 0) from a Lambertian rectangle [x0, x1] x [y0, y1] at height h facing
// down, of power P: E = pi L F = P F / A, F by superposition of four corner rectangles.
double rectangleIrradiance(double P, double x0, double x1, double y0, double y1, double h,
                           double x, double y) {
    const double F = cornerFactor(x1 - x, y1 - y, h) - cornerFactor(x0 - x, y1 - y, h) -
                     cornerFactor(x1 - x, y0 - y, h) + cornerFactor(x0 - x, y0 - y, h);
    return P * F / ((x1 - x0) * (y1 - y0));
}

// The same for an ellipse of semi-axes a (along x) and b centred above (cx, cy) at height h,
// by midpoint quadrature of L cos^2 / d^2 = L h^2 / d^4 over it in scaled polar coordinates
// (80 x 160 cells; the integrand is smooth for h ~ a: error ~1e-4).
double ellipseIrradiance(double P, double a, double b, double cx, double cy, double h, double x,
                         double y) {
    const double L = P / (kPi * (kPi * a * b));  // P / (pi A), A = pi a b
    const int nr = 80, nphi = 160;
    double sum = 0;
    for (int i = 0; i < nr; ++i) {
        const double r = (i + 0.5) / nr;
        for (int j = 0; j < nphi; ++j) {
            const double phi = 2 * kPi * (j + 0.5) / nphi;
            const double dx = cx + a * r * std::cos(phi) - x, dy = cy + b * r * std::sin(phi) - y;
            const double d2 = dx * dx + dy * dy + h * h;
            sum += h * h / (d2 * d2) * r;  // dA = a b r dr dphi
        }
    }
    return L * sum * a * b * (1.0 / nr) * (2 * kPi / nphi);
}

using test::downCamera;
using test::pixelMean;
using test::render;

// Renders @p s from above in path mode (32 x 32, 256 spp) and compares each 4 x 4 block of
// pixels with albedo / pi times the block's mean irradiance @p E(x, y) (at gridPoints^2 points
// a pixel; 1: its centre), within @p blockTol of
// the peak, and the whole image's mean within @p meanTol of its expectation.
template <typename F>
void expectPathMatches(const Scene& s, float albedo, double peak, double blockTol, double meanTol,
                       int gridPoints, F&& E) {
    const Camera cam = downCamera(3.f, 60.f);
    const int size = 32;
    const Image img = render(s, nullptr, cam, RenderMode::Path, size, 256);
    const PinholeCamera pc(cam, size, size);
    std::vector<double> expected(size_t(size) * size);
    for (int py = 0; py < size; ++py)
        for (int px = 0; px < size; ++px)
            expected[size_t(py) * size + size_t(px)] =
                albedo / kPi * pixelMean(pc, cam.eye, px, py, gridPoints, E);
    double meanImg = 0, meanRef = 0;
    for (int by = 0; by < size; by += 4)
        for (int bx = 0; bx < size; bx += 4) {
            double a = 0, b = 0;
            for (int y = by; y < by + 4; ++y)
                for (int x = bx; x < bx + 4; ++x) {
                    a += img.rgb[(size_t(y) * size + size_t(x)) * 3];
                    b += expected[size_t(y) * size + size_t(x)];
                }
            meanImg += a;
            meanRef += b;
            EXPECT_NEAR(a / 16, b / 16, blockTol * albedo / kPi * peak) << "block " << bx << " " << by;
        }
    std::printf("image mean %.6g, analytic %.6g (ratio %.5f)\n", meanImg / (size * size),
                meanRef / (size * size), meanImg / meanRef);
    EXPECT_NEAR(meanImg / meanRef, 1.0, meanTol);
}

TEST(AreaLight, RectangleOverAPlaneIsItsViewFactor) {
    // A 1.5 x 0.8 rectangle of 40 W at height 1: E = P F / A, F from Howell's corner formula.
    // Path mode: 256 stratified light samples per pixel, 4096 per 4 x 4 block, on a light whose
    // cos^2 / d^2 varies by ~2x over it: 1 sigma per block well under 0.5 % of the peak;
    // tolerance 2 % of the peak per block, 0.5 % on the image mean (1 sigma ~0.05 %).
    const double P = 40, h = 1, sx = 1.5, sy = 0.8;
    Scene s = plane(3.f, 0.5f);
    s.areaLights.push_back(light(AreaShape::Rectangle, glm::vec3(0.2f, -0.1f, float(h)), float(sx), float(sy), float(P)));
    const double x0 = 0.2 - sx / 2, x1 = 0.2 + sx / 2, y0 = -0.1 - sy / 2, y1 = -0.1 + sy / 2;
    const double peak = rectangleIrradiance(P, x0, x1, y0, y1, h, 0.2, -0.1);
    expectPathMatches(s, 0.5f, peak, 0.02, 0.005, 8, [&](double x, double y) {
        return rectangleIrradiance(P, x0, x1, y0, y1, h, x, y);
    });
    // The power: all of P leaves the front (a Lambertian surface of L = P / (pi A)).
    const LightSet lights(s);
    EXPECT_NEAR(lights.totalPower().x, P, 1e-5 * P);
    EXPECT_NEAR(lights.lights()[0].radiance.x, P / (kPi * sx * sy), 1e-5 * P / (kPi * sx * sy));
}

TEST(AreaLight, DiskAndEllipseMatchTheirIntegrals) {
    // A disk of radius 0.6 on its axis: E = P / (pi (R^2 + h^2)) (pi L sin^2 of its half-angle).
    // An ellipse of 1.6 x 0.6 turned 90 degrees (its local X along world y) off the image's
    // centre: E by quadrature. Tolerances as for the rectangle.
    const double P = 25, h = 0.9, R = 0.6;
    {
        Scene s = plane(3.f, 0.5f);
        s.areaLights.push_back(light(AreaShape::Ellipse, glm::vec3(0, 0, float(h)), float(2 * R), float(2 * R), float(P)));
        const double onAxis = P / (kPi * (R * R + h * h));
        EXPECT_NEAR(ellipseIrradiance(P, R, R, 0, 0, h, 0, 0), onAxis, 1e-4 * onAxis);  // the quadrature
        expectPathMatches(s, 0.5f, onAxis, 0.02, 0.005, 1, [&](double x, double y) {
            return ellipseIrradiance(P, R, R, 0, 0, h, x, y);
        });
    }
    Scene s = plane(3.f, 0.5f);
    AreaLight e = light(AreaShape::Ellipse, glm::vec3(0.3f, 0.2f, float(h)), 1.6f, 0.6f, float(P));
    e.xAxis = glm::vec3(0, 1, 0);  // size x 1.6 along world y
    s.areaLights.push_back(e);
    const double peak = ellipseIrradiance(P, 0.3, 0.8, 0.3, 0.2, h, 0.3, 0.2);
    expectPathMatches(s, 0.5f, peak, 0.02, 0.005, 1, [&](double x, double y) {
        return ellipseIrradiance(P, 0.3, 0.8, 0.3, 0.2, h, x, y);
    });
}

TEST(AreaLight, PhotonsBakeTheViewFactor) {
    // 4e6 photons from a 2 x 2 rectangle of 10 W at height 1, all towards the 6 x 6 plane (most
    // land on it): under the light E ~ 0.14 P, so a kernel of h = 0.2 holds ~70000 photons
    // (1 sigma ~0.5 %); the blur bias h^2/16 laplacian(E)/E is ~1 % under the light's middle and
    // larger near its edge's ramp. Tolerance 3 % at points under the light, 5 % farther out.
    const double P = 10, h = 1;
    Scene s = plane(3.f, 0.5f);
    s.areaLights.push_back(light(AreaShape::Rectangle, glm::vec3(0, 0, float(h)), 2.f, 2.f, float(P)));
    const OctreeCache cache = test::bake(s, 96, 4000000, 0.2 - 0.5 * 6.0 / 95.0);
    CacheQuery q(cache);
    for (const auto& [x, y, tol] : {std::array<double, 3>{0.0, 0.0, 0.03}, {0.5, -0.3, 0.03},
                                    {-0.6, 0.6, 0.03}, {1.6, 0.2, 0.05}, {-1.5, -1.8, 0.05}}) {
        const openvdb::Vec3d c = cache.transform().indexToWorld(
            cache.transform().worldToIndexCellCentered(openvdb::Vec3d(x, y, 0.0)));
        const double expected = rectangleIrradiance(P, -1, 1, -1, 1, h, c.x(), c.y());
        const openvdb::Vec3f e = q.lookup(openvdb::Vec3f(float(x), float(y), 0.f), openvdb::Vec3f(0, 0, 1));
        std::printf("area light cache (%.2f, %.2f): %.5f, expected %.5f\n", c.x(), c.y(), e[0], expected);
        EXPECT_NEAR(e[0], expected, tol * expected) << x << " " << y;
    }
    // Its back is dark: nothing reaches the plane's underside.
    EXPECT_EQ(q.lookup(openvdb::Vec3f(0.1f, 0.1f, 0.f), openvdb::Vec3f(0, 0, -1)), openvdb::Vec3f(0.f));
}

TEST(AreaLight, PhotonsLeaveItsFrontFromUniformPointsWithCosineDirections) {
    // 200000 photons from an ellipse of 2 x 1 at z = 1: every origin inside it, every direction
    // on its lit side; the mean cosine to its normal 2/3 and the mean of (x/a)^2 + (y/b)^2 1/2
    // (uniform over the area); 1 sigma ~0.0005 each, tolerance 0.004. Each carries the total.
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    s.areaLights.push_back(light(AreaShape::Ellipse, glm::vec3(0, 0, 1), 2.f, 1.f, 3.f));
    const LightSet lights(s);
    Rng rng(5, 0);
    const int n = 200000;
    double cosSum = 0, r2Sum = 0;
    for (int i = 0; i < n; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        const double r2 = double(e.origin.x) * e.origin.x + 4.0 * e.origin.y * e.origin.y;
        ASSERT_LE(r2, 1.0 + 1e-5) << i;
        ASSERT_NEAR(e.origin.z, 1.0, 1e-4);
        ASSERT_LT(e.direction.z, 0.f);
        cosSum += -e.direction.z;
        r2Sum += r2;
        ASSERT_NEAR(e.power.x, 3.f, 1e-5f);
    }
    EXPECT_NEAR(cosSum / n, 2.0 / 3.0, 0.004);
    EXPECT_NEAR(r2Sum / n, 0.5, 0.004);
}

// A mirror's view of a light: the pixels of @p img whose four corner rays all meet the light
// (@p met) are each within @p tol of @p expected (tol < 0: not checked one by one) and their mean
// within @p meanTol of it; those whose corners all miss it are black. More than @p minInside and
// @p minOutside of each.
template <typename F>
void expectMirrorShows(const Image& img, int size, F&& met, double expected, double tol,
                       double meanTol, int minInside, int minOutside, const char* what) {
    int inside = 0, outside = 0;
    double sum = 0;
    for (int py = 0; py < size; ++py)
        for (int px = 0; px < size; ++px) {
            const bool all = met(px, py) && met(px + 1, py) && met(px, py + 1) && met(px + 1, py + 1);
            const bool none = !met(px, py) && !met(px + 1, py) && !met(px, py + 1) && !met(px + 1, py + 1);
            const float v = img.rgb[(size_t(py) * size + size_t(px)) * 3];
            if (all) {
                ++inside;
                sum += v;
                if (tol >= 0) ASSERT_NEAR(v, expected, tol * expected) << what << " " << px << " " << py;
            } else if (none) {
                ++outside;
                ASSERT_NEAR(v, 0.f, 1e-3 * expected) << what << " " << px << " " << py;
            }
        }
    EXPECT_GT(inside, minInside) << what;
    EXPECT_GT(outside, minOutside) << what;
    std::printf("%s: mean of the %d pixels that see the light %.5f, expected %.5f\n", what, inside,
                sum / inside, expected);
    EXPECT_NEAR(sum / inside, expected, meanTol * expected) << what;
}

TEST(AreaLight, AMirrorShowsItAtItsRadianceInEveryMode) {
    // A smooth white-ish metal (F0 0.9, roughness 0) under a 1 x 1 light of 30 W at height 1,
    // seen from 3 above: the pixels whose mirrored rays all meet the light show F L, L = P /
    // (pi A); Schlick's Fresnel at under 10 degrees adds < 1e-6. Those that all miss it show
    // nothing (black sky, no diffuse lobe). The camera's own rays pass through the light, which
    // it does not see. Direct mode follows the mirror ray alone: each such pixel within 1 % (the
    // sharpest GGX lobe is not a delta: its spread reaches past a pixel's edge by a hair). Path
    // mode plays Russian roulette on the bounce (survival 0.9): a sample is 0 or F L / 0.9,
    // relative sigma 1/3: 4.2 % per pixel of 64 samples, ~0.5 % over the ~60 pixels; gather
    // mode weighs the mirror ray against light samples, the rare one that lands in the sharp
    // lobe heavy. Both by the mean of those pixels, within 2.5 %, and each pixel within 25 %
    // (path: 6 sigma) and 10 % (gather).
    Material metal{"metal", glm::vec3(0.9f)};
    metal.metallic = 1.f;
    metal.roughness = 0.f;
    Scene s = plane(3.f, metal);
    const float P = 30.f;
    s.areaLights.push_back(light(AreaShape::Rectangle, glm::vec3(0, 0, 1), 1.f, 1.f, P));
    const double L = P / kPi;
    const Camera cam = downCamera(3.f, 40.f);
    const int size = 24;
    const PinholeCamera pc(cam, size, size);
    // The ray from the eye (0, 0, 3) to (x, y, 0), mirrored, rises 1 over a run of |(x, y)| / 3:
    // it meets z = 1 at (x, y) 4/3.
    auto metAt = [&](float px, float py) {
        const glm::vec3 d = pc.direction(px, py);
        const float t = -3.f / d.z;
        const glm::vec2 q = glm::vec2(t * d.x, t * d.y) * (1.f + 1.f / 3.f);
        return std::abs(q.x) < 0.5f && std::abs(q.y) < 0.5f;
    };
    const OctreeCache cache = test::bake(s, 32, 20000, 0.0);
    for (RenderMode mode : {RenderMode::Direct, RenderMode::Gather, RenderMode::Path}) {
        const bool path = mode == RenderMode::Path;
        const Image img = render(s, path ? nullptr : &cache, cam, mode, size, mode == RenderMode::Direct ? 4 : 64);
        const double tol = mode == RenderMode::Direct ? 0.01 : path ? 0.25 : 0.1;
        expectMirrorShows(img, size, metAt, 0.9 * L, tol, 0.025, 30, 100, renderModeName(mode));
    }
}

TEST(AreaLight, ItCastsNoShadowAndTheCameraDoesNotSeeIt) {
    // A sun straight down on a plane, and between them a 1 x 1 area light facing up: the plane's
    // irradiance is the sun's alone, E everywhere, in path mode exactly (light sampling of a sun
    // is deterministic; the area light lights only the sky side), and the bake is the bake of
    // the scene without it, bit for bit (its photons pass through). Its power is 1e-6 W, so
    // light sampling all but never picks it (p ~ 4e-9; no photon of these 1e6 does): what is
    // tested is that it blocks nothing, whatever its power.
    const float E = 4.f;
    Scene s = plane(3.f, 0.5f);
    s.directionalLights.push_back({"sun", glm::vec3(0, 0, -1), glm::vec3(E)});
    AreaLight up = light(AreaShape::Rectangle, glm::vec3(0, 0, 1), 1.f, 1.f, 1e-6f);
    up.direction = glm::vec3(0, 0, 1);
    s.areaLights.push_back(up);
    const Image img = render(s, nullptr, downCamera(3.f, 40.f), RenderMode::Path, 16, 4);
    for (size_t i = 0; i < img.rgb.size(); ++i) ASSERT_NEAR(img.rgb[i], 0.5 / kPi * E, 1e-4 * E) << i;
    Scene open = s;
    open.areaLights.clear();
    const OctreeCache cache = test::bake(s, 64, 1000000, 0.3 - 0.5 * 6.0 / 63.0);
    const OctreeCache without = test::bake(open, 64, 1000000, 0.3 - 0.5 * 6.0 / 63.0);
    CacheQuery q(cache), qw(without);
    for (float x : {0.f, 0.2f, -0.4f, 1.5f}) {
        const openvdb::Vec3f p(x, 0.1f, 0.f), n(0, 0, 1);
        EXPECT_EQ(q.lookup(p, n), qw.lookup(p, n)) << x;
        EXPECT_GT(q.lookup(p, n)[0], 0.9f * E) << x;
    }
    // A camera under a 40 W light looking up into its lit side sees the black sky through it
    // (the light would be L = 40 / pi there), in every mode.
    Scene lit = plane(3.f, 0.5f);
    lit.areaLights.push_back(light(AreaShape::Rectangle, glm::vec3(0, 0, 1), 1.f, 1.f, 40.f));
    Camera upCam = downCamera(0.5f, 20.f);
    upCam.target = glm::vec3(0, 0, 2);
    const OctreeCache litCache = test::bake(lit, 32, 20000, 0.0);
    for (RenderMode mode : {RenderMode::Direct, RenderMode::Gather, RenderMode::Path}) {
        const Image view = render(lit, mode == RenderMode::Path ? nullptr : &litCache, upCam, mode, 8, 4);
        for (size_t i = 0; i < view.rgb.size(); ++i) ASSERT_EQ(view.rgb[i], 0.f) << renderModeName(mode) << " " << i;
    }
}


// ---- Point and spot lights with a radius (Blender's): a sphere, or with Blender's soft
// falloff (its default) a disc facing each receiver, of radiance I / (pi r^2). ----

// Irradiance at (x, y, 0) (normal +z) from a disc of radius r centred at c facing the point, of
// radiance L f(w) along the direction w from the disc's point to the receiver: midpoint
// quadrature in polar coordinates (100 x 100 cells; the integrand is smooth).
template <typename F>
double facingDiscIrradiance(double L, double r, const glm::dvec3& c, double x, double y, F&& f) {
    const glm::dvec3 p(x, y, 0);
    const glm::dvec3 nd = glm::normalize(p - c);
    const glm::dvec3 t = glm::normalize(glm::cross(nd, std::abs(nd.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0)));
    const glm::dvec3 b = glm::cross(nd, t);
    const int n = 100;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
        const double rho = r * (i + 0.5) / n;
        for (int j = 0; j < n; ++j) {
            const double phi = 2 * kPi * (j + 0.5) / n;
            const glm::dvec3 q = c + rho * (std::cos(phi) * t + std::sin(phi) * b);
            const glm::dvec3 d = p - q;
            const double len = glm::length(d);
            const double cosx = q.z / len, cosl = glm::dot(nd, d) / len;
            if (cosx > 0 && cosl > 0) sum += f(d / len) * cosx * cosl / (len * len) * rho;
        }
    }
    return L * sum * (r / n) * (2 * kPi / n);
}

PointLight roundPoint(glm::vec3 c, float power, float radius, bool soft) {
    PointLight l{c, glm::vec3(power), "bulb"};
    l.radius = radius;
    l.softFalloff = soft;
    return l;
}

TEST(LightRadius, ASoftFalloffLightIsADiscFacingEachReceiver) {
    // Blender's default: a point light of radius r is a disc of radiance P / (4 pi^2 r^2)
    // facing the receiver; on its axis E = I / (h^2 + r^2), not the point's (or sphere's)
    // I / h^2: with r = 0.5 at h = 1, 0.8 of it. A spot of radius 0.3 likewise, its cone's
    // Blender edge (blend 0.3) taken along each direction from the disc. Path mode as for the
    // area lights: 2 % of the peak per 4 x 4 block, 0.5 % on the image's mean.
    const double P = 30, h = 1, r = 0.5, I = P / (4 * kPi);
    Scene s = plane(3.f, 0.5f);
    s.pointLights.push_back(roundPoint(glm::vec3(0.2f, -0.1f, float(h)), float(P), float(r), true));
    const glm::dvec3 c(0.2, -0.1, h);
    const double L = I / (kPi * r * r);
    const auto one = [](const glm::dvec3&) { return 1.0; };
    const double onAxis = I / (h * h + r * r);
    EXPECT_NEAR(facingDiscIrradiance(L, r, c, 0.2, -0.1, one), onAxis, 1e-4 * onAxis);  // the quadrature
    expectPathMatches(s, 0.5f, onAxis, 0.02, 0.005, 1, [&](double x, double y) {
        return facingDiscIrradiance(L, r, c, x, y, one);
    });

    Scene t = plane(3.f, 0.5f);
    SpotLight spot;
    spot.name = "spot";
    spot.position = glm::vec3(-0.1f, 0.1f, 1.2f);
    spot.direction = glm::normalize(glm::vec3(0.2f, 0.f, -1.f));
    spot.intensity = glm::vec3(4.f);
    spot.outerAngle = float(35 * kPi / 180);
    spot.curve = SpotCurve::Blender;
    spot.blend = 0.3f;
    spot.innerAngle = (1.f - spot.blend) * spot.outerAngle;
    spot.radius = 0.3f;
    t.spotLights.push_back(spot);
    const SpotProfile profile = spotProfile(spot);
    const glm::dvec3 axis(spot.direction), sc(spot.position);
    const double Ls = 4.0 / (kPi * 0.3 * 0.3);
    const auto cone = [&](const glm::dvec3& w) { return double(profile.falloff(float(glm::dot(axis, w)))); };
    const double peak = facingDiscIrradiance(Ls, 0.3, sc, sc.x + 1.2 * 0.2, sc.y, cone);
    expectPathMatches(t, 0.5f, peak, 0.02, 0.005, 1, [&](double x, double y) {
        return facingDiscIrradiance(Ls, 0.3, sc, x, y, cone);
    });
}

TEST(LightRadius, ASphereLightOnAPlaneIsItsPointLight) {
    // Without soft falloff the light is a sphere of radiance I / (pi r^2): wherever it is wholly
    // above the horizon it lights a plane exactly as the point would, E = I h / d^3.
    const double P = 30, h = 1, r = 0.5, I = P / (4 * kPi);
    Scene s = plane(3.f, 0.5f);
    s.pointLights.push_back(roundPoint(glm::vec3(0.2f, -0.1f, float(h)), float(P), float(r), false));
    expectPathMatches(s, 0.5f, I / (h * h), 0.02, 0.005, 4, [&](double x, double y) {
        const double dx = x - 0.2, dy = y + 0.1, d2 = dx * dx + dy * dy + h * h;
        return I * h / (d2 * std::sqrt(d2));
    });
}

TEST(LightRadius, ASphereLightCastsItsPenumbra) {
    // A sphere of radius 0.15 at height 2 over a black half-plane (x < 0) at height 1: at floor
    // point x the light is the cone of directions to the sphere (half-angle asin(r / D)) minus
    // those that cross z = 1 at x' < 0; E(x) = L times the integral of w_z over the rest, by
    // quadrature (300 x 300 cells). The penumbra is ~2 r h / (H - h) = 0.3 wide about x = 0.
    // Path mode, a camera under the half-plane looking down, 256 spp: as for the sun's
    // penumbra, 3 % of the full light per pixel.
    const double P = 100, H = 2, r = 0.15, I = P / (4 * kPi), L = I / (kPi * r * r);
    Scene s = plane(3.f, 0.5f);
    s.materials.push_back(Material{"black", glm::vec3(0.f)});
    test::addQuad(s, {-5, -5, 1}, {0, -5, 1}, {0, 5, 1}, {-5, 5, 1}, 1);
    s.pointLights.push_back(roundPoint(glm::vec3(0, 0, float(H)), float(P), float(r), false));
    auto irradiance = [&](double x) {
        const glm::dvec3 toC = glm::dvec3(0, 0, H) - glm::dvec3(x, 0, 0);
        const double D = glm::length(toC), alpha = std::asin(r / D);
        const glm::dvec3 a = toC / D, t = glm::normalize(glm::cross(a, glm::dvec3(0, 1, 0))),
                         b = glm::cross(a, t);
        const int n = 300;
        double sum = 0;
        for (int i = 0; i < n; ++i) {
            const double th = alpha * (i + 0.5) / n;
            for (int j = 0; j < n; ++j) {
                const double phi = 2 * kPi * (j + 0.5) / n;
                const glm::dvec3 w = std::cos(th) * a + std::sin(th) * (std::cos(phi) * t + std::sin(phi) * b);
                if (x + w.x / w.z > 0) sum += w.z * std::sin(th);
            }
        }
        return L * sum * (alpha / n) * (2 * kPi / n);
    };
    const double full = I / (H * H);
    EXPECT_NEAR(irradiance(0.5) / (I * H / std::pow(0.25 + H * H, 1.5)), 1.0, 2e-3);  // the quadrature
    const int ramp = test::expectPenumbra(s, 0.5, full, 0.03, irradiance);
    EXPECT_GT(ramp, 12);  // the penumbra spans pixels
}

TEST(LightRadius, PhotonsBakeADiscFacingEachReceiver) {
    // 1.2e7 photons from a soft-falloff point light of 10 W, radius 0.6, at height 1 over the
    // 6 x 6 plane: E by facingDiscIrradiance (on the axis I / 1.36, 26 % under a point's). Half
    // the photons go up and are lost, so at the farthest point (E ~0.046) a kernel of h ~0.17
    // holds ~5000 photons: 1 sigma ~1.5 % with the kernel's weights. The kernel's blur as for
    // the area light's bake: 3 % under the light, 5 % farther out.
    const double P = 10, h = 1, r = 0.6, I = P / (4 * kPi), L = I / (kPi * r * r);
    Scene s = plane(3.f, 0.5f);
    s.pointLights.push_back(roundPoint(glm::vec3(0, 0, float(h)), float(P), float(r), true));
    const OctreeCache cache = test::bake(s, 96, 12000000, 0.2 - 0.5 * 6.0 / 95.0);
    CacheQuery q(cache);
    const auto one = [](const glm::dvec3&) { return 1.0; };
    for (const auto& [x, y, tol] : {std::array<double, 3>{0.0, 0.0, 0.03}, {0.5, -0.3, 0.03},
                                    {-0.6, 0.6, 0.03}, {1.6, 0.2, 0.05}, {-1.5, -1.8, 0.05}}) {
        const openvdb::Vec3d c = cache.transform().indexToWorld(
            cache.transform().worldToIndexCellCentered(openvdb::Vec3d(x, y, 0.0)));
        const double expected = facingDiscIrradiance(L, r, glm::dvec3(0, 0, h), c.x(), c.y(), one);
        const openvdb::Vec3f e = q.lookup(openvdb::Vec3f(float(x), float(y), 0.f), openvdb::Vec3f(0, 0, 1));
        std::printf("round light cache (%.2f, %.2f): %.5f, expected %.5f\n", c.x(), c.y(), e[0], expected);
        EXPECT_NEAR(e[0], expected, tol * expected) << x << " " << y;
    }
}

TEST(LightRadius, SpherePhotonsLeaveItsSurfaceLikeALambertianSphere) {
    // 200000 photons from a sphere light of radius 0.4: each starts on the sphere and leaves
    // outwards, at an angle to its normal whose mean cosine is 2/3 (Lambertian); 1 sigma
    // ~0.0005, tolerance 0.004. Each carries the total power.
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    s.pointLights.push_back(roundPoint(glm::vec3(0.5f, 0.5f, 1.f), 3.f, 0.4f, false));
    const LightSet lights(s);
    Rng rng(7, 0);
    const int n = 200000;
    double cosSum = 0;
    for (int i = 0; i < n; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        const glm::vec3 off = e.origin - glm::vec3(0.5f, 0.5f, 1.f);
        ASSERT_NEAR(glm::length(off), 0.4f, 1e-5f) << i;
        const float c = glm::dot(off / 0.4f, e.direction);
        ASSERT_GE(c, -1e-5f) << i;
        cosSum += c;
        ASSERT_NEAR(e.power.x, 3.f, 1e-5f);
    }
    EXPECT_NEAR(cosSum / n, 2.0 / 3.0, 0.004);
}

TEST(LightRadius, AMirrorShowsItsDisc) {
    // A smooth metal (F0 0.9) under a soft-falloff point light of radius 0.3 at height 1, seen
    // from 3 above: a mirrored ray from floor point p meets the disc facing p when it passes
    // within 0.3 of the centre in that disc's plane; those pixels show F L, L = P / (4 pi^2
    // r^2), in direct mode within 1 % and in path mode by their mean within 2.5 % (as for the
    // area light's mirror); the pixels whose rays all miss show nothing.
    Material metal{"metal", glm::vec3(0.9f)};
    metal.metallic = 1.f;
    metal.roughness = 0.f;
    Scene s = plane(3.f, metal);
    const float P = 30.f, r = 0.3f;
    s.pointLights.push_back(roundPoint(glm::vec3(0, 0, 1), P, r, true));
    const double L = P / (4 * kPi * kPi * r * r);
    const Camera cam = downCamera(3.f, 30.f);
    const int size = 24;
    const PinholeCamera pc(cam, size, size);
    auto metAt = [&](float px, float py) {
        const glm::dvec3 d(pc.direction(px, py));
        const glm::dvec3 p = glm::dvec3(cam.eye) + (-3.0 / d.z) * d;
        const glm::dvec3 m(d.x, d.y, -d.z), c(0, 0, 1);
        const glm::dvec3 nd = glm::normalize(p - c);
        const double t = glm::dot(c - p, nd) / glm::dot(m, nd);
        return t > 0 && glm::length(p + t * m - c) < r;
    };
    const OctreeCache cache = test::bake(s, 32, 20000, 0.0);
    for (RenderMode mode : {RenderMode::Direct, RenderMode::Path}) {
        const bool path = mode == RenderMode::Path;
        const Image img = render(s, path ? nullptr : &cache, cam, mode, size, path ? 64 : 4);
        expectMirrorShows(img, size, metAt, 0.9 * L, path ? -1.0 : 0.01, 0.025, 20, 100, renderModeName(mode));
    }
}

}  // namespace
}  // namespace vdb_bake
