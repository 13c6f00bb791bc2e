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
        const glm::vec3 L =
            m.hasEmissionMap() ? meanTriangleEmission(scene, uint32_t(t)) : m.emission;
        l.power = glm::vec3(kPi * glm::dvec3(L) * double(l.area) * m2PerUnit2);
        if (m.hasEmissionMap() && !(l.power.x + l.power.y + l.power.z > 0.f))
            continue;  // black there
        mLights.push_back(l);
    }
    mAreaLights = mLights.size();
    for (const auto& p : scene.pointLights) {
        if (p.power.x + p.power.y + p.power.z <= 0.f) continue;
        Light l;
        l.type = Type::Point;
        l.position = p.position;
        l.power = p.power;
        if (p.radius > 0.f) {
            // Cycles' radiance of its sphere or disc: the intensity P / (4 pi) over pi r^2.
            l.radius = p.radius;
            l.softFalloff = p.softFalloff;
            l.radiance = glm::vec3(glm::dvec3(p.power) / (4.0 * kPi * kPi * double(p.radius) *
                                                          double(p.radius) * m2PerUnit2));
            mRound = true;
        }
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
        if (s.radius > 0.f) {
            // On the axis the intensity I over pi r^2 (the cone's falloff then masks it).
            l.radius = s.radius;
            l.softFalloff = s.softFalloff;
            l.radiance = glm::vec3(glm::dvec3(s.intensity) /
                                   (kPi * double(s.radius) * double(s.radius) * m2PerUnit2));
            mRound = mRound || l.power.x + l.power.y + l.power.z > 0.f;
        }
        if (l.power.x + l.power.y + l.power.z > 0.f) mLights.push_back(l);
    }
    mShapeBegin = mLights.size();
    for (const auto& a : scene.areaLights) {
        Light l;
        l.type = Type::Shape;
        l.position = a.position;
        l.direction = glm::normalize(a.direction);
        // The axes made exactly perpendicular (checkSceneLimits allows float rounding).
        const glm::vec3 x = glm::normalize(a.xAxis - glm::dot(a.xAxis, l.direction) * l.direction);
        const glm::vec3 y = glm::cross(-l.direction, x);
        l.halfX = 0.5f * a.sizeX * x;
        l.halfY = 0.5f * a.sizeY * y;
        l.shape = a.shape;
        l.area = float(a.area());
        l.power = a.power;
        // A Lambertian emitter of power P over A m^2: L = P / (pi A) (Cycles' area light).
        l.radiance = glm::vec3(glm::dvec3(a.power) / (kPi * a.area() * m2PerUnit2));
        if (l.power.x + l.power.y + l.power.z > 0.f) mLights.push_back(l);
    }
    mShapeEnd = mLights.size();
    if (!scene.directionalLights.empty() || scene.environment.present()) {
        mSphere = boundingSphere(scene);
        const double r = mSphere.radius * scene.metersPerUnit;  // metres
        for (const auto& d : scene.directionalLights) {
            Light l;
            l.type = Type::Directional;
            l.direction = glm::normalize(d.direction);
            l.irradiance = d.irradiance;
            l.power =
                glm::vec3(glm::dvec3(d.irradiance) * (kPi * r * r) * sunSpreadFactor(d.angle));
            if (d.angle > 0.f) {
                const double half = 0.5 * double(d.angle), s = std::sin(half);
                l.sunOneMinusCos = 2.0 * std::sin(0.5 * half) * std::sin(0.5 * half);
                l.sunSolidAngle = float(2.0 * kPi * l.sunOneMinusCos);
                l.radiance = glm::vec3(glm::dvec3(d.irradiance) / (kPi * s * s));
                mSunDiscs = true;
            }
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
            throw InputError(
                scene.sourcePath + ": the lights emit " + std::to_string(mTotalPower[k]) +
                " W in total with their emission textures, more than 1e+30 W (lower the "
                "emission or the scene's scale)");
    if (mLights.empty() || !(sum > 0.0))
        throw InputError(scene.sourcePath +
                         ": scene has no lights (no emissive material and no point, spot, area, "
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

glm::vec3 LightSet::shapePoint(const Light& l, float u1, float u2) {
    const glm::vec2 q = l.shape == AreaShape::Ellipse ? sampleConcentricDisc(u1, u2)
                                                      : glm::vec2(2.f * u1 - 1.f, 2.f * u2 - 1.f);
    return l.position + q.x * l.halfX + q.y * l.halfY;
}

float LightSet::roundFalloff(const Light& l, const glm::vec3& w) {
    return l.type == Type::Spot ? l.spot.falloff(glm::dot(l.direction, w)) : 1.f;
}

bool LightSet::roundSample(const Light& l, const glm::vec3& o, float u1, float u2, glm::vec3& y,
                           float& pdf) {
    const glm::vec3 toO = o - l.position;
    const float D2 = glm::dot(toO, toO), r2 = l.radius * l.radius;
    if (!(D2 > r2)) return false;  // at or inside the light
    const float D = std::sqrt(D2);
    const glm::vec3 nd = toO / D;  // the disc's normal (towards o), or the sphere's axis
    if (l.softFalloff) {
        glm::vec3 t, b;
        orthonormalBasis(nd, t, b);
        const glm::vec2 q = sampleConcentricDisc(u1, u2) * l.radius;
        y = l.position + q.x * t + q.y * b;
        const glm::vec3 d = y - o;
        const float t2 = glm::dot(d, d);
        const float cosl = -glm::dot(nd, d) / std::sqrt(t2);
        pdf = t2 / (cosl * float(kPi) * r2);
        return cosl > 0.f;
    }
    // The sphere: directions uniform over the cone it fills, 1 - cos by its complement's
    // stable form (sin^2 / (1 + cos)).
    const double s2 = double(r2) / double(D2);
    const double oneMinusCos = s2 / (1.0 + std::sqrt(1.0 - s2));
    const glm::vec3 w = sampleUniformCone(-nd, oneMinusCos, u1, u2);
    const float b = glm::dot(-toO, w);  // distance along w to the point nearest the centre
    const float t = b - std::sqrt(std::max(0.f, r2 - (D2 - b * b)));
    y = o + t * w;
    pdf = float(1.0 / (2.0 * kPi * oneMinusCos));
    return t > 0.f;
}

float LightSet::roundHit(const Light& l, const glm::vec3& o, const glm::vec3& d, float tmax,
                         float& pdf) {
    const glm::vec3 toC = l.position - o;
    const float D2 = glm::dot(toC, toC), r2 = l.radius * l.radius;
    if (!(D2 > r2)) return -1.f;
    const float b = glm::dot(toC, d);  // d unit
    if (!(b > 0.f)) return -1.f;       // it runs away from the light
    float t;
    if (l.softFalloff) {
        // The disc through the centre facing o.
        const float D = std::sqrt(D2);
        const float cosl = b / D;
        t = D / cosl;
        const glm::vec3 p = o + t * d - l.position;
        if (!(glm::dot(p, p) <= r2)) return -1.f;
        pdf = t * t / (cosl * float(kPi) * r2);
    } else {
        const float h2 = D2 - b * b;  // squared distance of the ray from the centre
        if (!(h2 <= r2)) return -1.f;
        t = b - std::sqrt(r2 - h2);
        const double s2 = double(r2) / double(D2);
        pdf = float(1.0 / (2.0 * kPi * (s2 / (1.0 + std::sqrt(1.0 - s2)))));
    }
    return t > 0.f && t < tmax ? t : -1.f;
}

float LightSet::shapeHit(const Light& l, const glm::vec3& o, const glm::vec3& d, float tmax) {
    const float cosd = glm::dot(d, l.direction);
    if (!(cosd < 0.f)) return -1.f;  // its back, or parallel: it lights only its front
    const float t = glm::dot(l.position - o, l.direction) / cosd;
    if (!(t > 0.f && t < tmax)) return -1.f;
    const glm::vec3 p = o + t * d - l.position;
    const float a = glm::dot(p, l.halfX) / glm::dot(l.halfX, l.halfX);
    const float b = glm::dot(p, l.halfY) / glm::dot(l.halfY, l.halfY);
    const bool inside = l.shape == AreaShape::Ellipse ? a * a + b * b <= 1.f
                                                      : std::abs(a) <= 1.f && std::abs(b) <= 1.f;
    return inside ? t : -1.f;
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

glm::vec3 LightSet::roundOrigin(const Light& l, const glm::vec3& d, Rng& rng) {
    // The lines of direction d that a light of radius r sends are those passing within r of its
    // centre, uniform in their offset q (a disc across d): for a sphere of radiance L, each
    // carries L from where it leaves the sphere, sqrt(r^2 - q^2) past the disc. Blender's soft
    // falloff is a disc facing the receiver x, which from x fills the cone of half-angle
    // atan(r / D) (D = |x - c|) rather than the sphere's asin(r / D): a line of offset q meets
    // such a disc only for receivers with q <= r D / sqrt(D^2 + r^2), those past
    // q^2 / sqrt(r^2 - q^2) along it, so its photon starts there.
    glm::vec3 t, b;
    orthonormalBasis(d, t, b);
    const float u1 = rng.uniform(), u2 = rng.uniform();
    const glm::vec2 q = sampleConcentricDisc(u1, u2) * l.radius;
    const double q2 = double(glm::dot(q, q)), r2 = double(l.radius) * double(l.radius);
    const double rest = std::max(r2 - q2, 0.0);
    double along =
        l.softFalloff ? (rest > 0.0 ? q2 / std::sqrt(rest) : kMaxWorldCoordinate) : std::sqrt(rest);
    along = std::min(along, kMaxWorldCoordinate);
    return l.position + q.x * t + q.y * b + float(along) * d;
}

LightSet::Emission LightSet::emit(Rng& rng) const {
    const size_t i = choose(rng.uniform());
    const Light& l = mLights[i];
    Emission e;
    e.power = l.power / float(mProbability[i]);
    if (l.type == Type::Point) {
        e.origin = l.position;
        e.direction = sampleUniformSphere(rng.uniform(), rng.uniform());
        if (l.radius > 0.f) e.origin = roundOrigin(l, e.direction, rng);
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
        if (l.radius > 0.f) e.origin = roundOrigin(l, e.direction, rng);
        return e;
    }
    if (l.type == Type::Shape) {
        // A point uniform over the shape, a cosine-distributed direction on its lit side.
        const float u1 = rng.uniform(), u2 = rng.uniform();
        e.origin = shapePoint(l, u1, u2) + mEpsilon * l.direction;
        const float u3 = rng.uniform(), u4 = rng.uniform();
        e.direction = sampleCosineHemisphere(l.direction, u3, u4);
        return e;
    }
    if (l.atInfinity()) {
        // A direction (the sun's, or uniform over the sphere for the sky), then a point uniform
        // on the disc of radius R tangent to the bounding sphere on the side the light comes from.
        glm::dvec3 d;
        if (l.isSunDisc()) {
            // A direction of travel uniform over the sun's cone: each passes L dw pi R^2.
            const float u1 = rng.uniform(), u2 = rng.uniform();
            d = glm::dvec3(sampleUniformCone(l.direction, l.sunOneMinusCos, u1, u2));
        } else if (l.type == Type::Directional) {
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
                             rho * std::cos(phi) * glm::dvec3(t) +
                             rho * std::sin(phi) * glm::dvec3(b);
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
