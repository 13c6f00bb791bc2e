// The scene's light sources: emissive triangles (area lights, front face only), point lights,
// spot lights, Blender's area lights (shape lights: a rectangle or an ellipse, scene.h's
// AreaLight), directional (sun) lights and a constant environment (sky).
//
// Scene stage. Sampling lights by power drives photon emission; the renderer's next-event
// estimation samples them too. Powers are in W: area light pi * Le * area (area in m^2; with an
// emission map Le is the triangle's mean, meanTriangleEmission in texture.h, and each photon
// carries the emission at its own point; a triangle the map leaves black is no light); spot
// I * spotSolidAngle (scene.h), with a radius or not (roundOrigin); a shape light its power;
// the directional and environment lights send their photons from a disc of the scene's
// bounding-sphere radius R (boundingSphere, scene.h) facing the scene, so
// their power is what crosses that sphere: a sun E_perp * pi R^2, a sky of radiance L
// L * 4 pi^2 R^2 (each of the 4 pi sr of directions brings L * pi R^2 through its disc; the same
// as pi L, the irradiance under an open sky, over the sphere's 4 pi R^2). R in metres.
// Light order (and so the CDF) is area, point, spot, shape, directional, environment: a scene
// without some type samples exactly as before that type existed.
#pragma once

#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

class LightSet {
public:
    /// Throws InputError naming the scene file when it has no light with non-zero power.
    /// The scene must outlive the set.
    explicit LightSet(const Scene& scene);

    /// Area: an emissive triangle; Shape: an AreaLight (rectangle or ellipse).
    enum class Type { Area, Point, Spot, Shape, Directional, Environment };
    struct Light {
        Type type = Type::Area;
        uint32_t triangle = ~0u;  ///< area light: index into Scene::triangles
        glm::vec3 position{0.f};  ///< point and spot light, shape light's centre: world space
        glm::vec3 power{0.f};     ///< W per channel
        float area = 0.f;         ///< area and shape light: world units^2
        /// Spot: unit axis; shape: unit normal of the side it lights; directional: unit
        /// direction of travel.
        glm::vec3 direction{0.f};
        glm::vec3 intensity{0.f};              ///< spot: on the axis, W/sr
        float cosInner = 1.f, cosOuter = 1.f;  ///< spot: cosines of the cone half-angles
        SpotProfile spot;                      ///< spot: the falloff (either curve)
        glm::vec3 irradiance{0.f};             ///< directional: perpendicular to the light, W/m^2
        /// Directional with an angle: 1 - cos of its half-angle (0: parallel) and the cone's
        /// solid angle 2 pi (1 - cos), sr; its radiance (in `radiance`) E / (pi sin^2).
        double sunOneMinusCos = 0.0;
        float sunSolidAngle = 0.f;
        glm::vec3 radiance{0.f};  ///< environment, shape light, sun with an angle: W/(sr m^2)
        /// Shape light: its half extents along its local X and Y (world space vectors) and
        /// its outline.
        glm::vec3 halfX{0.f}, halfY{0.f};
        AreaShape shape = AreaShape::Rectangle;
        /// Point and spot light with a radius (world units; 0: a point): a sphere, or with
        /// softFalloff a disc facing each receiver (Blender's), of radiance `radiance` (W/(sr
        /// m^2); a spot's on its axis).
        float radius = 0.f;
        bool softFalloff = true;
        bool isPoint() const { return type == Type::Point; }
        /// A point or spot light with a radius (not a delta: rays can meet it).
        bool isRound() const { return radius > 0.f; }
        /// A sun with an angular diameter (a disc in the sky, not a delta).
        bool isSunDisc() const { return type == Type::Directional && sunOneMinusCos > 0.0; }
        /// Directional and environment lights are at infinity (shadow rays have no end).
        bool atInfinity() const { return type == Type::Directional || type == Type::Environment; }
    };

    /// A photon leaving a light. `power` is the light's power divided by the probability of
    /// choosing it, so the mean over samples is the total power; divide by the photon count.
    /// Spot photons leave within the outer cone, distributed exactly as the falloff (so all
    /// carry the same power); directional and environment photons start on a disc of radius R
    /// tangent to the bounding sphere on the side they come from (environment: the direction
    /// uniform over the sphere), uniformly over its area.
    struct Emission {
        glm::vec3 origin, direction, power;
    };
    Emission emit(Rng& rng) const;

