// The scene's light sources: emissive triangles (area lights, front face only) and point lights.
//
// Scene stage. Sampling lights by power drives photon emission; the renderer's next-event
// estimation samples them too. Powers are in W (area-light power = pi * Le * area, area in m^2).
#pragma once

#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

class LightSet {
public:
    /// Throws InputError naming the scene file when it has no light with non-zero power.
    explicit LightSet(const Scene& scene);

    struct Light {
        bool isPoint = false;
        uint32_t triangle = ~0u;     ///< area light: index into Scene::triangles
        glm::vec3 position{0.f};     ///< point light: world space
        glm::vec3 power{0.f};        ///< W per channel
        float area = 0.f;            ///< area light: world units^2
    };

    /// A photon leaving a light. `power` is the light's power divided by the probability of
    /// choosing it, so the mean over samples is the total power; divide by the photon count.
    struct Emission {
        glm::vec3 origin, direction, power;
    };
    Emission emit(Rng& rng) const;

    const std::vector<Light>& lights() const { return mLights; }
    glm::dvec3 totalPower() const { return mTotalPower; }  ///< W per channel
    /// Probability of choosing light @p i (proportional to its summed RGB power).
    double probability(size_t i) const { return mProbability[i]; }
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
    glm::dvec3 mTotalPower{0.0};
    float mEpsilon = 0.f;
};

}  // namespace vdb_bake
