#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "vdb_bake/scene/texture.h"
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
        // Lambertian emitter: exitant power = pi * L * A (with an emission map, L is the mean
        // over the triangle: meanTriangleEmission, texture.h).
        const glm::vec3 L = m.hasEmissionMap() ? meanTriangleEmission(scene, uint32_t(t)) : m.emission;
        l.power = glm::vec3(kPi * glm::dvec3(L) * double(l.area) * m2PerUnit2);
        if (m.hasEmissionMap() && !(l.power.x + l.power.y + l.power.z > 0.f)) continue;  // black there
        mLights.push_back(l);
    }
    mAreaLights = mLights.size();
    for (const auto& p : scene.pointLights) {
        if (p.power.x + p.power.y + p.power.z <= 0.f) continue;
        Light l;
        l.type = Type::Point;
        l.position = p.position;
        l.power = p.power;
        mLights.push_back(l);
    }
    for (const auto& s : scene.spotLights) {
        Light l;
        l.type = Type::Spot;
        l.position = s.position;
        l.direction = glm::normalize(s.direction);
        l.intensity = s.intensity;
        l.spot = spotProfile(s);
        l.cosInner = l.spot.cosInner;
        l.cosOuter = l.spot.cosOuter;
        l.power = glm::vec3(glm::dvec3(s.intensity) * l.spot.solidAngle());
        if (l.power.x + l.power.y + l.power.z > 0.f) mLights.push_back(l);
    }
    if (!scene.directionalLights.empty() || scene.environment.present()) {
        mSphere = boundingSphere(scene);
        const double r = mSphere.radius * scene.metersPerUnit;  // metres
        for (const auto& d : scene.directionalLights) {
            Light l;
            l.type = Type::Directional;
            l.direction = glm::normalize(d.direction);
            l.irradiance = d.irradiance;
            l.power = glm::vec3(glm::dvec3(d.irradiance) * (kPi * r * r));
            if (l.power.x + l.power.y + l.power.z > 0.f) mLights.push_back(l);
        }
        if (scene.environment.present()) {
            Light l;
            l.type = Type::Environment;
            l.radiance = scene.environment.radiance;
            l.power = glm::vec3(glm::dvec3(l.radiance) * (4.0 * kPi * kPi * r * r));
            mLights.push_back(l);
            mEnvironment = l.radiance;
        }
    }
    double sum = 0.0;
    for (const auto& l : mLights) {
        sum += double(l.power.x) + l.power.y + l.power.z;
        mCdf.push_back(sum);
        mTotalPower += glm::dvec3(l.power);
    }
    // An emission map's texels may brighten a light past its factor (a float image): the total
    // is checked again here with the maps (validateScene checks the factors).
    for (int k = 0; k < 3; ++k)
        if (!(mTotalPower[k] <= kMaxTotalPower))
            throw InputError(scene.sourcePath + ": the lights emit " + std::to_string(mTotalPower[k]) +
                             " W in total with their emission textures, more than 1e+30 W (lower the "
                             "emission or the scene's scale)");
    if (mLights.empty() || !(sum > 0.0))
        throw InputError(scene.sourcePath +
                         ": scene has no lights (no emissive material and no point, spot, "
                         "directional or environment light with power > 0)");
    for (size_t i = 0; i < mLights.size(); ++i) {
        const auto& p = mLights[i].power;
        mProbability.push_back((double(p.x) + p.y + p.z) / sum);
        mCdf[i] /= sum;
    }
    mCdf.back() = 1.0;
    const Bounds b = scene.bounds();
    mEpsilon = float(1e-5 * glm::length(b.extent()));
}

size_t LightSet::areaLightIndex(uint32_t triangle) const {
    const auto end = mLights.begin() + std::ptrdiff_t(mAreaLights);
    const auto it = std::lower_bound(mLights.begin(), end, triangle,
                                     [](const Light& l, uint32_t t) { return l.triangle < t; });
    return it != end && it->triangle == triangle ? size_t(it - mLights.begin()) : kNoLight;
}

double LightSet::environmentProbability() const {
    return !mLights.empty() && mLights.back().type == Type::Environment ? mProbability.back() : 0.0;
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
    if (l.type == Type::Point) {
        e.origin = l.position;
        e.direction = sampleUniformSphere(rng.uniform(), rng.uniform());
        return e;
    }
    if (l.type == Type::Spot) {
        // The direction's cosine mu to the axis has density falloff(mu) on [cos outer, 1].
        const double u = rng.uniform(), v = rng.uniform();
        const double mu = l.spot.sampleCosine(u, v);
        const double sinT = std::sqrt(std::max(0.0, 1.0 - mu * mu));
        const double phi = 2.0 * kPi * double(rng.uniform());
        glm::vec3 t, b;
        orthonormalBasis(l.direction, t, b);
        e.origin = l.position;
        e.direction = glm::normalize(float(mu) * l.direction + float(sinT * std::cos(phi)) * t +
                                     float(sinT * std::sin(phi)) * b);
        return e;
    }
    if (l.atInfinity()) {
        // A direction (the sun's, or uniform over the sphere for the sky), then a point uniform
        // on the disc of radius R tangent to the bounding sphere on the side the light comes from.
        glm::dvec3 d;
        if (l.type == Type::Directional) {
            d = glm::dvec3(l.direction);
        } else {
            const float u1 = rng.uniform(), u2 = rng.uniform();
            d = glm::dvec3(sampleUniformSphere(u1, u2));
        }
        glm::vec3 t, b;
        orthonormalBasis(glm::vec3(d), t, b);
        const double rho = mSphere.radius * std::sqrt(double(rng.uniform()));
        const double phi = 2.0 * kPi * double(rng.uniform());
        const glm::dvec3 p = mSphere.centre - mSphere.radius * d +
                             rho * std::cos(phi) * glm::dvec3(t) + rho * std::sin(phi) * glm::dvec3(b);
        e.origin = glm::vec3(p);
        e.direction = glm::vec3(d);
        return e;
    }
    const glm::vec3 b = sampleTriangleBarycentric(rng.uniform(), rng.uniform());
    const auto& tri = mScene.triangles[l.triangle];
    const glm::vec3 p = b.x * mScene.positions[tri[0]] + b.y * mScene.positions[tri[1]] +
                        b.z * mScene.positions[tri[2]];
    const glm::vec3 n = glm::vec3(glm::normalize(mScene.geometricNormal(l.triangle)));
    if (mScene.materials[mScene.triangleMaterial[l.triangle]].hasEmissionMap()) {
        // The photon carries the emission at its own point: pi L(x) A / P(light), whose mean
        // over the triangle is the light's power / P(light) (however the mean was estimated).
        const double m2 = mScene.metersPerUnit * mScene.metersPerUnit;
        const glm::vec3 L = texturedEmission(mScene, l.triangle, b.y, b.z);
        e.power = glm::vec3(kPi * glm::dvec3(L) * double(l.area) * m2 / mProbability[i]);
    }
    e.origin = p + mEpsilon * n;
    e.direction = sampleCosineHemisphere(n, rng.uniform(), rng.uniform());
    return e;
}

}  // namespace vdb_bake
