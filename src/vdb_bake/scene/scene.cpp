#include "vdb_bake/scene/scene.h"

#include <cstring>

#include <glm/geometric.hpp>

namespace vdb_bake {

void Bounds::extend(const glm::dvec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
}

glm::dvec3 Scene::geometricNormal(size_t tri) const {
    glm::dvec3 a(vertex(tri, 0)), b(vertex(tri, 1)), c(vertex(tri, 2));
    return glm::cross(b - a, c - a);
}

Bounds Scene::bounds() const {
    Bounds b;
    for (const auto& t : triangles)
        for (uint32_t i : t) b.extend(glm::dvec3(positions[i]));
    return b;
}

const Camera* Scene::findCamera(const std::string& name) const {
    for (const auto& c : cameras)
        if (c.name == name) return &c;
    return nullptr;
}

namespace {
struct Fnv {
    uint64_t h = 1469598103934665603ull;
    void bytes(const void* p, size_t n) {
        auto* c = static_cast<const unsigned char*>(p);
        for (size_t i = 0; i < n; ++i) {
            h ^= c[i];
            h *= 1099511628211ull;
        }
    }
    template <typename T>
    void pod(const T& v) { bytes(&v, sizeof(T)); }
};
}  // namespace

uint64_t Scene::contentHash() const {
    Fnv f;
    f.pod(triangles.size());
    for (size_t t = 0; t < triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) f.pod(vertex(t, k));
        const Material& m = materials[triangleMaterial[t]];
        f.pod(m.albedo);
        f.pod(m.emission);
    }
    f.pod(pointLights.size());
    for (const auto& l : pointLights) {
        f.pod(l.position);
        f.pod(l.power);
    }
    f.pod(metersPerUnit);
    return f.h;
}

void appendScene(Scene& scene, const Scene& other) {
    uint32_t vOff = static_cast<uint32_t>(scene.positions.size());
    uint32_t mOff = static_cast<uint32_t>(scene.materials.size());
    scene.positions.insert(scene.positions.end(), other.positions.begin(), other.positions.end());
    for (auto t : other.triangles) scene.triangles.push_back({t[0] + vOff, t[1] + vOff, t[2] + vOff});
    for (auto m : other.triangleMaterial) scene.triangleMaterial.push_back(m + mOff);
    scene.materials.insert(scene.materials.end(), other.materials.begin(), other.materials.end());
    scene.pointLights.insert(scene.pointLights.end(), other.pointLights.begin(),
                             other.pointLights.end());
    scene.cameras.insert(scene.cameras.end(), other.cameras.begin(), other.cameras.end());
    scene.skippedDegenerate += other.skippedDegenerate;
    scene.inputFiles.insert(scene.inputFiles.end(), other.inputFiles.begin(), other.inputFiles.end());
}

}  // namespace vdb_bake
