// Helpers of the light tests (light_physics_test.cpp, area_light_test.cpp): a camera looking
// straight down, a square render of a scene, and a pixel's mean of a function over the plane
// z = 0.
#pragma once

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

}  // namespace vdb_bake::test
