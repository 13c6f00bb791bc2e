#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>

#include <glm/geometric.hpp>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

LightSet::LightSet(const Scene& scene) : mScene(scene) {
    const double m2PerUnit2 = scene.metersPerUnit * scene.metersPerUnit;
    for (size_t t = 0; t < scene.triangleCount(); ++t) {
        const Material& m = scene.materials[scene.triangleMaterial[t]];
        if (!m.isEmissive()) continue;
        Light l;
        l.triangle = uint32_t(t);
        l.area = float(0.5 * glm::length(scene.geometricNormal(t)));
        // Lambertian emitter: exitant power = pi * L * A.
        l.power = glm::vec3(kPi * glm::dvec3(m.emission) * double(l.area) * m2PerUnit2);
        mLights.push_back(l);
    }
    for (const auto& p : scene.pointLights) {
        if (p.power.x + p.power.y + p.power.z <= 0.f) continue;
        Light l;
        l.isPoint = true;
        l.position = p.position;
        l.power = p.power;
        mLights.push_back(l);
    }
    double sum = 0.0;
    for (const auto& l : mLights) {
        sum += double(l.power.x) + l.power.y + l.power.z;
        mCdf.push_back(sum);
        mTotalPower += glm::dvec3(l.power);
    }
    if (mLights.empty() || !(sum > 0.0))
        throw InputError(scene.sourcePath +
                         ": scene has no lights (no emissive material and no point light with "
                         "power > 0)");
    for (size_t i = 0; i < mLights.size(); ++i) {
        const auto& p = mLights[i].power;
        mProbability.push_back((double(p.x) + p.y + p.z) / sum);
        mCdf[i] /= sum;
    }
    mCdf.back() = 1.0;
    const Bounds b = scene.bounds();
    mEpsilon = float(1e-5 * glm::length(b.extent()));
}

size_t LightSet::choose(float u) const {
    auto it = std::upper_bound(mCdf.begin(), mCdf.end(), double(u));
    return std::min(size_t(it - mCdf.begin()), mLights.size() - 1);
}

size_t LightSet::choose(float u, float& remapped) const {
    const size_t i = choose(u);
    const double lo = i ? mCdf[i - 1] : 0.0, width = mCdf[i] - lo;
    const double r = width > 0.0 ? (double(u) - lo) / width : 0.0;
    remapped = float(std::clamp(r, 0.0, double(0x1.fffffep-1f)));
    return i;
}

LightSet::Emission LightSet::emit(Rng& rng) const {
    const size_t i = choose(rng.uniform());
    const Light& l = mLights[i];
    Emission e;
    e.power = l.power / float(mProbability[i]);
    if (l.isPoint) {
        e.origin = l.position;
        e.direction = sampleUniformSphere(rng.uniform(), rng.uniform());
        return e;
    }
    const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
    const auto& tri = mScene.triangles[l.triangle];
    const glm::vec3 p = b.x * mScene.positions[tri[0]] + b.y * mScene.positions[tri[1]] +
                        b.z * mScene.positions[tri[2]];
    const glm::vec3 n = glm::vec3(glm::normalize(mScene.geometricNormal(l.triangle)));
    e.origin = p + mEpsilon * n;
    e.direction = sampleCosineHemisphere(n, rng.uniform(), rng.uniform());
    return e;
}

}  // namespace vdb_bake
