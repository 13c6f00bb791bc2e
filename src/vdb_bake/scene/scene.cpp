#include "vdb_bake/scene/scene.h"

#include <algorithm>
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
    void pod(const T& v) {
        bytes(&v, sizeof(T));
    }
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
        // Lambert materials hash as before the specular, metal and glass parameters existed.
        if (!m.isLambert()) {
            f.pod(m.metallic);
            f.pod(m.roughness);
            f.pod(m.specular);
            f.pod(m.ior);
            f.pod(m.transmission);
            // Materials without a metallic-roughness map hash as before it was read.
            if (m.hasMetallicRoughnessMap()) {
                f.pod(m.metallicRoughnessTexture.contentHash);
                f.pod(m.metallicRoughnessTexture.wrapS);
                f.pod(m.metallicRoughnessTexture.wrapT);
                if (!m.isTextured() && t < triangleUV.size()) f.pod(triangleUV[t]);
            }
        }
        // Materials without an emission map hash as before it was read.
        if (m.hasEmissionMap()) {
            f.pod(m.emissionTexture.contentHash);
            f.pod(m.emissionTexture.wrapS);
            f.pod(m.emissionTexture.wrapT);
            if (t < triangleUV.size()) f.pod(triangleUV[t]);
        }
    }
    f.pod(pointLights.size());
    for (const auto& l : pointLights) {
        f.pod(l.position);
        f.pod(l.power);
    }
    f.pod(metersPerUnit);
    // The newer light types join the hash only when present, so a scene of area and point
    // lights hashes (and its cache's metadata reads) as before they existed.
    if (!spotLights.empty() || !directionalLights.empty() || environment.present()) {
        f.pod(spotLights.size());
        for (const auto& l : spotLights) {
            f.pod(l.position);
            f.pod(l.direction);
            f.pod(l.intensity);
            f.pod(l.innerAngle);
            f.pod(l.outerAngle);
            // glTF-curve spots hash as before Blender's curve existed.
            if (l.curve == SpotCurve::Blender) {
                f.pod(l.curve);
                f.pod(l.blend);
            }
        }
        f.pod(directionalLights.size());
        for (const auto& l : directionalLights) {
            f.pod(l.direction);
            f.pod(l.irradiance);
            if (l.angle != 0.f) f.pod(l.angle);  // parallel suns hash as before the angle existed
        }
        f.pod(environment.radiance);
    }
    // Area lights join the hash only when present (scenes without them hash as before).
    if (!areaLights.empty()) {
        f.pod(areaLights.size());
        for (const auto& l : areaLights) {
            f.pod(l.position);
            f.pod(l.direction);
            f.pod(l.xAxis);
            f.pod(l.sizeX);
            f.pod(l.sizeY);
            f.pod(l.shape);
            f.pod(l.power);
        }
    }
    // Light radii join the hash only when some light has one (points hash as before).
    const auto round = [](const auto& l) { return l.radius != 0.f; };
    if (std::any_of(pointLights.begin(), pointLights.end(), round) ||
        std::any_of(spotLights.begin(), spotLights.end(), round)) {
        for (const auto& l : pointLights) {
            f.pod(l.radius);
            f.pod(l.softFalloff);
        }
        for (const auto& l : spotLights) {
            f.pod(l.radius);
            f.pod(l.softFalloff);
        }
    }
    return f.h;
}

double AreaLight::area() const {
    const double a = double(sizeX) * double(sizeY);
    return shape == AreaShape::Ellipse ? 0.25 * kPi * a : a;
}

float spotFalloff(float cosAngle, float cosInner, float cosOuter) {
    if (cosAngle <= cosOuter) return 0.f;
    if (cosAngle >= cosInner) return 1.f;
    const float t = (cosAngle - cosOuter) / (cosInner - cosOuter);  // cosInner > cosOuter here
    return t * t;
}

