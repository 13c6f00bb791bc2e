// Image metrics shared by the quality benchmarks (bench/compare, bench/gather_study): which
// pixels show an emitter, and relative RMSE against a reference.
#pragma once

#include <cmath>
#include <vector>

#include <glm/geometric.hpp>

#include "vdb_bake/render/camera.h"
#include "vdb_bake/render/image_io.h"
#include "vdb_bake/scene/embree_scene.h"

namespace vdb_bake {

// Pixels any of whose 4x4 sub-pixel rays sees an emitter, and their neighbours: their radiance is the light's own
// (hundreds of times the walls') and differs between renders only by anti-aliasing, which
// would swamp the error of the illumination being compared.
inline std::vector<bool> emitterPixels(const EmbreeScene& rt, const PinholeCamera& cam, int width, int height) {
    std::vector<bool> mask(size_t(width) * size_t(height), false);
    const Scene& s = rt.scene();
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int j = 0; j < 16 && !mask[size_t(y) * width + x]; ++j) {
                const glm::vec3 d = cam.direction(x + (j % 4 + 0.5f) / 4.f, y + (j / 4 + 0.5f) / 4.f);
                const Hit h = rt.intersect(cam.eye(), d);
                if (h.valid() && glm::length(s.materials[s.triangleMaterial[h.triangle]].emission) > 0.f)
                    mask[size_t(y) * width + x] = true;
            }
    // Grown by one pixel: a light edge can clip a pixel between its 4x4 probe points, and the
    // pixel across that edge is then fully covered.
    std::vector<bool> grown = mask;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int u = x + dx, v = y + dy;
                    if (u >= 0 && v >= 0 && u < width && v < height && mask[size_t(v) * width + u])
                        grown[size_t(y) * width + x] = true;
                }
    return grown;
}

// sqrt(mean (x - ref)^2) / mean(ref) over the RGB values of the unmasked pixels.
inline double relativeRmse(const Image& x, const Image& ref, const std::vector<bool>& masked) {
    double se = 0.0, mean = 0.0;
    size_t n = 0;
    for (size_t i = 0; i < ref.rgb.size(); ++i) {
        if (masked[i / 3]) continue;
        const double d = double(x.rgb[i]) - double(ref.rgb[i]);
        se += d * d;
        mean += ref.rgb[i];
        ++n;
    }
    if (n == 0 || !(mean > 0.0)) return 0.0;
    mean /= double(n);
    return std::sqrt(se / double(n)) / mean;
}

}  // namespace vdb_bake
