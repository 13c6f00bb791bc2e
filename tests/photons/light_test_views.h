// Helpers of the light tests (light_physics_test.cpp, area_light_test.cpp): a camera looking
// straight down, a square render of a scene, and a pixel's mean of a function over the plane
// z = 0.
#pragma once

#include <cmath>

#include "test_bake.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/lights.h"

namespace vdb_bake::test {

// A camera straight above the origin at @p height looking down (-z), image +x to the right.
inline Camera downCamera(float height, float fovDegrees) {
    Camera c;
    c.name = "down";
    c.eye = glm::vec3(0, 0, height);
    c.target = glm::vec3(0, 0, 0);
    c.up = glm::vec3(0, 1, 0);
    c.fovDegrees = fovDegrees;
    return c;
}

// @p s from @p cam, size x size pixels, @p spp rays a pixel (all shaded), 4 gather rays.
inline Image render(const Scene& s, const OctreeCache* cache, const Camera& cam, RenderMode mode,
                    int size, int spp) {
    EmbreeScene rt(s);
    LightSet lights(s);
    PinholeCamera camera(cam, size, size);
    RenderOptions o;
    o.mode = mode;
    o.width = o.height = size;
    o.spp = spp;
    o.shadeSpp = spp;
    o.gatherRays = 4;
    return renderImage(rt, lights, cache, camera, o);
}

// Mean over pixel (px, py) of f at the points of the plane z = 0 that an n x n grid of rays
// through it hits.
template <typename F>
double pixelMean(const PinholeCamera& cam, const glm::vec3& eye, int px, int py, int n, F&& f) {
    double sum = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const glm::vec3 d = cam.direction(float(px) + (i + 0.5f) / n, float(py) + (j + 0.5f) / n);
            const double t = -double(eye.z) / d.z;
            sum += f(double(eye.x) + t * d.x, double(eye.y) + t * d.y);
        }
    return sum / (n * n);
}

// Renders @p s in path mode (256 spp, 32 x 32) from a camera 0.6 above the plane z = 0 looking
// down (40 degrees), under an occluder whose shadow edge runs along y, and checks every fifth
// row of each pixel column against albedo / pi times the column's mean of @p E(x) (E varies
// along x only; 8 points across the pixel), within @p tol of albedo / pi times @p full.
// Returns the number of columns in the penumbra (E between 5 % and 95 % of full).
template <typename F>
int expectPenumbra(const Scene& s, double albedo, double full, double tol, F&& E) {
    Camera cam = downCamera(0.6f, 40.f);
    const int size = 32;
    const Image img = render(s, nullptr, cam, RenderMode::Path, size, 256);
    const PinholeCamera pc(cam, size, size);
    const double k = albedo / 3.14159265358979323846;
    int ramp = 0;
    for (int px = 0; px < size; ++px) {
        double Em = 0;
        for (int j = 0; j < 8; ++j) {
            const glm::vec3 d = pc.direction(float(px) + (j + 0.5f) / 8, size / 2.f);
            Em += E(0.6 * d.x / -d.z) / 8;
        }
        ramp += Em > 0.05 * full && Em < 0.95 * full;
        for (int py = 0; py < size; py += 5) {
            const float v = img.rgb[(size_t(py) * size + size_t(px)) * 3];
            EXPECT_NEAR(v, k * Em, tol * k * full) << "pixel " << px << " " << py;
            if (std::abs(v - k * Em) > tol * k * full) return ramp;  // one failure is enough
        }
    }
    return ramp;
}

}  // namespace vdb_bake::test