SpotProfile spotProfile(const SpotLight& l) {
    SpotProfile p;
    p.curve = l.curve;
    p.cosOuter = std::cos(l.outerAngle);
    if (l.curve == SpotCurve::Gltf) {
        p.cosInner = std::cos(l.innerAngle);
        p.solid = spotSolidAngle(l.innerAngle, l.outerAngle);
    } else {
        // Cycles: spot_smooth = 1 / ((1 - cos_half_spot_angle) x blend).
        p.band = (1.f - p.cosOuter) * l.blend;
        p.cosInner = p.cosOuter + p.band;
        // The smoothstep's mean over its band is 1/2.
        const double co = p.cosOuter, w = p.band;
        p.solid = 2.0 * kPi * ((1.0 - co - w) + 0.5 * w);
    }
    return p;
}

float SpotProfile::falloff(float mu) const {
    if (curve == SpotCurve::Gltf) return spotFalloff(mu, cosInner, cosOuter);
    if (mu <= cosOuter) return 0.f;
    const float t = band > 0.f ? (mu - cosOuter) / band : 1.f;
    if (t >= 1.f) return 1.f;
    return t * t * (3.f - 2.f * t);
}

double SpotProfile::sampleCosine(double u, double v) const {
    const double co = cosOuter, ci = cosInner;
    double mu;
    if (curve == SpotCurve::Gltf) {
        // The part [ci, 1] has weight 1 - ci and density 1; [co, ci] has weight (ci - co)/3 and
        // density ((mu - co)/(ci - co))^2, whose CDF is t^3: mu = co + (ci - co) v^(1/3).
        const double flat = 1.0 - ci, ramp = (ci - co) / 3.0;
        if (u * (flat + ramp) < flat)
            mu = ci + (1.0 - ci) * v;
        else
            mu = co + (ci - co) * std::cbrt(v);
    } else {
        // [co + w, 1] flat, weight 1 - co - w; the band [co, co + w] weight w/2, density
        // 3t^2 - 2t^3 in t = (mu - co)/w, whose normalised CDF F(t) = 2t^3 - t^4 is increasing
        // on [0, 1]: F(t) = v by bisection (deterministic, 48 halvings: below double's step).
        const double w = double(band), flat = 1.0 - co - w, ramp = 0.5 * w;
        if (u * (flat + ramp) < flat) {
            mu = co + w + flat * v;
        } else {
            double lo = 0.0, hi = 1.0;
            for (int i = 0; i < 48; ++i) {
                const double t = 0.5 * (lo + hi);
                (2.0 * t * t * t - t * t * t * t < v ? lo : hi) = t;
            }
            mu = co + w * 0.5 * (lo + hi);
        }
    }
    return std::min(1.0, std::max(-1.0, mu));
}

double sunSpreadFactor(float angle) {
    return 2.0 / (1.0 + std::cos(0.5 * double(angle)));
}

double spotSolidAngle(float innerAngle, float outerAngle) {
    // Integral of falloff over the sphere, in mu = cos(angle): 2 pi [ int_{ci}^{1} 1 dmu +
    // int_{co}^{ci} ((mu - co) / (ci - co))^2 dmu ] = 2 pi [(1 - ci) + (ci - co) / 3].
    const double ci = std::cos(double(innerAngle)), co = std::cos(double(outerAngle));
    return 2.0 * kPi * ((1.0 - ci) + (ci - co) / 3.0);
}

BoundingSphere boundingSphere(const Scene& scene) {
    const Bounds b = scene.bounds();
    BoundingSphere s;
    if (b.empty()) return s;
    s.centre = 0.5 * (b.lo + b.hi);
    // 0.1% larger than the box's half-diagonal, so a photon disc tangent to the sphere starts
    // clear of every triangle.
    s.radius = 0.5 * glm::length(b.hi - b.lo) * 1.001;
    return s;
}