    const std::vector<Light>& lights() const { return mLights; }
    /// The environment's radiance, W/(sr m^2) (zero when the scene has none): what a ray that
    /// leaves the scene sees.
    glm::vec3 environmentRadiance() const { return mEnvironment; }
    glm::dvec3 totalPower() const { return mTotalPower; }  ///< W per channel
    /// Probability of choosing light @p i (proportional to its summed RGB power).
    double probability(size_t i) const { return mProbability[i]; }
    /// Index of the area light of triangle @p triangle, kNoLight when it is none (for multiple
    /// importance sampling: a BSDF-sampled ray that meets an emitter).
    static constexpr size_t kNoLight = ~size_t(0);
    size_t areaLightIndex(uint32_t triangle) const;
    /// Probability of choosing the environment light, 0 when there is none.
    double environmentProbability() const;
    /// The shape lights are lights()[shapeBegin() .. shapeEnd()).
    size_t shapeBegin() const { return mShapeBegin; }
    size_t shapeEnd() const { return mShapeEnd; }
    /// True when some sun has an angular diameter (Light::isSunDisc): rays leaving the scene
    /// may look into it.
    bool hasSunDiscs() const { return mSunDiscs; }
    /// The point and spot lights are lights()[roundBegin() .. shapeBegin()); some have a
    /// radius when hasRoundLights().
    size_t roundBegin() const { return mAreaLights; }
    bool hasRoundLights() const { return mRound; }
    /// The falloff of round light @p l along unit direction @p w leaving it (a spot's cone; 1
    /// for a point light).
    static float roundFalloff(const Light& l, const glm::vec3& w);
    /// A point @p y of round light @p l for a receiver at @p o, from two uniform numbers, and
    /// the solid-angle density @p pdf (seen from o) it was drawn with: uniform over the disc
    /// facing o, or over the cone of directions the sphere fills. False when o is inside it.
    static bool roundSample(const Light& l, const glm::vec3& o, float u1, float u2, glm::vec3& y,
                            float& pdf);
    /// The distance t in (0, tmax) at which the ray o + t d (d unit) meets round light @p l
    /// (the disc facing o, or the sphere), with the density @p pdf roundSample would have drawn
    /// that direction with; -1 when it does not.
    static float roundHit(const Light& l, const glm::vec3& o, const glm::vec3& d, float tmax,
                          float& pdf);
    /// A point of shape light @p l from two uniform numbers, uniform over its area.
    static glm::vec3 shapePoint(const Light& l, float u1, float u2);
    /// The distance t in (0, tmax) at which the ray o + t d (d unit) meets the lit side of
    /// shape light @p l, or -1 when it does not (misses it, meets its back, or runs parallel).
    static float shapeHit(const Light& l, const glm::vec3& o, const glm::vec3& d, float tmax);
    /// Index of a light chosen with probability(i), from one uniform number.
    size_t choose(float u) const;
    /// The same choice from @p u in [0, 1), with @p u's position inside the chosen light's
    /// interval of the CDF rescaled to [0, 1) in @p remapped: a second uniform number from the
    /// first, so a stratified @p u stays stratified over the chosen light (renderer samplers).
    size_t choose(float u, float& remapped) const;

private:
    const Scene& mScene;
    std::vector<Light> mLights;
    std::vector<double> mCdf, mProbability;
    size_t mAreaLights = 0;  // the first lights, in increasing triangle order
    size_t mShapeBegin = 0, mShapeEnd = 0;
    bool mSunDiscs = false, mRound = false;
    // A photon's origin on round light @p l for direction @p d (emit).
    static glm::vec3 roundOrigin(const Light& l, const glm::vec3& d, Rng& rng);
    glm::dvec3 mTotalPower{0.0};
    float mEpsilon = 0.f;
    BoundingSphere mSphere;
    glm::vec3 mEnvironment{0.f};
};

}  // namespace vdb_bake
