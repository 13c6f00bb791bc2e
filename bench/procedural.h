// Procedural benchmark scenes: displaced tessellated spheres inside an open box.
#pragma once

#include <cmath>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake::bench {

/// About @p targetTriangles triangles: a 4x4x? grid of displaced UV spheres in a 10-unit box
/// (floor, back and side walls, ceiling with an emissive patch).
inline Scene displacedSpheres(size_t targetTriangles = 200000) {
    Scene s;
    s.materials = {Material{"wall", glm::vec3(0.7f), glm::vec3(0.f)},
                   Material{"sphere", glm::vec3(0.6f, 0.5f, 0.4f), glm::vec3(0.f)},
                   Material{"light", glm::vec3(0.f), glm::vec3(20.f)}};
    s.sourcePath = "procedural:displaced_spheres";
    auto quad = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, uint32_t mat) {
        uint32_t base = uint32_t(s.positions.size());
        for (auto p : {a, b, c, d}) s.positions.push_back(p);
        s.triangles.push_back({base, base + 1, base + 2});
        s.triangles.push_back({base, base + 2, base + 3});
        s.triangleMaterial.push_back(mat);
        s.triangleMaterial.push_back(mat);
    };
    const float L = 10.f;
    quad({0, 0, 0}, {0, 0, L}, {L, 0, L}, {L, 0, 0}, 0);  // floor, facing +y
    quad({0, L, 0}, {L, L, 0}, {L, L, L}, {0, L, L}, 0);  // ceiling, facing -y
    quad({0, 0, L}, {0, L, L}, {L, L, L}, {L, 0, L}, 0);  // back
    quad({0, 0, 0}, {0, L, 0}, {0, L, L}, {0, 0, L}, 0);  // left
    quad({L, 0, 0}, {L, 0, L}, {L, L, L}, {L, L, 0}, 0);  // right
    quad({4, L - 0.01f, 4}, {6, L - 0.01f, 4}, {6, L - 0.01f, 6}, {4, L - 0.01f, 6}, 2);  // light

    const int perAxis = 3;
    const int spheres = perAxis * perAxis * 2;
    const int trisPerSphere = int(targetTriangles / spheres);
    // UV sphere with n rings and 2n segments has 2 * n * 2n - 4n ~= 4 n^2 triangles.
    const int rings = std::max(4, int(std::ceil(std::sqrt(trisPerSphere / 4.0))) + 1);
    const int segs = 2 * rings;
    const float pi = 3.14159265358979f;
    for (int sx = 0; sx < perAxis; ++sx)
        for (int sz = 0; sz < perAxis; ++sz)
            for (int sy = 0; sy < 2; ++sy) {
                const glm::vec3 c(2.f + 3.f * sx, 2.5f + 4.5f * sy, 2.f + 3.f * sz);
                const float R = 1.2f;
                const uint32_t base = uint32_t(s.positions.size());
                for (int i = 0; i <= rings; ++i)
                    for (int j = 0; j < segs; ++j) {
                        const float th = pi * i / rings, ph = 2 * pi * j / segs;
                        const float r = R * (1.f + 0.12f * std::sin(5 * th) * std::sin(7 * ph));
                        s.positions.push_back(c + r * glm::vec3(std::sin(th) * std::cos(ph), std::cos(th),
                                                                std::sin(th) * std::sin(ph)));
                    }
                auto id = [&](int i, int j) { return base + uint32_t(i * segs + (j % segs)); };
                for (int i = 0; i < rings; ++i)
                    for (int j = 0; j < segs; ++j) {
                        if (i != 0) {
                            s.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
                            s.triangleMaterial.push_back(1);
                        }
                        if (i != rings - 1) {
                            s.triangles.push_back({id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)});
                            s.triangleMaterial.push_back(1);
                        }
                    }
            }
    return s;
}

}  // namespace vdb_bake::bench