void appendScene(Scene& scene, const Scene& other) {
    uint32_t vOff = static_cast<uint32_t>(scene.positions.size());
    uint32_t mOff = static_cast<uint32_t>(scene.materials.size());
    scene.positions.insert(scene.positions.end(), other.positions.begin(), other.positions.end());
    for (auto t : other.triangles)
        scene.triangles.push_back({t[0] + vOff, t[1] + vOff, t[2] + vOff});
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
    // Lightmap UVs and objects: likewise, the other part's objects renumbered after ours.
    if (!scene.triangleLightmapUV.empty() || !other.triangleLightmapUV.empty()) {
        const float nan = std::nanf("");
        const std::array<glm::vec2, 3> none{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
        const size_t before = scene.triangles.size() - other.triangles.size();
        scene.triangleLightmapUV.resize(before, none);
        scene.triangleLightmapObject.resize(before, Scene::kNoLightmap);
        const uint32_t oOff = static_cast<uint32_t>(scene.lightmapObjects.size());
        if (other.triangleLightmapUV.empty()) {
            scene.triangleLightmapUV.resize(scene.triangles.size(), none);
            scene.triangleLightmapObject.resize(scene.triangles.size(), Scene::kNoLightmap);
        } else {
            scene.triangleLightmapUV.insert(scene.triangleLightmapUV.end(),
                                            other.triangleLightmapUV.begin(),
                                            other.triangleLightmapUV.end());
            for (uint32_t o : other.triangleLightmapObject)
                scene.triangleLightmapObject.push_back(o == Scene::kNoLightmap ? o : o + oOff);
        }
        scene.lightmapObjects.insert(scene.lightmapObjects.end(), other.lightmapObjects.begin(),
                                     other.lightmapObjects.end());
    }
    scene.materials.insert(scene.materials.end(), other.materials.begin(), other.materials.end());
    scene.pointLights.insert(scene.pointLights.end(), other.pointLights.begin(),
                             other.pointLights.end());
    scene.spotLights.insert(scene.spotLights.end(), other.spotLights.begin(),
                            other.spotLights.end());
    scene.directionalLights.insert(scene.directionalLights.end(), other.directionalLights.begin(),
                                   other.directionalLights.end());
    scene.areaLights.insert(scene.areaLights.end(), other.areaLights.begin(),
                            other.areaLights.end());
    scene.environment.radiance += other.environment.radiance;
    scene.cameras.insert(scene.cameras.end(), other.cameras.begin(), other.cameras.end());
    scene.skippedDegenerate += other.skippedDegenerate;
    scene.importNotes.insert(scene.importNotes.end(), other.importNotes.begin(),
                             other.importNotes.end());
    scene.inputFiles.insert(scene.inputFiles.end(), other.inputFiles.begin(),
                            other.inputFiles.end());
}

namespace {
std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
}

// A limit as the scene holds its values: a float, so a value given as exactly the limit (1e30,
// read as a double and checked against it by the scene readers) is within it after rounding
// to float (1e30f is 1.0000000150e30).
/// Largest mean irradiance (the largest channel of the total emitted power over the surface
/// area), W/m^2. An emitter at the largest radiance, kMaxEmission, has an exitance of pi * 1e30
/// W/m^2, so a scene of such emitters passes; float's 3.4e38 then leaves a cluster 3e6 times
/// brighter than the mean (a kernel-limited peak is at most ~ area / (pi h^2) times the mean).
/// Beyond that the cache write refuses the irradiance grid (vdbio/cache_io.cpp).
constexpr double kMaxMeanIrradiance = 1e32;

double floatLimit(double limit) {
    return double(float(limit));
}

// @p v for a message saying it is beyond @p limit: with the digits that tell it from the
// limit (1.0001e30 is not printed as the limit's "1e+30").
std::string beyond(double v, double limit) {
    if (num(v) != num(limit)) return num(v);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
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
    for (const SpotLight& l : scene.spotLights)
        p += glm::dvec3(l.intensity) * spotProfile(l).solidAngle();
    for (const AreaLight& l : scene.areaLights) p += glm::dvec3(l.power);
    if (!scene.directionalLights.empty() || scene.environment.present()) {
        const double r = boundingSphere(scene).radius * scene.metersPerUnit;  // metres
        for (const DirectionalLight& l : scene.directionalLights)
            p += glm::dvec3(l.irradiance) * (kPi * r * r) * sunSpreadFactor(l.angle);
        p += glm::dvec3(scene.environment.radiance) * (4.0 * kPi * kPi * r * r);
    }
    return p;
}

void checkSceneLimits(const Scene& scene) {
    const std::string& file = scene.sourcePath;
    auto checkRadius = [](float r, const std::string& where) {
        if (!(r >= 0.f && r <= float(kMaxWorldCoordinate)))
            throw InputError(where + "radius " + num(r) + " is not in [0, " +
                             kMaxWorldCoordinateText + "] world units");
    };
    if (!(scene.metersPerUnit >= kMinMetersPerUnit && scene.metersPerUnit <= kMaxMetersPerUnit))
        throw InputError(file + ": meters_per_unit " + num(scene.metersPerUnit) +
                         " is out of range [" + num(kMinMetersPerUnit) + ", " +
                         num(kMaxMetersPerUnit) + "]");
    for (const Material& m : scene.materials)
        for (int k = 0; k < 3; ++k) {
            const double e = m.emission[k];
            if (!std::isfinite(e) || e < 0 || e > floatLimit(kMaxEmission))
                throw InputError(file + ": material '" + m.name + "': emission " +
                                 beyond(e, kMaxEmission) + " is not a radiance in [0, " +
                                 num(kMaxEmission) + "] W/(sr m^2)");
            if (!std::isfinite(m.albedo[k]))
                throw InputError(file + ": material '" + m.name + "': albedo is not finite");
        }
    for (size_t i = 0; i < scene.pointLights.size(); ++i) {
        const PointLight& l = scene.pointLights[i];
        const std::string where = file + ": point light " + std::to_string(i) +
                                  (l.name.empty() ? "" : " '" + l.name + "'") + ": ";
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(l.position[k]) || std::abs(l.position[k]) > kMaxWorldCoordinate)
                throw InputError(where + "position must be finite and within " +
                                 kMaxWorldCoordinateText + " world units");
            if (!std::isfinite(l.power[k]) || l.power[k] < 0 ||
                l.power[k] > floatLimit(kMaxTotalPower))
                throw InputError(where + "power " + beyond(l.power[k], kMaxTotalPower) +
                                 " is not in [0, " + num(kMaxTotalPower) + "] W");
        }
        checkRadius(l.radius, where);
    }
    auto lightName = [](const char* kind, size_t i, const std::string& name) {
        return std::string(kind) + " " + std::to_string(i) +
               (name.empty() ? "" : " '" + name + "'") + ": ";
    };
    auto checkPosition = [&](const glm::vec3& v, const std::string& where) {
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(v[k]) || std::abs(v[k]) > kMaxWorldCoordinate)
                throw InputError(where + "position must be finite and within " +
                                 kMaxWorldCoordinateText + " world units");
    };
    auto checkDirection = [&](const glm::vec3& v, const std::string& where) {
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(v[k])) throw InputError(where + "direction is not finite");
        if (!(glm::length(glm::dvec3(v)) > 0.0)) throw InputError(where + "direction is zero");
    };
    auto checkAmount = [&](const glm::vec3& v, double limit, const std::string& where,
                           const char* what, const char* unit) {
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(v[k]) || v[k] < 0 || v[k] > floatLimit(limit))
                throw InputError(where + what + " " + beyond(v[k], limit) + " is not in [0, " +
                                 num(limit) + "] " + unit);
    };
    for (size_t i = 0; i < scene.spotLights.size(); ++i) {
        const SpotLight& l = scene.spotLights[i];
        const std::string where = file + ": " + lightName("spot light", i, l.name);
        checkPosition(l.position, where);
        checkDirection(l.direction, where);
        checkAmount(l.intensity, kMaxIntensity, where, "intensity", "W/sr");
        if (!(l.outerAngle > 0.f && l.outerAngle <= float(0.5 * kPi) && l.innerAngle >= 0.f &&
              l.innerAngle <= l.outerAngle))
            throw InputError(where + "cone angles inner " + num(l.innerAngle) + ", outer " +
                             num(l.outerAngle) +
                             " rad are not 0 <= inner <= outer <= pi/2, outer > 0");
        if (l.curve == SpotCurve::Blender && !(l.blend >= 0.f && l.blend <= 1.f))
            throw InputError(where + "blend " + num(l.blend) + " is not in [0, 1]");
        checkRadius(l.radius, where);
    }
    for (size_t i = 0; i < scene.directionalLights.size(); ++i) {
        const DirectionalLight& l = scene.directionalLights[i];
        const std::string where = file + ": " + lightName("directional light", i, l.name);
        checkDirection(l.direction, where);
        checkAmount(l.irradiance, kMaxIrradiance, where, "irradiance", "W/m^2");
        if (!(l.angle >= 0.f && l.angle <= float(kPi)))
            throw InputError(where + "angle " + num(l.angle) + " rad is not in [0, pi]");
    }
    for (size_t i = 0; i < scene.areaLights.size(); ++i) {
        const AreaLight& l = scene.areaLights[i];
        const std::string where = file + ": " + lightName("area light", i, l.name);
        checkPosition(l.position, where);
        checkDirection(l.direction, where);
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(l.xAxis[k])) throw InputError(where + "x axis is not finite");
        const glm::dvec3 d = glm::normalize(glm::dvec3(l.direction)), x(l.xAxis);
        const double xl = glm::length(x);
        // Perpendicular to within ~0.06 degrees (a float-rounded basis passes).
        if (!(xl > 0.0) || std::abs(glm::dot(d, x / xl)) > 1e-3)
            throw InputError(where +
                             "x axis must be a non-zero vector perpendicular to the direction");
        for (const float s : {l.sizeX, l.sizeY})
            if (!(s > 0.f && s <= float(kMaxWorldCoordinate)))
                throw InputError(where + "size " + num(s) + " is not in (0, " +
                                 kMaxWorldCoordinateText + "] world units");
        checkAmount(l.power, kMaxTotalPower, where, "power", "W");
    }
    checkAmount(scene.environment.radiance, kMaxRadiance, file + ": environment: ", "radiance",
                "W/(sr m^2)");
    const glm::dvec3 p = totalEmittedPower(scene);
    for (int k = 0; k < 3; ++k)
        if (!(p[k] <= floatLimit(kMaxTotalPower)))
            throw InputError(file + ": the lights emit " + beyond(p[k], kMaxTotalPower) +
                             " W in total, more than " + num(kMaxTotalPower) +
                             " W (lower the emission or the scene's scale)");
    // The cache holds irradiance as float (at most 3.4e38 W/m^2): the mean irradiance, the total
    // power over the surface area, is bounded (kMaxMeanIrradiance) so that a cluster far
    // brighter than the mean still fits (a 1e27 W light in a sub-micron scene baked Inf).
    double area = 0.0;  // m^2
    for (size_t t = 0; t < scene.triangleCount(); ++t)
        area += 0.5 * glm::length(scene.geometricNormal(t));
    area *= scene.metersPerUnit * scene.metersPerUnit;
    const double power = std::max({p.x, p.y, p.z});
    if (area > 0.0 && !(power / area <= kMaxMeanIrradiance))
        throw InputError(file + ": the lights' " + num(power) + " W over the scene's " + num(area) +
                         " m^2 of surface is a mean irradiance of " + num(power / area) +
                         " W/m^2, more than " + num(kMaxMeanIrradiance) +
                         " (irradiance is stored as float; lower the power or "
                         "enlarge the scene)");
}

}  // namespace vdb_bake
