#include "vdb_bake/scene/scene.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include <glm/geometric.hpp>

#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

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

uint64_t hashBytes(const void* data, size_t n) {
    Fnv f;
    f.bytes(data, n);
    return f.h;
}

uint64_t Scene::contentHash() const {
    Fnv f;
    f.pod(triangles.size());
    for (size_t t = 0; t < triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) f.pod(vertex(t, k));
        const Material& m = materials[triangleMaterial[t]];
        f.pod(m.albedo);
        f.pod(m.emission);
        // Untextured materials hash as before this field existed (caches stay valid).
        if (m.isTextured()) {
            f.pod(m.albedoTexture.contentHash);
            f.pod(m.albedoTexture.wrapS);
            f.pod(m.albedoTexture.wrapT);
            if (t < triangleUV.size()) f.pod(triangleUV[t]);
        }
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
    // UVs: kept for all triangles once either part has them (NaN where a part has none).
    if (!scene.triangleUV.empty() || !other.triangleUV.empty()) {
        const float nan = std::nanf("");
        const std::array<glm::vec2, 3> none{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
        const size_t before = scene.triangles.size() - other.triangles.size();
        scene.triangleUV.resize(before, none);
        if (other.triangleUV.empty())
            scene.triangleUV.resize(scene.triangles.size(), none);
        else
            scene.triangleUV.insert(scene.triangleUV.end(), other.triangleUV.begin(),
                                    other.triangleUV.end());
    }
    scene.materials.insert(scene.materials.end(), other.materials.begin(), other.materials.end());
    scene.pointLights.insert(scene.pointLights.end(), other.pointLights.begin(),
                             other.pointLights.end());
    scene.cameras.insert(scene.cameras.end(), other.cameras.begin(), other.cameras.end());
    scene.skippedDegenerate += other.skippedDegenerate;
    scene.inputFiles.insert(scene.inputFiles.end(), other.inputFiles.begin(), other.inputFiles.end());
}

namespace {
std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
}
}  // namespace

glm::dvec3 totalEmittedPower(const Scene& scene) {
    glm::dvec3 p(0.0);
    const double m2 = scene.metersPerUnit * scene.metersPerUnit;
    for (size_t t = 0; t < scene.triangleCount(); ++t) {
        const Material& m = scene.materials[scene.triangleMaterial[t]];
        if (!m.isEmissive()) continue;
        const double area = 0.5 * glm::length(scene.geometricNormal(t));
        p += kPi * glm::dvec3(m.emission) * area * m2;
    }
    for (const PointLight& l : scene.pointLights) p += glm::dvec3(l.power);
    return p;
}

void checkSceneLimits(const Scene& scene) {
    const std::string& file = scene.sourcePath;
    if (!(scene.metersPerUnit >= kMinMetersPerUnit && scene.metersPerUnit <= kMaxMetersPerUnit))
        throw InputError(file + ": meters_per_unit " + num(scene.metersPerUnit) + " is out of range [" +
                         num(kMinMetersPerUnit) + ", " + num(kMaxMetersPerUnit) + "]");
    for (const Material& m : scene.materials)
        for (int k = 0; k < 3; ++k) {
            const double e = m.emission[k];
            if (!std::isfinite(e) || e < 0 || e > kMaxEmission)
                throw InputError(file + ": material '" + m.name + "': emission " + num(e) +
                                 " is not a radiance in [0, " + num(kMaxEmission) + "] W/(sr m^2)");
            if (!std::isfinite(m.albedo[k]))
                throw InputError(file + ": material '" + m.name + "': albedo is not finite");
        }
    for (size_t i = 0; i < scene.pointLights.size(); ++i) {
        const PointLight& l = scene.pointLights[i];
        const std::string where = file + ": point light " + std::to_string(i) + ": ";
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(l.position[k]) || std::abs(l.position[k]) > kMaxWorldCoordinate)
                throw InputError(where + "position must be finite and within " +
                                 kMaxWorldCoordinateText + " world units");
            if (!std::isfinite(l.power[k]) || l.power[k] < 0 || l.power[k] > kMaxTotalPower)
                throw InputError(where + "power " + num(l.power[k]) + " is not in [0, " +
                                 num(kMaxTotalPower) + "] W");
        }
    }
    const glm::dvec3 p = totalEmittedPower(scene);
    for (int k = 0; k < 3; ++k)
        if (!(p[k] <= kMaxTotalPower))
            throw InputError(file + ": the lights emit " + num(p[k]) + " W in total, more than " +
                             num(kMaxTotalPower) + " W (lower the emission or the scene's scale)");
}

}  // namespace vdb_bake
